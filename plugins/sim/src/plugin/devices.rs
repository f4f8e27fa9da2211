//! `SimRobot`, `SimCamera`, `SimForceTorque`: the sensor-level side of the world, served
//! through the core's Robot, Camera and ForceTorque interfaces exactly as a driver would.
//!
//! Why these and nothing more: a node that works against these services works against
//! the cell. They report only what the hardware could measure (commanded pose and
//! motion status, frames, noisy biased F/T samples); no call here returns ground truth.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tines_feeding::fork::{self, ForkRates};
use tines_sdk::prelude::*;
use tines_sdk::services::{Intrinsics, OwnedFrame};

use super::world::{advance, lookup_world, WorldState};
use crate::{ForceGuard, ForkVelocity, MotionStatus};

fn default_world() -> String {
    "world".into()
}

/// Configuration of `SimRobot`, `SimOperator` and `SimAnnotator`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DeviceConfig {
    /// Name of the `SimWorld` service this device belongs to (default `world`).
    pub world: String,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        DeviceConfig {
            world: default_world(),
        }
    }
}

/// The `SimRobot` service (interface Robot): the world's fork robot.
pub struct SimRobot {
    world: Arc<Mutex<WorldState>>,
}

fn check_finite(what: &str, v: &[f64]) -> Result<(), String> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(format!("{what} must be finite numbers, got {v:?}"))
    }
}

fn guard(force_limit: Option<f64>) -> Option<ForceGuard> {
    force_limit
        .filter(|f| *f > 0.0 && f.is_finite())
        .map(|max_force_n| ForceGuard { max_force_n })
}

/// The world's fork pose as the Robot interface's tool pose (the feeding convention).
fn tool_of(p: &crate::ForkPose) -> ToolPose {
    fork::ForkPose::new(p.position, p.roll, p.pitch).to_tool()
}

/// Angles this close to the current ones are the current ones: a target that holds an
/// angle comes back through the quaternion with round-off, which would otherwise drift.
const HOLD_RAD: f64 = 1e-9;

/// The world's fork pose for a commanded tool pose, from the current pose `now`: the roll
/// turns the short way, and angles held (within [`HOLD_RAD`]) keep their exact value.
fn fork_of(target: &ToolPose, now: &crate::ForkPose) -> crate::ForkPose {
    let f = fork::ForkPose::from_tool_near(target, now.roll);
    let held = |a: f64, current: f64| {
        if (a - current).abs() <= HOLD_RAD {
            current
        } else {
            a
        }
    };
    crate::ForkPose {
        position: target.position,
        roll: held(f.roll, now.roll),
        pitch: held(f.pitch, now.pitch),
    }
}

/// A guard reads the F/T stream: a guarded motion is refused while the stream is stale,
/// since the robot could not stop at the limit.
fn check_guard_sensor(world: &crate::World, guard: Option<ForceGuard>) -> Result<(), String> {
    match (guard, world.ft_stale()) {
        (Some(g), Some((age, bound))) => Err(format!(
            "refusing a motion guarded at {:.1} N: the force sensor is stale (newest sample {:.0} ms old, stale after {:.0} ms)",
            g.max_force_n,
            age * 1e3,
            bound * 1e3
        )),
        _ => Ok(()),
    }
}

