//! `RecordSample`: the annotator's label and the probe's data appended to a dataset (see
//! [`crate::dataset`]).

use std::path::PathBuf;

use tines_feeding::Annotator;
use tines_sdk::prelude::*;

use super::{meta, status};
use crate::dataset::{
    choose_test, lock_writer, shared_writer, Record, Sample, SharedWriter, SPLITS,
};

/// The dataset writer of a node's `dataset` port, with run (`plate`, `seed`) begun when both
/// are given.
pub(super) fn node_writer(
    init: &Init,
    dataset: u32,
    plate: Option<&str>,
    seed: Option<&str>,
) -> Result<(SharedWriter, PathBuf), String> {
    let dir = meta(init, dataset).ok_or("port `dataset` must be a literal directory (or $VAR)")?;
    let root = init.resolve_path(&dir);
    let w = shared_writer(&root)?;
    if let (Some(p), Some(s)) = (plate, seed) {
        lock_writer(&w).begin_run(p, s)?;
    }
    Ok((w, root))
}

pub fn record_sample_decl() -> NodeDecl {
    NodeDecl::new::<RecordSample>(
        "RecordSample",
        Kind::Action,
        "Asks the Annotator for the label at `pose` and appends (image, force window, label) to a dataset in the public HapticVisualNet layout ({train,test}/{images,force,labels}/%05d, manifest.jsonl); crash-safe, resumes numbering.",
    )
    .port(PortDecl::input("image", Type::Tensor, "u8 [H, W, 3] RGB post-contact image (Probe's `image`)"))
    .port(PortDecl::input("force_window", Type::Tensor, "f32 [26] force magnitudes, N (Probe's `force_window`)"))
    .port(PortDecl::input("pose", Type::Pose, "where the probe touched: the annotator labels the item there"))
    .port(PortDecl::input("dataset", Type::String, "dataset directory (literal, relative to the tree file; or $VAR)"))
    .port(PortDecl::input("split", Type::String, "train or test; unset: drawn with test_fraction").optional())
    .port(PortDecl::input("test_fraction", Type::Float, "probability of the test split when `split` is unset").default(0.2))
    .port(PortDecl::input("split_seed", Type::Int, "seed of the split choice").default(0i64))
    .port(PortDecl::input("annotator", Type::String, "annotator service").default_str("annotator"))
    .port(PortDecl::input("plate", Type::String, "manifest metadata: plate name (or $VAR)").optional())
    .port(PortDecl::input("seed", Type::String, "manifest metadata: run seed (or $VAR)").optional())
    .port(PortDecl::input("food", Type::String, "manifest metadata: the food, if someone knows it (or $VAR)").optional())
    .port(PortDecl::input("peak_force", Type::Float, "manifest metadata: Probe's peak force, N").optional())
    .port(PortDecl::output("index", Type::Int, "the record's index in its split"))
    .port(PortDecl::output("label", Type::String, "the annotator's label"))
    .port(PortDecl::output("split_out", Type::String, "the split it went to"))
}

pub struct RecordSample {
    writer: SharedWriter,
    annotator: Annotator,
    split: Option<String>,
    test_fraction: f64,
    split_seed: i64,
    plate: Option<String>,
    seed: Option<String>,
    food: Option<String>,
    n: u64,
}

impl RecordSample {
    const IMAGE: u32 = 0;
    const FORCE: u32 = 1;
    const POSE: u32 = 2;
    const DATASET: u32 = 3;
    const SPLIT: u32 = 4;
    const TEST_FRACTION: u32 = 5;
    const SPLIT_SEED: u32 = 6;
    const ANNOTATOR: u32 = 7;
    const PLATE: u32 = 8;
    const SEED: u32 = 9;
    const FOOD: u32 = 10;
    const PEAK: u32 = 11;
    const INDEX: u32 = 12;
    const LABEL: u32 = 13;
    const OUT_SPLIT: u32 = 14;
}

