//! `SkeweringPoseOnnx`: SkeweringPoseNet (Sundaresan et al., CoRL 2022: a ResNet-18 giving
//! the skewering keypoint inside the item's box and the fork roll) through ONNX Runtime,
//! writing exactly what the classical `SkeweringPose` writes (`pose`, `roll`, `point`,
//! `plate_z`).
//!
//! ## The contract, checked when the tree loads
//!
//! | tensor | type and shape |
//! |---|---|
//! | input `image` | float32 `[N, 3, S, S]`, `S` fixed: a square crop of the overhead frame centred on the item's box, side `max(box w, box h) × (1 + margin)`, resized to S×S (nearest neighbour), RGB planes in [0, 1] |
//! | output `heatmap` | float32 `[N, 1, A, B]` (any A, B): its argmax is the skewering point, mapped back through the crop proportionally |
//! | output `angle` | float32 `[N, 1]`: the item's major axis in the image, radians from the u axis towards v (the crop is not rotated) |
//!
//! The keypoint's depth is the median valid overhead depth in the 5×5 window around it; it
//! is deprojected with `tines_sdk::geometry::deproject` to (x̂, ŷ, ẑ). The roll γ̂ turns the
//! fork's tine row onto the axis: a point 5 px along it is deprojected too, as the
//! classical node does, and γ̂ is wrapped to (−90°, 90°]. `plate_z` is the median height
//! of the valid depth pixels of the crop outside the box (the plate around the item).

use std::sync::Arc;

use ort::session::RunOptions;
use tines_sdk::prelude::*;
use tines_sdk::value::ValueRef;

use crate::detect::load_model;
use crate::frame::{
    argmax, depth_near, pose_with_roll, region_to_chw, roll_from_image_axis, Square,
};
use crate::model::{Dim, Expect, Model};

pub const IMAGE: Expect = Expect {
    name: "image",
    dims: &[Dim::N, Dim::Fixed(3), Dim::Any("S"), Dim::Any("S")],
};
pub const HEATMAP: Expect = Expect {
    name: "heatmap",
    dims: &[Dim::N, Dim::Fixed(1), Dim::Any("A"), Dim::Any("B")],
};
pub const ANGLE: Expect = Expect {
    name: "angle",
    dims: &[Dim::N, Dim::Fixed(1)],
};

/// The model's crop side S, which must be fixed and square.
fn crop_side(model: &Model) -> Result<usize, String> {
    let s = model.input_shape(IMAGE.name).unwrap_or(&[]);
    match s {
        [_, _, a, b] if *a > 0 && a == b => Ok(*a as usize),
        _ => Err(format!(
            "model {}: input `image` is {}, expected `image` float32 [N, 3, S, S] with S fixed (the crop size)",
            model.path.display(),
            crate::model::show_shape(s)
        )),
    }
}

/// What the network says about one crop: the keypoint in crop-output pixels (continuous,
/// the heatmap cell's centre scaled to S) and the axis angle.
pub fn run_pose(
    model: &Model,
    planes: Vec<f32>,
    side: usize,
    options: &RunOptions,
) -> Result<((f64, f64), f64), String> {
    let out = model.run_shaped(
        vec![(IMAGE.name, vec![1, 3, side, side], planes)],
        &[HEATMAP.name, ANGLE.name],
        options,
    )?;
    let ((hs, heat), angle) = (&out[0], &out[1].1);
    let (a, b) = (
        hs.get(2).copied().unwrap_or(0),
        hs.get(3).copied().unwrap_or(0),
    );
    if a * b == 0 || heat.len() != a * b || angle.len() != 1 {
        return Err(format!("model {}: got heatmap {:?} and {} angle values for one crop; expected [1, 1, A, B] and 1", model.path.display(), hs, angle.len()));
    }
    let i = argmax(heat).ok_or("the heatmap holds no finite value")?;
    let (row, col) = ((i / b) as f64, (i % b) as f64);
    // Heatmap cell centre → crop pixels of the S×S input.
    let key = (
        (col + 0.5) * side as f64 / b as f64 - 0.5,
        (row + 0.5) * side as f64 / a as f64 - 0.5,
    );
    let ang = angle[0] as f64;
    if !ang.is_finite() {
        return Err("the model's `angle` is not finite".into());
    }
    Ok((key, ang))
}

pub struct SkeweringPoseOnnx {
    cam: Camera,
    model: Arc<Model>,
    side: usize,
}

impl SkeweringPoseOnnx {
    const CAMERA: u32 = 0;
    const ITEM: u32 = 1;
    const MODEL: u32 = 2;
    const MARGIN: u32 = 3;
    const THREADS: u32 = 4;
    const POSE: u32 = 5;
    const ROLL: u32 = 6;
    const POINT: u32 = 7;
    const PLATE_Z: u32 = 8;

    pub fn decl() -> NodeDecl {
        NodeDecl::new::<SkeweringPoseOnnx>(
            "SkeweringPoseOnnx",
            Kind::Action,
            "SkeweringPoseNet through ONNX: keypoint heatmap and axis angle from a crop around the item, deprojected with overhead depth; same outputs as SkeweringPose.",
        )
        .port(PortDecl::input("camera", Type::String, "overhead RGB-D camera service").default_str("overhead_camera"))
        .port(PortDecl::input("item", Type::List, "one detection [u_min, v_min, u_max, v_max, score, cx, cy]"))
        .port(PortDecl::input("model", Type::String, "ONNX model (image [N,3,S,S] → heatmap [N,1,A,B], angle [N,1]), relative to the tree file; loaded and checked when the tree loads"))
        .port(PortDecl::input("margin", Type::Float, "crop side = max(box width, height) × (1 + margin), centred on the box").default(0.25))
        .port(PortDecl::input("threads", Type::Int, "ONNX Runtime intra-op threads").default(1i64))
        .port(PortDecl::output("pose", Type::Pose, "skewering point (x̂, ŷ, ẑ = item top) in the robot frame; orientation = roll γ̂ about z"))
        .port(PortDecl::output("roll", Type::Float, "fork roll γ̂, rad: the tine row along the item's major axis"))
        .port(PortDecl::output("point", Type::List, "[x, y, z] of the skewering point"))
        .port(PortDecl::output("plate_z", Type::Float, "plate surface height around the item, m"))
    }
}

