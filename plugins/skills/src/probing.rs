//! The probe's motion (see the crate docs' Probe section): a guarded approach to a point
//! above the item, a tare, a press while the force window fills, then the fork held still
//! in contact. No port code: `nodes/probe_ports.rs` reads the ports into [`ProbeParams`].

use nalgebra::Isometry3;
use tines_sdk::prelude::*;

use crate::contact::{window, FtStream, Window};
use crate::motion::{fork_pose, roll_of, Guarded, Step};

/// What the probe does, from the node's ports (lengths m, speeds m/s, forces N, times s).
#[derive(Clone, Copy, Debug)]
pub struct ProbeParams {
    pub approach_height: f64,
    pub approach_speed: f64,
    pub speed: f64,
    pub press_depth: f64,
    pub contact_threshold: f64,
    pub samples: usize,
    pub stale_after: f64,
    pub tare: bool,
    /// The safety limit: a force above it is a failure (≤ 0: unguarded).
    pub force_limit: f64,
    /// Ends the press after contact (≤ `force_limit`).
    pub press_limit: f64,
}

/// A finished probe: the force window and the tine-tip height at its onset.
pub struct Contact {
    pub window: Window,
    pub contact_z: f64,
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Phase {
    Idle,
    Approach,
    Descend,
    /// The press ended (press limit or full travel) after contact; the fork holds still,
    /// in contact, until the window's samples are in.
    Hold,
}

/// One probe at a time on a guarded robot and a force/torque stream.
pub struct ProbeRun {
    pub m: Guarded,
    pub stream: FtStream,
    phase: Phase,
    target_z: f64,
    /// Where and when (engine time) the descent started, for the contact height.
    descent_start: (f64, f64),
    /// Contact onset seen; the window is still filling.
    touched: bool,
}

impl ProbeRun {
    pub fn new(m: Guarded, stream: FtStream) -> Self {
        ProbeRun {
            m,
            stream,
            phase: Phase::Idle,
            target_z: 0.0,
            descent_start: (0.0, 0.0),
            touched: false,
        }
    }

    /// Whether this probe has seen contact onset (the window's first sample); true until
    /// the probe ends.
    pub fn touched(&self) -> bool {
        self.touched
    }

    /// Advances the probe at engine time `now` toward `item` (its z the item top, its
    /// rotation the fork's roll): `Ok(None)` while it runs, the contact once the window is
    /// in (the robot stopped, the fork still in contact). Any error stops the robot.
    pub fn step(
        &mut self,
        now: f64,
        item: &Isometry3<f64>,
        p: &ProbeParams,
    ) -> Result<Option<Contact>, NodeError> {
        let r = self.advance(now, item, p);
        if r.is_err() {
            self.stop();
        }
        r
    }

    /// Stops the robot and forgets the probe (a halt, or the end of one).
    pub fn stop(&mut self) {
        self.m.stop();
        self.phase = Phase::Idle;
        self.touched = false;
        self.stream.reset();
    }

    fn advance(
        &mut self,
        now: f64,
        item: &Isometry3<f64>,
        p: &ProbeParams,
    ) -> Result<Option<Contact>, NodeError> {
        let (limit, stale) = (p.force_limit, p.stale_after);
        let z_item = item.translation.vector.z;
        let st = self.m.state()?;
        let q = st.pose.position;
        match self.phase {
            Phase::Idle => {
                self.stream.healthy()?;
                let start = fork_pose([q[0], q[1], z_item + p.approach_height], roll_of(item), 0.0);
                self.m
                    .start(now, start, p.approach_speed, 1.0, limit, 20.0)?;
                self.phase = Phase::Approach;
            }
            Phase::Approach => {
                // The stream is watched on the way down too: a stall during the approach is
                // noticed within `stale_after`, not at the tare that follows it.
                let fresh = self.stream.read(now, stale);
                self.stream.clear();
                fresh?;
                if !self.m.poll_reached(now, "the probe's approach", limit)? {
                    return Ok(None);
                }
                if p.tare {
                    self.stream.ft.tare().context("tare failed")?;
                }
                self.stream.clear();
                self.stream.read(now, stale)?;
                self.stream.clear();
                self.target_z = z_item - p.press_depth;
                self.descent_start = (q[2], now);
                let target = fork_pose([q[0], q[1], self.target_z], st.pose.roll, st.pose.pitch);
                let guard = if limit > 0.0 {
                    p.press_limit.min(limit)
                } else {
                    p.press_limit
                };
                self.m.start(now, target, p.speed, 1.0, guard, 10.0)?;
                self.phase = Phase::Descend;
            }
            Phase::Descend | Phase::Hold => {
                self.stream.read(now, stale)?;
                match window(&self.stream.samples, p.contact_threshold, p.samples.max(1)) {
                    (_, Some(w)) => return self.finish(w, p).map(Some),
                    (onset, None) => {
                        self.touched |= onset.is_some();
                        self.press(now, onset.is_some(), p)?
                    }
                }
            }
        }
        Ok(None)
    }

    /// The press goes on until the window is in; it may end early after contact (at the
    /// press limit or full travel), then the fork holds still.
    fn press(&mut self, now: f64, contact: bool, p: &ProbeParams) -> Result<(), NodeError> {
        if self.phase == Phase::Hold {
            return Ok(());
        }
        let limit = p.force_limit;
        match self.m.poll(now) {
            Step::Running => {}
            Step::Reached if contact => self.phase = Phase::Hold,
            Step::GuardTripped(f) if contact && (limit <= 0.0 || f <= limit) => {
                self.phase = Phase::Hold
            }
            Step::Reached => fail!(
                "no contact within travel (down to z = {:.3} m)",
                self.target_z
            ),
            Step::GuardTripped(f) => {
                return Err(self
                    .m
                    .guard_reason("the probe's press", f, p.press_limit)
                    .into());
            }
            Step::Failed(e) => return Err(e.into()),
        }
        Ok(())
    }

    /// The window is in: stop (the fork stays in contact) and say where contact began.
    fn finish(&mut self, w: Window, p: &ProbeParams) -> Result<Contact, NodeError> {
        self.m.robot.stop().context("robot stop failed")?;
        let st = self.m.robot.state()?;
        // The press limit ends the press; only the safety limit is a failure.
        let tripped = Motion::from_abi(st.motion) == Motion::GuardTripped;
        if tripped && p.force_limit > 0.0 && st.guard_force > p.force_limit {
            return Err(self
                .m
                .guard_reason("Probe", st.guard_force, p.force_limit)
                .into());
        }
        self.m = Guarded::new(self.m.robot);
        // Constant-speed descent from its start: where the tips were at onset.
        let (z0, t0) = self.descent_start;
        let fall = p.speed * (w.onset_stamp - t0).max(0.0);
        let contact_z = (z0 - fall).clamp(self.target_z.min(z0), z0);
        self.stop();
        Ok(Contact {
            window: w,
            contact_z,
        })
    }
}
