//! `ItemCrop`: SPANet's pre-contact image of one item (see [`crate::trials`]).

use tines_sdk::prelude::*;

use super::{item, service_name, status};
use crate::trials::{crop_rgb, crop_square, CROP_SIDE};

pub struct ItemCrop {
    cam: Camera,
    size: usize,
    margin: f64,
    min_side: f64,
}

impl ItemCrop {
    const ITEM: u32 = 1;
    const SIZE: u32 = 2;
    const MARGIN: u32 = 3;
    const MIN_SIDE: u32 = 4;
    const IMAGE: u32 = 5;
    const TIME: u32 = 6;
}

pub fn item_crop_decl() -> NodeDecl {
    NodeDecl::new::<ItemCrop>(
        "ItemCrop",
        Kind::Action,
        "The item's pre-contact image for SPANet: a square crop of the overhead frame around the detection, resized to size×size (park the fork out of view first).",
    )
    .port(PortDecl::input("camera", Type::String, "overhead camera service").default_str("overhead_camera"))
    .port(PortDecl::input("item", Type::List, "one detection [u_min, v_min, u_max, v_max, ...]"))
    .port(PortDecl::input("size", Type::Int, "output side, px (SPANet: 144)").default(CROP_SIDE as i64))
    .port(PortDecl::input("margin", Type::Float, "crop side = max(box width, height) × (1 + margin)").default(0.2))
    .port(PortDecl::input("min_side", Type::Float, "smallest crop side in the frame, px").default(24.0))
    .port(PortDecl::output("image", Type::Tensor, "u8 [size, size, 3] RGB"))
    .port(PortDecl::output("time", Type::Float, "engine time of the frame, s (a trial's start)"))
}

impl NodeImpl for ItemCrop {
    fn create(init: &Init) -> Result<Self, String> {
        let size = init.literal_int(Self::SIZE).unwrap_or(CROP_SIDE as i64);
        if !(8..=1024).contains(&size) {
            return Err(format!("port `size` is {size}; expected 8 to 1024 px"));
        }
        let margin = init.literal_f64(Self::MARGIN).unwrap_or(0.2);
        if !(0.0..=4.0).contains(&margin) {
            return Err(format!("port `margin` is {margin}; expected 0 to 4"));
        }
        let min_side = init.literal_f64(Self::MIN_SIDE).unwrap_or(24.0);
        if !(1.0..=4096.0).contains(&min_side) {
            return Err(format!(
                "port `min_side` is {min_side}; expected 1 to 4096 px"
            ));
        }
        Ok(ItemCrop {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
            size: size as usize,
            margin,
            min_side,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }
}

impl ItemCrop {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let b = item(ctx, Self::ITEM)?.bbox;
        if !b.iter().all(|v| v.is_finite()) || b[2] <= b[0] || b[3] <= b[1] {
            return Err(format!("the item's box {b:?} is empty or not finite"));
        }
        let shot = self.cam.snapshot()?;
        let sq = crop_square(b, self.margin, self.min_side);
        let px = crop_rgb(&shot.rgb, shot.w, shot.h, sq, self.size);
        let now = ctx.now();
        ctx.set(
            Self::IMAGE,
            OwnedValue::TensorU8 {
                shape: vec![self.size, self.size, 3],
                data: px,
            },
        )?;
        ctx.set(Self::TIME, now)?;
        Ok(Status::Success)
    }
}