impl NodeImpl for RecordSample {
    fn create(init: &Init) -> Result<Self, String> {
        let plate = meta(init, Self::PLATE);
        let seed = meta(init, Self::SEED);
        let (writer, root) = node_writer(init, Self::DATASET, plate.as_deref(), seed.as_deref())?;
        let split = meta(init, Self::SPLIT);
        if let Some(s) = &split {
            if !SPLITS.contains(&s.as_str()) {
                return Err(format!("port `split` is `{s}`; expected train or test"));
            }
        }
        let test_fraction = init.literal_f64(Self::TEST_FRACTION).unwrap_or(0.2);
        if !(0.0..=1.0).contains(&test_fraction) {
            return Err(format!("test_fraction {test_fraction} is not in [0, 1]"));
        }
        let annotator = init.service::<Annotator>(
            &init
                .literal_str(Self::ANNOTATOR)
                .unwrap_or_else(|| "annotator".into()),
        )?;
        {
            let w = lock_writer(&writer);
            tracing::info!(dataset = %root.display(), next_train = w.next_index("train"), next_test = w.next_index("test"), "recording");
        }
        Ok(RecordSample {
            writer,
            annotator,
            split,
            test_fraction,
            split_seed: init.literal_int(Self::SPLIT_SEED).unwrap_or(0),
            plate,
            seed,
            food: meta(init, Self::FOOD),
            n: 0,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }
}

impl RecordSample {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let img = ctx.tensor(Self::IMAGE).ok_or("no image")?;
        let shape = img.shape().to_vec();
        let rgb = img
            .as_u8()
            .map(|s| s.to_vec())
            .ok_or("image is not a u8 tensor")?;
        if shape.len() != 3 || shape[2] != 3 {
            return Err(format!("image shape {shape:?}; expected [H, W, 3]"));
        }
        let fw = ctx.tensor(Self::FORCE).ok_or("no force_window")?;
        let force = fw
            .as_f32()
            .map(|s| s.to_vec())
            .ok_or("force_window is not an f32 tensor")?;
        if fw.shape().len() != 1 || force.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "force_window shape {:?} or values not finite (the public code drops such traces)",
                fw.shape()
            ));
        }
        let pose = ctx.pose(Self::POSE).ok_or("no pose")?;
        let t = pose.translation.vector;
        let q = pose.rotation.coords; // i, j, k, w
        let point = [t.x, t.y, t.z];
        let label = self
            .annotator
            .label_at(point)
            .map_err(|e| format!("annotator gave no label at {point:?}: {e}"))?;
        let split = match &self.split {
            Some(s) => s.clone(),
            None => {
                let test = choose_test(
                    self.split_seed,
                    self.plate.as_deref().unwrap_or(""),
                    self.seed.as_deref().unwrap_or(""),
                    self.n,
                    self.test_fraction,
                );
                (if test { "test" } else { "train" }).to_string()
            }
        };
        self.n += 1;
        let rec = Record {
            index: 0,
            split,
            label,
            class: 0,
            plate: self.plate.clone(),
            seed: self.seed.clone(),
            pose: vec![t.x, t.y, t.z, q[0], q[1], q[2], q[3]],
            peak_force: ctx
                .f64(Self::PEAK)
                .or_else(|| Some(force.iter().cloned().fold(0.0f32, f32::max) as f64)),
            time: Some(ctx.now()),
            food: self.food.clone(),
        };
        let sample = Sample {
            rgb: &rgb,
            width: shape[1],
            height: shape[0],
            force: &force,
        };
        let written = lock_writer(&self.writer).write(rec, &sample);
        let r = written.map_err(|e| format!("recording failed: {e}"))?;
        tracing::info!(split = %r.split, index = r.index, label = %r.label, "recorded sample");
        let _ = ctx.set(Self::INDEX, r.index as i64);
        let _ = ctx.set(Self::LABEL, r.label.as_str());
        let _ = ctx.set(Self::OUT_SPLIT, r.split.as_str());
        Ok(Status::Success)
    }
}
