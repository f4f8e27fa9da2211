//! `RecordingDone`: marks a recording run finished (see [`crate::dataset`]).

use tines_sdk::prelude::*;

use super::meta;
use super::record_sample::node_writer;
use crate::dataset::{lock_writer, SharedWriter};

#[derive(Clone, Copy)]
pub struct RecordingDonePorts {
    dataset: Input<String>,
    plate: Input<String>,
    seed: Input<String>,
    records: Output<i64>,
}

/// Marks the recording run (`plate`, `seed`) finished, so a resumed collection skips it.
pub struct RecordingDone {
    p: RecordingDonePorts,
    writer: SharedWriter,
    /// Why there is no run to mark (plate or seed not given), reported when ticked.
    unnamed: Option<String>,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<RecordingDone>("RecordingDone", Kind::Action, "Marks the recording run (plate, seed) finished in the dataset's runs.jsonl: a resumed collection skips it, and an unfinished one is recorded again from the start without duplicates.")
}

impl Node for RecordingDone {
    type Ports = RecordingDonePorts;

    fn declare(d: &mut Declare) -> RecordingDonePorts {
        RecordingDonePorts {
            dataset: d
                .input::<String>("dataset")
                .doc("dataset directory, as RecordSample's"),
            plate: d.input::<String>("plate").doc("the run's plate (or $VAR)"),
            seed: d.input::<String>("seed").doc("the run's seed (or $VAR)"),
            records: d.output::<i64>("records").doc("records the run wrote"),
        }
    }

    fn create(init: &Init, p: RecordingDonePorts) -> Result<Self, NodeError> {
        let (plate, seed) = (meta(init, p.plate), meta(init, p.seed));
        // A tree must load to be validated, so an unnamed run fails when it ends, not here.
        let written = |port| {
            init.literal(port)
                .ok()
                .flatten()
                .unwrap_or("not given")
                .to_string()
        };
        let unnamed = (plate.is_none() || seed.is_none()).then(|| format!(
            "no run to mark finished: ports `plate` and `seed` must both be given (plate: {}, seed: {}; a `$VAR` is read from the environment, which `tines collect` sets)",
            written(p.plate),
            written(p.seed),
        ));
        let (writer, _) = node_writer(init, p.dataset, plate.as_deref(), seed.as_deref())?;
        Ok(RecordingDone { p, writer, unnamed })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        if let Some(why) = &self.unnamed {
            return Err(why.as_str().into());
        }
        let d = lock_writer(&self.writer)
            .finish_run()
            .context("cannot mark the run finished")?;
        tracing::info!(plate = %d.plate, seed = %d.seed, records = d.records, "recording run finished");
        let _ = ctx.set(self.p.records, d.records as i64);
        Ok(Status::Success)
    }
}
