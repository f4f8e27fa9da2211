//! `SpanetChoose`: the open-loop SPANet-style baseline without a network (see the crate
//! docs' SPANet baseline heuristic).

use tines_sdk::prelude::*;

use super::{item, service_name, status};
use crate::perception::ShotViews;
use crate::vision::{self, SegParams};

pub struct SpanetChoose {
    cam: Camera,
}

impl SpanetChoose {
    const ITEM: u32 = 1;
    const TEXTURE: u32 = 2;
    const PALE: u32 = 3;
    const ELONG: u32 = 4;
    const PRIMITIVE: u32 = 5;
}

pub fn spanet_choose_decl() -> NodeDecl {
    NodeDecl::new::<SpanetChoose>(
        "SpanetChoose",
        Kind::Action,
        "Open-loop SPANet-style baseline without a network: one of 6 primitives from the item's overhead appearance (see the crate docs).",
    )
    .port(PortDecl::input("camera", Type::String, "overhead camera service").default_str("overhead_camera"))
    .port(PortDecl::input("item", Type::List, "one detection"))
    .port(PortDecl::input("texture_min", Type::Float, "brightness SD at or above this: a textured, irregular item → vertical").default(0.12))
    .port(PortDecl::input("pale_max", Type::Float, "mean saturation below this on a smooth item: soft-looking → tilted_angled").default(0.35))
    .port(PortDecl::input("elongation_min", Type::Float, "major/minor axis ratio at or above this: elongated → roll _0 (tines along the axis)").default(1.6))
    .port(PortDecl::output("primitive", Type::String, "vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"))
}

/// The baseline's rule; see the crate docs.
pub fn spanet_rule(
    a: &vision::Appearance,
    texture_min: f64,
    pale_max: f64,
    elongation_min: f64,
) -> String {
    let family = if a.texture >= texture_min {
        "vertical"
    } else if a.saturation < pale_max {
        "tilted_angled"
    } else {
        "tilted_vertical"
    };
    let roll = if a.elongation >= elongation_min {
        "0"
    } else {
        "90"
    };
    format!("{family}_{roll}")
}

impl SpanetChoose {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let det = item(ctx, Self::ITEM)?;
        let shot = self.cam.snapshot()?;
        let scene = vision::segment(&shot.img(), shot.geo().as_ref(), &SegParams::default())?;
        let px = vision::item_pixels(&scene, &det);
        let a =
            vision::appearance(&shot.img(), &px).ok_or("no food pixels inside the item's box")?;
        let prim = spanet_rule(
            &a,
            ctx.f64(Self::TEXTURE).unwrap_or(0.12),
            ctx.f64(Self::PALE).unwrap_or(0.35),
            ctx.f64(Self::ELONG).unwrap_or(1.6),
        );
        tracing::info!(primitive = %prim, saturation = a.saturation, texture = a.texture, elongation = a.elongation, "SPANet baseline choice");
        ctx.set(Self::PRIMITIVE, prim)?;
        Ok(Status::Success)
    }
}

impl NodeImpl for SpanetChoose {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(SpanetChoose {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }
}
