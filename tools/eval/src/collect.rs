//! `tines collect`: records a dataset by running a recording tree (trees/collect.yaml) once
//! per (plate, seed), in this process, one run after another.
//!
//! Why a command and not a shell loop: a loop over `tines run` cannot tell a run that was
//! killed from one that finished, so a re-run either records everything again (duplicates)
//! or skips what it should redo; and a pipeline that filters the output hides the exit
//! status of a failed run. Here the dataset itself says which runs finished (`runs.jsonl`,
//! written by the tree's `RecordingDone`); a finished run is skipped and said so, an
//! unfinished one is recorded again from its start (RecordSample drops its partial
//! records), and a run that fails makes the collection exit non-zero, naming it.
//!
//! The tree learns its run and dataset from the environment (`TINES_PLATE`, `TINES_SEED`,
//! `TINES_DATASET`), which its `RecordSample` and `RecordingDone` ports read (`$VAR`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use serde::Deserialize;
use tines_engine::run::{RunOptions, RunOutcome};
use tines_engine::TreeSource;
use tines_host::{Session, SessionOptions};

#[derive(Clone, Debug, Default)]
pub struct CollectOptions {
    pub tree: PathBuf,
    pub plates: Vec<PathBuf>,
    pub seeds: Vec<u64>,
    /// The dataset folder (given to the tree as `TINES_DATASET`).
    pub dataset: PathBuf,
    pub config: Option<PathBuf>,
    pub plugin_path: Vec<PathBuf>,
    pub overrides: Vec<(String, String)>,
    pub rate_hz: f64,
    pub max_ticks: Option<u64>,
    /// Set (e.g. by Ctrl-C) to halt the running tree and stop.
    pub stop: Option<Arc<AtomicBool>>,
}

/// What a collection did.
#[derive(Debug, Default)]
pub struct CollectReport {
    /// Runs recorded now: (plate, seed, records).
    pub recorded: Vec<(String, u64, u64)>,
    /// Runs already finished before: (plate, seed, records).
    pub skipped: Vec<(String, u64, u64)>,
    /// Runs that failed: (plate, seed, why).
    pub failed: Vec<(String, u64, String)>,
    pub interrupted: bool,
}

impl CollectReport {
    /// The exit status: 0 when every run is recorded, 1 when one failed, 130 when
    /// interrupted.
    pub fn exit_code(&self) -> u8 {
        if self.interrupted {
            130
        } else if !self.failed.is_empty() {
            1
        } else {
            0
        }
    }
}

#[derive(Deserialize)]
struct RunDone {
    plate: String,
    seed: String,
    records: u64,
}

/// Runs `dataset` says finished (the skills' `runs.jsonl`; complete lines only).
pub fn finished_runs(dataset: &Path) -> Vec<(String, String, u64)> {
    let text = std::fs::read_to_string(dataset.join("runs.jsonl")).unwrap_or_default();
    let complete = text.rfind('\n').map(|k| k + 1).unwrap_or(0);
    text[..complete]
        .lines()
        .filter_map(|l| serde_json::from_str::<RunDone>(l).ok())
        .map(|r| (r.plate, r.seed, r.records))
        .collect()
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// `FIRST-LAST`, `N` or `a,b,c`.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let bad = || format!("--seeds: expected FIRST-LAST, N or a,b,c; got `{s}`");
    if let Some((a, b)) = s.split_once('-') {
        let (a, b): (u64, u64) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        if a > b {
            return Err(bad());
        }
        return Ok((a..=b).collect());
    }
    s.split(',')
        .map(|x| x.trim().parse::<u64>().map_err(|_| bad()))
        .collect()
}

