//! `RecordTrial`: appends one SPANet trial to a trial dataset (see [`crate::trials`]).

use tines_sdk::prelude::*;

use super::{meta, numbers, status};
use crate::dataset::{choose_test, SPLITS};
use crate::trials::{TrialRecord, TrialWriter};

pub struct RecordTrial {
    writer: TrialWriter,
    split: String,
    plate: Option<String>,
    seed: Option<String>,
    run: Option<String>,
}

impl RecordTrial {
    const IMAGE: u32 = 0;
    const PRIMITIVE: u32 = 1;
    const SINCE: u32 = 2;
    const ITEM: u32 = 3;
    const POSE: u32 = 4;
    const DATASET: u32 = 5;
    const SPLIT: u32 = 6;
    const TEST_FRACTION: u32 = 7;
    const SPLIT_SEED: u32 = 8;
    const PLATE: u32 = 9;
    const SEED: u32 = 10;
    const RUN: u32 = 11;
    const INDEX: u32 = 12;
    const OUT_SPLIT: u32 = 13;
}

pub fn record_trial_decl() -> NodeDecl {
    NodeDecl::new::<RecordTrial>(
        "RecordTrial",
        Kind::Action,
        "Appends one SPANet trial (pre-contact item crop, primitive tried, time window) to a trial dataset; its outcome comes from the experimenter's record of the run (see the crate docs).",
    )
    .port(PortDecl::input("image", Type::Tensor, "u8 [S, S, 3] RGB item crop (ItemCrop's `image`)"))
    .port(PortDecl::input("primitive", Type::String, "the primitive tried (one of SPANet's 6)"))
    .port(PortDecl::input("since", Type::Float, "engine time the trial started (ItemCrop's `time`), s"))
    .port(PortDecl::input("item", Type::List, "manifest metadata: the detection").optional())
    .port(PortDecl::input("pose", Type::Pose, "manifest metadata: the skewering pose").optional())
    .port(PortDecl::input("dataset", Type::String, "dataset directory (literal, relative to the tree file; or $VAR)"))
    .port(PortDecl::input("split", Type::String, "train or test; unset: the whole run drawn with test_fraction").optional())
    .port(PortDecl::input("test_fraction", Type::Float, "probability that a run is held out").default(0.2))
    .port(PortDecl::input("split_seed", Type::Int, "seed of the split choice").default(0i64))
    .port(PortDecl::input("plate", Type::String, "manifest metadata: plate name (or $VAR)").optional())
    .port(PortDecl::input("seed", Type::String, "manifest metadata: run seed (or $VAR)").optional())
    .port(PortDecl::input("run", Type::String, "the run's id: its experimenter record is experimenter/<run>.jsonl (or $VAR)").optional())
    .port(PortDecl::output("index", Type::Int, "the trial's index in its split"))
    .port(PortDecl::output("split_out", Type::String, "the split it went to"))
}

impl NodeImpl for RecordTrial {
    fn create(init: &Init) -> Result<Self, String> {
        let dir = meta(init, Self::DATASET)
            .ok_or("port `dataset` must be a literal directory (or $VAR)")?;
        let root = init.resolve_path(&dir);
        let writer = TrialWriter::open(&root)?;
        let plate = meta(init, Self::PLATE);
        let seed = meta(init, Self::SEED);
        let run = meta(init, Self::RUN);
        if let Some(r) = &run {
            if r.is_empty()
                || r.starts_with('.')
                || !r
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            {
                return Err(format!(
                    "port `run` is `{r}`; a run id is a file name: letters, digits, - _ ."
                ));
            }
        }
        let split = match meta(init, Self::SPLIT) {
            Some(s) if SPLITS.contains(&s.as_str()) => s,
            Some(s) => return Err(format!("port `split` is `{s}`; expected train or test")),
            None => {
                let f = init.literal_f64(Self::TEST_FRACTION).unwrap_or(0.2);
                if !(0.0..=1.0).contains(&f) {
                    return Err(format!("test_fraction {f} is not in [0, 1]"));
                }
                let seed_ = init.literal_int(Self::SPLIT_SEED).unwrap_or(0);
                let test = choose_test(
                    seed_,
                    plate.as_deref().unwrap_or(""),
                    seed.as_deref().unwrap_or(""),
                    0,
                    f,
                );
                (if test { "test" } else { "train" }).to_string()
            }
        };
        tracing::info!(dataset = %root.display(), split = %split, run = ?run, "recording SPANet trials");
        Ok(RecordTrial {
            writer,
            split,
            plate,
            seed,
            run,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }
}

impl RecordTrial {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let img = ctx.tensor(Self::IMAGE).ok_or("no image")?;
        let shape = img.shape().to_vec();
        let rgb = img
            .as_u8()
            .map(|s| s.to_vec())
            .ok_or("image is not a u8 tensor")?;
        if shape.len() != 3 || shape[2] != 3 || shape[0] != shape[1] || shape[0] == 0 {
            return Err(format!(
                "image shape {shape:?}; expected a square [S, S, 3] crop"
            ));
        }
        let primitive = ctx
            .str(Self::PRIMITIVE)
            .map(str::to_string)
            .ok_or("no primitive")?;
        let now = ctx.now();
        let since = ctx
            .f64(Self::SINCE)
            .filter(|t| t.is_finite() && *t <= now)
            .ok_or("`since` must be the engine time the trial started, not after now")?;
        let bbox = numbers(ctx, Self::ITEM)
            .map(|v| v.into_iter().take(4).collect())
            .unwrap_or_default();
        let pose = ctx
            .pose(Self::POSE)
            .map(|p| {
                let (t, q) = (p.translation.vector, p.rotation.coords);
                vec![t.x, t.y, t.z, q[0], q[1], q[2], q[3]]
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
            .map_err(|e| format!("recording failed: {e}"))?;
        tracing::info!(split = %r.split, index = r.index, primitive = %r.primitive, "recorded trial");
        let _ = ctx.set(Self::INDEX, r.index as i64);
        let _ = ctx.set(Self::OUT_SPLIT, r.split.as_str());
        Ok(Status::Success)
    }
}
