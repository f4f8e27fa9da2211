//! `Probe`: the contact probe (see the crate docs): approach, tare, press while the force
//! window fills, then the post-contact wrist image, the fork still in contact.

use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use super::{force_limit_port, robot, robot_port};
use crate::contact::{window, FtStream, Window};
use crate::motion::{fork_pose, roll_of, Guarded, Step};
use crate::perception::ShotViews;
use crate::vision;

#[derive(Clone, Copy)]
pub struct ProbePorts {
    robot: Input<String>,
    sensor: Input<String>,
    camera: Input<String>,
    pose: Input<Pose>,
    approach_height: Input<f64>,
    speed: Input<f64>,
    approach_speed: Input<f64>,
    press_depth: Input<f64>,
    contact_threshold: Input<f64>,
    samples: Input<i64>,
    stale_after: Input<f64>,
    tare: Input<bool>,
    crop_x: Input<i64>,
    crop_y: Input<i64>,
    crop_size: Input<i64>,
    force_limit: Input<f64>,
    force_window: Output<Tensor>,
    image: Output<Tensor>,
    contact_z: Output<f64>,
    peak_force: Output<f64>,
    press_limit: Input<f64>,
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

pub struct Probe {
    p: ProbePorts,
    m: Guarded,
    stream: FtStream,
    cam: Camera,
    phase: Phase,
    target_z: f64,
    /// Where and when (engine time) the descent started, for the contact height.
    descent_start: (f64, f64),
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<Probe>("Probe", Kind::Action, "From approach_height above the item, descends until contact and keeps pressing (to press_depth below the item top, or until press_limit) while it records the first 26 ms of contact force magnitude, so a thin item bottoms out on the plate inside the window; then a 200×200 post-contact wrist image. The fork stays still and in contact.")
}

impl Node for Probe {
    type Ports = ProbePorts;

    fn declare(d: &mut Declare) -> ProbePorts {
        ProbePorts {
            robot: robot_port(d),
            sensor: d.input::<String>("sensor").default("ft").doc("force/torque service"),
            camera: d.input::<String>("camera").default("wrist_camera").doc("wrist camera service"),
            pose: d.input::<Pose>("pose").doc("skewering pose: its z is the item top; x/y are where the fork is (after Servo)"),
            approach_height: d.input::<f64>("approach_height").default(0.01).doc("start this far above the item, m (APPROACH_HEIGHT)"),
            speed: d.input::<f64>("speed").default(0.2).doc("descent speed, m/s (the paper's probe covers APPROACH_HEIGHT in one 20 Hz control step: 0.2 m/s)"),
            approach_speed: d.input::<f64>("approach_speed").default(0.05).doc("speed to the start point, m/s"),
            press_depth: d.input::<f64>("press_depth").default(0.006).doc("the press goes this far below the item top (unless press_limit stops it first): about the 26 ms window's travel at 0.2 m/s plus a millimetre, so the press ends about when the window does; no contact by then is a failure, m"),
            contact_threshold: d.input::<f64>("contact_threshold").default(0.25).doc("contact: two successive force magnitudes above this, N (after tare)"),
            samples: d.input::<i64>("samples").default(26).doc("window length, samples (26 ms at 1 kHz)"),
            stale_after: d.input::<f64>("stale_after").default(0.5).doc("fail if the newest F/T sample is older than this, s"),
            tare: d.input::<bool>("tare").default(true).doc("tare the sensor at the start point"),
            crop_x: d.input::<i64>("crop_x").default(60).doc("post-contact crop of the wrist image: left, px"),
            crop_y: d.input::<i64>("crop_y").default(20).doc("post-contact crop: top, px"),
            crop_size: d.input::<i64>("crop_size").default(200).doc("post-contact crop: side, px (resized to 200)"),
            force_limit: force_limit_port(d),
            force_window: d.output::<Tensor>("force_window").doc("f32 [samples]: force magnitude from contact onset, N"),
            image: d.output::<Tensor>("image").doc("u8 [200, 200, 3] post-contact wrist crop, RGB"),
            contact_z: d.output::<f64>("contact_z").doc("tine-tip height at contact onset, m"),
            peak_force: d.output::<f64>("peak_force").doc("largest force magnitude in the window, N"),
            press_limit: d.input::<f64>("press_limit").default(10.0).doc("the press stops when the tared force exceeds this, N; after contact that ends the press normally (≤ force_limit)"),
        }
    }

