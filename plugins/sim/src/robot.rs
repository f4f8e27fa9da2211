//! The fork robot: a Cartesian position-controlled end-effector.
//!
//! Why a 1 kHz internal controller with synchronised straight-line motion: the Panda's
//! Cartesian interface is fed at 1 kHz and skills command (pose, speed) targets at 10-30 Hz;
//! the sim interpolates position and angles together so an angled skewer "tilts gradually
//! during insertion" as the paper describes. Force guards are checked every physics step so
//! a guard trips within one millisecond, as FCI-level guards would. A guard reads the F/T
//! stream: when the stream is stale a guarded motion stops with a fault, and a guarded
//! motion is refused while it is (see `plugin::devices`).

use serde::{Deserialize, Serialize};

/// Tine-tip midpoint in the robot frame (m, z up) plus fork roll γ about the vertical and
/// pitch β (0 = vertical fork, π/2 = horizontal). This is the commanded (nominal) pose;
/// the physical tines may be shifted a few mm in their mount.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForkPose {
    pub position: [f64; 3],
    /// Roll γ, rad.
    pub roll: f64,
    /// Pitch β, rad.
    pub pitch: f64,
}

/// Stop the motion when the sensed force magnitude (tared F/T reading) exceeds this.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceGuard {
    pub max_force_n: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum MotionStatus {
    Idle,
    Moving,
    Reached,
    GuardTripped {
        force: f64,
    },
    Stopped,
    /// A guarded motion stopped because the guard's force sensor went stale: the newest
    /// reading was `age_s` old. A guard that cannot see the force does not let the robot move.
    SensorStale {
        age_s: f64,
    },
}

/// Robot velocity: linear m/s, roll and pitch rates rad/s.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct ForkVelocity {
    pub linear: [f64; 3],
    pub roll_rate: f64,
    pub pitch_rate: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotLimits {
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    pub max_speed_m_s: f64,
    pub max_angular_speed_rad_s: f64,
    /// Pitch range, rad.
    pub pitch_min: f64,
    pub pitch_max: f64,
}

/// What a robot driver reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    pub t: std::time::Duration,
    pub pose: ForkPose,
    pub velocity: ForkVelocity,
    pub status: MotionStatus,
    pub limits: RobotLimits,
}

#[derive(Clone, Debug)]
pub(crate) enum Motion {
    None,
    Linear {
        start: ForkPose,
        target: ForkPose,
        duration: f64,
        elapsed: f64,
    },
    Velocity {
        vel: ForkVelocity,
        remaining: f64,
    },
}

#[derive(Clone, Debug)]
pub(crate) struct Robot {
    pub pose: ForkPose,
    pub velocity: ForkVelocity,
    pub status: MotionStatus,
    pub motion: Motion,
    pub guard: Option<ForceGuard>,
    pub limits: RobotLimits,
    /// The current motion tilts the fork as an angled skewer does (to 30-70 deg, or tilting
    /// while descending), as opposed to a scoop to near-horizontal.
    pub angled_motion: bool,
}

