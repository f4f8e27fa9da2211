//! `ItemCrop`: SPANet's pre-contact image of one item (see [`crate::trials`]).

use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use super::{item, literal};
use crate::trials::{crop_rgb, crop_square, CROP_SIDE};

#[derive(Clone, Copy)]
pub struct ItemCropPorts {
    camera: Input<String>,
    item: Input<Vec<f64>>,
    size: Input<i64>,
    margin: Input<f64>,
    min_side: Input<f64>,
    image: Output<Tensor>,
    time: Output<f64>,
}

pub struct ItemCrop {
    p: ItemCropPorts,
    cam: Camera,
    size: usize,
    margin: f64,
    min_side: f64,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<ItemCrop>("ItemCrop", Kind::Action, "The item's pre-contact image for SPANet: a square crop of the overhead frame around the detection, resized to size×size (park the fork out of view first).")
}

impl Node for ItemCrop {
    type Ports = ItemCropPorts;

    fn declare(d: &mut Declare) -> ItemCropPorts {
        ItemCropPorts {
            camera: d
                .input::<String>("camera")
                .default("overhead_camera")
                .doc("overhead camera service"),
            item: d
                .input::<Vec<f64>>("item")
                .doc("one detection [u_min, v_min, u_max, v_max, ...]"),
            size: d
                .input::<i64>("size")
                .default(CROP_SIDE as i64)
                .doc("output side, px (SPANet: 144)"),
            margin: d
                .input::<f64>("margin")
                .default(0.2)
                .doc("crop side = max(box width, height) × (1 + margin)"),
            min_side: d
                .input::<f64>("min_side")
                .default(24.0)
                .doc("smallest crop side in the frame, px"),
            image: d.output::<Tensor>("image").doc("u8 [size, size, 3] RGB"),
            time: d
                .output::<f64>("time")
                .doc("engine time of the frame, s (a trial's start)"),
        }
    }

    fn create(init: &Init, p: ItemCropPorts) -> Result<Self, NodeError> {
        let size = literal(init, p.size)?;
        if !(8..=1024).contains(&size) {
            fail!("port `size` is {size}; expected 8 to 1024 px");
        }
        let margin = literal(init, p.margin)?;
        if !(0.0..=4.0).contains(&margin) {
            fail!("port `margin` is {margin}; expected 0 to 4");
        }
        let min_side = literal(init, p.min_side)?;
        if !(1.0..=4096.0).contains(&min_side) {
            fail!("port `min_side` is {min_side}; expected 1 to 4096 px");
        }
        let cam = init.service_from::<Camera>(p.camera)?;
        Ok(ItemCrop {
            p,
            cam,
            size: size as usize,
            margin,
            min_side,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let b = item(ctx, self.p.item)?.bbox;
        if !b.iter().all(|v| v.is_finite()) || b[2] <= b[0] || b[3] <= b[1] {
            fail!("the item's box {b:?} is empty or not finite");
        }
        let shot = self.cam.snapshot()?;
        let sq = crop_square(b, self.margin, self.min_side);
        let data = crop_rgb(&shot.rgb, shot.w, shot.h, sq, self.size);
        let shape = vec![self.size, self.size, 3];
        let now = ctx.now();
        ctx.set(self.p.image, Tensor::u8(shape, data)?)?;
        ctx.set(self.p.time, now)?;
        Ok(Status::Success)
    }
}
