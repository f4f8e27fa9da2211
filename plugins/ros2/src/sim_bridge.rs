//! The simulated world (tines-sim) as a ROS 2 cell, for the end-to-end test and for
//! trying a ROS 2 setup without hardware: the world runs in real time in this process and
//! publishes what a real cell's drivers would (wrench at the sensor rate, tool pose, both
//! RGB-D cameras with CameraInfo), tracks the streamed setpoints and twists, and answers
//! the operator's services. Topic names are config/ros2.yaml's.
//!
//! The world's own guards are not used: guards are enforced by tines from the wrench
//! stream, as on a real arm.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use tines_sim::{Catalog, Plate, SimConfig, World};

use crate::config::{LinkConfig, QosConfig};
use crate::link::Link;
use crate::msgs::*;
use crate::pose::{from_ros, to_ros};
use crate::Ros2Error;

/// What to simulate and where to publish it.
#[derive(Clone, Debug)]
pub struct SimBridgeOptions {
    pub foods: std::path::PathBuf,
    pub plate: std::path::PathBuf,
    pub seed: u64,
    pub items: Option<usize>,
    pub domain_id: u16,
    /// Camera frames a second (each camera), default 10.
    pub camera_hz: f64,
}

/// The world's outcome when the bridge stops: the sim's per-item summary.
pub struct SimBridgeReport {
    pub summary: (usize, usize),
    pub items_left: usize,
    pub sim_seconds: f64,
}

fn stamp(wall0: SystemTime, t: Duration) -> Time {
    Time::from_system(wall0 + t)
}

