//! The arm over ROS 2: Cartesian setpoints out (`PoseStamped`, `TwistStamped` for
//! servoing), the measured tool pose in (`PoseStamped`), the force guard in this process
//! from the wrench stream.
//!
//! Why the bridge streams setpoints instead of sending one goal: the simulated robot's
//! semantics (straight-line motion, position and angles synchronised, at the commanded
//! speed) must hold whatever the arm's own planner does, so the bridge interpolates and
//! publishes the moving setpoint every control period, as a Cartesian impedance or servo
//! controller (franka_ros2, MoveIt Servo) expects. The arm only has to track it.
//!
//! Semantics, as the simulated robot's: `move_to` clamps the target into the workspace and
//! pitch range and ends `Reached` once the setpoint is at the target and the measured pose
//! is within tolerance; `move_velocity` ends `Reached` after its duration (`Stopped` if it
//! hit the workspace); `stop` holds the measured pose (`Stopped` if moving). A guard trips
//! on the first wrench sample above the limit, checked on the wrench receive thread, and
//! holds the arm where it is (`GuardTripped`); a guarded motion is refused while the
//! wrench stream is stale and stops with `Fault` when it goes stale. Dropping the driver
//! (halt, shutdown, a signal handled by the host) stops the arm.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use ros2_client::dds::Publisher;

use crate::config::{Check, RobotConfig};
use crate::link::{Link, Reader};
use crate::msgs::{Header, PoseStamped, Twist, TwistStamped, Vector3, WrenchStamped};
use crate::pose::{distance, from_ros, to_ros, ForkPose};
use crate::Ros2Error;

/// Where a motion stands, as the core's `Motion`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotionState {
    Idle,
    Moving,
    Reached,
    GuardTripped {
        force: f64,
    },
    Stopped,
    /// The guard's wrench stream went stale (age in s) or the pose stream did.
    Fault {
        reason: FaultReason,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultReason {
    WrenchStale { age_s: f64 },
    PoseStale { age_s: f64 },
}

/// Fork velocity: linear m/s, roll and pitch rates rad/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForkVelocity {
    pub linear: [f64; 3],
    pub roll_rate: f64,
    pub pitch_rate: f64,
}

/// What the driver reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmState {
    /// When the measured pose arrived.
    pub received: Instant,
    pub pose: ForkPose,
    /// Finite difference of the last two measured poses.
    pub velocity: ForkVelocity,
    pub motion: MotionState,
    /// The active guard's limit, N (0 when unguarded).
    pub guard_force: f64,
}

#[derive(Clone, Copy, Debug)]
enum Plan {
    None,
    Linear {
        start: ForkPose,
        target: ForkPose,
        duration: f64,
        started: Instant,
    },
    Velocity {
        vel: ForkVelocity,
        until: Instant,
    },
}

#[derive(Clone, Copy, Debug)]
struct Guard {
    limit: f64,
    bias: [f64; 3],
    /// Samples still to average into `bias` before the guard is armed.
    to_average: usize,
    averaged: usize,
    sum: [f64; 3],
}

struct State {
    plan: Plan,
    motion: MotionState,
    guard: Option<Guard>,
    measured: Option<(ForkPose, Instant)>,
    previous: Option<(ForkPose, Instant)>,
    wrench_at: Option<Instant>,
    /// The pose a hold publishes once (after stop, trip or fault), then nothing.
    hold: Option<ForkPose>,
}

struct Shared {
    cfg: RobotConfig,
    state: Mutex<State>,
    target_pub: Publisher<PoseStamped>,
    twist_pub: Publisher<TwistStamped>,
}

/// The arm.
pub struct ArmDriver {
    shared: Arc<Shared>,
    running: Arc<AtomicBool>,
    control: Option<JoinHandle<()>>,
    _readers: Vec<Reader>,
    _link: Arc<Link>,
}

