//! `Spanet`: SPANet (Feng et al. 2019) through ONNX Runtime: from the pre-contact image of
//! one item, the success score of each of its 6 primitives; the best one is the choice.
//!
//! The image is the skills' `ItemCrop` output (a square crop of the overhead frame around
//! the detection, resized to 144×144), the same crop `trees/collect_spanet.yaml` recorded
//! for training (`tools/train/train_spanet.py`).
//!
//! ## The contract, checked when the tree loads
//!
//! | tensor | type and shape |
//! |---|---|
//! | input `image` | float32 `[N, 3, 144, 144]`: RGB planes in [0, 1], no normalisation |
//! | output `scores` | float32 `[N, 6]`: success probabilities in [0, 1], in the order of `tines_feeding::SPANET_PRIMITIVES` |
//!
//! A model may say its order in the metadata entry `primitives` (comma-separated names;
//! `tools/train/export_spanet.py` writes it): a different order or set is refused. The
//! model must also run: one warm-up inference at load, whose scores must be 6 values in
//! [0, 1] (a model that outputs logits is refused, not silently squashed).

use std::sync::Arc;
use std::time::Instant;

use ort::session::RunOptions;
use tines_feeding::SPANET_PRIMITIVES;
use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use crate::inference::{inline_below_port, literal, load_model, threads_port, Inference, Progress};
use crate::model::{Dim, Expect, Model};

pub const SIDE: usize = 144;

pub const IMAGE: Expect = Expect {
    name: "image",
    dims: &[
        Dim::N,
        Dim::Fixed(3),
        Dim::Fixed(SIDE as i64),
        Dim::Fixed(SIDE as i64),
    ],
};
pub const SCORES: Expect = Expect {
    name: "scores",
    dims: &[Dim::N, Dim::Fixed(SPANET_PRIMITIVES.len() as i64)],
};

/// Checks the optional `primitives` metadata entry against SPANET_PRIMITIVES.
pub fn check_order(model: &Model, entry: Option<&str>) -> Result<(), String> {
    let Some(text) = entry else {
        return Ok(());
    };
    let names: Vec<&str> = text.split(',').map(str::trim).collect();
    if names != SPANET_PRIMITIVES {
        return Err(format!(
            "model {}: its metadata says the scores are [{}]; the Spanet node needs [{}] in this order",
            model.path.display(),
            names.join(", "),
            SPANET_PRIMITIVES.join(", ")
        ));
    }
    Ok(())
}

/// An `[S, S, 3]` RGB image (u8, or f32 in [0, 1]; a leading 1 allowed) → RGB planes.
pub fn image_planes(t: &TensorView<'_>) -> Result<Vec<f32>, String> {
    let shape = t.shape();
    let dims: &[usize] = if shape.len() == 4 && shape[0] == 1 {
        &shape[1..]
    } else {
        shape
    };
    if dims != [SIDE, SIDE, 3] {
        return Err(format!("input `image` has shape {shape:?}; expected [144, 144, 3] (H×W×C RGB: ItemCrop's crop of the item)"));
    }
    let n = SIDE * SIDE;
    let mut out = vec![0.0f32; 3 * n];
    if let Some(px) = t.as_u8() {
        for (i, p) in px.chunks_exact(3).enumerate() {
            for c in 0..3 {
                out[c * n + i] = p[c] as f32 / 255.0;
            }
        }
    } else if let Some(px) = t.as_f32() {
        if px.iter().any(|v| !v.is_finite()) {
            return Err("input `image` holds NaN or infinite values".into());
        }
        for (i, p) in px.chunks_exact(3).enumerate() {
            for c in 0..3 {
                out[c * n + i] = p[c];
            }
        }
    } else {
        return Err("input `image` must be a u8 (0-255) or f32 (0-1) tensor".into());
    }
    Ok(out)
}

/// The index of the highest score (the first on a tie).
pub fn best(scores: &[f64]) -> usize {
    let mut k = 0;
    for (i, &s) in scores.iter().enumerate() {
        if s > scores[k] {
            k = i;
        }
    }
    k
}

/// One inference: the 6 scores and the time taken from `started`, ms.
fn infer(
    model: &Model,
    planes: Vec<f32>,
    options: &RunOptions,
    started: Instant,
) -> Result<(Vec<f64>, f64), String> {
    let out = model.run(vec![(IMAGE.name, planes)], SCORES.name, options)?;
    if out.len() != SPANET_PRIMITIVES.len() {
        return Err(format!(
            "model {}: `scores` held {} values for one image; expected 6",
            model.path.display(),
            out.len()
        ));
    }
    if out
        .iter()
        .any(|v| !v.is_finite() || !(-1e-6..=1.0 + 1e-6).contains(v))
    {
        return Err(format!(
            "model {}: `scores` {out:?} are not probabilities in [0, 1] (export the sigmoid with the model)",
            model.path.display()
        ));
    }
    Ok((
        out.iter().map(|&v| v.clamp(0.0, 1.0) as f64).collect(),
        started.elapsed().as_secs_f64() * 1e3,
    ))
}