/// One run: the tree on `plate` with `seed`, in its own session.
fn run_one(
    o: &CollectOptions,
    plate: &Path,
    seed: u64,
    stop: &Arc<AtomicBool>,
) -> Result<RunOutcome, String> {
    let mut overrides = o.overrides.clone();
    overrides.push(("plate".into(), plate.display().to_string()));
    overrides.push(("seed".into(), seed.to_string()));
    let so = SessionOptions {
        config: o.config.clone(),
        plugin_path: o.plugin_path.clone(),
        extra_plugins: vec![],
        overrides,
    };
    let source = TreeSource::read(&o.tree);
    if !source.read_errors().is_empty() {
        return Err(source
            .read_errors()
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
            .join("\n"));
    }
    let session = Session::open(&so, Some(&source)).map_err(|e| e.to_string())?;
    let mut loaded = session.compile(source).map_err(|e| e.to_string())?;
    let ro = RunOptions {
        rate_hz: o.rate_hz,
        max_ticks: o.max_ticks,
        simulated_time: true,
        stop: Some(stop.clone()),
        ..RunOptions::default()
    };
    let report = session.run(&mut loaded.tree, &ro)?;
    // Nodes (and the dataset writer they share) go before the services.
    drop(loaded);
    drop(session);
    Ok(report.outcome)
}

/// Records every (plate, seed) of `o` not yet finished in the dataset, seeds outer.
pub fn run(o: &CollectOptions) -> Result<CollectReport, String> {
    std::fs::create_dir_all(&o.dataset)
        .map_err(|e| format!("cannot create {}: {e}", o.dataset.display()))?;
    let dataset = o
        .dataset
        .canonicalize()
        .map_err(|e| format!("{}: {e}", o.dataset.display()))?;
    let plates: Vec<PathBuf> = o
        .plates
        .iter()
        .map(|p| {
            p.canonicalize()
                .map_err(|e| format!("{}: {e}", p.display()))
        })
        .collect::<Result<_, _>>()?;
    let stop = o.stop.clone().unwrap_or_default();
    let mut rep = CollectReport::default();
    // The tree reads its run from the environment; runs are one after another, so one
    // value at a time is set.
    std::env::set_var("TINES_DATASET", &dataset);
    'runs: for &seed in &o.seeds {
        for plate in &plates {
            if stop.load(Ordering::SeqCst) {
                rep.interrupted = true;
                break 'runs;
            }
            let name = stem(plate);
            let done = |d: &Path| {
                finished_runs(d)
                    .into_iter()
                    .find(|(p, s, _)| *p == name && *s == seed.to_string())
                    .map(|(_, _, n)| n)
            };
            if let Some(n) = done(&dataset) {
                eprintln!("== {name} seed {seed}: already recorded ({n} records), skipped");
                rep.skipped.push((name, seed, n));
                continue;
            }
            eprintln!("== {name} seed {seed}");
            std::env::set_var("TINES_PLATE", &name);
            std::env::set_var("TINES_SEED", seed.to_string());
            let outcome = run_one(o, plate, seed, &stop);
            let why = match outcome {
                Ok(RunOutcome::Finished(tines_engine::Status::Success)) => match done(&dataset) {
                    Some(n) => {
                        eprintln!("== {name} seed {seed}: SUCCESS, {n} records");
                        rep.recorded.push((name, seed, n));
                        continue;
                    }
                    None => {
                        "the tree succeeded but did not mark the run finished (no RecordingDone?)"
                            .to_string()
                    }
                },
                Ok(RunOutcome::Finished(s)) => format!("the tree ended {}", s.as_str()),
                Ok(RunOutcome::TickLimit { .. }) => "the tick limit was reached".to_string(),
                Ok(RunOutcome::Interrupted { .. }) => {
                    rep.interrupted = true;
                    eprintln!("== {name} seed {seed}: interrupted; it is recorded again next time");
                    break 'runs;
                }
                Err(e) => e,
            };
            eprintln!("== {name} seed {seed}: FAILED: {why}");
            rep.failed.push((name, seed, why));
        }
    }
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse() {
        assert_eq!(parse_seeds("0-3"), Ok(vec![0, 1, 2, 3]));
        assert_eq!(parse_seeds("5"), Ok(vec![5]));
        assert_eq!(parse_seeds("1,4"), Ok(vec![1, 4]));
        assert!(parse_seeds("3-1").is_err() && parse_seeds("x").is_err());
    }
}
