//! `DetectOnnx`: food detection in the overhead RGB frame with an ONNX detector, writing
//! exactly what the classical `Detect` of the skills plugin writes (`items`, `count`,
//! `first`), so a tree swaps one for the other by editing YAML.
//!
//! ## The contract, checked when the tree loads
//!
//! | tensor | type and shape |
//! |---|---|
//! | input `image` | float32 `[N, 3, H, W]`: the overhead frame, RGB planes, values in [0, 1] (no mean/std normalisation). `H`, `W` dynamic or fixed; a model of fixed size gets the frame resized to it (nearest neighbour) and its boxes are scaled back |
//! | output `boxes` | float32 `[K, 4]`: `u_min, v_min, u_max, v_max` in the input's pixels (`u_max`, `v_max` exclusive), `K` any |
//! | output `scores` | float32 `[K]`, in [0, 1] |
//!
//! The node keeps boxes with `score ≥ min_score`, drops degenerate ones, applies greedy
//! non-maximum suppression (IoU above `nms_iou` with a better box), clips to the frame, and
//! writes one `[u_min, v_min, u_max, v_max, score, cx, cy]` per item (cx, cy the box
//! centre), best score first. FAILURE, with `count` 0, when none remain.

use std::sync::Arc;

use ort::session::RunOptions;
use tines_sdk::prelude::*;

use crate::frame::{nms, region_to_chw};
use crate::model::{Dim, Expect, Model};

pub const IMAGE: Expect = Expect {
    name: "image",
    dims: &[Dim::N, Dim::Fixed(3), Dim::Any("H"), Dim::Any("W")],
};
pub const BOXES: Expect = Expect {
    name: "boxes",
    dims: &[Dim::Any("K"), Dim::Fixed(4)],
};
pub const SCORES: Expect = Expect {
    name: "scores",
    dims: &[Dim::Any("K")],
};

/// Loads a node's model from its literal `model` port, relative to the tree file.
pub fn load_model(
    init: &Init,
    model_port: u32,
    threads_port: u32,
    inputs: &[Expect],
    outputs: &[Expect],
) -> Result<Arc<Model>, String> {
    let Some(file) = init.literal_str(model_port) else {
        return Err(
            "port `model` must be a literal string (it is loaded and checked when the tree loads)"
                .into(),
        );
    };
    let threads = init.literal_int(threads_port).unwrap_or(1);
    if !(1..=64).contains(&threads) {
        return Err(format!("port `threads` is {threads}; expected 1 to 64"));
    }
    let required: Vec<&str> = inputs.iter().map(|i| i.name).collect();
    Ok(Arc::new(Model::load(
        &init.resolve_path(&file),
        threads as usize,
        inputs,
        &required,
        "",
        outputs,
    )?))
}

/// The model's fixed input size (H, W), if it has one.
fn fixed_size(model: &Model) -> Option<(usize, usize)> {
    let s = model.input_shape(IMAGE.name)?;
    (s[2] > 0 && s[3] > 0).then(|| (s[2] as usize, s[3] as usize))
}

/// Runs the detector on an RGB frame: boxes in frame pixels and scores, unfiltered.
pub fn run_detector(
    model: &Model,
    rgb: &[u8],
    w: usize,
    h: usize,
    options: &RunOptions,
) -> Result<(Vec<[f64; 4]>, Vec<f64>), String> {
    let (mh, mw) = fixed_size(model).unwrap_or((h, w));
    let planes = region_to_chw(rgb, w, h, 0.0, 0.0, w as f64, h as f64, mw, mh);
    let out = model.run_shaped(
        vec![(IMAGE.name, vec![1, 3, mh, mw], planes)],
        &[BOXES.name, SCORES.name],
        options,
    )?;
    let (boxes, scores) = (&out[0].1, &out[1].1);
    if boxes.len() % 4 != 0 || boxes.len() / 4 != scores.len() {
        return Err(format!(
            "model {}: `boxes` holds {} values and `scores` {}; expected 4 K and K",
            model.path.display(),
            boxes.len(),
            scores.len()
        ));
    }
    let (sx, sy) = (w as f64 / mw as f64, h as f64 / mh as f64);
    let b = boxes
        .chunks_exact(4)
        .map(|c| {
            [
                c[0] as f64 * sx,
                c[1] as f64 * sy,
                c[2] as f64 * sx,
                c[3] as f64 * sy,
            ]
        })
        .collect();
    Ok((b, scores.iter().map(|&s| s as f64).collect()))
}

pub struct DetectOnnx {
    cam: Camera,
    model: Arc<Model>,
}