fn image_msgs(f: &tines_sim::CameraFrame, header: &Header) -> (Image, Image, CameraInfo) {
    let (w, h) = (f.rgb.width, f.rgb.height);
    let color = Image {
        header: header.clone(),
        height: h,
        width: w,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: 3 * w,
        data: f.rgb.data.clone().into(),
    };
    let mut depth_bytes = Vec::with_capacity(f.depth.data.len() * 4);
    for z in &f.depth.data {
        depth_bytes.extend_from_slice(&z.to_le_bytes());
    }
    let depth = Image {
        header: header.clone(),
        height: h,
        width: w,
        encoding: "32FC1".into(),
        is_bigendian: 0,
        step: 4 * w,
        data: depth_bytes.into(),
    };
    let i = f.intrinsics;
    let info = CameraInfo {
        header: header.clone(),
        height: h,
        width: w,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [i.fx, 0.0, i.cx, 0.0, i.fy, i.cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            i.fx, 0.0, i.cx, 0.0, 0.0, i.fy, i.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        ..CameraInfo::default()
    };
    (color, depth, info)
}

/// Runs the world until `stop` is set; returns its outcome.
pub fn run(opts: &SimBridgeOptions, stop: &AtomicBool) -> Result<SimBridgeReport, Ros2Error> {
    run_with(opts, stop, &AtomicBool::new(false))
}

/// [`run`], setting `ready` once the world runs in real time.
pub fn run_with(
    opts: &SimBridgeOptions,
    stop: &AtomicBool,
    ready: &AtomicBool,
) -> Result<SimBridgeReport, Ros2Error> {
    let cfg_err = |key: &str, e: String| Ros2Error::Config {
        key: key.into(),
        reason: e,
    };
    let catalog = Catalog::load(&opts.foods).map_err(|e| cfg_err("foods", e.to_string()))?;
    let mut plate =
        Plate::load(&opts.plate, &catalog).map_err(|e| cfg_err("plate", e.to_string()))?;
    if let Some(n) = opts.items {
        plate.items = Some(n);
        for e in &mut plate.entries {
            if e.count.take().is_some() {
                e.weight = 1.0;
            }
        }
    }
    let sim = SimConfig::default();
    let mut world = World::new(&catalog, &plate, opts.seed, sim.clone());
    let link = Link::open(&LinkConfig {
        domain_id: opts.domain_id,
        node: "tines_sim_cell".into(),
        namespace: "/".into(),
    })?;
    let sensor = QosConfig::SENSOR;
    let reliable = QosConfig::DEFAULT;
    // A deep history: the 1 kHz stream must not lose samples while the DDS send thread
    // waits for a core (a loaded machine, a render).
    let ft_qos = QosConfig {
        depth: 1000,
        ..sensor
    };
    let wrench_pub =
        link.publisher::<WrenchStamped>("/ft/wrench", ("geometry_msgs", "WrenchStamped"), &ft_qos)?;
    let pose_pub =
        link.publisher::<PoseStamped>("/arm/pose", ("geometry_msgs", "PoseStamped"), &sensor)?;
    let target_sub = link.subscribe::<PoseStamped>(
        "/arm/target_pose",
        ("geometry_msgs", "PoseStamped"),
        &reliable,
    )?;
    let twist_sub = link.subscribe::<TwistStamped>(
        "/arm/target_twist",
        ("geometry_msgs", "TwistStamped"),
        &reliable,
    )?;
    let image = ("sensor_msgs", "Image");
    let info_t = ("sensor_msgs", "CameraInfo");
    let cams = ["overhead", "wrist"].map(|c| {
        Ok::<_, Ros2Error>((
            link.publisher::<Image>(&format!("/{c}/color/image_raw"), image, &sensor)?,
            link.publisher::<Image>(
                &format!("/{c}/aligned_depth_to_color/image_raw"),
                image,
                &sensor,
            )?,
            link.publisher::<CameraInfo>(&format!("/{c}/color/camera_info"), info_t, &sensor)?,
        ))
    });
    let [overhead, wrist] = cams;
    let (overhead, wrist) = (overhead?, wrist?);
    let fork_srv = link.server::<TriggerRequest, TriggerResponse>(
        "/operator/remove_from_fork",
        ("std_srvs", "Trigger"),
    )?;
    let item_srv = link.server::<RemoveItemAtRequest, TriggerResponse>(
        "/operator/remove_item_at",
        ("tines_msgs", "RemoveItemAt"),
    )?;
    let publish = |r: Result<(), String>| {
        if let Err(e) = r {
            eprintln!("tines-ros2-sim: {e}");
        }
    };
    // The first render of each camera fills the renderer's caches (hundreds of ms in a
    // debug build): do it before the clock starts, so the 1 kHz loop never stalls on it.
    let _ = (world.overhead_frame(), world.wrist_frame());
    let wall0 = SystemTime::now();
    let start = Instant::now();
    ready.store(true, Ordering::SeqCst);
    let period = Duration::from_millis(1);
    let camera_period = Duration::from_secs_f64(1.0 / opts.camera_hz.clamp(0.1, 60.0));
    let mut next_pose = Duration::ZERO;
    let mut next_camera = Duration::ZERO;
    let mut next_is_wrist = false;
    let mut twist_until: Option<Duration> = None;
    let mut answered_fork = Vec::new();
    let mut answered_item = Vec::new();
    while !stop.load(Ordering::SeqCst) {
        let t = start.elapsed();
        // Commands: the newest setpoint or twist wins.
        let mut target = None;
        while let Ok(Some((m, _))) = target_sub.take() {
            target = Some(m);
        }
        if let Some(m) = target {
            if let Some(p) = from_ros(&m.pose) {
                world.move_to(
                    tines_sim::ForkPose {
                        position: p.position,
                        roll: p.roll,
                        pitch: p.pitch,
                    },
                    sim.max_speed_m_s,
                    sim.max_angular_speed_rad_s,
                    None,
                );
                twist_until = None;
            }
        }
        let mut twist = None;
        while let Ok(Some((m, _))) = twist_sub.take() {
            twist = Some(m);
        }
        if let Some(m) = twist {
            let v = m.twist;
            let zero = v.linear.to_array().iter().all(|c| *c == 0.0)
                && v.angular.y == 0.0
                && v.angular.z == 0.0;
            if zero {
                if twist_until.take().is_some() {
                    world.stop();
                }
            } else {
                // A servo controller's watchdog: a twist holds for 100 ms unless renewed.
                world.move_velocity(
                    tines_sim::ForkVelocity {
                        linear: v.linear.to_array(),
                        roll_rate: v.angular.z,
                        pitch_rate: v.angular.y,
                    },
                    Duration::from_millis(100),
                    None,
                );
                twist_until = Some(t + Duration::from_millis(100));
            }
        }
        world.step_to(t);
        for s in world.drain_ft_samples() {
            publish(
                wrench_pub
                    .publish(WrenchStamped {
                        header: Header {
                            stamp: stamp(wall0, s.t),
                            frame_id: "ft_sensor".into(),
                        },
                        wrench: Wrench {
                            force: Vector3::from_array(s.force),
                            torque: Vector3::from_array(s.torque),
                        },
                    })
                    .map_err(|e| format!("{e:?}")),
            );
        }
        if t >= next_pose {
            next_pose = t + Duration::from_millis(4);
            let p = world.robot_state().pose;
            publish(
                pose_pub
                    .publish(PoseStamped {
                        header: Header {
                            stamp: stamp(wall0, t),
                            frame_id: "base_link".into(),
                        },
                        pose: to_ros(&crate::pose::ForkPose {
                            position: p.position,
                            roll: p.roll,
                            pitch: p.pitch,
                        }),
                    })
                    .map_err(|e| format!("{e:?}")),
            );
        }
        // One camera per cycle, alternating, and none while the loop is behind: a render
        // (tens of ms in a debug build) must not starve the wrench and pose streams.
        let behind = start.elapsed().saturating_sub(t) > Duration::from_millis(5);
        if t >= next_camera && !behind {
            let (frame, pubs) = if next_is_wrist {
                (world.wrist_frame(), &wrist)
            } else {
                (world.overhead_frame(), &overhead)
            };
            if next_is_wrist {
                next_camera = t + camera_period;
            }
            next_is_wrist = !next_is_wrist;
            let header = Header {
                stamp: stamp(wall0, t),
                frame_id: "camera_color_optical_frame".into(),
            };
            let (c, d, i) = image_msgs(&frame, &header);
            publish(pubs.2.publish(i).map_err(|e| format!("{e:?}")));
            publish(pubs.1.publish(d).map_err(|e| format!("{e:?}")));
            publish(pubs.0.publish(c).map_err(|e| format!("{e:?}")));
        }
        // The operator. A repeated request (the client re-sends until answered) gets the
        // first answer again instead of acting twice.
        while let Ok(Some((id, _))) = fork_srv.receive_request() {
            let resp = match answered_fork.iter().find(|(i, _)| *i == id) {
                Some((_, r)) => Clone::clone(r),
                None => {
                    let r = match world.operator().remove_from_fork() {
                        // The sim's operator answers with the item's name, None for nothing.
                        Some(name) => TriggerResponse {
                            success: true,
                            message: name,
                        },
                        None => TriggerResponse {
                            success: false,
                            message: "the operator finds nothing on the fork".into(),
                        },
                    };
                    answered_fork.push((id, r.clone()));
                    r
                }
            };
            let _ = fork_srv.send_response(id, resp);
        }
        while let Ok(Some((id, req))) = item_srv.receive_request() {
            let resp = match answered_item.iter().find(|(i, _)| *i == id) {
                Some((_, r)) => Clone::clone(r),
                None => {
                    let r = match world.operator().remove_item_at(req.point.to_array()) {
                        Some(name) => TriggerResponse {
                            success: true,
                            message: name,
                        },
                        None => TriggerResponse {
                            success: false,
                            message: format!(
                                "the operator finds no item on the plate at ({:.3}, {:.3})",
                                req.point.x, req.point.y
                            ),
                        },
                    };
                    answered_item.push((id, r.clone()));
                    r
                }
            };
            let _ = item_srv.send_response(id, resp);
        }
        let next = start + t + period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        }
    }
    let left = world.annotator().items().len();
    Ok(SimBridgeReport {
        summary: world.experimenter_record().summary(),
        items_left: left,
        sim_seconds: world.time().as_secs_f64(),
    })
}