impl RobotService for SimRobot {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: DeviceConfig = init.config()?;
        Ok(SimRobot {
            world: lookup_world(init, &cfg.world)?,
        })
    }

    fn state(&self) -> Result<RobotState, String> {
        let (g, now) = advance(&self.world);
        let s = g.world.robot_state();
        let (motion, guard_force) = match s.status {
            MotionStatus::Idle => (Motion::Idle, 0.0),
            MotionStatus::Moving => (Motion::Moving, 0.0),
            MotionStatus::Reached => (Motion::Reached, 0.0),
            MotionStatus::GuardTripped { force } => (Motion::GuardTripped, force),
            MotionStatus::Stopped => (Motion::Stopped, 0.0),
            MotionStatus::SensorStale { .. } => (Motion::Fault, 0.0),
        };
        Ok(RobotState {
            stamp: now,
            pose: tool_of(&s.pose),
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
            workspace_min: s.limits.workspace_min,
            workspace_max: s.limits.workspace_max,
            max_speed: s.limits.max_speed_m_s,
            max_angular_speed: s.limits.max_angular_speed_rad_s,
        })
    }

    fn move_to(
        &self,
        target: &ToolPose,
        max_speed: f64,
        max_angular_speed: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        // The SDK has checked that `target` is finite with a unit quaternion.
        check_finite("move_to speeds", &[max_speed, max_angular_speed])?;
        if max_speed <= 0.0 || max_angular_speed <= 0.0 {
            return Err(format!("move_to needs positive speed limits, got {max_speed} m/s and {max_angular_speed} rad/s"));
        }
        let (mut g, _) = advance(&self.world);
        let guard = guard(force_limit);
        check_guard_sensor(&g.world, guard)?;
        let pose = fork_of(target, &g.world.robot_state().pose);
        g.world.move_to(pose, max_speed, max_angular_speed, guard);
        Ok(())
    }

    fn move_velocity(
        &self,
        twist: &Twist,
        duration: f64,
        force_limit: Option<f64>,
    ) -> Result<(), String> {
        let (l, w) = (twist.linear, twist.angular);
        check_finite(
            "move_velocity",
            &[l[0], l[1], l[2], w[0], w[1], w[2], duration],
        )?;
        if duration < 0.0 {
            return Err(format!(
                "move_velocity needs a duration >= 0 s, got {duration}"
            ));
        }
        let (mut g, _) = advance(&self.world);
        let guard = guard(force_limit);
        check_guard_sensor(&g.world, guard)?;
        // The fork turns about the vertical and its tine row; the rates are taken at the
        // roll the command starts from.
        let roll = g.world.robot_state().pose.roll;
        let across = w[0] * roll.cos() + w[1] * roll.sin();
        if across.abs() > 1e-9 {
            return Err(format!("the simulated fork turns only about the vertical and its tine row; this twist turns it at {across} rad/s about the axis across the tines"));
        }
        let rates = ForkRates::from_angular(w, roll);
        g.world.move_velocity(
            ForkVelocity {
                linear: l,
                roll_rate: rates.roll_rate,
                pitch_rate: rates.pitch_rate,
            },
            Duration::from_secs_f64(duration),
            guard,
        );
        Ok(())
    }

    fn stop(&self) -> Result<(), String> {
        let (mut g, _) = advance(&self.world);
        g.world.stop();
        Ok(())
    }
}

/// Which of the world's cameras a `SimCamera` serves.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum CameraChoice {
    /// The fixed overhead RGB-D camera (default).
    #[default]
    Overhead,
    /// The wrist camera on the fork mount.
    Wrist,
}

/// Configuration of `SimCamera`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Name of the `SimWorld` service (default `world`).
    pub world: String,
    /// `overhead` (default) or `wrist`.
    pub camera: CameraChoice,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            world: default_world(),
            camera: CameraChoice::Overhead,
        }
    }
}

/// The `SimCamera` service (interface Camera): RGB (u8 H×W×3), depth (f32 H×W, metres
/// along the optical axis, 0 = no return), intrinsics, and camera-to-robot (OpenCV axes:
/// x right, y down, z forward).
pub struct SimCamera {
    world: Arc<Mutex<WorldState>>,
    camera: CameraChoice,
}

impl CameraService for SimCamera {
    fn create(init: &Init) -> Result<Self, String> {
        // Which camera is not guessed: a config that forgot it would silently serve the
        // overhead view to whatever asked for the wrist.
        let given: serde_json::Value = init.config()?;
        if given.get("camera").is_none() {
            return Err("`camera` is required: overhead or wrist".into());
        }
        let cfg: CameraConfig = init.config()?;
        Ok(SimCamera {
            world: lookup_world(init, &cfg.world)?,
            camera: cfg.camera,
        })
    }

    fn capture(&self) -> Result<OwnedFrame, String> {
        let (g, now) = advance(&self.world);
        let f = match self.camera {
            CameraChoice::Overhead => g.world.overhead_frame(),
            CameraChoice::Wrist => g.world.wrist_frame(),
        };
        drop(g);
        let i = f.intrinsics;
        Ok(OwnedFrame {
            stamp: now,
            width: f.rgb.width as usize,
            height: f.rgb.height as usize,
            rgb: f.rgb.data,
            depth: f.depth.data,
            intrinsics: Intrinsics {
                fx: i.fx,
                fy: i.fy,
                cx: i.cx,
                cy: i.cy,
                width: i.width,
                height: i.height,
            },
            camera_to_robot: f.extrinsics,
        })
    }
}

/// Configuration of `SimForceTorque`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FtConfig {
    /// Name of the `SimWorld` service (default `world`).
    pub world: String,
    /// `health()` reports Stale when the newest sample is older than this, in seconds of
    /// engine time (default 0.1); the robot's force guard uses the same bound.
    pub stale_after: f64,
    /// Fault injection: from this engine time (s) on, no sample is delivered, as when a
    /// Net F/T stream stalls; `health()` turns Stale `stale_after` later. The world's
    /// sensor stalls, so the robot's force guard loses its reading too: a guarded motion
    /// stops with a fault `stale_after` after the stall, and none is accepted while it
    /// lasts. Default: never.
    pub stop_streaming_at: Option<f64>,
}

