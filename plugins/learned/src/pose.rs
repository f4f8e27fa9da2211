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

use crate::frame::{
    argmax, depth_near, pose_with_roll, region_to_chw, roll_from_image_axis, Shot, Square,
};
use crate::inference::{load_model, threads_port};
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

#[derive(Clone, Copy)]
pub struct SkeweringPoseOnnxPorts {
    camera: Input<String>,
    item: Input<Vec<f64>>,
    model: Input<String>,
    margin: Input<f64>,
    threads: Input<i64>,
    pose: Output<Pose>,
    roll: Output<f64>,
    point: Output<Vec<f64>>,
    plate_z: Output<f64>,
}

pub struct SkeweringPoseOnnx {
    p: SkeweringPoseOnnxPorts,
    cam: Camera,
    model: Arc<Model>,
    side: usize,
}

impl SkeweringPoseOnnx {
    pub fn decl() -> NodeDecl {
        NodeDecl::of::<SkeweringPoseOnnx>("SkeweringPoseOnnx", Kind::Action, "SkeweringPoseNet through ONNX: keypoint heatmap and axis angle from a crop around the item, deprojected with overhead depth; same outputs as SkeweringPose.")
    }
}

impl Node for SkeweringPoseOnnx {
    type Ports = SkeweringPoseOnnxPorts;

    fn declare(d: &mut Declare) -> SkeweringPoseOnnxPorts {
        SkeweringPoseOnnxPorts {
            camera: d.input::<String>("camera").default("overhead_camera").doc("overhead RGB-D camera service"),
            item: d.input::<Vec<f64>>("item").doc("one detection [u_min, v_min, u_max, v_max, score, cx, cy]"),
            model: d.input::<String>("model").doc("ONNX model (image [N,3,S,S] → heatmap [N,1,A,B], angle [N,1]), relative to the tree file; loaded and checked when the tree loads"),
            margin: d.input::<f64>("margin").default(0.25).doc("crop side = max(box width, height) × (1 + margin), centred on the box"),
            threads: threads_port(d),
            pose: d.output::<Pose>("pose").doc("skewering point (x̂, ŷ, ẑ = item top) in the robot frame; orientation = roll γ̂ about z"),
            roll: d.output::<f64>("roll").doc("fork roll γ̂, rad: the tine row along the item's major axis"),
            point: d.output::<Vec<f64>>("point").doc("[x, y, z] of the skewering point"),
            plate_z: d.output::<f64>("plate_z").doc("plate surface height around the item, m"),
        }
    }

    fn create(init: &Init, p: SkeweringPoseOnnxPorts) -> Result<Self, NodeError> {
        let model = load_model(init, p.model, p.threads, &[IMAGE], &[HEATMAP, ANGLE])?;
        let side = crop_side(&model)?;
        // (Not in a check-only process, which has no session: tines validate.)
        if !model.unbuilt() {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            run_pose(&model, vec![0.0; 3 * side * side], side, &options)?;
        }
        let cam = init.service_from::<Camera>(p.camera)?;
        tracing::info!(model = %model.path.display(), side, "SkeweringPoseOnnx model loaded");
        Ok(SkeweringPoseOnnx {
            p,
            cam,
            model,
            side,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.p;
        let item = ctx.get(p.item)?;
        if item.len() < 4
            || item[..4].iter().any(|x| !x.is_finite())
            || item[2] <= item[0]
            || item[3] <= item[1]
        {
            fail!("a detection is [u_min, v_min, u_max, v_max, score, cx, cy] with a non-empty box; got {item:?}");
        }
        let shot = self.cam.snapshot()?;
        let depth = shot
            .depth
            .as_deref()
            .context("the overhead camera gave no depth image")?;
        let side = (item[2] - item[0]).max(item[3] - item[1]) * (1.0 + ctx.get(p.margin)?.max(0.0));
        let sq = Square {
            x0: (item[0] + item[2]) / 2.0 - side / 2.0,
            y0: (item[1] + item[3]) / 2.0 - side / 2.0,
            side,
        };
        let planes = region_to_chw(
            &shot.rgb, shot.w, shot.h, sq.x0, sq.y0, side, side, self.side, self.side,
        );
        let options = RunOptions::new().context("ONNX Runtime")?;
        let ((kc, kr), angle) = run_pose(&self.model, planes, self.side, &options)?;
        let (ku, kv) = sq.to_source(kc, kr, self.side);
        if !(0.0..shot.w as f64).contains(&ku) || !(0.0..shot.h as f64).contains(&kv) {
            fail!("the keypoint ({ku:.1}, {kv:.1}) is outside the overhead frame");
        }
        let z = depth_near(depth, shot.w, shot.h, ku as usize, kv as usize, 2, None)
            .context("no valid depth at the skewering point")?;
        let q = shot
            .deproject(ku, kv, z)
            .context("cannot deproject the skewering point")?;
        let roll = roll_from_image_axis(&shot, ku, kv, z, angle)
            .context("cannot deproject the item's axis")?;
        let plate_z = plate_around(&shot, depth, &sq, &item);
        tracing::info!(
            x = q.x,
            y = q.y,
            z = q.z,
            roll,
            angle,
            "skewering pose (ONNX)"
        );
        ctx.set(p.pose, pose_with_roll([q.x, q.y, q.z], roll))?;
        ctx.set(p.roll, roll)?;
        ctx.set(p.point, vec![q.x, q.y, q.z])?;
        if let Some(z) = plate_z {
            ctx.set(p.plate_z, z)?;
        }
        Ok(Status::Success)
    }
}

/// The plate's height around an item: the median height of the crop's pixels outside the
/// item's box.
fn plate_around(shot: &Shot, depth: &[f32], sq: &Square, item: &[f64]) -> Option<f64> {
    let mut zs = Vec::new();
    let (u0, v0) = (sq.x0.max(0.0) as usize, sq.y0.max(0.0) as usize);
    let (u1, v1) = (
        ((sq.x0 + sq.side).ceil().max(0.0) as usize).min(shot.w),
        ((sq.y0 + sq.side).ceil().max(0.0) as usize).min(shot.h),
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
    zs.get(zs.len() / 2).copied()
}
