//! The drivers as a tines plugin (`plugins: [ros2]`, `libtines_ros2.so`).
//!
//! | service type | interface | config |
//! |---|---|---|
//! | `Ros2ForceTorque` | ForceTorque | [`FtConfig`](crate::config::FtConfig) |
//! | `Ros2Camera` | Camera | [`CameraConfig`](crate::config::CameraConfig) |
//! | `Ros2Robot` | Robot | [`RobotConfig`](crate::config::RobotConfig) |
//!
//! Stamps go onto the engine clock by age: a message stamped (or, with `stamps: arrival`,
//! received) `d` seconds ago on the wall clock gets `now() - d`, so they compare with the
//! tree's time. A stamp from the future (clock skew) counts as now.

use std::time::Duration;

use crossbeam_channel::RecvTimeoutError;
use tines_feeding::fork::{ForkPose, ForkRates};
use tines_sdk::prelude::*;
use tines_sdk::services::{
    camera_service, force_torque_service, robot_service, Intrinsics, OwnedFrame,
};

use crate::config::{CameraConfig, FtConfig, RobotConfig, StampSource};
use crate::{ArmDriver, CameraDriver, FtDriver, Health, MotionState};

fn engine_stamp(age_s: f64) -> f64 {
    tines_sdk::host::now() - age_s.max(0.0)
}

/// ForceTorque from a WrenchStamped topic.
pub struct Ros2ForceTorque {
    driver: FtDriver,
}

impl Ros2ForceTorque {
    fn convert(&self, s: &crate::FtSample) -> FtSample {
        let age = match self.driver.config().stamps {
            StampSource::Header => s.stamp.age_s(),
            StampSource::Arrival => s.received.elapsed().as_secs_f64(),
        };
        FtSample {
            stamp: engine_stamp(age),
            force: s.force,
            torque: s.torque,
        }
    }
}

impl ForceTorqueService for Ros2ForceTorque {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: FtConfig = init.config()?;
        Ok(Ros2ForceTorque {
            driver: FtDriver::start(cfg).map_err(|e| e.to_string())?,
        })
    }

    fn read(&self, out: &mut [FtSample], timeout: f64) -> usize {
        let rx = self.driver.samples();
        let mut n = 0;
        if timeout > 0.0 && !out.is_empty() {
            match rx.recv_timeout(Duration::from_secs_f64(timeout.min(3600.0))) {
                Ok(s) => {
                    out[0] = self.convert(&s);
                    n = 1;
                }
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return 0,
            }
        }
        while n < out.len() {
            match rx.try_recv() {
                Ok(s) => {
                    out[n] = self.convert(&s);
                    n += 1;
                }
                Err(_) => break,
            }
        }
        n
    }

    fn tare(&self) -> Result<(), String> {
        self.driver.tare().map_err(|e| e.to_string())
    }

    fn health(&self) -> (FtHealth, String) {
        let s = self.driver.stats();
        let counters = format!(
            "received {}, lost {}, reordered {}, overflowed {}",
            s.received, s.lost, s.reordered, s.overflowed
        );
        match self.driver.health() {
            Health::Healthy => (FtHealth::Healthy, counters),
            Health::NotStarted => (
                FtHealth::NotStarted,
                format!("nothing received on {} yet", self.driver.config().topic),
            ),
            Health::Stalled { since } => (
                FtHealth::Stale,
                format!(
                    "nothing on {} for {:.0} ms; {counters}",
                    self.driver.config().topic,
                    since.elapsed().as_secs_f64() * 1e3
                ),
            ),
        }
    }

    fn rate_hz(&self) -> f64 {
        self.driver.rate_hz()
    }
}

/// Camera from Image + CameraInfo topics.
pub struct Ros2Camera {
    driver: CameraDriver,
}

impl CameraService for Ros2Camera {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: CameraConfig = init.config()?;
        Ok(Ros2Camera {
            driver: CameraDriver::start(cfg).map_err(|e| e.to_string())?,
        })
    }

    fn capture(&self) -> Result<OwnedFrame, String> {
        let f = self.driver.capture().map_err(|e| e.to_string())?;
        let i = f.intrinsics;
        Ok(OwnedFrame {
            stamp: engine_stamp(f.stamp.age_s()),
            width: f.width,
            height: f.height,
            rgb: f.rgb,
            depth: f.depth,
            intrinsics: Intrinsics {
                fx: i.fx,
                fy: i.fy,
                cx: i.cx,
                cy: i.cy,
                width: i.width,
                height: i.height,
            },
            camera_to_robot: f.camera_to_robot,
        })
    }
}

/// Robot over PoseStamped / TwistStamped.
pub struct Ros2Robot {
    driver: ArmDriver,
}