impl ArmDriver {
    pub fn start(cfg: RobotConfig) -> Result<ArmDriver, Ros2Error> {
        cfg.check()?;
        let link = Link::open(&cfg.link)?;
        let target_pub = link.publisher::<PoseStamped>(
            &cfg.target_topic,
            ("geometry_msgs", "PoseStamped"),
            &cfg.command_qos,
        )?;
        let twist_pub = link.publisher::<TwistStamped>(
            &cfg.twist_topic,
            ("geometry_msgs", "TwistStamped"),
            &cfg.command_qos,
        )?;
        let pose_sub = link.subscribe::<PoseStamped>(
            &cfg.pose_topic,
            ("geometry_msgs", "PoseStamped"),
            &cfg.pose_qos,
        )?;
        let wrench_sub = link.subscribe::<WrenchStamped>(
            &cfg.wrench_topic,
            ("geometry_msgs", "WrenchStamped"),
            &cfg.wrench_qos,
        )?;
        let shared = Arc::new(Shared {
            cfg,
            state: Mutex::new(State {
                plan: Plan::None,
                motion: MotionState::Idle,
                guard: None,
                measured: None,
                previous: None,
                wrench_at: None,
                hold: None,
            }),
            target_pub,
            twist_pub,
        });
        let mut readers = Vec::new();
        let s = shared.clone();
        readers.push(Reader::spawn(
            &shared.cfg.pose_topic,
            pose_sub,
            move |m: PoseStamped, _, at| s.on_pose(m, at),
        )?);
        let s = shared.clone();
        readers.push(Reader::spawn(
            &shared.cfg.wrench_topic,
            wrench_sub,
            move |m: WrenchStamped, _, at| s.on_wrench(m, at),
        )?);
        let running = Arc::new(AtomicBool::new(true));
        let control = {
            let s = shared.clone();
            let r = running.clone();
            std::thread::Builder::new()
                .name("ros2-arm-control".into())
                .spawn(move || s.control_loop(&r))
                .map_err(|e| Ros2Error::Create {
                    what: "arm control thread".into(),
                    reason: e.to_string(),
                })?
        };
        Ok(ArmDriver {
            shared,
            running,
            control: Some(control),
            _readers: readers,
            _link: link,
        })
    }

    pub fn config(&self) -> &RobotConfig {
        &self.shared.cfg
    }

