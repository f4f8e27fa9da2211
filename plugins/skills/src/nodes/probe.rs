//! `Probe`: the contact probe (see the crate docs): approach, tare, press while the force
//! window fills, then the post-contact wrist image, the fork still in contact.

use tines_sdk::prelude::*;

use super::{force_port, robot, service_name, status};
use crate::contact::{window, FtStream, Window};
use crate::motion::{fork_pose, roll_of, Guarded, Step};
use crate::perception::ShotViews;
use crate::vision;

#[derive(Clone, Copy, PartialEq, Debug)]
enum ProbePhase {
    Idle,
    Approach,
    Descend,
    /// The press ended (press limit or full travel) after contact; the fork holds still,
    /// in contact, until the window's samples are in.
    Hold,
}

pub struct Probe {
    m: Guarded,
    stream: FtStream,
    cam: Camera,
    phase: ProbePhase,
    target_z: f64,
    /// Where and when (engine time) the descent started, for the contact height.
    descent_start: (f64, f64),
}

impl Probe {
    const POSE: u32 = 3;
    const APPROACH: u32 = 4;
    const SPEED: u32 = 5;
    const APPROACH_SPEED: u32 = 6;
    const PRESS: u32 = 7;
    const THRESH: u32 = 8;
    const N: u32 = 9;
    const STALE: u32 = 10;
    const TARE: u32 = 11;
    const CROP_X: u32 = 12;
    const CROP_Y: u32 = 13;
    const CROP_SIZE: u32 = 14;
    const FORCE: u32 = 15;
    const WINDOW: u32 = 16;
    const IMAGE: u32 = 17;
    const CONTACT_Z: u32 = 18;
    const PEAK: u32 = 19;
    const PRESS_LIMIT: u32 = 20;
}

pub fn probe_decl() -> NodeDecl {
    force_port(
        NodeDecl::new::<Probe>(
            "Probe",
            Kind::Action,
            "From approach_height above the item, descends until contact and keeps pressing (to press_depth below the item top, or until press_limit) while it records the first 26 ms of contact force magnitude, so a thin item bottoms out on the plate inside the window; then a 200×200 post-contact wrist image. The fork stays still and in contact.",
        )
        .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
        .port(PortDecl::input("sensor", Type::String, "force/torque service").default_str("ft"))
        .port(PortDecl::input("camera", Type::String, "wrist camera service").default_str("wrist_camera"))
        .port(PortDecl::input("pose", Type::Pose, "skewering pose: its z is the item top; x/y are where the fork is (after Servo)"))
        .port(PortDecl::input("approach_height", Type::Float, "start this far above the item, m (APPROACH_HEIGHT)").default(0.01))
        .port(PortDecl::input("speed", Type::Float, "descent speed, m/s (the paper's probe covers APPROACH_HEIGHT in one 20 Hz control step: 0.2 m/s)").default(0.2))
        .port(PortDecl::input("approach_speed", Type::Float, "speed to the start point, m/s").default(0.05))
        .port(PortDecl::input("press_depth", Type::Float, "the press goes this far below the item top (unless press_limit stops it first): about the 26 ms window's travel at 0.2 m/s plus a millimetre, so the press ends about when the window does; no contact by then is a failure, m").default(0.006))
        .port(PortDecl::input("contact_threshold", Type::Float, "contact: two successive force magnitudes above this, N (after tare)").default(0.25))
        .port(PortDecl::input("samples", Type::Int, "window length, samples (26 ms at 1 kHz)").default(26i64))
        .port(PortDecl::input("stale_after", Type::Float, "fail if the newest F/T sample is older than this, s").default(0.5))
        .port(PortDecl::input("tare", Type::Bool, "tare the sensor at the start point").default(true))
        .port(PortDecl::input("crop_x", Type::Int, "post-contact crop of the wrist image: left, px").default(60i64))
        .port(PortDecl::input("crop_y", Type::Int, "post-contact crop: top, px").default(20i64))
        .port(PortDecl::input("crop_size", Type::Int, "post-contact crop: side, px (resized to 200)").default(200i64)),
    )
    .port(PortDecl::output("force_window", Type::Tensor, "f32 [samples]: force magnitude from contact onset, N"))
    .port(PortDecl::output("image", Type::Tensor, "u8 [200, 200, 3] post-contact wrist crop, RGB"))
    .port(PortDecl::output("contact_z", Type::Float, "tine-tip height at contact onset, m"))
    .port(PortDecl::output("peak_force", Type::Float, "largest force magnitude in the window, N"))
    .port(PortDecl::input("press_limit", Type::Float, "the press stops when the tared force exceeds this, N; after contact that ends the press normally (≤ force_limit)").default(10.0))
}

