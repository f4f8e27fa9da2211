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
use crate::inference::{load_model, threads_port};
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

#[derive(Clone, Copy)]
pub struct DetectOnnxPorts {
    camera: Input<String>,
    model: Input<String>,
    min_score: Input<f64>,
    nms_iou: Input<f64>,
    threads: Input<i64>,
    items: Output<Vec<Vec<f64>>>,
    count: Output<i64>,
    first: Output<Vec<f64>>,
}

pub struct DetectOnnx {
    p: DetectOnnxPorts,
    cam: Camera,
    model: Arc<Model>,
}

impl DetectOnnx {
    pub fn decl() -> NodeDecl {
        NodeDecl::of::<DetectOnnx>("DetectOnnx", Kind::Action, "Food detection in the overhead RGB frame with an ONNX detector (image [N,3,H,W] in [0,1] → boxes [K,4] px, scores [K]); same outputs as Detect; FAILURE when none pass min_score.")
    }
}

impl Node for DetectOnnx {
    type Ports = DetectOnnxPorts;

    fn declare(d: &mut Declare) -> DetectOnnxPorts {
        DetectOnnxPorts {
            camera: d.input::<String>("camera").default("overhead_camera").doc("overhead camera service"),
            model: d.input::<String>("model").doc("ONNX detector (image [N,3,H,W] → boxes [K,4], scores [K]), relative to the tree file; loaded and checked when the tree loads"),
            min_score: d.input::<f64>("min_score").default(0.5).doc("keep boxes scoring at least this"),
            nms_iou: d.input::<f64>("nms_iou").default(0.5).doc("non-maximum suppression: drop a box overlapping a better one by more than this IoU"),
            threads: threads_port(d),
            items: d.output::<Vec<Vec<f64>>>("items").doc("one [u_min, v_min, u_max, v_max, score, cx, cy] per item (cx, cy the box centre), best score first"),
            count: d.output::<i64>("count").doc("number of items"),
            first: d.output::<Vec<f64>>("first").doc("the best item, [u_min, v_min, u_max, v_max, score, cx, cy]"),
        }
    }

    fn create(init: &Init, p: DetectOnnxPorts) -> Result<Self, NodeError> {
        let model = load_model(init, p.model, p.threads, &[IMAGE], &[BOXES, SCORES])?;
        let (h, w) = fixed_size(&model).unwrap_or((64, 64));
        // (Not in a check-only process, which has no session: tines validate.)
        if !model.unbuilt() {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            run_detector(&model, &vec![0u8; w * h * 3], w, h, &options)?;
        }
        let cam = init.service_from::<Camera>(p.camera)?;
        tracing::info!(model = %model.path.display(), "DetectOnnx model loaded");
        Ok(DetectOnnx { p, cam, model })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.p;
        let shot = self.cam.snapshot()?;
        let options = RunOptions::new().context("ONNX Runtime")?;
        let (boxes, scores) = run_detector(&self.model, &shot.rgb, shot.w, shot.h, &options)?;
        let (w, h) = (shot.w as f64, shot.h as f64);
        let clip = |b: &[f64; 4]| {
            [
                b[0].clamp(0.0, w),
                b[1].clamp(0.0, h),
                b[2].clamp(0.0, w),
                b[3].clamp(0.0, h),
            ]
        };
        let clipped: Vec<[f64; 4]> = boxes.iter().map(clip).collect();
        let kept = nms(
            &clipped,
            &scores,
            ctx.get(p.min_score)?,
            ctx.get(p.nms_iou)?,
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
        let (n, first) = (rows.len() as i64, rows.first().cloned());
        ctx.set(p.items, rows)?;
        ctx.set(p.count, n)?;
        if let Some(r) = first {
            ctx.set(p.first, r)?;
        }
        tracing::info!(
            count = n,
            proposals = scores.len(),
            "detected food items (ONNX)"
        );
        if n == 0 {
            fail!("no food detected on the plate");
        }
        Ok(Status::Success)
    }
}