    fn create(init: &Init, p: ProbePorts) -> Result<Self, NodeError> {
        Ok(Probe {
            m: robot(init, p.robot)?,
            stream: FtStream::new(init.service_from::<ForceTorque>(p.sensor)?),
            cam: init.service_from::<Camera>(p.camera)?,
            p,
            phase: Phase::Idle,
            target_z: 0.0,
            descent_start: (0.0, 0.0),
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let r = self.step(ctx);
        if r.is_err() {
            self.halt(ctx)?;
        }
        r
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.m.stop();
        self.phase = Phase::Idle;
        self.stream.reset();
        Ok(())
    }
}

impl Probe {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (now, p) = (ctx.now(), self.p);
        let (limit, stale) = (ctx.get(p.force_limit)?, ctx.get(p.stale_after)?);
        let pose = ctx.get(p.pose)?;
        let z_item = pose.translation.vector.z;
        let st = self.m.state()?;
        let q = st.pose.position;
        match self.phase {
            Phase::Idle => {
                self.stream.healthy()?;
                let z = z_item + ctx.get(p.approach_height)?;
                let start = fork_pose([q[0], q[1], z], roll_of(&pose), 0.0);
                self.m
                    .start(now, start, ctx.get(p.approach_speed)?, 1.0, limit, 20.0)?;
                self.phase = Phase::Approach;
            }
            Phase::Approach => {
                // The stream is watched on the way down too: a stall during the approach is
                // noticed within `stale_after`, not at the tare that follows it.
                let fresh = self.stream.read(now, stale);
                self.stream.clear();
                fresh?;
                if !self.m.poll_reached(now, "the probe's approach", limit)? {
                    return Ok(Status::Running);
                }
                if ctx.get(p.tare)? {
                    self.stream.ft.tare().context("tare failed")?;
                }
                self.stream.clear();
                self.stream.read(now, stale)?;
                self.stream.clear();
                self.target_z = z_item - ctx.get(p.press_depth)?;
                self.descent_start = (q[2], now);
                let target = fork_pose([q[0], q[1], self.target_z], st.pose.roll, st.pose.pitch);
                let press = ctx.get(p.press_limit)?;
                let guard = if limit > 0.0 { press.min(limit) } else { press };
                self.m
                    .start(now, target, ctx.get(p.speed)?, 1.0, guard, 10.0)?;
                self.phase = Phase::Descend;
            }
            Phase::Descend | Phase::Hold => {
                self.stream.read(now, stale)?;
                let n = ctx.get(p.samples)?.max(1) as usize;
                match window(&self.stream.samples, ctx.get(p.contact_threshold)?, n) {
                    (_, Some(w)) => return self.finish(ctx, w, limit),
                    (onset, None) => self.press(ctx, onset.is_some(), limit)?,
                }
            }
        }
        Ok(Status::Running)
    }

    /// The press goes on until the window is in; it may end early after contact (at the
    /// press limit or full travel), then the fork holds still.
    fn press(&mut self, ctx: &Ctx, contact: bool, limit: f64) -> Result<(), NodeError> {
        if self.phase == Phase::Hold {
            return Ok(());
        }
        match self.m.poll(ctx.now()) {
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
                let press = ctx.get(self.p.press_limit)?;
                return Err(self.m.guard_reason("the probe's press", f, press).into());
            }
            Step::Failed(e) => return Err(e.into()),
        }
        Ok(())
    }

    /// The window is in: hold still, in contact, and write the outputs.
    fn finish(&mut self, ctx: &mut Ctx, w: Window, limit: f64) -> Result<Status, NodeError> {
        let p = self.p;
        self.m.robot.stop().context("robot stop failed")?;
        let st = self.m.robot.state()?;
        // The press limit ends the press; only the safety limit is a failure.
        let tripped = Motion::from_abi(st.motion) == Motion::GuardTripped;
        if tripped && limit > 0.0 && st.guard_force > limit {
            return Err(self.m.guard_reason("Probe", st.guard_force, limit).into());
        }
        self.m = Guarded::new(self.m.robot);
        // Constant-speed descent from its start: where the tips were at onset.
        let (z0, t0) = self.descent_start;
        let fall = ctx.get(p.speed)? * (w.onset_stamp - t0).max(0.0);
        let contact_z = (z0 - fall).clamp(self.target_z.min(z0), z0);
        let shot = self.cam.snapshot()?;
        let (cx, cy) = (
            ctx.get(p.crop_x)?.max(0) as usize,
            ctx.get(p.crop_y)?.max(0) as usize,
        );
        let cs = ctx.get(p.crop_size)?.max(1) as usize;
        let image = vision::crop_resize(&shot.img(), cx, cy, cs, 200);
        // Typed: eval reads these fields from the run record as numbers.
        ctx.event("probe_contact")
            .field("peak_force", w.peak)
            .field("contact_z", contact_z)
            .field("onset_stamp", w.onset_stamp)
            .emit();
        self.halt(ctx)?;
        let shape = vec![w.forces.len()];
        ctx.set(p.force_window, Tensor::f32(shape, w.forces)?)?;
        ctx.set(p.image, Tensor::u8(vec![200, 200, 3], image)?)?;
        ctx.set(p.contact_z, contact_z)?;
        ctx.set(p.peak_force, w.peak)?;
        Ok(Status::Success)
    }
}