fn clamp3(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> [f64; 3] {
    [
        p[0].clamp(lo[0], hi[0]),
        p[1].clamp(lo[1], hi[1]),
        p[2].clamp(lo[2], hi[2]),
    ]
}

impl Robot {
    pub fn new(pose: ForkPose, limits: RobotLimits) -> Self {
        Robot {
            pose,
            velocity: ForkVelocity::default(),
            status: MotionStatus::Idle,
            motion: Motion::None,
            guard: None,
            limits,
            angled_motion: false,
        }
    }

    fn clamp_pose(&self, p: ForkPose) -> ForkPose {
        ForkPose {
            position: clamp3(
                p.position,
                self.limits.workspace_min,
                self.limits.workspace_max,
            ),
            roll: p.roll,
            pitch: p.pitch.clamp(self.limits.pitch_min, self.limits.pitch_max),
        }
    }

    pub fn move_to(
        &mut self,
        target: ForkPose,
        max_speed: f64,
        max_ang: f64,
        guard: Option<ForceGuard>,
    ) {
        let target = self.clamp_pose(target);
        let v = max_speed.clamp(1e-6, self.limits.max_speed_m_s);
        let w = max_ang.clamp(1e-6, self.limits.max_angular_speed_rad_s);
        let s = self.pose;
        let d = ((target.position[0] - s.position[0]).powi(2)
            + (target.position[1] - s.position[1]).powi(2)
            + (target.position[2] - s.position[2]).powi(2))
        .sqrt();
        let da = (target.roll - s.roll)
            .abs()
            .max((target.pitch - s.pitch).abs());
        let duration = (d / v).max(da / w);
        let lo = 30f64.to_radians();
        let hi = 70f64.to_radians();
        self.angled_motion =
            target.pitch >= lo && (target.pitch < hi || target.position[2] < s.position[2] - 0.001);
        self.guard = guard;
        self.status = MotionStatus::Moving;
        self.motion = Motion::Linear {
            start: s,
            target,
            duration,
            elapsed: 0.0,
        };
    }

    pub fn move_velocity(&mut self, vel: ForkVelocity, duration: f64, guard: Option<ForceGuard>) {
        let sp = (vel.linear[0].powi(2) + vel.linear[1].powi(2) + vel.linear[2].powi(2)).sqrt();
        let mut vel = vel;
        if sp > self.limits.max_speed_m_s {
            let k = self.limits.max_speed_m_s / sp;
            for c in vel.linear.iter_mut() {
                *c *= k;
            }
        }
        let wmax = self.limits.max_angular_speed_rad_s;
        vel.roll_rate = vel.roll_rate.clamp(-wmax, wmax);
        vel.pitch_rate = vel.pitch_rate.clamp(-wmax, wmax);
        self.angled_motion = vel.pitch_rate > 0.0 && vel.linear[2] < 0.0;
        self.guard = guard;
        self.status = MotionStatus::Moving;
        self.motion = Motion::Velocity {
            vel,
            remaining: duration.max(0.0),
        };
    }

    pub fn stop(&mut self) {
        self.motion = Motion::None;
        self.velocity = ForkVelocity::default();
        if self.status == MotionStatus::Moving {
            self.status = MotionStatus::Stopped;
        }
    }

    /// Guard trip: the robot halts where it is.
    pub fn trip(&mut self, force: f64) {
        self.motion = Motion::None;
        self.velocity = ForkVelocity::default();
        self.status = MotionStatus::GuardTripped { force };
    }

    /// The guard's sensor went stale: the robot halts where it is, with a fault.
    pub fn sensor_fault(&mut self, age_s: f64) {
        self.motion = Motion::None;
        self.velocity = ForkVelocity::default();
        self.status = MotionStatus::SensorStale { age_s };
    }

    /// Advances the controller by `dt` seconds.
    pub fn step(&mut self, dt: f64) {
        let prev = self.pose;
        match &mut self.motion {
            Motion::None => {}
            Motion::Linear {
                start,
                target,
                duration,
                elapsed,
            } => {
                *elapsed += dt;
                let f = if *duration <= 0.0 {
                    1.0
                } else {
                    (*elapsed / *duration).min(1.0)
                };
                let lerp = |a: f64, b: f64| a + (b - a) * f;
                self.pose = ForkPose {
                    position: [
                        lerp(start.position[0], target.position[0]),
                        lerp(start.position[1], target.position[1]),
                        lerp(start.position[2], target.position[2]),
                    ],
                    roll: lerp(start.roll, target.roll),
                    pitch: lerp(start.pitch, target.pitch),
                };
                if f >= 1.0 {
                    self.pose = *target;
                    self.motion = Motion::None;
                    self.status = MotionStatus::Reached;
                }
            }
            Motion::Velocity { vel, remaining } => {
                let h = dt.min(*remaining);
                let p = self.pose;
                let np = ForkPose {
                    position: [
                        p.position[0] + vel.linear[0] * h,
                        p.position[1] + vel.linear[1] * h,
                        p.position[2] + vel.linear[2] * h,
                    ],
                    roll: p.roll + vel.roll_rate * h,
                    pitch: p.pitch + vel.pitch_rate * h,
                };
                *remaining -= h;
                let clamped = {
                    let lim = self.limits;
                    ForkPose {
                        position: clamp3(np.position, lim.workspace_min, lim.workspace_max),
                        roll: np.roll,
                        pitch: np.pitch.clamp(lim.pitch_min, lim.pitch_max),
                    }
                };
                let hit_limit = clamped != np;
                self.pose = clamped;
                if *remaining <= 1e-12 || hit_limit {
                    self.motion = Motion::None;
                    self.status = if hit_limit {
                        MotionStatus::Stopped
                    } else {
                        MotionStatus::Reached
                    };
                }
            }
        }
        let inv = 1.0 / dt;
        self.velocity = ForkVelocity {
            linear: [
                (self.pose.position[0] - prev.position[0]) * inv,
                (self.pose.position[1] - prev.position[1]) * inv,
                (self.pose.position[2] - prev.position[2]) * inv,
            ],
            roll_rate: (self.pose.roll - prev.roll) * inv,
            pitch_rate: (self.pose.pitch - prev.pitch) * inv,
        };
        if matches!(self.motion, Motion::None) {
            self.velocity = ForkVelocity::default();
        }
    }
}
