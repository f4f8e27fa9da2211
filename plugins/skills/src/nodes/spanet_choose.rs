//! `SpanetChoose`: the open-loop SPANet-style baseline without a network (see the crate
//! docs' SPANet baseline heuristic).

use tines_sdk::prelude::*;

use super::item;
use crate::perception::ShotViews;
use crate::vision::{self, SegParams};

#[derive(Clone, Copy)]
pub struct SpanetChoosePorts {
    camera: Input<String>,
    item: Input<Vec<f64>>,
    texture_min: Input<f64>,
    pale_max: Input<f64>,
    elongation_min: Input<f64>,
    primitive: Output<String>,
}

pub struct SpanetChoose {
    p: SpanetChoosePorts,
    cam: Camera,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<SpanetChoose>("SpanetChoose", Kind::Action, "Open-loop SPANet-style baseline without a network: one of 6 primitives from the item's overhead appearance (see the crate docs).")
}

impl Node for SpanetChoose {
    type Ports = SpanetChoosePorts;

    fn declare(d: &mut Declare) -> SpanetChoosePorts {
        SpanetChoosePorts {
            camera: d.input::<String>("camera").default("overhead_camera").doc("overhead camera service"),
            item: d.input::<Vec<f64>>("item").doc("one detection"),
            texture_min: d.input::<f64>("texture_min").default(0.12).doc("brightness SD at or above this: a textured, irregular item → vertical"),
            pale_max: d.input::<f64>("pale_max").default(0.35).doc("mean saturation below this on a smooth item: soft-looking → tilted_angled"),
            elongation_min: d.input::<f64>("elongation_min").default(1.6).doc("major/minor axis ratio at or above this: elongated → roll _0 (tines along the axis)"),
            primitive: d.output::<String>("primitive").doc("vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"),
        }
    }

    fn create(init: &Init, p: SpanetChoosePorts) -> Result<Self, NodeError> {
        Ok(SpanetChoose {
            cam: init.service_from::<Camera>(p.camera)?,
            p,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.p;
        let det = item(ctx, p.item)?;
        let shot = self.cam.snapshot()?;
        let scene = vision::segment(&shot.img(), shot.geo().as_ref(), &SegParams::default())?;
        let px = vision::item_pixels(&scene, &det);
        let a =
            vision::appearance(&shot.img(), &px).context("no food pixels inside the item's box")?;
        let (texture, pale) = (ctx.get(p.texture_min)?, ctx.get(p.pale_max)?);
        let prim = spanet_rule(&a, texture, pale, ctx.get(p.elongation_min)?);
        tracing::info!(primitive = %prim, saturation = a.saturation, texture = a.texture, elongation = a.elongation, "SPANet baseline choice");
        ctx.set(p.primitive, prim)?;
        Ok(Status::Success)
    }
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
