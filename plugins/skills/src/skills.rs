//! Motion nodes: MoveTo, Servo, Probe, the skewering primitives, Scoop.

use tines_sdk::prelude::*;

use crate::motion::{fork_pose, pose_with_roll, roll_of, Guarded, Step};
use crate::perception::{service_name, Shot, ShotViews};
use crate::vision;
use tines_feeding::servo::{self, ServoLimits, ServoStep};

const DEG: f64 = std::f64::consts::PI / 180.0;

fn robot(init: &Init, i: u32) -> Result<Guarded, String> {
    Ok(Guarded::new(
        init.service::<Robot>(&service_name(init, i, "robot"))?,
    ))
}

fn force_port(d: NodeDecl) -> NodeDecl {
    d.port(
        PortDecl::input(
            "force_limit",
            Type::Float,
            "force guard passed to the robot, N (≤ 0: unguarded)",
        )
        .default(20.0),
    )
}

// ---- MoveTo ------------------------------------------------------------------------------

pub struct MoveTo {
    m: Guarded,
}

impl MoveTo {
    const POSE: u32 = 1;
    const HEIGHT: u32 = 2;
    const SPEED: u32 = 3;
    const ANG: u32 = 4;
    const PITCH: u32 = 5;
    const TIMEOUT: u32 = 6;
    const FORCE: u32 = 7;
}

pub fn move_to_decl() -> NodeDecl {
    force_port(
        NodeDecl::new::<MoveTo>("MoveTo", Kind::Action, "Guarded move of the tine tips to `height` above `pose` (roll from the pose); RUNNING until reached.")
            .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
            .port(PortDecl::input("pose", Type::Pose, "target; roll γ is its rotation about z"))
            .port(PortDecl::input("height", Type::Float, "height above the pose, m").default(0.05))
            .port(PortDecl::input("speed", Type::Float, "max linear speed, m/s").default(0.1))
            .port(PortDecl::input("angular_speed", Type::Float, "max angular speed, rad/s").default(1.0))
            .port(PortDecl::input("pitch", Type::Float, "fork pitch β at the target, degrees").default(0.0))
            .port(PortDecl::input("timeout", Type::Float, "fail if not reached within this, s").default(20.0)),
    )
}

impl NodeImpl for MoveTo {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(MoveTo { m: robot(init, 0)? })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        if !self.m.active() {
            let Some(p) = ctx.pose(Self::POSE) else {
                return ctx.fail("no pose given");
            };
            let t = p.translation.vector;
            let target = fork_pose(
                [t.x, t.y, t.z + ctx.f64(Self::HEIGHT).unwrap_or(0.05)],
                roll_of(&p),
                ctx.f64(Self::PITCH).unwrap_or(0.0) * DEG,
            );
            let r = self.m.start(
                now,
                target,
                ctx.f64(Self::SPEED).unwrap_or(0.1),
                ctx.f64(Self::ANG).unwrap_or(1.0),
                limit,
                ctx.f64(Self::TIMEOUT).unwrap_or(20.0),
            );
            if let Err(e) = r {
                return ctx.fail(e);
            }
            return Status::Running;
        }
        match self.m.poll(now) {
            Step::Running => Status::Running,
            Step::Reached => Status::Success,
            Step::GuardTripped(f) => {
                let r = self.m.guard_reason("MoveTo", f, limit);
                ctx.fail(r)
            }
            Step::Failed(e) => ctx.fail(e),
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.m.stop();
    }
}

// ---- Servo -------------------------------------------------------------------------------

pub struct Servo {
    m: Guarded,
    cam: Camera,
    iteration: i64,
}

impl Servo {
    const POSE: u32 = 2;
    const PLATE_Z: u32 = 3;
    const MAX_IT: u32 = 4;
    const TOL: u32 = 5;
    const MAX_STEP: u32 = 6;
    const RADIUS: u32 = 7;
    const SPEED: u32 = 8;
    const NEAR: u32 = 9;
    const STRICT: u32 = 10;
    const FORCE: u32 = 11;
    const OUT_POSE: u32 = 12;
    const ERROR: u32 = 13;
}

