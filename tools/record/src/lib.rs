//! # tines-record
//!
//! The run record: one JSON-lines file per run, versioned and append-only, holding the
//! tree (stable node ids, names, SubTree structure), every status transition, halt and
//! blackboard write, and every plugin or `Log` event with its fields. `tines eval`,
//! `tines inspect` and the trace files (JSON lines, Chrome; [`traces`]) derive from
//! it; `tines view` draws it, live from a running process or replayed from a file.
//! The format is documented in `docs/run-record.md`.
//!
//! Cost on the tick: the recorder is an engine [`tines_engine::Observer`]; it appends
//! to a buffer while a tick runs and writes the tick's lines in one `write` at its end.
//! A live view gets the same lines through a bounded channel it can never block.

pub mod format;
pub mod read;
pub mod recorder;
pub mod traces;
pub mod view;

pub use format::{NodeDef, Record, SlotDef, FORMAT, VERSION};
pub use read::{read, RunRecord};
pub use recorder::{RecordOptions, Recorder};