    /// Waits up to `timeout` for the first measured pose.
    pub fn wait_for_pose(&self, timeout: Duration) -> Result<ForkPose, Ros2Error> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some((p, _)) = self.shared.lock().measured {
                return Ok(p);
            }
            if Instant::now() >= deadline {
                return Err(Ros2Error::NoData {
                    topic: self.shared.cfg.pose_topic.clone(),
                    waited_s: timeout.as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits up to `timeout` for the first wrench the guard reads; false if none came.
    pub fn wait_for_wrench(&self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while self.shared.lock().wrench_at.is_none() {
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        true
    }

    /// The measured pose and the motion's state; fails while the pose is stale.
    pub fn state(&self) -> Result<ArmState, Ros2Error> {
        let st = self.shared.lock();
        let cfg = &self.shared.cfg;
        let Some((pose, at)) = st.measured else {
            return Err(Ros2Error::Silent {
                topic: cfg.pose_topic.clone(),
            });
        };
        let age = at.elapsed().as_secs_f64();
        if age > cfg.pose_stale_after_s {
            return Err(Ros2Error::NoData {
                topic: cfg.pose_topic.clone(),
                waited_s: age,
            });
        }
        let velocity = match st.previous {
            Some((p0, t0)) if at > t0 && !matches!(st.plan, Plan::None) => {
                let dt = (at - t0).as_secs_f64();
                ForkVelocity {
                    linear: [0, 1, 2].map(|i| (pose.position[i] - p0.position[i]) / dt),
                    roll_rate: (pose.roll - p0.roll) / dt,
                    pitch_rate: (pose.pitch - p0.pitch) / dt,
                }
            }
            _ => ForkVelocity::default(),
        };
        Ok(ArmState {
            received: at,
            pose,
            velocity,
            motion: st.motion,
            guard_force: st.guard.map_or(0.0, |g| g.limit),
        })
    }

    /// Starts a straight-line move to `target` (clamped into the workspace).
    pub fn move_to(
        &self,
        target: ForkPose,
        max_speed: f64,
        max_angular_speed: f64,
        force_limit: Option<f64>,
    ) -> Result<(), Ros2Error> {
        let cfg = &self.shared.cfg;
        if !(max_speed > 0.0 && max_angular_speed > 0.0) {
            return Err(crate::config::bad(
                "move_to",
                format!("needs positive speed limits, got {max_speed} m/s and {max_angular_speed} rad/s"),
            ));
        }
        let mut st = self.shared.lock();
        let start = self.fresh_pose(&st)?;
        let guard = self.guard_for(&st, force_limit)?;
        let target = ForkPose {
            position: [0, 1, 2]
                .map(|i| target.position[i].clamp(cfg.workspace_min[i], cfg.workspace_max[i])),
            roll: target.roll,
            pitch: target.pitch.clamp(cfg.pitch_min, cfg.pitch_max),
        };
        let v = max_speed.min(cfg.max_speed);
        let w = max_angular_speed.min(cfg.max_angular_speed);
        let (d, a) = distance(&start, &target);
        st.plan = Plan::Linear {
            start,
            target: ForkPose {
                // Roll the short way round.
                roll: start.roll
                    + (target.roll - start.roll + std::f64::consts::PI)
                        .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI,
                ..target
            },
            duration: (d / v).max(a / w),
            started: Instant::now(),
        };
        st.guard = guard;
        st.hold = None;
        st.motion = MotionState::Moving;
        Ok(())
    }

    /// Starts a velocity motion for `duration` s (speeds clamped to the limits).
    pub fn move_velocity(
        &self,
        vel: ForkVelocity,
        duration: f64,
        force_limit: Option<f64>,
    ) -> Result<(), Ros2Error> {
        let cfg = &self.shared.cfg;
        if !(0.0..=3600.0).contains(&duration) {
            return Err(crate::config::bad(
                "move_velocity",
                format!("duration must be 0 to 3600 s, got {duration}"),
            ));
        }
        let mut st = self.shared.lock();
        self.fresh_pose(&st)?;
        let guard = self.guard_for(&st, force_limit)?;
        let mut vel = vel;
        let sp = vel.linear.iter().map(|v| v * v).sum::<f64>().sqrt();
        if sp > cfg.max_speed {
            vel.linear = vel.linear.map(|v| v * cfg.max_speed / sp);
        }
        let w = cfg.max_angular_speed;
        vel.roll_rate = vel.roll_rate.clamp(-w, w);
        vel.pitch_rate = vel.pitch_rate.clamp(-w, w);
        st.plan = Plan::Velocity {
            vel,
            until: Instant::now() + Duration::from_secs_f64(duration),
        };
        st.guard = guard;
        st.hold = None;
        st.motion = MotionState::Moving;
        Ok(())
    }

    /// Stops any motion: the arm holds its measured pose.
    pub fn stop(&self) -> Result<(), Ros2Error> {
        let hold = {
            let mut st = self.shared.lock();
            let next = if st.motion == MotionState::Moving {
                MotionState::Stopped
            } else {
                st.motion
            };
            st.halt(next)
        };
        self.shared.publish_hold(hold)
    }

    fn fresh_pose(&self, st: &State) -> Result<ForkPose, Ros2Error> {
        let cfg = &self.shared.cfg;
        match st.measured {
            Some((p, at)) if at.elapsed().as_secs_f64() <= cfg.pose_stale_after_s => Ok(p),
            Some((_, at)) => Err(Ros2Error::NoData {
                topic: cfg.pose_topic.clone(),
                waited_s: at.elapsed().as_secs_f64(),
            }),
            None => Err(Ros2Error::Silent {
                topic: cfg.pose_topic.clone(),
            }),
        }
    }

    fn guard_for(&self, st: &State, limit: Option<f64>) -> Result<Option<Guard>, Ros2Error> {
        let cfg = &self.shared.cfg;
        let Some(limit) = limit else {
            return Ok(None);
        };
        if !(limit.is_finite() && limit > 0.0) {
            return Err(crate::config::bad(
                "force_limit",
                format!("must be a positive number of newtons, got {limit}"),
            ));
        }
        let why = match st.wrench_at.map(|t| t.elapsed().as_secs_f64()) {
            Some(a) if a <= cfg.wrench_stale_after_s => None,
            Some(a) => Some(format!(
                "the newest wrench on {} is {:.0} ms old (stale after {:.0} ms)",
                cfg.wrench_topic,
                a * 1e3,
                cfg.wrench_stale_after_s * 1e3
            )),
            None => Some(format!("no wrench received on {} yet", cfg.wrench_topic)),
        };
        if let Some(why) = why {
            return Err(Ros2Error::Refused {
                reason: format!("refusing a motion guarded at {limit:.1} N: {why}"),
            });
        }
        Ok(Some(Guard {
            limit,
            bias: [0.0; 3],
            to_average: cfg.guard_tare_samples,
            averaged: 0,
            sum: [0.0; 3],
        }))
    }
}

impl Drop for ArmDriver {
    fn drop(&mut self) {
        // Shutdown stops the arm: the last thing the bridge says is "hold here".
        let _ = self.stop();
        self.running.store(false, Ordering::SeqCst);
        if let Some(t) = self.control.take() {
            let _ = t.join();
        }
    }
}

impl State {
    /// Ends the motion with `motion`; returns the pose to hold.
    fn halt(&mut self, motion: MotionState) -> Option<ForkPose> {
        self.plan = Plan::None;
        self.guard = None;
        self.motion = motion;
        self.measured.map(|(p, _)| p)
    }
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn header(&self) -> Header {
        Header::now(&self.cfg.frame_id)
    }

    fn publish_pose(&self, p: &ForkPose) -> Result<(), Ros2Error> {
        self.target_pub
            .publish(PoseStamped {
                header: self.header(),
                pose: to_ros(p),
            })
            .map_err(|e| Ros2Error::Publish {
                topic: self.cfg.target_topic.clone(),
                reason: format!("{e:?}"),
            })
    }

    fn publish_twist(&self, v: &ForkVelocity) -> Result<(), Ros2Error> {
        self.twist_pub
            .publish(TwistStamped {
                header: self.header(),
                twist: Twist {
                    linear: Vector3::from_array(v.linear),
                    // Roll is about the robot's z; pitch about the fork's tilt axis,
                    // which is the y axis of the frame rotated by the roll.
                    angular: Vector3 {
                        x: 0.0,
                        y: v.pitch_rate,
                        z: v.roll_rate,
                    },
                },
            })
            .map_err(|e| Ros2Error::Publish {
                topic: self.cfg.twist_topic.clone(),
                reason: format!("{e:?}"),
            })
    }

    /// Zero twist, then the hold pose as setpoint.
    fn publish_hold(&self, hold: Option<ForkPose>) -> Result<(), Ros2Error> {
        self.publish_twist(&ForkVelocity::default())?;
        match hold {
            Some(p) => self.publish_pose(&p),
            None => Ok(()),
        }
    }

    fn on_pose(&self, m: PoseStamped, at: Instant) {
        if !m.header.frame_id.is_empty() && m.header.frame_id != self.cfg.frame_id {
            // A pose in another frame is not a pose of this arm: it is ignored, and the
            // pose goes stale, which state() reports.
            return;
        }
        let Some(p) = from_ros(&m.pose) else {
            return;
        };
        let mut st = self.lock();
        st.previous = st.measured;
        st.measured = Some((p, at));
    }

    fn on_wrench(&self, m: WrenchStamped, at: Instant) {
        let f = m.wrench.force.to_array();
        if f.iter().any(|v| !v.is_finite()) {
            return;
        }
        let hold = {
            let mut st = self.lock();
            st.wrench_at = Some(at);
            let Some(g) = st.guard.as_mut() else {
                return;
            };
            if g.averaged < g.to_average {
                for (s, v) in g.sum.iter_mut().zip(f) {
                    *s += v;
                }
                g.averaged += 1;
                if g.averaged == g.to_average {
                    g.bias = g.sum.map(|s| s / g.averaged as f64);
                }
                return;
            }
            let mag = (0..3)
                .map(|i| (f[i] - g.bias[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            if mag <= g.limit {
                return;
            }
            st.halt(MotionState::GuardTripped { force: mag })
        };
        let _ = self.publish_hold(hold);
    }

    fn control_loop(&self, running: &AtomicBool) {
        let period = Duration::from_secs_f64(self.cfg.control_period_s);
        let mut next = Instant::now();
        while running.load(Ordering::SeqCst) {
            self.control_step();
            next += period;
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else {
                next = now;
            }
        }
    }

    fn control_step(&self) {
        enum Out {
            Nothing,
            Pose(ForkPose),
            Twist(ForkVelocity),
            Hold(Option<ForkPose>),
        }
        let out = {
            let mut st = self.lock();
            let now = Instant::now();
            // Watchdogs: a guarded motion needs fresh force, every motion a fresh pose.
            if st.motion == MotionState::Moving {
                let wrench_age = st
                    .wrench_at
                    .map_or(f64::INFINITY, |t| (now - t).as_secs_f64());
                let pose_age = st
                    .measured
                    .map_or(f64::INFINITY, |(_, t)| (now - t).as_secs_f64());
                if st.guard.is_some() && wrench_age > self.cfg.wrench_stale_after_s {
                    let h = st.halt(MotionState::Fault {
                        reason: FaultReason::WrenchStale { age_s: wrench_age },
                    });
                    drop(st);
                    let _ = self.publish_hold(h);
                    return;
                }
                if pose_age > self.cfg.pose_stale_after_s {
                    let h = st.halt(MotionState::Fault {
                        reason: FaultReason::PoseStale { age_s: pose_age },
                    });
                    drop(st);
                    let _ = self.publish_hold(h);
                    return;
                }
            }
            match st.plan {
                Plan::None => Out::Nothing,
                Plan::Linear {
                    start,
                    target,
                    duration,
                    started,
                } => {
                    let f = if duration <= 0.0 {
                        1.0
                    } else {
                        ((now - started).as_secs_f64() / duration).min(1.0)
                    };
                    let lerp = |a: f64, b: f64| a + (b - a) * f;
                    let setpoint = ForkPose {
                        position: [0, 1, 2].map(|i| lerp(start.position[i], target.position[i])),
                        roll: lerp(start.roll, target.roll),
                        pitch: lerp(start.pitch, target.pitch),
                    };
                    if f >= 1.0 {
                        if let Some((m, _)) = st.measured {
                            let (d, a) = distance(&m, &target);
                            if d <= self.cfg.position_tolerance_m
                                && a <= self.cfg.angle_tolerance_rad
                            {
                                st.plan = Plan::None;
                                st.guard = None;
                                st.motion = MotionState::Reached;
                            }
                        }
                    }
                    Out::Pose(setpoint)
                }
                Plan::Velocity { vel, until } => {
                    if now >= until {
                        let h = st.halt(MotionState::Reached);
                        Out::Hold(h)
                    } else if st
                        .measured
                        .is_some_and(|(m, _)| self.at_workspace_edge(&m, &vel))
                    {
                        let h = st.halt(MotionState::Stopped);
                        Out::Hold(h)
                    } else {
                        Out::Twist(vel)
                    }
                }
            }
        };
        let _ = match out {
            Out::Nothing => Ok(()),
            Out::Pose(p) => self.publish_pose(&p),
            Out::Twist(v) => self.publish_twist(&v),
            Out::Hold(h) => self.publish_hold(h),
        };
    }

    /// True when the velocity would push the measured pose out of the workspace.
    fn at_workspace_edge(&self, p: &ForkPose, v: &ForkVelocity) -> bool {
        let c = &self.cfg;
        (0..3).any(|i| {
            (p.position[i] <= c.workspace_min[i] && v.linear[i] < 0.0)
                || (p.position[i] >= c.workspace_max[i] && v.linear[i] > 0.0)
        }) || (p.pitch <= c.pitch_min && v.pitch_rate < 0.0)
            || (p.pitch >= c.pitch_max && v.pitch_rate > 0.0)
    }
}