pub fn servo_decl() -> NodeDecl {
    force_port(
        NodeDecl::new::<Servo>(
            "Servo",
            Kind::Action,
            "Visual servoing on the wrist camera: finds the tine tips and the item, moves the fork in x/y until the tip midpoint is over the item (see the crate docs for the ServoNet contract).",
        )
        .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
        .port(PortDecl::input("camera", Type::String, "wrist RGB-D camera service").default_str("wrist_camera"))
        .port(PortDecl::input("pose", Type::Pose, "the item's skewering pose"))
        .port(PortDecl::input("plate_z", Type::Float, "plate surface height, m (default: the lowest point near the item)").optional())
        .port(PortDecl::input("max_iterations", Type::Int, "corrections at most").default(5i64))
        .port(PortDecl::input("tolerance_px", Type::Float, "done when the tip midpoint is this close to the item in the wrist image, px").default(3.0))
        .port(PortDecl::input("max_step", Type::Float, "largest correction per iteration, m").default(0.01))
        .port(PortDecl::input("search_radius", Type::Float, "the item is looked for this far around the pose, m").default(0.02))
        .port(PortDecl::input("speed", Type::Float, "correction speed, m/s").default(0.05))
        .port(PortDecl::input("fork_near", Type::Float, "tine pixels are nearer to the wrist camera than this, m").default(0.15))
        .port(PortDecl::input("strict", Type::Bool, "fail when not converged after max_iterations (else succeed with a warning)").default(false)),
    )
    .port(PortDecl::output("corrected", Type::Pose, "the pose shifted by the corrections made"))
    .port(PortDecl::output("error_px", Type::Float, "the last measured error, px"))
}

/// One measurement: the correction (dx, dy) in m that brings the tine tips over the item,
/// and the error in wrist-image pixels.
fn servo_measure(
    shot: &Shot,
    item: [f64; 3],
    plate_z: Option<f64>,
    radius: f64,
    near: f32,
) -> Result<(f64, f64, f64), String> {
    let geo = shot.geo().ok_or("the wrist camera gave no depth image")?;
    let img = shot.img();
    let (tu, tv, tz) = vision::tine_tips(&img, geo.depth, near, 0.15)
        .ok_or("tine tips not found in the wrist image")?;
    let tip = tines_sdk::geometry::deproject(&geo.k, &geo.cam_to_robot, tu, tv, tz)
        .ok_or("cannot deproject the tine tips")?;
    // Food pixels near the expected item, above the plate and well below the fork.
    let mut pts = Vec::new();
    for i in 0..shot.w * shot.h {
        if let Some(q) = geo.point(i, shot.w) {
            if (q.x - item[0]).hypot(q.y - item[1]) < radius && q.z < tip.z - 0.01 {
                pts.push(q);
            }
        }
    }
    if pts.is_empty() {
        return Err("the item is not in the wrist camera's view".into());
    }
    let floor = plate_z.unwrap_or_else(|| pts.iter().map(|q| q.z).fold(f64::INFINITY, f64::min));
    let food: Vec<_> = pts.iter().filter(|q| q.z > floor + 0.001).collect();
    if food.is_empty() {
        return Err("no food above the plate near the item".into());
    }
    let n = food.len() as f64;
    let (fx, fy, fz) = (
        food.iter().map(|q| q.x).sum::<f64>() / n,
        food.iter().map(|q| q.y).sum::<f64>() / n,
        food.iter().map(|q| q.z).sum::<f64>() / n,
    );
    let (dx, dy) = (fx - tip.x, fy - tip.y);
    // Error in pixels: where the tips would land on the food's height vs the food centre.
    let below = nalgebra::Point3::new(tip.x, tip.y, fz);
    let at = nalgebra::Point3::new(fx, fy, fz);
    let err = match (geo.project(&below), geo.project(&at)) {
        (Some(a), Some(b)) => (a.0 - b.0).hypot(a.1 - b.1),
        _ => f64::INFINITY,
    };
    Ok((dx, dy, err))
}

impl NodeImpl for Servo {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Servo {
            m: robot(init, 0)?,
            cam: init.service::<Camera>(&service_name(init, 1, "wrist_camera"))?,
            iteration: 0,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        if self.m.active() {
            match self.m.poll(now) {
                Step::Running => return Status::Running,
                Step::Reached => {}
                Step::GuardTripped(f) => {
                    self.iteration = 0;
                    let r = self.m.guard_reason("Servo", f, limit);
                    return ctx.fail(r);
                }
                Step::Failed(e) => {
                    self.iteration = 0;
                    return ctx.fail(e);
                }
            }
        }
        let Some(p) = ctx.pose(Self::POSE) else {
            return ctx.fail("no pose given");
        };
        let t = p.translation.vector;
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let (dx, dy, err) = match servo_measure(
            &shot,
            [t.x, t.y, t.z],
            ctx.f64(Self::PLATE_Z),
            ctx.f64(Self::RADIUS).unwrap_or(0.02),
            ctx.f64(Self::NEAR).unwrap_or(0.15) as f32,
        ) {
            Ok(v) => v,
            Err(e) => {
                self.iteration = 0;
                return ctx.fail(e);
            }
        };
        let st = match self.m.state() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let _ = ctx.set(Self::ERROR, err);
        let _ = ctx.set(
            Self::OUT_POSE,
            pose_with_roll([st.pose.position[0], st.pose.position[1], t.z], roll_of(&p)),
        );
        tracing::info!(
            iteration = self.iteration,
            error_px = err,
            dx_mm = dx * 1e3,
            dy_mm = dy * 1e3,
            "servo"
        );
        let (mx, my) = match servo::decide(
            &mut self.iteration,
            err,
            dx,
            dy,
            &ServoLimits::from_ports(ctx, Self::TOL, Self::MAX_IT, Self::STRICT, Self::MAX_STEP),
        ) {
            ServoStep::Done => return Status::Success,
            ServoStep::Failed(why) => return ctx.fail(why),
            ServoStep::Move(mx, my) => (mx, my),
        };
        let q = st.pose.position;
        let target = fork_pose([q[0] + mx, q[1] + my, q[2]], st.pose.roll, st.pose.pitch);
        if let Err(e) = self.m.start(
            now,
            target,
            ctx.f64(Self::SPEED).unwrap_or(0.05),
            1.0,
            limit,
            10.0,
        ) {
            return ctx.fail(e);
        }
        Status::Running
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.iteration = 0;
        self.m.stop();
    }
}