impl DetectOnnx {
    const CAMERA: u32 = 0;
    const MODEL: u32 = 1;
    const MIN_SCORE: u32 = 2;
    const NMS_IOU: u32 = 3;
    const THREADS: u32 = 4;
    const ITEMS: u32 = 5;
    const COUNT: u32 = 6;
    const FIRST: u32 = 7;

    pub fn decl() -> NodeDecl {
        NodeDecl::new::<DetectOnnx>(
            "DetectOnnx",
            Kind::Action,
            "Food detection in the overhead RGB frame with an ONNX detector (image [N,3,H,W] in [0,1] → boxes [K,4] px, scores [K]); same outputs as Detect; FAILURE when none pass min_score.",
        )
        .port(PortDecl::input("camera", Type::String, "overhead camera service").default_str("overhead_camera"))
        .port(PortDecl::input("model", Type::String, "ONNX detector (image [N,3,H,W] → boxes [K,4], scores [K]), relative to the tree file; loaded and checked when the tree loads"))
        .port(PortDecl::input("min_score", Type::Float, "keep boxes scoring at least this").default(0.5))
        .port(PortDecl::input("nms_iou", Type::Float, "non-maximum suppression: drop a box overlapping a better one by more than this IoU").default(0.5))
        .port(PortDecl::input("threads", Type::Int, "ONNX Runtime intra-op threads").default(1i64))
        .port(PortDecl::output("items", Type::List, "one [u_min, v_min, u_max, v_max, score, cx, cy] per item (cx, cy the box centre), best score first"))
        .port(PortDecl::output("count", Type::Int, "number of items"))
        .port(PortDecl::output("first", Type::List, "the best item, [u_min, v_min, u_max, v_max, score, cx, cy]"))
    }
}

impl NodeImpl for DetectOnnx {
    fn create(init: &Init) -> Result<Self, String> {
        let model = load_model(init, Self::MODEL, Self::THREADS, &[IMAGE], &[BOXES, SCORES])?;
        // Prove it runs on the contract: one run on a black frame of the model's size.
        let (h, w) = fixed_size(&model).unwrap_or((64, 64));
        // (Not in a check-only process, which has no session: tines validate.)
        if !model.unbuilt() {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            run_detector(&model, &vec![0u8; w * h * 3], w, h, &options)?;
        }
        let cam = init.service::<Camera>(
            &init
                .literal_str(Self::CAMERA)
                .unwrap_or_else(|| "overhead_camera".into()),
        )?;
        tracing::info!(model = %model.path.display(), "DetectOnnx model loaded");
        Ok(DetectOnnx { cam, model })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let options = match RunOptions::new() {
            Ok(o) => o,
            Err(e) => return ctx.fail(format!("ONNX Runtime: {e}")),
        };
        let (boxes, scores) = match run_detector(&self.model, &shot.rgb, shot.w, shot.h, &options) {
            Ok(v) => v,
            Err(e) => return ctx.fail(e),
        };
        let (w, h) = (shot.w as f64, shot.h as f64);
        let clipped: Vec<[f64; 4]> = boxes
            .iter()
            .map(|b| {
                [
                    b[0].clamp(0.0, w),
                    b[1].clamp(0.0, h),
                    b[2].clamp(0.0, w),
                    b[3].clamp(0.0, h),
                ]
            })
            .collect();
        let kept = nms(
            &clipped,
            &scores,
            ctx.f64(Self::MIN_SCORE).unwrap_or(0.5),
            ctx.f64(Self::NMS_IOU).unwrap_or(0.5),
        );
        let rows: Vec<Vec<f64>> = kept
            .iter()
            .map(|(b, s)| {
                vec![
                    b[0],
                    b[1],
                    b[2],
                    b[3],
                    *s,
                    (b[0] + b[2]) / 2.0,
                    (b[1] + b[3]) / 2.0,
                ]
            })
            .collect();
        let n = rows.len() as i64;
        let items = OwnedValue::List(rows.iter().map(|r| OwnedValue::floats(r)).collect());
        if let Err(e) = ctx
            .set(Self::ITEMS, items)
            .and_then(|_| ctx.set(Self::COUNT, n))
        {
            return ctx.fail(e);
        }
        if let Some(r) = rows.first() {
            if let Err(e) = ctx.set(Self::FIRST, OwnedValue::floats(r)) {
                return ctx.fail(e);
            }
        }
        tracing::info!(
            count = n,
            proposals = scores.len(),
            "detected food items (ONNX)"
        );
        if n == 0 {
            return ctx.fail("no food detected on the plate");
        }
        Status::Success
    }
}
