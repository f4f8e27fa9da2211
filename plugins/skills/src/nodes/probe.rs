//! `Probe`: the contact probe (see the crate docs): approach, tare, press while the force
//! window fills ([`crate::probing`]), then the post-contact wrist image, the fork still in
//! contact (or, with `image_at: contact`, the image at the window's first sample, written
//! while the window fills).

use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use super::probe_ports::ProbePorts;
use super::robot;
use crate::contact::FtStream;
use crate::perception::ShotViews;
use crate::probing::{Contact, ProbeRun};
use crate::vision;

pub struct Probe {
    p: ProbePorts,
    run: ProbeRun,
    cam: Camera,
    /// `image_at: contact`: this probe's image is written already.
    image_taken: bool,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<Probe>("Probe", Kind::Action, "From approach_height above the item, descends until contact and keeps pressing (to press_depth below the item top, or until press_limit) while it records the first 26 ms of contact force magnitude, so a thin item bottoms out on the plate inside the window; then a 200×200 post-contact wrist image. The fork stays still and in contact.")
}

impl Node for Probe {
    type Ports = ProbePorts;

    fn declare(d: &mut Declare) -> ProbePorts {
        ProbePorts::declare(d)
    }

    fn create(init: &Init, p: ProbePorts) -> Result<Self, NodeError> {
        let stream = FtStream::new(init.service_from::<ForceTorque>(p.sensor)?);
        let cam = init.service_from::<Camera>(p.camera)?;
        Ok(Probe {
            run: ProbeRun::new(robot(init, p.robot)?, stream),
            cam,
            p,
            image_taken: false,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let r = self.advance(ctx);
        if !matches!(r, Ok(Status::Running)) {
            self.image_taken = false;
        }
        r
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.run.stop();
        self.image_taken = false;
        Ok(())
    }
}

impl Probe {
    fn advance(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (p, params) = (self.p, self.p.params(ctx)?);
        let at_contact = p.image_at_contact(ctx)?;
        let step = self.run.step(ctx.now(), &ctx.get(p.pose)?, &params)?;
        // At the window's first sample (or, if the whole window came in one tick, now).
        if at_contact && !self.image_taken && (self.run.touched() || step.is_some()) {
            let image = self.post_contact_image(ctx)?;
            ctx.set(p.image, Tensor::u8(vec![200, 200, 3], image)?)?;
            self.image_taken = true;
        }
        let Some(contact) = step else {
            return Ok(Status::Running);
        };
        let image = if self.image_taken {
            None
        } else {
            Some(self.post_contact_image(ctx)?)
        };
        self.write(ctx, contact, image)?;
        Ok(Status::Success)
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

    /// The probe's outputs; `image` is `None` when it was written at contact.
    fn write(&self, ctx: &mut Ctx, c: Contact, image: Option<Vec<u8>>) -> Result<(), NodeError> {
        let (p, w) = (self.p, c.window);
        // Typed: eval reads these fields from the run record as numbers.
        ctx.event("probe_contact")
            .field("peak_force", w.peak)
            .field("contact_z", c.contact_z)
            .field("onset_stamp", w.onset_stamp)
            .emit();
        let shape = vec![w.forces.len()];
        ctx.set(p.force_window, Tensor::f32(shape, w.forces)?)?;
        if let Some(image) = image {
            ctx.set(p.image, Tensor::u8(vec![200, 200, 3], image)?)?;
        }
        ctx.set(p.contact_z, c.contact_z)?;
        ctx.set(p.peak_force, w.peak)
    }
}
