//! The session one simulated run opens, as `eval` and `collect` both open it: the config,
//! plugin path and overrides, the tree file compiled (its read errors as text), and run
//! options on simulated time that a stop flag can end.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use tines_engine::run::RunOptions;
use tines_engine::{Loaded, TreeSource};
use tines_host::{Session, SessionOptions};

/// Opens a session for `tree` and compiles it. Drop the loaded tree before the session:
/// nodes go before the services they use.
pub(crate) fn open(
    config: &Option<PathBuf>,
    plugin_path: &[PathBuf],
    overrides: Vec<(String, String)>,
    tree: &Path,
) -> Result<(Session, Loaded), String> {
    let so = SessionOptions {
        config: config.clone(),
        plugin_path: plugin_path.to_vec(),
        extra_plugins: vec![],
        overrides,
    };
    let source = TreeSource::read(tree);
    if !source.read_errors().is_empty() {
        return Err(source
            .read_errors()
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join("\n"));
    }
    let session = Session::open(&so, Some(&source)).map_err(|e| e.to_string())?;
    let loaded = session.compile(source).map_err(|e| e.to_string())?;
    Ok((session, loaded))
}

/// A run at `rate_hz` on simulated time, at most `max_ticks`, until `stop` is set.
pub(crate) fn run_options(
    rate_hz: f64,
    max_ticks: Option<u64>,
    stop: &Arc<AtomicBool>,
) -> RunOptions {
    RunOptions {
        rate_hz,
        max_ticks,
        simulated_time: true,
        stop: Some(stop.clone()),
        ..RunOptions::default()
    }
}
