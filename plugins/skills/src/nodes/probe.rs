//! `Probe`: the contact probe (see the crate docs): approach, tare, press while the force
//! window fills ([`crate::probing`]), then the post-contact wrist image, the fork still in
//! contact.

use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use super::{force_limit_port, robot, robot_port};
use crate::contact::FtStream;
use crate::perception::ShotViews;
use crate::probing::{Contact, ProbeParams, ProbeRun};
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

pub struct Probe {
    p: ProbePorts,
    run: ProbeRun,
    cam: Camera,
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
        let stream = FtStream::new(init.service_from::<ForceTorque>(p.sensor)?);
        let cam = init.service_from::<Camera>(p.camera)?;
        Ok(Probe {
            run: ProbeRun::new(robot(init, p.robot)?, stream),
            cam,
            p,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (p, params) = (self.p, self.params(ctx)?);
        let Some(contact) = self.run.step(ctx.now(), &ctx.get(p.pose)?, &params)? else {
            return Ok(Status::Running);
        };
        let image = self.post_contact_image(ctx)?;
        self.write(ctx, contact, image)?;
        Ok(Status::Success)
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.run.stop();
        Ok(())
    }
}

impl Probe {
    /// What the probe does, from the ports.
    fn params(&self, ctx: &Ctx) -> Result<ProbeParams, NodeError> {
        let p = self.p;
        Ok(ProbeParams {
            approach_height: ctx.get(p.approach_height)?,
            approach_speed: ctx.get(p.approach_speed)?,
            speed: ctx.get(p.speed)?,
            press_depth: ctx.get(p.press_depth)?,
            contact_threshold: ctx.get(p.contact_threshold)?,
            samples: ctx.get(p.samples)?.max(1) as usize,
            stale_after: ctx.get(p.stale_after)?,
            tare: ctx.get(p.tare)?,
            force_limit: ctx.get(p.force_limit)?,
            press_limit: ctx.get(p.press_limit)?,
        })
    }

    /// The wrist image with the fork in contact: the ports' crop, resized to 200 × 200.
    fn post_contact_image(&self, ctx: &Ctx) -> Result<Vec<u8>, NodeError> {
        let p = self.p;
        let shot = self.cam.snapshot()?;
        let (x, y) = (ctx.get(p.crop_x)?.max(0), ctx.get(p.crop_y)?.max(0));
        let side = ctx.get(p.crop_size)?.max(1);
        Ok(vision::crop_resize(
            &shot.img(),
            x as usize,
            y as usize,
            side as usize,
            200,
        ))
    }

    fn write(&self, ctx: &mut Ctx, c: Contact, image: Vec<u8>) -> Result<(), NodeError> {
        let (p, w) = (self.p, c.window);
        // Typed: eval reads these fields from the run record as numbers.
        ctx.event("probe_contact")
            .field("peak_force", w.peak)
            .field("contact_z", c.contact_z)
            .field("onset_stamp", w.onset_stamp)
            .emit();
        let shape = vec![w.forces.len()];
        ctx.set(p.force_window, Tensor::f32(shape, w.forces)?)?;
        ctx.set(p.image, Tensor::u8(vec![200, 200, 3], image)?)?;
        ctx.set(p.contact_z, c.contact_z)?;
        ctx.set(p.peak_force, w.peak)
    }
}