#[derive(Clone, Copy)]
pub struct SpanetPorts {
    image: Input<Tensor>,
    model: Input<String>,
    threads: Input<i64>,
    inline_below_ms: Input<f64>,
    primitive: Output<String>,
    score: Output<f64>,
    scores: Output<Vec<f64>>,
    latency_ms: Output<f64>,
}

pub struct Spanet {
    p: SpanetPorts,
    model: Arc<Model>,
    run: Inference<(Vec<f64>, f64)>,
}

impl Spanet {
    pub fn decl() -> NodeDecl {
        NodeDecl::of::<Spanet>("Spanet", Kind::Action, "SPANet: success scores of its 6 primitives from the item's pre-contact image (ONNX model image [N,3,144,144] → scores [N,6], checked when the tree loads); the best is the choice.")
    }

    fn finish(
        &mut self,
        ctx: &mut Ctx,
        (scores, latency): (Vec<f64>, f64),
    ) -> Result<Status, NodeError> {
        let p = self.p;
        let k = best(&scores);
        let primitive = SPANET_PRIMITIVES[k];
        tracing::info!(primitive, score = scores[k], scores = ?scores, latency_ms = latency, "SPANet choice");
        ctx.set(p.primitive, primitive.to_string())?;
        ctx.set(p.score, scores[k])?;
        ctx.set(p.scores, scores)?;
        ctx.set(p.latency_ms, latency)?;
        Ok(Status::Success)
    }
}

impl Node for Spanet {
    type Ports = SpanetPorts;

    fn declare(d: &mut Declare) -> SpanetPorts {
        SpanetPorts {
            image: d.input::<Tensor>("image").doc("the item crop, u8 [144,144,3] H×W×C RGB (ItemCrop's `image`; f32 in [0,1] also accepted)"),
            model: d.input::<String>("model").doc("ONNX model file, relative to the tree file; loaded and checked when the tree loads"),
            threads: threads_port(d),
            inline_below_ms: inline_below_port(d),
            primitive: d.output::<String>("primitive").doc("the highest-scoring primitive: vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"),
            score: d.output::<f64>("score").doc("its score"),
            scores: d.output::<Vec<f64>>("scores").doc("the 6 scores, in the order of the primitives above"),
            latency_ms: d.output::<f64>("latency_ms").doc("preprocessing + inference time, ms"),
        }
    }

    fn create(init: &Init, p: SpanetPorts) -> Result<Self, NodeError> {
        let model = load_model(init, p.model, p.threads, &[IMAGE], &[SCORES])?;
        check_order(&model, model.metadata("primitives").as_deref())?;
        let inline_below = literal(init, p.inline_below_ms)?;
        if !inline_below.is_finite() || inline_below < 0.0 {
            fail!("port `inline_below_ms` is {inline_below}; expected 0 or more");
        }
        // Warm up, and prove the model runs on this contract and gives probabilities.
        // A check-only process (tines validate) has no session and runs nothing.
        let inline = model.unbuilt() || {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            let zeros = || vec![0.0f32; 3 * SIDE * SIDE];
            infer(&model, zeros(), &options, Instant::now())?;
            let (_, warm_ms) = infer(&model, zeros(), &options, Instant::now())?;
            warm_ms < inline_below
        };
        tracing::info!(model = %model.path.display(), inline, "Spanet model loaded");
        Ok(Spanet {
            p,
            model,
            run: Inference::new(inline),
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let progress = if self.run.busy() {
            self.run.poll()
        } else {
            let started = Instant::now();
            let planes = image_planes(&ctx.get(self.p.image)?)?;
            let model = self.model.clone();
            self.run.start("spanet", move |options| {
                infer(&model, planes, options, started)
            })
        };
        match progress {
            Progress::Running => Ok(Status::Running),
            Progress::Done(r) => self.finish(ctx, r?),
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.run.halt();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_of_equal_best_scores_wins() {
        assert_eq!(best(&[0.1, 0.7, 0.7, 0.2, 0.0, 0.69]), 1);
        assert_eq!(best(&[0.5; 6]), 0);
        assert_eq!(best(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.01]), 5);
    }
}
