//! `RecordTrial`: appends one SPANet trial to a trial dataset (see [`crate::trials`]).

use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use super::{literal, meta};
use crate::dataset::{choose_test, SPLITS};
use crate::trials::{TrialRecord, TrialWriter};

#[derive(Clone, Copy)]
pub struct RecordTrialPorts {
    image: Input<Tensor>,
    primitive: Input<String>,
    since: Input<f64>,
    item: OptionalInput<Vec<f64>>,
    pose: OptionalInput<Pose>,
    dataset: Input<String>,
    split: OptionalInput<String>,
    test_fraction: Input<f64>,
    split_seed: Input<i64>,
    plate: OptionalInput<String>,
    seed: OptionalInput<String>,
    run: OptionalInput<String>,
    index: Output<i64>,
    split_out: Output<String>,
}

pub struct RecordTrial {
    p: RecordTrialPorts,
    writer: TrialWriter,
    split: String,
    plate: Option<String>,
    seed: Option<String>,
    run: Option<String>,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<RecordTrial>("RecordTrial", Kind::Action, "Appends one SPANet trial (pre-contact item crop, primitive tried, time window) to a trial dataset; its outcome comes from the experimenter's record of the run (see the crate docs).")
}

impl Node for RecordTrial {
    type Ports = RecordTrialPorts;

    fn declare(d: &mut Declare) -> RecordTrialPorts {
        RecordTrialPorts {
            image: d
                .input::<Tensor>("image")
                .doc("u8 [S, S, 3] RGB item crop (ItemCrop's `image`)"),
            primitive: d
                .input::<String>("primitive")
                .doc("the primitive tried (one of SPANet's 6)"),
            since: d
                .input::<f64>("since")
                .doc("engine time the trial started (ItemCrop's `time`), s"),
            item: d
                .input::<Vec<f64>>("item")
                .optional()
                .doc("manifest metadata: the detection"),
            pose: d
                .input::<Pose>("pose")
                .optional()
                .doc("manifest metadata: the skewering pose"),
            dataset: d
                .input::<String>("dataset")
                .doc("dataset directory (literal, relative to the tree file; or $VAR)"),
            split: d
                .input::<String>("split")
                .optional()
                .doc("train or test; unset: the whole run drawn with test_fraction"),
            test_fraction: d
                .input::<f64>("test_fraction")
                .default(0.2)
                .doc("probability that a run is held out"),
            split_seed: d
                .input::<i64>("split_seed")
                .default(0)
                .doc("seed of the split choice"),
            plate: d
                .input::<String>("plate")
                .optional()
                .doc("manifest metadata: plate name (or $VAR)"),
            seed: d
                .input::<String>("seed")
                .optional()
                .doc("manifest metadata: run seed (or $VAR)"),
            run: d
                .input::<String>("run")
                .optional()
                .doc("the run's id: its experimenter record is experimenter/<run>.jsonl (or $VAR)"),
            index: d
                .output::<i64>("index")
                .doc("the trial's index in its split"),
            split_out: d.output::<String>("split_out").doc("the split it went to"),
        }
    }

    fn create(init: &Init, p: RecordTrialPorts) -> Result<Self, NodeError> {
        let dir = meta(init, p.dataset)
            .context("port `dataset` must be a literal directory (or $VAR)")?;
        let root = init.resolve_path(&dir);
        let writer = TrialWriter::open(&root)?;
        let (plate, seed, run) = (meta(init, p.plate), meta(init, p.seed), meta(init, p.run));
        let file_name = |r: &str| {
            !r.is_empty()
                && !r.starts_with('.')
                && r.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        };
        if let Some(r) = run.as_deref().filter(|r| !file_name(r)) {
            fail!("port `run` is `{r}`; a run id is a file name: letters, digits, - _ .");
        }
        let split = match meta(init, p.split) {
            Some(s) if SPLITS.contains(&s.as_str()) => s,
            Some(s) => fail!("port `split` is `{s}`; expected train or test"),
            None => {
                let f = literal(init, p.test_fraction)?;
                if !(0.0..=1.0).contains(&f) {
                    fail!("test_fraction {f} is not in [0, 1]");
                }
                let (pl, se) = (
                    plate.as_deref().unwrap_or(""),
                    seed.as_deref().unwrap_or(""),
                );
                let test = choose_test(literal(init, p.split_seed)?, pl, se, 0, f);
                (if test { "test" } else { "train" }).to_string()
            }
        };
        tracing::info!(dataset = %root.display(), split = %split, run = ?run, "recording SPANet trials");
        Ok(RecordTrial {
            p,
            writer,
            split,
            plate,
            seed,
            run,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.p;
        let img = ctx.get(p.image)?;
        let shape = img.shape().to_vec();
        let rgb = img.as_u8().context("image is not a u8 tensor")?.to_vec();
        if shape.len() != 3 || shape[2] != 3 || shape[0] != shape[1] || shape[0] == 0 {
            fail!("image shape {shape:?}; expected a square [S, S, 3] crop");
        }
        let primitive = ctx.get(p.primitive)?.to_string();
        let now = ctx.now();
        let since = Some(ctx.get(p.since)?)
            .filter(|t| t.is_finite() && *t <= now)
            .context("`since` must be the engine time the trial started, not after now")?;
        let bbox = ctx
            .get(p.item)?
            .map(|v| v.into_iter().take(4).collect())
            .unwrap_or_default();
        let pose = ctx
            .get(p.pose)?
            .map(|q| {
                let (t, r) = (q.translation.vector, q.rotation.coords);
                vec![t.x, t.y, t.z, r[0], r[1], r[2], r[3]]
            })
            .unwrap_or_default();
        let rec = TrialRecord {
            index: 0,
            split: self.split.clone(),
            primitive,
            action: 0,
            plate: self.plate.clone(),
            seed: self.seed.clone(),
            run: self.run.clone(),
            t_start: since,
            t_end: now,
            bbox,
            pose,
            size: 0,
        };
        let r = self
            .writer
            .write(rec, &rgb, shape[0])
            .context("recording failed")?;
        tracing::info!(split = %r.split, index = r.index, primitive = %r.primitive, "recorded trial");
        let _ = ctx.set(p.index, r.index as i64);
        let _ = ctx.set(p.split_out, r.split);
        Ok(Status::Success)
    }
}
