//! `RecordingDone`: marks a recording run finished (see [`crate::dataset`]).

use tines_sdk::prelude::*;

use super::meta;
use super::record_sample::node_writer;
use crate::dataset::{lock_writer, SharedWriter};

pub fn recording_done_decl() -> NodeDecl {
    NodeDecl::new::<RecordingDone>(
        "RecordingDone",
        Kind::Action,
        "Marks the recording run (plate, seed) finished in the dataset's runs.jsonl: a resumed collection skips it, and an unfinished one is recorded again from the start without duplicates.",
    )
    .port(PortDecl::input("dataset", Type::String, "dataset directory, as RecordSample's"))
    .port(PortDecl::input("plate", Type::String, "the run's plate (or $VAR)"))
    .port(PortDecl::input("seed", Type::String, "the run's seed (or $VAR)"))
    .port(PortDecl::output("records", Type::Int, "records the run wrote"))
}

/// Marks the recording run (`plate`, `seed`) finished, so a resumed collection skips it.
pub struct RecordingDone {
    writer: SharedWriter,
    /// Why there is no run to mark (plate or seed not given), reported when ticked.
    unnamed: Option<String>,
}

impl RecordingDone {
    const DATASET: u32 = 0;
    const PLATE: u32 = 1;
    const SEED: u32 = 2;
    const RECORDS: u32 = 3;
}

impl NodeImpl for RecordingDone {
    fn create(init: &Init) -> Result<Self, String> {
        let (plate, seed) = (meta(init, Self::PLATE), meta(init, Self::SEED));
        // A tree must load to be validated, so an unnamed run fails when it ends, not here.
        let unnamed = (plate.is_none() || seed.is_none()).then(|| format!(
            "no run to mark finished: ports `plate` and `seed` must both be given (plate: {}, seed: {}; a `$VAR` is read from the environment, which `tines collect` sets)",
            init.literal_str(Self::PLATE).unwrap_or_else(|| "not given".into()),
            init.literal_str(Self::SEED).unwrap_or_else(|| "not given".into()),
        ));
        let (writer, _) = node_writer(init, Self::DATASET, plate.as_deref(), seed.as_deref())?;
        Ok(RecordingDone { writer, unnamed })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(why) = &self.unnamed {
            return ctx.fail(why);
        }
        let done = lock_writer(&self.writer).finish_run();
        match done {
            Ok(d) => {
                tracing::info!(plate = %d.plate, seed = %d.seed, records = d.records, "recording run finished");
                let _ = ctx.set(Self::RECORDS, d.records as i64);
                Status::Success
            }
            Err(e) => ctx.fail(format!("cannot mark the run finished: {e}")),
        }
    }
}