impl Default for FtConfig {
    fn default() -> Self {
        FtConfig {
            world: default_world(),
            stale_after: 0.1,
            stop_streaming_at: None,
        }
    }
}

struct FtBuffer {
    unread: VecDeque<FtSample>,
    /// Stamp of the newest sample delivered so far (0 before the first).
    newest: f64,
    started: bool,
}

/// The `SimForceTorque` service (interface ForceTorque): the world's samples, oldest
/// first, stamped on the engine clock. One such service per world: it takes the world's
/// samples as they are produced.
pub struct SimForceTorque {
    world: Arc<Mutex<WorldState>>,
    cfg: FtConfig,
    buf: Mutex<FtBuffer>,
}

/// Unread samples kept at most (60 s at 7 kHz, the Net F/T's top rate); older ones are dropped.
const MAX_UNREAD: usize = 7000 * 60;

impl SimForceTorque {
    /// Steps the world and moves its new samples into the unread buffer; returns engine time.
    fn pull(&self) -> (std::sync::MutexGuard<'_, FtBuffer>, f64) {
        let (mut g, now) = advance(&self.world);
        let samples = g.world.drain_ft_samples();
        let mut b = self.buf.lock().unwrap_or_else(|e| e.into_inner());
        drop(g);
        for s in samples {
            let stamp = s.t.as_secs_f64();
            if b.unread.len() >= MAX_UNREAD {
                b.unread.pop_front();
            }
            b.unread.push_back(FtSample {
                stamp,
                force: s.force,
                torque: s.torque,
            });
            b.newest = stamp;
            b.started = true;
        }
        (b, now)
    }
}

impl ForceTorqueService for SimForceTorque {
    fn create(init: &Init) -> Result<Self, String> {
        let cfg: FtConfig = init.config()?;
        if !(cfg.stale_after > 0.0 && cfg.stale_after.is_finite()) {
            return Err(format!(
                "stale_after must be a positive number of seconds, got {}",
                cfg.stale_after
            ));
        }
        if let Some(t) = cfg.stop_streaming_at {
            if !(t >= 0.0 && t.is_finite()) {
                return Err(format!("stop_streaming_at must be a time >= 0 s, got {t}"));
            }
        }
        let world = lookup_world(init, &cfg.world)?;
        // The stall is the world's sensor's, so the robot's force guard is starved too.
        world
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .world
            .set_ft_stream(
                cfg.stop_streaming_at.map(Duration::from_secs_f64),
                Duration::from_secs_f64(cfg.stale_after),
            );
        Ok(SimForceTorque {
            world,
            cfg,
            buf: Mutex::new(FtBuffer {
                unread: VecDeque::new(),
                newest: 0.0,
                started: false,
            }),
        })
    }

    /// Never blocks: simulated time does not pass while a node waits inside a tick, so a
    /// timeout could only delay the run. Returns what was produced up to the engine clock.
    fn read(&self, out: &mut [FtSample], _timeout: f64) -> usize {
        let (mut b, _) = self.pull();
        let n = out.len().min(b.unread.len());
        for (o, s) in out.iter_mut().zip(b.unread.drain(..n)) {
            *o = s;
        }
        n
    }

    fn tare(&self) -> Result<(), String> {
        // Samples produced before the tare keep their old offset, as on the real box.
        let (b, _) = self.pull();
        drop(b);
        let mut g = self.world.lock().unwrap_or_else(|e| e.into_inner());
        g.world.tare_ft();
        Ok(())
    }

    fn health(&self) -> (FtHealth, String) {
        let (b, now) = self.pull();
        let age = now - b.newest;
        if age > self.cfg.stale_after {
            let what = if b.started {
                format!("newest sample {:.0} ms old", age * 1e3)
            } else {
                format!("no sample in {:.0} ms", age * 1e3)
            };
            (
                FtHealth::Stale,
                format!("{what} (stale after {:.0} ms)", self.cfg.stale_after * 1e3),
            )
        } else {
            (
                FtHealth::Healthy,
                format!("{} unread samples", b.unread.len()),
            )
        }
    }

    fn rate_hz(&self) -> f64 {
        let g = self.world.lock().unwrap_or_else(|e| e.into_inner());
        g.world.ft_rate_hz() as f64
    }
}
