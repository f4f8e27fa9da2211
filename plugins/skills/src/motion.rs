//! Guarded robot motions polled across ticks.
//!
//! A motion is started with one `Robot::move_to` call carrying the node's `force_limit`,
//! so the robot itself stops within one control period when the tared force exceeds it;
//! every later tick polls `Robot::state()`. A node that is halted calls [`Guarded::stop`].

use tines_feeding::fork::{ForkPose, ForkRobot, ForkState};
use tines_sdk::prelude::*;

/// One degree, rad: ports give angles in degrees.
pub const DEG: f64 = std::f64::consts::PI / 180.0;

/// What a poll found.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Running,
    Reached,
    /// The force guard stopped the motion; the force (N) the robot reports.
    GuardTripped(f64),
    Failed(String),
}

/// One guarded motion at a time.
pub struct Guarded {
    pub robot: Robot,
    started: Option<f64>,
    limit: Option<f64>,
    timeout: f64,
}

impl Guarded {
    pub fn new(robot: Robot) -> Self {
        Guarded {
            robot,
            started: None,
            limit: None,
            timeout: 30.0,
        }
    }

    pub fn active(&self) -> bool {
        self.started.is_some()
    }

    /// Starts a move to `target`; `force_limit` ≤ 0 means unguarded.
    pub fn start(
        &mut self,
        now: f64,
        target: ForkPose,
        speed: f64,
        angular_speed: f64,
        force_limit: f64,
        timeout: f64,
    ) -> Result<(), String> {
        let limit = (force_limit > 0.0).then_some(force_limit);
        self.robot
            .move_fork(&target, speed, angular_speed, limit)
            .map_err(|e| format!("robot refused the move: {e}"))?;
        self.started = Some(now);
        self.limit = limit;
        self.timeout = timeout;
        Ok(())
    }

    /// Polls the motion started last; finished motions leave the helper idle.
    pub fn poll(&mut self, now: f64) -> Step {
        let Some(t0) = self.started else {
            return Step::Failed("no motion was started".into());
        };
        let st = match self.robot.state() {
            Ok(s) => s,
            Err(e) => {
                self.started = None;
                let _ = self.robot.stop();
                return Step::Failed(format!("robot state unavailable: {e}"));
            }
        };
        let step = match Motion::from_abi(st.motion) {
            Motion::Moving => {
                if now - t0 > self.timeout {
                    let _ = self.robot.stop();
                    Step::Failed(format!(
                        "motion did not finish within {:.1} s",
                        self.timeout
                    ))
                } else {
                    return Step::Running;
                }
            }
            // Idle right after the command: the robot has not picked it up yet.
            Motion::Idle if now - t0 <= 0.0 => return Step::Running,
            Motion::Idle => Step::Failed("robot went idle without reaching the target".into()),
            Motion::Reached => Step::Reached,
            Motion::GuardTripped => Step::GuardTripped(st.guard_force),
            Motion::Stopped => Step::Failed("robot stopped before reaching the target".into()),
            Motion::Fault => Step::Failed("robot reported a fault".into()),
        };
        self.started = None;
        step
    }

    /// Polls as [`Guarded::poll`]: `Ok(false)` while running, `Ok(true)` once reached; a
    /// guard trip is an error naming `what` and the force, as is a failed motion.
    pub fn poll_reached(&mut self, now: f64, what: &str, limit: f64) -> Result<bool, String> {
        match self.poll(now) {
            Step::Running => Ok(false),
            Step::Reached => Ok(true),
            Step::GuardTripped(f) => Err(self.guard_reason(what, f, limit)),
            Step::Failed(e) => Err(e),
        }
    }

    /// A reason naming the force for a guard trip.
    pub fn guard_reason(&self, what: &str, force: f64, limit: f64) -> String {
        format!("force guard tripped during {what}: {force:.1} N exceeds the {limit:.1} N limit")
    }

    pub fn stop(&mut self) {
        if self.started.take().is_some() {
            if let Err(e) = self.robot.stop() {
                tracing::warn!(error = %e, "robot stop failed");
            }
        }
    }

    /// The robot's state, its pose read as a fork.
    pub fn state(&self) -> Result<ForkState, String> {
        self.robot.fork_state()
    }
}

pub fn fork_pose(p: [f64; 3], roll: f64, pitch: f64) -> ForkPose {
    ForkPose::new(p, roll, pitch)
}

// The fork's pose convention is the feeding interface's, shared with the learned plugin.
pub use tines_feeding::fork::{pose_with_roll, roll_of, wrap_half_turn};