// ---- Probe -------------------------------------------------------------------------------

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
    ft: ForceTorque,
    cam: Camera,
    phase: ProbePhase,
    samples: Vec<FtSample>,
    target_z: f64,
    /// Where and when (engine time) the descent started, for the contact height.
    descent_start: (f64, f64),
    /// Since when (engine time) the sensor has given nothing: a sensor is allowed
    /// `stale_after` seconds to deliver its first sample after a tare, not one tick.
    waiting_since: Option<f64>,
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

fn magnitude(s: &FtSample) -> f64 {
    (s.force[0] * s.force[0] + s.force[1] * s.force[1] + s.force[2] * s.force[2]).sqrt()
}

/// Index of contact onset: the first of two successive samples above `threshold`.
pub fn contact_onset(mags: &[f64], threshold: f64) -> Option<usize> {
    mags.windows(2)
        .position(|w| w[0] > threshold && w[1] > threshold)
}

impl Probe {
    fn reset(&mut self) {
        self.phase = ProbePhase::Idle;
        self.samples.clear();
        self.waiting_since = None;
    }

    fn fail(&mut self, ctx: &mut Ctx, why: impl AsRef<str>) -> Status {
        self.m.stop();
        self.reset();
        ctx.fail(why)
    }

    /// Reads new samples and checks the sensor's health and freshness.
    fn read_ft(&mut self, ctx: &Ctx) -> Result<(), String> {
        let (h, detail) = self.ft.health();
        if h != FtHealth::Healthy {
            return Err(format!("F/T sensor unhealthy ({h:?}): {detail}"));
        }
        loop {
            let n = self.ft.read(&mut self.samples, 4096, 0.0);
            if n < 4096 {
                break;
            }
        }
        let stale = ctx.f64(Self::STALE).unwrap_or(0.5);
        match self.samples.last() {
            Some(s) if ctx.now() - s.stamp > stale => Err(format!(
                "F/T stream is stale: newest sample {:.3} s old",
                ctx.now() - s.stamp
            )),
            None => {
                let since = *self.waiting_since.get_or_insert(ctx.now());
                if ctx.now() - since > stale {
                    Err(format!(
                        "F/T sensor gave no samples for {:.3} s",
                        ctx.now() - since
                    ))
                } else {
                    Ok(())
                }
            }
            _ => {
                self.waiting_since = None;
                Ok(())
            }
        }
    }
}