impl RobotService for Ros2Robot {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: RobotConfig = init.config()?;
        let driver = ArmDriver::start(cfg).map_err(|e| e.to_string())?;
        // The tree's first node needs a pose: wait (bounded) for the arm to publish one.
        driver
            .wait_for_pose(Duration::from_secs(10))
            .map_err(|e| e.to_string())?;
        // Guarded moves need the wrench stream; give discovery a moment to match it, but
        // a cell without one still runs unguarded moves (guarded ones are refused).
        if !driver.wait_for_wrench(Duration::from_secs(5)) {
            tracing::warn!(
                "no wrench on {} yet: guarded motions are refused until one arrives",
                driver.config().wrench_topic
            );
        }
        Ok(Ros2Robot { driver })
    }

    fn state(&self) -> Result<RobotState, String> {
        let s = self.driver.state().map_err(|e| e.to_string())?;
        let cfg = self.driver.config();
        let (motion, guard_force) = match s.motion {
            MotionState::Idle => (Motion::Idle, s.guard_force),
            MotionState::Moving => (Motion::Moving, s.guard_force),
            MotionState::Reached => (Motion::Reached, 0.0),
            MotionState::GuardTripped { force } => (Motion::GuardTripped, force),
            MotionState::Stopped => (Motion::Stopped, 0.0),
            MotionState::Fault { .. } => (Motion::Fault, 0.0),
        };
        Ok(RobotState {
            stamp: engine_stamp(s.received.elapsed().as_secs_f64()),
            pose: s.pose.to_tool(),
            velocity: Twist {
                linear: s.velocity.linear,
                angular: ForkRates {
                    roll_rate: s.velocity.roll_rate,
                    pitch_rate: s.velocity.pitch_rate,
                }
                .angular(s.pose.roll),
            },
            motion: motion.to_abi(),
            guard_force,
            workspace_min: cfg.workspace_min,
            workspace_max: cfg.workspace_max,
            max_speed: cfg.max_speed,
            max_angular_speed: cfg.max_angular_speed,
        })
    }

    fn move_to(
        &self,
        target: &ToolPose,
        max_speed: f64,
        max_angular_speed: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        // The driver turns the roll the short way itself.
        self.driver
            .move_to(
                ForkPose::from_tool(target),
                max_speed,
                max_angular_speed,
                force_limit,
            )
            .map_err(|e| e.to_string())
    }

    fn move_velocity(
        &self,
        twist: &Twist,
        duration: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        // A fork turns about the vertical and its tine row, at the roll it has now.
        let roll = self.driver.state().map_err(|e| e.to_string())?.pose.roll;
        let w = twist.angular;
        let across = w[0] * roll.cos() + w[1] * roll.sin();
        if across.abs() > 1e-9 {
            return Err(format!("a fork turns only about the vertical and its tine row; this twist turns it at {across} rad/s about the axis across the tines"));
        }
        let rates = ForkRates::from_angular(w, roll);
        let vel = crate::ForkVelocity {
            linear: twist.linear,
            roll_rate: rates.roll_rate,
            pitch_rate: rates.pitch_rate,
        };
        self.driver
            .move_velocity(vel, duration, force_limit)
            .map_err(|e| e.to_string())
    }

    fn stop(&self) -> Result<(), String> {
        self.driver.stop().map_err(|e| e.to_string())
    }
}

/// The operator (feeding interface Operator) over ROS 2 services.
pub struct Ros2Operator {
    client: crate::operator::OperatorClient,
}

impl tines_sdk::services::CustomService for Ros2Operator {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: crate::operator::OperatorConfig = init.config()?;
        Ok(Ros2Operator {
            client: crate::operator::OperatorClient::start(cfg).map_err(|e| e.to_string())?,
        })
    }
}

impl tines_feeding::OperatorService for Ros2Operator {
    fn remove_from_fork(&self) -> Result<(), String> {
        self.client.remove_from_fork().map_err(|e| e.to_string())
    }

    fn remove_item_at(&self, point: [f64; 3]) -> Result<(), String> {
        self.client.remove_item_at(point).map_err(|e| e.to_string())
    }
}

tines_sdk::export_plugin! {
    name: "ros2",
    version: env!("CARGO_PKG_VERSION"),
    nodes: [],
    services: [
        force_torque_service::<Ros2ForceTorque>("Ros2ForceTorque", "force/torque from a geometry_msgs/WrenchStamped topic; config: link, topic, qos, stale_after_s, queue, tare, stamps"),
        camera_service::<Ros2Camera>("Ros2Camera", "RGB-D camera from sensor_msgs/Image + CameraInfo topics; config: link, color_topic, depth_topic, info_topic, qos, pair_tolerance_s, capture_timeout_s, stale_after_s, camera_to_robot"),
        tines_feeding::operator_service::<Ros2Operator>("Ros2Operator", "the human operator over ROS 2 services (std_srvs/Trigger remove_from_fork, tines_msgs/RemoveItemAt); config: link, remove_from_fork_service, remove_item_service, timeout_s"),
        robot_service::<Ros2Robot>("Ros2Robot", "arm commanded by PoseStamped/TwistStamped setpoints, measured by a PoseStamped topic, force guard from a WrenchStamped topic; config: link, target_topic, twist_topic, pose_topic, frame_id, wrench_topic, workspace_min/max, max_speed, max_angular_speed, ..."),
    ],
}
