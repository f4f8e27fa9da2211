//! # tines-eval
//!
//! Evaluation of bite-acquisition trees in the simulated cell, and inspection of runs:
//!
//! - [`eval`]: the job list (tree × plate × seed), one session and world per job on its
//!   own worker thread, results streamed to disk (resumable, shardable, mergeable);
//! - [`collect`]: `tines collect`, recording a dataset run by run, resumable;
//! - [`sweep`]: the sweep manifest that `--resume` and `eval merge` check;
//! - [`tables`]: the paper's Table 1, Wilson intervals, failure modes;
//! - [`report`]: a self-contained HTML report with SVG plots (plotters);
//! - [`inspect`]: a run's trace as a per-attempt timeline, node statistics, the tree
//!   with success/failure counts, and Chrome/Perfetto export.
//!
//! What is known of the simulated world's record lives in [`sim_record`] alone.

pub mod collect;
pub mod eval;
pub mod inspect;
pub mod report;
pub mod results;
mod session;
pub mod sim_record;
pub mod slurm;
pub mod stats;
pub mod sweep;
pub mod tables;
pub mod trace;
