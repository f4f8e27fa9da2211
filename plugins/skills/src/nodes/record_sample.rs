//! `RecordSample`: the annotator's label and the probe's data appended to a dataset (see
//! [`crate::dataset`]).

use std::path::PathBuf;

use tines_feeding::Annotator;
use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use super::{literal, meta};
use crate::dataset::{
    choose_test, lock_writer, shared_writer, Record, Sample, SharedWriter, SPLITS,
};

/// The dataset writer of a node's `dataset` port, with run (`plate`, `seed`) begun when both
/// are given.
pub(super) fn node_writer(
    init: &Init,
    dataset: Input<String>,
    plate: Option<&str>,
    seed: Option<&str>,
) -> Result<(SharedWriter, PathBuf), NodeError> {
    let dir =
        meta(init, dataset).context("port `dataset` must be a literal directory (or $VAR)")?;
    let root = init.resolve_path(&dir);
    let w = shared_writer(&root)?;
    if let (Some(p), Some(s)) = (plate, seed) {
        lock_writer(&w).begin_run(p, s)?;
    }
    Ok((w, root))
}

#[derive(Clone, Copy)]
pub struct RecordSamplePorts {
    image: Input<Tensor>,
    force_window: Input<Tensor>,
    pose: Input<Pose>,
    dataset: Input<String>,
    split: OptionalInput<String>,
    test_fraction: Input<f64>,
    split_seed: Input<i64>,
    annotator: Input<String>,
    plate: OptionalInput<String>,
    seed: OptionalInput<String>,
    food: OptionalInput<String>,
    peak_force: OptionalInput<f64>,
    index: Output<i64>,
    label: Output<String>,
    split_out: Output<String>,
}

pub struct RecordSample {
    p: RecordSamplePorts,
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

pub fn decl() -> NodeDecl {
    NodeDecl::of::<RecordSample>("RecordSample", Kind::Action, "Asks the Annotator for the label (and, as metadata, the food and height) at `pose` and appends (image, force window, label) to a dataset in the public HapticVisualNet layout ({train,test}/{images,force,labels}/%05d, manifest.jsonl); crash-safe, resumes numbering.")
}

impl Node for RecordSample {
    type Ports = RecordSamplePorts;

    fn declare(d: &mut Declare) -> RecordSamplePorts {
        RecordSamplePorts {
            image: d
                .input::<Tensor>("image")
                .doc("u8 [H, W, 3] RGB post-contact image (Probe's `image`)"),
            force_window: d
                .input::<Tensor>("force_window")
                .doc("f32 [26] force magnitudes, N (Probe's `force_window`)"),
            pose: d
                .input::<Pose>("pose")
                .doc("where the probe touched: the annotator labels the item there"),
            dataset: d
                .input::<String>("dataset")
                .doc("dataset directory (literal, relative to the tree file; or $VAR)"),
            split: d
                .input::<String>("split")
                .optional()
                .doc("train or test; unset: drawn with test_fraction"),
            test_fraction: d
                .input::<f64>("test_fraction")
                .default(0.2)
                .doc("probability of the test split when `split` is unset"),
            split_seed: d
                .input::<i64>("split_seed")
                .default(0)
                .doc("seed of the split choice"),
            annotator: d
                .input::<String>("annotator")
                .default("annotator")
                .doc("annotator service"),
            plate: d
                .input::<String>("plate")
                .optional()
                .doc("manifest metadata: plate name (or $VAR)"),
            seed: d
                .input::<String>("seed")
                .optional()
                .doc("manifest metadata: run seed (or $VAR)"),
            food: d
                .input::<String>("food")
                .optional()
                .doc("manifest metadata: the food (or $VAR); unset: the annotator's, if it knows"),
            peak_force: d
                .input::<f64>("peak_force")
                .optional()
                .doc("manifest metadata: Probe's peak force, N"),
            index: d
                .output::<i64>("index")
                .doc("the record's index in its split"),
            label: d.output::<String>("label").doc("the annotator's label"),
            split_out: d.output::<String>("split_out").doc("the split it went to"),
        }
    }

