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
use tines_sdk::prelude::*;

use crate::detect::load_model;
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

struct Job {
    task: Task<Result<(Vec<f64>, f64), String>>,
    options: Arc<RunOptions>,
}

pub struct Spanet {
    model: Arc<Model>,
    inline: bool,
    job: Option<Job>,
}

impl Spanet {
    const IMAGE: u32 = 0;
    const MODEL: u32 = 1;
    const THREADS: u32 = 2;
    const INLINE_BELOW_MS: u32 = 3;
    const PRIMITIVE: u32 = 4;
    const SCORE: u32 = 5;
    const SCORES: u32 = 6;
    const LATENCY_MS: u32 = 7;

    pub fn decl() -> NodeDecl {
        NodeDecl::new::<Spanet>(
            "Spanet",
            Kind::Action,
            "SPANet: success scores of its 6 primitives from the item's pre-contact image (ONNX model image [N,3,144,144] → scores [N,6], checked when the tree loads); the best is the choice.",
        )
        .port(PortDecl::input("image", Type::Tensor, "the item crop, u8 [144,144,3] H×W×C RGB (ItemCrop's `image`; f32 in [0,1] also accepted)"))
        .port(PortDecl::input("model", Type::String, "ONNX model file, relative to the tree file; loaded and checked when the tree loads"))
        .port(PortDecl::input("threads", Type::Int, "ONNX Runtime intra-op threads").default(1i64))
        .port(PortDecl::input("inline_below_ms", Type::Float, "run inside the tick if the warm-up inference at load took less than this (ms), else on a worker thread (RUNNING until done); 0 = always a worker").default(2.0))
        .port(PortDecl::output("primitive", Type::String, "the highest-scoring primitive: vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"))
        .port(PortDecl::output("score", Type::Float, "its score"))
        .port(PortDecl::output("scores", Type::List, "the 6 scores, in the order of the primitives above"))
        .port(PortDecl::output("latency_ms", Type::Float, "preprocessing + inference time, ms"))
    }

    fn finish(&mut self, ctx: &mut Ctx, r: Result<(Vec<f64>, f64), String>) -> Status {
        let (scores, latency) = match r {
            Ok(v) => v,
            Err(e) => return ctx.fail(e),
        };
        let k = best(&scores);
        let primitive = SPANET_PRIMITIVES[k];
        tracing::info!(primitive, score = scores[k], scores = ?scores, latency_ms = latency, "SPANet choice");
        let writes = [
            ctx.set(Self::PRIMITIVE, primitive),
            ctx.set(Self::SCORE, scores[k]),
            ctx.set(Self::SCORES, OwnedValue::floats(&scores)),
            ctx.set(Self::LATENCY_MS, latency),
        ];
        match writes.into_iter().find_map(Result::err) {
            Some(e) => ctx.fail(e),
            None => Status::Success,
        }
    }
}

impl NodeImpl for Spanet {
    fn create(init: &Init) -> Result<Self, String> {
        let model = load_model(init, Self::MODEL, Self::THREADS, &[IMAGE], &[SCORES])?;
        check_order(&model, model.metadata("primitives").as_deref())?;
        let inline_below = init.literal_f64(Self::INLINE_BELOW_MS).unwrap_or(2.0);
        if !inline_below.is_finite() || inline_below < 0.0 {
            return Err(format!(
                "port `inline_below_ms` is {inline_below}; expected 0 or more"
            ));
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
            model,
            inline,
            job: None,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if self.job.is_none() {
            let started = Instant::now();
            let planes = match ctx.tensor(Self::IMAGE) {
                Some(t) => image_planes(&t),
                None => Err("no `image` yet (the input is unbound or its entry is empty)".into()),
            };
            let planes = match planes {
                Ok(p) => p,
                Err(e) => return ctx.fail(e),
            };
            let options = match RunOptions::new() {
                Ok(o) => Arc::new(o),
                Err(e) => return ctx.fail(format!("ONNX Runtime: {e}")),
            };
            if self.inline {
                let r = infer(&self.model, planes, &options, started);
                return self.finish(ctx, r);
            }
            let (model, opts) = (self.model.clone(), options.clone());
            let task = Task::spawn("spanet", move |_cancel| {
                infer(&model, planes, &opts, started)
            });
            self.job = Some(Job { task, options });
            return Status::Running;
        }
        let polled = self.job.as_mut().map(|j| j.task.poll());
        match polled {
            Some(Poll::Pending) => Status::Running,
            Some(Poll::Ready(r)) => {
                self.job = None;
                self.finish(ctx, r)
            }
            Some(Poll::Panicked(m)) => {
                self.job = None;
                ctx.fail(format!("inference panicked: {m}"))
            }
            None => Status::Failure,
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        if let Some(mut job) = self.job.take() {
            let _ = job.options.terminate();
            job.task.cancel();
        }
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
