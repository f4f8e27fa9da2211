//! The `tines` command line as a library: the argument definitions, the generic
//! commands, logging and signals, shared by the `tines` executable and by the external
//! executables that provide the feeding-specific commands (`tines-eval`: `eval`,
//! `collect`, `inspect`), which `tines` runs as git and cargo run theirs.

pub mod args;
mod bench;
pub mod commands;
pub mod external;
mod formats;
pub mod logging;
pub mod signals;

/// The argument parser, for the external executables' own matches.
pub use clap;