impl NodeImpl for Probe {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Probe {
            m: robot(init, 0)?,
            ft: init.service::<ForceTorque>(&service_name(init, 1, "ft"))?,
            cam: init.service::<Camera>(&service_name(init, 2, "wrist_camera"))?,
            phase: ProbePhase::Idle,
            samples: Vec::new(),
            waiting_since: None,
            target_z: 0.0,
            descent_start: (0.0, 0.0),
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        let Some(p) = ctx.pose(Self::POSE) else {
            return self.fail(ctx, "no pose given");
        };
        let z_item = p.translation.vector.z;
        let st = match self.m.state() {
            Ok(s) => s,
            Err(e) => return self.fail(ctx, e),
        };
        match self.phase {
            ProbePhase::Idle => {
                let (h, detail) = self.ft.health();
                if h != FtHealth::Healthy {
                    return self.fail(ctx, format!("F/T sensor unhealthy ({h:?}): {detail}"));
                }
                let q = st.pose.position;
                let start = fork_pose(
                    [q[0], q[1], z_item + ctx.f64(Self::APPROACH).unwrap_or(0.01)],
                    roll_of(&p),
                    0.0,
                );
                if let Err(e) = self.m.start(
                    now,
                    start,
                    ctx.f64(Self::APPROACH_SPEED).unwrap_or(0.05),
                    1.0,
                    limit,
                    20.0,
                ) {
                    return self.fail(ctx, e);
                }
                self.phase = ProbePhase::Approach;
                Status::Running
            }
            ProbePhase::Approach => {
                // The stream is watched on the way down too: a stall during the approach is
                // noticed within `stale_after`, not at the tare that follows it.
                let fresh = self.read_ft(ctx);
                self.samples.clear();
                if let Err(e) = fresh {
                    return self.fail(ctx, e);
                }
                match self.m.poll(now) {
                    Step::Running => Status::Running,
                    Step::Reached => {
                        if ctx.bool(Self::TARE).unwrap_or(true) {
                            if let Err(e) = self.ft.tare() {
                                return self.fail(ctx, format!("tare failed: {e}"));
                            }
                        }
                        self.samples.clear();
                        if let Err(e) = self.read_ft(ctx) {
                            return self.fail(ctx, e);
                        }
                        self.samples.clear();
                        self.target_z = z_item - ctx.f64(Self::PRESS).unwrap_or(0.006);
                        let q = st.pose.position;
                        self.descent_start = (q[2], now);
                        let target =
                            fork_pose([q[0], q[1], self.target_z], st.pose.roll, st.pose.pitch);
                        let press = ctx.f64(Self::PRESS_LIMIT).unwrap_or(10.0);
                        let guard = if limit > 0.0 { press.min(limit) } else { press };
                        if let Err(e) = self.m.start(
                            now,
                            target,
                            ctx.f64(Self::SPEED).unwrap_or(0.2),
                            1.0,
                            guard,
                            10.0,
                        ) {
                            return self.fail(ctx, e);
                        }
                        self.phase = ProbePhase::Descend;
                        Status::Running
                    }
                    Step::GuardTripped(f) => {
                        let r = self.m.guard_reason("the probe's approach", f, limit);
                        self.fail(ctx, r)
                    }
                    Step::Failed(e) => self.fail(ctx, e),
                }
            }
            ProbePhase::Descend | ProbePhase::Hold => {
                if let Err(e) = self.read_ft(ctx) {
                    return self.fail(ctx, e);
                }
                let n = ctx.int(Self::N).unwrap_or(26).max(1) as usize;
                let mags: Vec<f64> = self.samples.iter().map(magnitude).collect();
                let onset = contact_onset(&mags, ctx.f64(Self::THRESH).unwrap_or(0.25));
                let full = onset.filter(|&o| o + n <= mags.len());
                if full.is_none() {
                    if self.phase == ProbePhase::Hold {
                        return Status::Running;
                    }
                    let press = ctx.f64(Self::PRESS_LIMIT).unwrap_or(10.0);
                    match self.m.poll(now) {
                        Step::Running => return Status::Running,
                        // Pressed to the limit or to full depth after contact: hold still
                        // while the rest of the window comes in.
                        Step::Reached if onset.is_some() => {
                            self.phase = ProbePhase::Hold;
                            return Status::Running;
                        }
                        Step::GuardTripped(f)
                            if onset.is_some() && (limit <= 0.0 || f <= limit) =>
                        {
                            self.phase = ProbePhase::Hold;
                            return Status::Running;
                        }
                        Step::Reached => {
                            return self.fail(
                                ctx,
                                format!(
                                    "no contact within travel (down to z = {:.3} m)",
                                    self.target_z
                                ),
                            )
                        }
                        Step::GuardTripped(f) => {
                            let r = self.m.guard_reason("the probe's press", f, press);
                            return self.fail(ctx, r);
                        }
                        Step::Failed(e) => return self.fail(ctx, e),
                    }
                }
                let o = full.unwrap_or(0);
                // Hold still, in contact.
                if let Err(e) = self.m.robot.stop() {
                    return self.fail(ctx, format!("robot stop failed: {e}"));
                }
                let st = match self.m.robot.state() {
                    Ok(s) => s,
                    Err(e) => return self.fail(ctx, e),
                };
                // The press limit ends the press; only the safety limit is a failure.
                if Motion::from_abi(st.motion) == Motion::GuardTripped
                    && limit > 0.0
                    && st.guard_force > limit
                {
                    let r = self.m.guard_reason("Probe", st.guard_force, limit);
                    return self.fail(ctx, r);
                }
                self.m = Guarded::new(self.m.robot);
                let window: Vec<f32> = mags[o..o + n].iter().map(|&m| m as f32).collect();
                let peak = window.iter().cloned().fold(0.0f32, f32::max) as f64;
                // Constant-speed descent from its start: where the tips were at onset.
                let speed = ctx.f64(Self::SPEED).unwrap_or(0.2);
                let (z0, t0) = self.descent_start;
                let contact_z = (z0 - speed * (self.samples[o].stamp - t0).max(0.0))
                    .clamp(self.target_z.min(z0), z0);
                let shot = match self.cam.snapshot() {
                    Ok(s) => s,
                    Err(e) => return self.fail(ctx, e),
                };
                let (cx, cy, cs) = (
                    ctx.int(Self::CROP_X).unwrap_or(60).max(0) as usize,
                    ctx.int(Self::CROP_Y).unwrap_or(20).max(0) as usize,
                    ctx.int(Self::CROP_SIZE).unwrap_or(200).max(1) as usize,
                );
                let image = vision::crop_resize(&shot.img(), cx, cy, cs, 200);
                tracing::info!(
                    peak_force = peak,
                    contact_z,
                    onset_stamp = self.samples[o].stamp,
                    "probe contact"
                );
                self.reset();
                let r = ctx
                    .set(
                        Self::WINDOW,
                        OwnedValue::TensorF32 {
                            shape: vec![n],
                            data: window,
                        },
                    )
                    .and_then(|_| {
                        ctx.set(
                            Self::IMAGE,
                            OwnedValue::TensorU8 {
                                shape: vec![200, 200, 3],
                                data: image,
                            },
                        )
                    })
                    .and_then(|_| ctx.set(Self::CONTACT_Z, contact_z))
                    .and_then(|_| ctx.set(Self::PEAK, peak));
                match r {
                    Ok(()) => Status::Success,
                    Err(e) => ctx.fail(e),
                }
            }
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.m.stop();
        self.reset();
    }
}

// ---- Skewering primitives ----------------------------------------------------------------

/// A skewering primitive: optional in-place rotation to `start_pitch`, then a descent to
/// the plate while the pitch goes to `end_pitch`, at `speed`, roll γ̂ + `roll_offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    pub start_pitch: f64,
    pub end_pitch: f64,
    pub speed: f64,
    pub roll_offset: f64,
}