    fn create(init: &Init, p: RecordSamplePorts) -> Result<Self, NodeError> {
        let (plate, seed) = (meta(init, p.plate), meta(init, p.seed));
        let (writer, root) = node_writer(init, p.dataset, plate.as_deref(), seed.as_deref())?;
        let split = meta(init, p.split);
        if let Some(s) = split.as_deref().filter(|s| !SPLITS.contains(s)) {
            fail!("port `split` is `{s}`; expected train or test");
        }
        let test_fraction = literal(init, p.test_fraction)?;
        if !(0.0..=1.0).contains(&test_fraction) {
            fail!("test_fraction {test_fraction} is not in [0, 1]");
        }
        let annotator = init.service_from::<Annotator>(p.annotator)?;
        {
            let w = lock_writer(&writer);
            tracing::info!(dataset = %root.display(), next_train = w.next_index("train"), next_test = w.next_index("test"), "recording");
        }
        Ok(RecordSample {
            writer,
            annotator,
            split,
            test_fraction,
            split_seed: literal(init, p.split_seed)?,
            plate,
            seed,
            food: meta(init, p.food),
            n: 0,
            p,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.p;
        let img = ctx.get(p.image)?;
        let shape = img.shape().to_vec();
        let rgb = img.as_u8().context("image is not a u8 tensor")?.to_vec();
        if shape.len() != 3 || shape[2] != 3 {
            fail!("image shape {shape:?}; expected [H, W, 3]");
        }
        let fw = ctx.get(p.force_window)?;
        let force = fw
            .as_f32()
            .context("force_window is not an f32 tensor")?
            .to_vec();
        if fw.shape().len() != 1 || force.iter().any(|v| !v.is_finite()) {
            fail!(
                "force_window shape {:?} or values not finite (the public code drops such traces)",
                fw.shape()
            );
        }
        let pose = ctx.get(p.pose)?;
        let (t, q) = (pose.translation.vector, pose.rotation.coords); // q: i, j, k, w
        let point = [t.x, t.y, t.z];
        let label = self
            .annotator
            .label_at(point)
            .context(format!("annotator gave no label at {point:?}"))?;
        // Metadata only (per-food held-out accuracy): written beside the label, read by no node.
        let item = self.annotator.item_at(point).context(format!(
            "annotator could not describe the item at {point:?}"
        ))?;
        let split = match &self.split {
            Some(s) => s.clone(),
            None => {
                let (plate, seed) = (
                    self.plate.as_deref().unwrap_or(""),
                    self.seed.as_deref().unwrap_or(""),
                );
                let test = choose_test(self.split_seed, plate, seed, self.n, self.test_fraction);
                (if test { "test" } else { "train" }).to_string()
            }
        };
        self.n += 1;
        let peak = ctx
            .get(p.peak_force)?
            .unwrap_or_else(|| force.iter().cloned().fold(0.0f32, f32::max) as f64);
        let rec = Record {
            index: 0,
            split,
            label,
            class: 0,
            plate: self.plate.clone(),
            seed: self.seed.clone(),
            pose: vec![t.x, t.y, t.z, q[0], q[1], q[2], q[3]],
            peak_force: Some(peak),
            time: Some(ctx.now()),
            food: self
                .food
                .clone()
                .or_else(|| item.as_ref().map(|a| a.food.clone())),
            item_height_mm: item.map(|a| a.height_m * 1e3).filter(|h| h.is_finite()),
        };
        let sample = Sample {
            rgb: &rgb,
            width: shape[1],
            height: shape[0],
            force: &force,
        };
        let written = lock_writer(&self.writer).write(rec, &sample);
        let r = written.context("recording failed")?;
        tracing::info!(split = %r.split, index = r.index, label = %r.label, "recorded sample");
        let _ = ctx.set(p.index, r.index as i64);
        let _ = ctx.set(p.label, r.label);
        let _ = ctx.set(p.split_out, r.split);
        Ok(Status::Success)
    }
}