fn numbers(ctx: &Ctx, i: u32) -> Option<Vec<f64>> {
    let v = ctx.input(i)?;
    match v {
        ValueRef::List(_) => Some(v.list_items().iter().filter_map(|x| x.as_f64()).collect()),
        _ => None,
    }
}

impl NodeImpl for SkeweringPoseOnnx {
    fn create(init: &Init) -> Result<Self, String> {
        let model = load_model(
            init,
            Self::MODEL,
            Self::THREADS,
            &[IMAGE],
            &[HEATMAP, ANGLE],
        )?;
        let side = crop_side(&model)?;
        if !model.unbuilt() {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            run_pose(&model, vec![0.0; 3 * side * side], side, &options)?;
        }
        let cam = init.service::<Camera>(
            &init
                .literal_str(Self::CAMERA)
                .unwrap_or_else(|| "overhead_camera".into()),
        )?;
        tracing::info!(model = %model.path.display(), side, "SkeweringPoseOnnx model loaded");
        Ok(SkeweringPoseOnnx { cam, model, side })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Some(item) = numbers(ctx, Self::ITEM) else {
            return ctx.fail("no item given");
        };
        if item.len() < 4
            || item[..4].iter().any(|x| !x.is_finite())
            || item[2] <= item[0]
            || item[3] <= item[1]
        {
            return ctx.fail(format!("a detection is [u_min, v_min, u_max, v_max, score, cx, cy] with a non-empty box; got {item:?}"));
        }
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let Some(depth) = shot.depth.as_deref() else {
            return ctx.fail("the overhead camera gave no depth image");
        };
        let margin = ctx.f64(Self::MARGIN).unwrap_or(0.25).max(0.0);
        let (bw, bh) = (item[2] - item[0], item[3] - item[1]);
        let side = bw.max(bh) * (1.0 + margin);
        let sq = Square {
            x0: (item[0] + item[2]) / 2.0 - side / 2.0,
            y0: (item[1] + item[3]) / 2.0 - side / 2.0,
            side,
        };
        let planes = region_to_chw(
            &shot.rgb, shot.w, shot.h, sq.x0, sq.y0, side, side, self.side, self.side,
        );
        let options = match RunOptions::new() {
            Ok(o) => o,
            Err(e) => return ctx.fail(format!("ONNX Runtime: {e}")),
        };
        let ((kc, kr), angle) = match run_pose(&self.model, planes, self.side, &options) {
            Ok(v) => v,
            Err(e) => return ctx.fail(e),
        };
        let (ku, kv) = sq.to_source(kc, kr, self.side);
        if !(0.0..shot.w as f64).contains(&ku) || !(0.0..shot.h as f64).contains(&kv) {
            return ctx.fail(format!(
                "the keypoint ({ku:.1}, {kv:.1}) is outside the overhead frame"
            ));
        }
        let Some(z) = depth_near(depth, shot.w, shot.h, ku as usize, kv as usize, 2, None) else {
            return ctx.fail("no valid depth at the skewering point");
        };
        let Some(p) = shot.deproject(ku, kv, z) else {
            return ctx.fail("cannot deproject the skewering point");
        };
        let Some(roll) = roll_from_image_axis(&shot, ku, kv, z, angle) else {
            return ctx.fail("cannot deproject the item's axis");
        };
        // Plate height: the median height of the crop's valid pixels outside the box.
        let mut zs = Vec::new();
        let (u0, v0) = (sq.x0.max(0.0) as usize, sq.y0.max(0.0) as usize);
        let (u1, v1) = (
            ((sq.x0 + side).ceil().max(0.0) as usize).min(shot.w),
            ((sq.y0 + side).ceil().max(0.0) as usize).min(shot.h),
        );
        for v in v0..v1 {
            for u in u0..u1 {
                let (uf, vf) = (u as f64 + 0.5, v as f64 + 0.5);
                if uf >= item[0] && uf < item[2] && vf >= item[1] && vf < item[3] {
                    continue;
                }
                if let Some(q) = shot.deproject(uf, vf, depth[v * shot.w + u] as f64) {
                    zs.push(q.z);
                }
            }
        }
        zs.sort_by(f64::total_cmp);
        let plate_z = zs.get(zs.len() / 2).copied();
        tracing::info!(
            x = p.x,
            y = p.y,
            z = p.z,
            roll,
            angle,
            "skewering pose (ONNX)"
        );
        let mut r = ctx
            .set(Self::POSE, pose_with_roll([p.x, p.y, p.z], roll))
            .and_then(|_| ctx.set(Self::ROLL, roll))
            .and_then(|_| ctx.set(Self::POINT, OwnedValue::floats(&[p.x, p.y, p.z])));
        if let (Ok(()), Some(pz)) = (&r, plate_z) {
            r = ctx.set(Self::PLATE_Z, pz);
        }
        match r {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}