/// The primitive a name means, with the node's speeds and angles (radians).
pub fn primitive(
    name: &str,
    vertical_speed: f64,
    angled_speed: f64,
    angled_pitch: f64,
    tilt: f64,
) -> Result<Primitive, String> {
    let n = name.trim().to_ascii_lowercase().replace('-', "_");
    let (family, roll) = match n.rsplit_once('_') {
        Some((f, "0")) => (f.to_string(), 0.0),
        Some((f, "90")) => (f.to_string(), 90.0 * DEG),
        _ => (n.clone(), 0.0),
    };
    let p = match family.as_str() {
        "vertical" => Primitive { start_pitch: 0.0, end_pitch: 0.0, speed: vertical_speed, roll_offset: roll },
        "angled" => Primitive { start_pitch: 0.0, end_pitch: angled_pitch, speed: angled_speed, roll_offset: roll },
        "tilted_vertical" => Primitive { start_pitch: tilt, end_pitch: tilt, speed: vertical_speed, roll_offset: roll },
        "tilted_angled" => Primitive { start_pitch: tilt, end_pitch: angled_pitch, speed: angled_speed, roll_offset: roll },
        _ => {
            return Err(format!(
                "unknown primitive `{name}` (expected vertical, angled, vertical_0, vertical_90, tilted_vertical_0, tilted_vertical_90, tilted_angled_0, tilted_angled_90)"
            ))
        }
    };
    Ok(p)
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum SkPhase {
    Idle,
    Tilt,
    Insert,
}

/// Which node type a skewer instance is.
#[derive(Clone, Copy, PartialEq, Debug)]
enum SkKind {
    Vertical,
    Angled,
    Dispatch,
}

pub struct SkewerCore {
    m: Guarded,
    phase: SkPhase,
    kind: SkKind,
    prim: Option<Primitive>,
}

// Ports shared by VerticalSkewer, AngledSkewer and Skewer.
const SK_POSE: u32 = 1;
const SK_PLATE_Z: u32 = 2;
const SK_CLEARANCE: u32 = 3;
const SK_MAX_DEPTH: u32 = 4;
const SK_ANG: u32 = 5;
const SK_TIMEOUT: u32 = 6;
const SK_FORCE: u32 = 7;
const SK_STOPPED_BY: u32 = 8;
// VerticalSkewer / AngledSkewer: speed, pitch. Skewer: primitive and all the speeds.
const SK_SPEED: u32 = 9;
const SK_PITCH: u32 = 10;
const SK_PRIMITIVE: u32 = 9;
const SK_VSPEED: u32 = 10;
const SK_ASPEED: u32 = 11;
const SK_APITCH: u32 = 12;
const SK_TILT: u32 = 13;

fn skewer_common(d: NodeDecl) -> NodeDecl {
    force_port(
        d.port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
            .port(PortDecl::input(
                "pose",
                Type::Pose,
                "skewering pose (ẑ item top, roll γ̂); x/y are where the fork is",
            ))
            .port(
                PortDecl::input(
                    "plate_z",
                    Type::Float,
                    "plate surface height, m (default: pose z − max_depth)",
                )
                .optional(),
            )
            .port(
                PortDecl::input("clearance", Type::Float, "stop this far above the plate, m")
                    .default(0.002),
            )
            .port(
                PortDecl::input(
                    "max_depth",
                    Type::Float,
                    "insertion depth below the item top when plate_z is not given, m",
                )
                .default(0.03),
            )
            .port(
                PortDecl::input(
                    "angular_speed",
                    Type::Float,
                    "rotation speed of an in-place tilt, rad/s",
                )
                .default(1.0),
            )
            .port(
                PortDecl::input(
                    "timeout",
                    Type::Float,
                    "fail if not finished within this, s",
                )
                .default(10.0),
            ),
    )
    .port(PortDecl::output(
        "stopped_by",
        Type::String,
        "`plate` (reached plate height) or `force` (the force limit stopped it early)",
    ))
}

pub fn vertical_skewer_decl() -> NodeDecl {
    skewer_common(NodeDecl::new::<VerticalSkewer>(
        "VerticalSkewer",
        Kind::Action,
        "Vertical skewer: Δβ = 0°, down at 0.17 m/s to the plate or the force limit.",
    ))
    .port(PortDecl::input("speed", Type::Float, "insertion speed, m/s").default(0.17))
    .port(
        PortDecl::input(
            "pitch",
            Type::Float,
            "pitch at the end of insertion, degrees",
        )
        .default(0.0),
    )
}

pub fn angled_skewer_decl() -> NodeDecl {
    skewer_common(NodeDecl::new::<AngledSkewer>("AngledSkewer", Kind::Action, "Angled skewer: the fork tilts gradually to 65° while inserting at 0.08 m/s, to the plate or the force limit."))
        .port(PortDecl::input("speed", Type::Float, "insertion speed, m/s").default(0.08))
        .port(PortDecl::input("pitch", Type::Float, "pitch at the end of insertion, degrees").default(65.0))
}

pub fn skewer_decl() -> NodeDecl {
    skewer_common(NodeDecl::new::<Skewer>(
        "Skewer",
        Kind::Action,
        "Runs the primitive named by `primitive`: vertical | angled (HapticVisualNet) or SPANet's vertical_0/90, tilted_vertical_0/90, tilted_angled_0/90 (roll relative to the item's major axis).",
    ))
    .port(PortDecl::input("primitive", Type::String, "which primitive").default_str("vertical"))
    .port(PortDecl::input("vertical_speed", Type::Float, "speed of vertical primitives, m/s").default(0.17))
    .port(PortDecl::input("angled_speed", Type::Float, "speed of angled primitives, m/s").default(0.08))
    .port(PortDecl::input("angled_pitch", Type::Float, "final pitch of angled primitives, degrees").default(65.0))
    .port(PortDecl::input("tilt", Type::Float, "pitch held by SPANet's tilted primitives before insertion, degrees").default(25.0))
}

impl SkewerCore {
    fn new(init: &Init, kind: SkKind) -> Result<Self, String> {
        let core = SkewerCore {
            m: robot(init, 0)?,
            phase: SkPhase::Idle,
            kind,
            prim: None,
        };
        if kind == SkKind::Dispatch {
            if let Some(name) = init.literal_str(SK_PRIMITIVE) {
                primitive(&name, 0.17, 0.08, 1.0, 0.4)?;
            }
        }
        Ok(core)
    }

    fn choose(&self, ctx: &Ctx) -> Result<Primitive, String> {
        match self.kind {
            SkKind::Vertical => Ok(Primitive {
                start_pitch: 0.0,
                end_pitch: ctx.f64(SK_PITCH).unwrap_or(0.0) * DEG,
                speed: ctx.f64(SK_SPEED).unwrap_or(0.17),
                roll_offset: 0.0,
            }),
            SkKind::Angled => Ok(Primitive {
                start_pitch: 0.0,
                end_pitch: ctx.f64(SK_PITCH).unwrap_or(65.0) * DEG,
                speed: ctx.f64(SK_SPEED).unwrap_or(0.08),
                roll_offset: 0.0,
            }),
            SkKind::Dispatch => {
                let name = ctx
                    .str(SK_PRIMITIVE)
                    .ok_or("no primitive given")?
                    .to_string();
                primitive(
                    &name,
                    ctx.f64(SK_VSPEED).unwrap_or(0.17),
                    ctx.f64(SK_ASPEED).unwrap_or(0.08),
                    ctx.f64(SK_APITCH).unwrap_or(65.0) * DEG,
                    ctx.f64(SK_TILT).unwrap_or(25.0) * DEG,
                )
            }
        }
    }

    fn fail(&mut self, ctx: &mut Ctx, why: impl AsRef<str>) -> Status {
        self.m.stop();
        self.phase = SkPhase::Idle;
        ctx.fail(why)
    }

    fn insert(&mut self, ctx: &mut Ctx, prim: &Primitive) -> Status {
        let Some(p) = ctx.pose(SK_POSE) else {
            return self.fail(ctx, "no pose given");
        };
        let st = match self.m.state() {
            Ok(s) => s,
            Err(e) => return self.fail(ctx, e),
        };
        let q = st.pose.position;
        let floor = match ctx.f64(SK_PLATE_Z) {
            Some(z) => z + ctx.f64(SK_CLEARANCE).unwrap_or(0.002),
            None => p.translation.vector.z - ctx.f64(SK_MAX_DEPTH).unwrap_or(0.03),
        };
        let dist = (q[2] - floor).max(1e-4);
        // Synchronise the tilt with the descent: the fork tilts gradually as it goes in.
        let dpitch = (prim.end_pitch - st.pose.pitch).abs();
        let ang = if dpitch > 1e-6 {
            dpitch * prim.speed / dist
        } else {
            1.0
        };
        let target = fork_pose([q[0], q[1], floor], st.pose.roll, prim.end_pitch);
        if let Err(e) = self.m.start(
            ctx.now(),
            target,
            prim.speed,
            ang,
            ctx.f64(SK_FORCE).unwrap_or(20.0),
            ctx.f64(SK_TIMEOUT).unwrap_or(10.0),
        ) {
            return self.fail(ctx, e);
        }
        self.phase = SkPhase::Insert;
        Status::Running
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let now = ctx.now();
        let limit = ctx.f64(SK_FORCE).unwrap_or(20.0);
        match self.phase {
            SkPhase::Idle => {
                let prim = match self.choose(ctx) {
                    Ok(p) => p,
                    Err(e) => return self.fail(ctx, e),
                };
                self.prim = Some(prim);
                let Some(p) = ctx.pose(SK_POSE) else {
                    return self.fail(ctx, "no pose given");
                };
                let st = match self.m.state() {
                    Ok(s) => s,
                    Err(e) => return self.fail(ctx, e),
                };
                let roll = roll_of(&p) + prim.roll_offset;
                let needs_turn = (st.pose.pitch - prim.start_pitch).abs() > 1.0 * DEG
                    || (st.pose.roll - roll).abs() > 1.0 * DEG;
                tracing::info!(?prim, kind = ?self.kind, "skewer");
                if needs_turn {
                    let target = fork_pose(st.pose.position, roll, prim.start_pitch);
                    if let Err(e) = self.m.start(
                        now,
                        target,
                        0.05,
                        ctx.f64(SK_ANG).unwrap_or(1.0),
                        limit,
                        ctx.f64(SK_TIMEOUT).unwrap_or(10.0),
                    ) {
                        return self.fail(ctx, e);
                    }
                    self.phase = SkPhase::Tilt;
                    return Status::Running;
                }
                self.insert(ctx, &prim)
            }
            SkPhase::Tilt => match self.m.poll(now) {
                Step::Running => Status::Running,
                Step::Reached => {
                    let prim = self.prim.unwrap();
                    self.insert(ctx, &prim)
                }
                Step::GuardTripped(f) => {
                    let r = self.m.guard_reason("the skewer's tilt", f, limit);
                    self.fail(ctx, r)
                }
                Step::Failed(e) => self.fail(ctx, e),
            },
            SkPhase::Insert => match self.m.poll(now) {
                Step::Running => Status::Running,
                Step::Reached => {
                    self.phase = SkPhase::Idle;
                    let _ = ctx.set(SK_STOPPED_BY, "plate");
                    Status::Success
                }
                Step::GuardTripped(f) => {
                    // The paper's primitives stop early at a force limit: not a failure.
                    self.phase = SkPhase::Idle;
                    tracing::info!(force = f, limit, "skewer stopped early at the force limit");
                    let _ = ctx.set(SK_STOPPED_BY, "force");
                    Status::Success
                }
                Step::Failed(e) => self.fail(ctx, e),
            },
        }
    }

    fn halt(&mut self) {
        self.m.stop();
        self.phase = SkPhase::Idle;
    }
}

pub struct VerticalSkewer(SkewerCore);
pub struct AngledSkewer(SkewerCore);
pub struct Skewer(SkewerCore);

macro_rules! skewer_impl {
    ($t:ident, $k:expr) => {
        impl NodeImpl for $t {
            fn create(init: &Init) -> Result<Self, String> {
                Ok($t(SkewerCore::new(init, $k)?))
            }
            fn tick(&mut self, ctx: &mut Ctx) -> Status {
                self.0.tick(ctx)
            }
            fn halt(&mut self, _ctx: &mut Ctx) {
                self.0.halt()
            }
        }
    };
}
skewer_impl!(VerticalSkewer, SkKind::Vertical);
skewer_impl!(AngledSkewer, SkKind::Angled);
skewer_impl!(Skewer, SkKind::Dispatch);

// ---- Scoop -------------------------------------------------------------------------------

pub struct Scoop {
    m: Guarded,
    phase: u8,
}

impl Scoop {
    const PITCH: u32 = 1;
    const ANG: u32 = 2;
    const RISE: u32 = 3;
    const LIFT: u32 = 4;
    const LIFT_SPEED: u32 = 5;
    const FORCE: u32 = 6;
}

pub fn scoop_decl() -> NodeDecl {
    force_port(
        NodeDecl::new::<Scoop>("Scoop", Kind::Action, "Scoops: pitches the fork about the tine tips to β = 80° (nearly horizontal), then lifts the bite off the plate.")
            .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
            .port(PortDecl::input("pitch", Type::Float, "final pitch β, degrees").default(80.0))
            .port(PortDecl::input("angular_speed", Type::Float, "pitch rate, rad/s").default(1.0))
            .port(PortDecl::input("rise", Type::Float, "rise during the rotation, m").default(0.005))
            .port(PortDecl::input("lift", Type::Float, "lift after the rotation, m").default(0.05))
            .port(PortDecl::input("lift_speed", Type::Float, "lift speed, m/s").default(0.05)),
    )
}

impl NodeImpl for Scoop {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Scoop {
            m: robot(init, 0)?,
            phase: 0,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        let st = match self.m.state() {
            Ok(s) => s,
            Err(e) => {
                self.phase = 0;
                return ctx.fail(e);
            }
        };
        let q = st.pose.position;
        let start = |m: &mut Guarded, target: ForkPose, v: f64, w: f64| {
            m.start(now, target, v, w, limit, 15.0)
        };
        let r = match self.phase {
            0 => {
                let pitch = ctx.f64(Self::PITCH).unwrap_or(80.0) * DEG;
                let rise = ctx.f64(Self::RISE).unwrap_or(0.005);
                let w = ctx.f64(Self::ANG).unwrap_or(1.0);
                let dur = ((pitch - st.pose.pitch).abs() / w.max(1e-3)).max(0.05);
                start(
                    &mut self.m,
                    fork_pose([q[0], q[1], q[2] + rise], st.pose.roll, pitch),
                    (rise / dur).max(1e-3),
                    w,
                )
                .map(|_| 1)
            }
            1 => match self.m.poll(now) {
                Step::Running => return Status::Running,
                Step::Reached | Step::GuardTripped(_) => {
                    // A guard trip while rotating against the plate ends the rotation early.
                    let lift = ctx.f64(Self::LIFT).unwrap_or(0.05);
                    start(
                        &mut self.m,
                        fork_pose([q[0], q[1], q[2] + lift], st.pose.roll, st.pose.pitch),
                        ctx.f64(Self::LIFT_SPEED).unwrap_or(0.05),
                        1.0,
                    )
                    .map(|_| 2)
                }
                Step::Failed(e) => Err(e),
            },
            _ => match self.m.poll(now) {
                Step::Running => return Status::Running,
                Step::Reached => {
                    self.phase = 0;
                    return Status::Success;
                }
                Step::GuardTripped(f) => Err(self.m.guard_reason("the scoop's lift", f, limit)),
                Step::Failed(e) => Err(e),
            },
        };
        match r {
            Ok(p) => {
                self.phase = p;
                Status::Running
            }
            Err(e) => {
                self.phase = 0;
                self.m.stop();
                ctx.fail(e)
            }
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.phase = 0;
        self.m.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitive_names_parse() {
        let p = primitive("tilted-angled_90", 0.17, 0.08, 65.0 * DEG, 25.0 * DEG).unwrap();
        assert_eq!(
            p,
            Primitive {
                start_pitch: 25.0 * DEG,
                end_pitch: 65.0 * DEG,
                speed: 0.08,
                roll_offset: 90.0 * DEG
            }
        );
        assert_eq!(
            primitive("vertical", 0.17, 0.08, 1.0, 0.4)
                .unwrap()
                .end_pitch,
            0.0
        );
        assert_eq!(
            primitive("angled", 0.17, 0.08, 1.0, 0.4).unwrap().speed,
            0.08
        );
        assert!(primitive("sideways", 0.17, 0.08, 1.0, 0.4).is_err());
    }

    #[test]
    fn onset_needs_two_samples() {
        assert_eq!(
            contact_onset(&[0.1, 0.4, 0.1, 0.3, 0.5, 2.0], 0.25),
            Some(3)
        );
        assert_eq!(contact_onset(&[0.1, 0.2], 0.25), None);
    }
}