impl Probe {
    fn reset(&mut self) {
        self.phase = ProbePhase::Idle;
        self.stream.reset();
    }

    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        let stale = ctx.f64(Self::STALE).unwrap_or(0.5);
        let p = ctx.pose(Self::POSE).ok_or("no pose given")?;
        let z_item = p.translation.vector.z;
        let st = self.m.state()?;
        let q = st.pose.position;
        match self.phase {
            ProbePhase::Idle => {
                self.stream.healthy()?;
                let start = fork_pose(
                    [q[0], q[1], z_item + ctx.f64(Self::APPROACH).unwrap_or(0.01)],
                    roll_of(&p),
                    0.0,
                );
                let speed = ctx.f64(Self::APPROACH_SPEED).unwrap_or(0.05);
                self.m.start(now, start, speed, 1.0, limit, 20.0)?;
                self.phase = ProbePhase::Approach;
            }
            ProbePhase::Approach => {
                // The stream is watched on the way down too: a stall during the approach is
                // noticed within `stale_after`, not at the tare that follows it.
                let fresh = self.stream.read(now, stale);
                self.stream.clear();
                fresh?;
                if !self.m.poll_reached(now, "the probe's approach", limit)? {
                    return Ok(Status::Running);
                }
                if ctx.bool(Self::TARE).unwrap_or(true) {
                    self.stream
                        .ft
                        .tare()
                        .map_err(|e| format!("tare failed: {e}"))?;
                }
                self.stream.clear();
                self.stream.read(now, stale)?;
                self.stream.clear();
                self.target_z = z_item - ctx.f64(Self::PRESS).unwrap_or(0.006);
                self.descent_start = (q[2], now);
                let target = fork_pose([q[0], q[1], self.target_z], st.pose.roll, st.pose.pitch);
                let press = ctx.f64(Self::PRESS_LIMIT).unwrap_or(10.0);
                let guard = if limit > 0.0 { press.min(limit) } else { press };
                let speed = ctx.f64(Self::SPEED).unwrap_or(0.2);
                self.m.start(now, target, speed, 1.0, guard, 10.0)?;
                self.phase = ProbePhase::Descend;
            }
            ProbePhase::Descend | ProbePhase::Hold => {
                self.stream.read(now, stale)?;
                let n = ctx.int(Self::N).unwrap_or(26).max(1) as usize;
                let threshold = ctx.f64(Self::THRESH).unwrap_or(0.25);
                match window(&self.stream.samples, threshold, n) {
                    (_, Some(w)) => return self.finish(ctx, w, limit),
                    (onset, None) => self.press(ctx, onset.is_some(), limit)?,
                }
            }
        }
        Ok(Status::Running)
    }

    /// The press goes on until the window is in; it may end early after contact (at the
    /// press limit or full travel), then the fork holds still.
    fn press(&mut self, ctx: &Ctx, contact: bool, limit: f64) -> Result<(), String> {
        if self.phase == ProbePhase::Hold {
            return Ok(());
        }
        let press = ctx.f64(Self::PRESS_LIMIT).unwrap_or(10.0);
        match self.m.poll(ctx.now()) {
            Step::Running => {}
            Step::Reached if contact => self.phase = ProbePhase::Hold,
            Step::GuardTripped(f) if contact && (limit <= 0.0 || f <= limit) => {
                self.phase = ProbePhase::Hold
            }
            Step::Reached => {
                return Err(format!(
                    "no contact within travel (down to z = {:.3} m)",
                    self.target_z
                ))
            }
            Step::GuardTripped(f) => {
                return Err(self.m.guard_reason("the probe's press", f, press))
            }
            Step::Failed(e) => return Err(e),
        }
        Ok(())
    }

    /// The window is in: hold still, in contact, and write the outputs.
    fn finish(&mut self, ctx: &mut Ctx, w: Window, limit: f64) -> Result<Status, String> {
        self.m
            .robot
            .stop()
            .map_err(|e| format!("robot stop failed: {e}"))?;
        let st = self.m.robot.state()?;
        // The press limit ends the press; only the safety limit is a failure.
        if Motion::from_abi(st.motion) == Motion::GuardTripped
            && limit > 0.0
            && st.guard_force > limit
        {
            return Err(self.m.guard_reason("Probe", st.guard_force, limit));
        }
        self.m = Guarded::new(self.m.robot);
        // Constant-speed descent from its start: where the tips were at onset.
        let speed = ctx.f64(Self::SPEED).unwrap_or(0.2);
        let (z0, t0) = self.descent_start;
        let contact_z =
            (z0 - speed * (w.onset_stamp - t0).max(0.0)).clamp(self.target_z.min(z0), z0);
        let shot = self.cam.snapshot()?;
        let (cx, cy, cs) = (
            ctx.int(Self::CROP_X).unwrap_or(60).max(0) as usize,
            ctx.int(Self::CROP_Y).unwrap_or(20).max(0) as usize,
            ctx.int(Self::CROP_SIZE).unwrap_or(200).max(1) as usize,
        );
        let image = vision::crop_resize(&shot.img(), cx, cy, cs, 200);
        tracing::info!(
            peak_force = w.peak,
            contact_z,
            onset_stamp = w.onset_stamp,
            "probe contact"
        );
        self.reset();
        let n = w.forces.len();
        ctx.set(
            Self::WINDOW,
            OwnedValue::TensorF32 {
                shape: vec![n],
                data: w.forces,
            },
        )?;
        ctx.set(
            Self::IMAGE,
            OwnedValue::TensorU8 {
                shape: vec![200, 200, 3],
                data: image,
            },
        )?;
        ctx.set(Self::CONTACT_Z, contact_z)?;
        ctx.set(Self::PEAK, w.peak)?;
        Ok(Status::Success)
    }
}

impl NodeImpl for Probe {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Probe {
            m: robot(init, 0)?,
            stream: FtStream::new(init.service::<ForceTorque>(&service_name(init, 1, "ft"))?),
            cam: init.service::<Camera>(&service_name(init, 2, "wrist_camera"))?,
            phase: ProbePhase::Idle,
            target_z: 0.0,
            descent_start: (0.0, 0.0),
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        if r.is_err() {
            self.m.stop();
            self.reset();
        }
        status(ctx, r)
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.m.stop();
        self.reset();
    }
}