/// Runs the bridge on a thread until the returned handle is stopped.
pub struct SimBridge {
    stop: Arc<AtomicBool>,
    ready: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<SimBridgeReport, Ros2Error>>>,
}

impl SimBridge {
    pub fn spawn(opts: SimBridgeOptions) -> SimBridge {
        let stop = Arc::new(AtomicBool::new(false));
        let ready = Arc::new(AtomicBool::new(false));
        let (s, r) = (stop.clone(), ready.clone());
        let thread = std::thread::spawn(move || run_with(&opts, &s, &r));
        SimBridge {
            stop,
            ready,
            thread: Some(thread),
        }
    }

    /// Waits until the world runs (true) or the bridge ended or `timeout` passed (false).
    pub fn wait_ready(&self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while !self.ready.load(Ordering::SeqCst) {
            if Instant::now() >= deadline || self.thread.as_ref().is_none_or(|t| t.is_finished()) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        true
    }

    pub fn stop(mut self) -> Result<SimBridgeReport, Ros2Error> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r,
            _ => Err(Ros2Error::Refused {
                reason: "the sim bridge thread panicked".into(),
            }),
        }
    }
}

impl Drop for SimBridge {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::config::Extrinsics;

    fn extrinsics(v: &serde_json::Value) -> nalgebra::Isometry3<f64> {
        let e: Extrinsics = serde_json::from_value(v.clone()).unwrap();
        e.isometry()
    }

    /// config/ros2.yaml calibrates the cameras of the simulated cell: its numbers must be
    /// the sim's, or the end-to-end run would deproject items to the wrong places.
    #[test]
    fn config_ros2_yaml_has_the_sim_cells_camera_calibration() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let text = std::fs::read_to_string(root.join("config/ros2.yaml")).unwrap();
        let cfg: serde_json::Value = serde_saphyr::from_str(&text).unwrap();
        let sim = tines_sim::SimConfig::default();
        let look =
            |c: &tines_sim::CameraConfig| tines_sim::render::look_at(c.position, c.look_at, c.up);
        let s = &cfg["services"];
        let pairs = [
            (
                extrinsics(&s["overhead_camera"]["config"]["camera_to_robot"]),
                look(&sim.overhead),
            ),
            (
                extrinsics(&s["wrist_camera"]["config"]["mount"]["tool_to_camera"]),
                look(&sim.wrist),
            ),
        ];
        for (cfg, want) in pairs {
            let d = cfg.inverse() * want;
            assert!(d.translation.vector.norm() < 1e-6, "{cfg} vs {want}");
            assert!(d.rotation.angle() < 1e-6, "{cfg} vs {want}");
        }
    }
}
