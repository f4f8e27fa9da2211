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
use tines_engine::run::RunOutcome;

use crate::session;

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
    /// `(i, n)`, 1-based: only the runs whose place in the (seed, plate) order is `i - 1`
    /// modulo `n` (a Slurm array task's share; see [`merge`]).
    pub shard: Option<(usize, usize)>,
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
    let (session, mut loaded) = session::open(&o.config, &o.plugin_path, overrides, &o.tree)?;
    let ro = session::run_options(o.rate_hz, o.max_ticks, stop);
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
    check_identity(&dataset, &identity(o, &plates)?)?;
    let stop = o.stop.clone().unwrap_or_default();
    let mut rep = CollectReport::default();
    let mut place = 0usize;
    // The tree reads its run from the environment; runs are one after another, so one
    // value at a time is set.
    std::env::set_var("TINES_DATASET", &dataset);
    'runs: for &seed in &o.seeds {
        for plate in &plates {
            if stop.load(Ordering::SeqCst) {
                rep.interrupted = true;
                break 'runs;
            }
            let mine = o.shard.is_none_or(|s| crate::eval::in_shard(place, s));
            place += 1;
            if !mine {
                continue;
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

/// `collect.json`: what makes two recordings the same collection (tree, plates and config
/// by content, seeds, every setting), so a resumed collection and a merge never mix two.
pub const IDENTITY: &str = "collect.json";

fn sha(p: &Path) -> Result<String, String> {
    tines_host::discovery::sha256_hex(p).map_err(|e| format!("{}: {e}", p.display()))
}

/// The collection's identity, key by key (independent of where the files lie and of the
/// shard).
pub fn identity(
    o: &CollectOptions,
    plates: &[PathBuf],
) -> Result<std::collections::BTreeMap<String, String>, String> {
    let mut m = std::collections::BTreeMap::new();
    m.insert("tree".into(), sha(&o.tree)?);
    for f in crate::sweep::named_files(&o.tree) {
        m.insert(format!("tree > {}", f.0), sha(&f.1)?);
    }
    m.insert(
        "plates".into(),
        plates.iter().map(|p| stem(p)).collect::<Vec<_>>().join(","),
    );
    for p in plates {
        m.insert(format!("plate {}", stem(p)), sha(p)?);
    }
    m.insert(
        "seeds".into(),
        o.seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(","),
    );
    if let Some(c) = &o.config {
        m.insert("config".into(), sha(c)?);
        for f in crate::sweep::named_files(c) {
            m.insert(format!("config > {}", f.0), sha(&f.1)?);
        }
    }
    for (k, v) in &o.overrides {
        m.insert(format!("--set {k}"), v.clone());
    }
    m.insert("rate_hz".into(), o.rate_hz.to_string());
    if let Some(t) = o.max_ticks {
        m.insert("max_ticks".into(), t.to_string());
    }
    Ok(m)
}

fn read_identity(dir: &Path) -> Result<Option<std::collections::BTreeMap<String, String>>, String> {
    match std::fs::read_to_string(dir.join(IDENTITY)) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| format!("{}: {e}", dir.join(IDENTITY).display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: {e}", dir.join(IDENTITY).display())),
    }
}

/// Writes the identity into a new dataset; refuses a dataset of another collection.
fn check_identity(
    dataset: &Path,
    want: &std::collections::BTreeMap<String, String>,
) -> Result<(), String> {
    match read_identity(dataset)? {
        Some(have) => {
            // More seeds or plates extend a dataset (collect 0-29, then 30-59), and a run
            // may be redone with other settings (a sensor that died is replaced); what
            // must match is the tree, the config and its files, and a plate recorded
            // before must be the same plate. Shards merge only if recorded identically.
            let keep = |m: &std::collections::BTreeMap<String, String>,
                        other: &std::collections::BTreeMap<String, String>| {
                m.iter()
                    .filter(|(k, _)| {
                        !matches!(k.as_str(), "seeds" | "plates")
                            && !k.starts_with("--set ")
                            && (!k.starts_with("plate ") || other.contains_key(k.as_str()))
                    })
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect::<std::collections::BTreeMap<String, String>>()
            };
            let diff = crate::sweep::differences(
                "the dataset",
                &keep(&have, want),
                "this collection",
                &keep(want, &have),
            );
            if diff.is_empty() {
                Ok(())
            } else {
                Err(format!(
                    "{} holds another collection; refusing to mix them (choose another --dataset):\n  {}",
                    dataset.display(),
                    diff.join("\n  ")
                ))
            }
        }
        None => {
            let text = serde_json::to_string_pretty(want).map_err(|e| e.to_string())?;
            let tmp = dataset.join(".collect.json.tmp");
            std::fs::write(&tmp, text)
                .and_then(|_| std::fs::rename(&tmp, dataset.join(IDENTITY)))
                .map_err(|e| format!("cannot write {}: {e}", dataset.join(IDENTITY).display()))
        }
    }
}

/// What a merge of recording shards did.
#[derive(Debug, Default)]
pub struct MergedDataset {
    pub runs: usize,
    pub records: usize,
    /// Runs of the collection that no part has finished: (plate, seed).
    pub missing: Vec<(String, String)>,
}

/// Merges the parts of one collection (shards recorded apart) into `out` in the paper's
/// layout, renumbered per split in the collection's own (seed, plate) order, so the result
/// is the dataset one unsharded `tines collect` would have written: only finished runs, each
/// once (a run finished in two parts is refused), parts of another collection refused.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<MergedDataset, String> {
    let mut ident: Option<(PathBuf, std::collections::BTreeMap<String, String>)> = None;
    for p in parts {
        let id = read_identity(p)?.ok_or_else(|| {
            format!(
                "{} has no {IDENTITY}; it was not recorded by `tines collect`",
                p.display()
            )
        })?;
        if let Some((p0, id0)) = &ident {
            let diff = crate::sweep::differences(
                &p0.display().to_string(),
                id0,
                &p.display().to_string(),
                &id,
            );
            if !diff.is_empty() {
                return Err(format!(
                    "collect merge: {} and {} are not parts of the same collection:\n  {}",
                    p0.display(),
                    p.display(),
                    diff.join("\n  ")
                ));
            }
        } else {
            ident = Some((p.clone(), id));
        }
    }
    let Some((_, id)) = ident else {
        return Err("collect merge: give the part folders to merge".into());
    };
    if out.join(crate::collect::MANIFEST_FILE).exists() || out.join("runs.jsonl").exists() {
        return Err(format!(
            "{} already holds a dataset; merge into a new folder",
            out.display()
        ));
    }
    // The collection's run order: seeds outer, plates inner, as `run` records them.
    let plates: Vec<&str> = id.get("plates").map_or(vec![], |s| s.split(',').collect());
    let seeds: Vec<&str> = id.get("seeds").map_or(vec![], |s| s.split(',').collect());
    // (plate, seed) -> (part, its runs.jsonl line)
    let mut owner: std::collections::HashMap<(String, String), (usize, String)> =
        std::collections::HashMap::new();
    for (k, p) in parts.iter().enumerate() {
        let text = std::fs::read_to_string(p.join("runs.jsonl")).unwrap_or_default();
        let complete = text.rfind('\n').map(|i| i + 1).unwrap_or(0);
        for line in text[..complete].lines() {
            let Ok(r) = serde_json::from_str::<RunDone>(line) else {
                continue;
            };
            let key = (r.plate.clone(), r.seed.clone());
            if let Some((j, _)) = owner.get(&key) {
                return Err(format!(
                    "collect merge: run {} seed {} is finished in both {} and {}; each run belongs to one part",
                    r.plate,
                    r.seed,
                    parts[*j].display(),
                    p.display()
                ));
            }
            owner.insert(key, (k, line.to_owned()));
        }
    }
    // Each part's complete manifest lines, by run.
    let mut lines: Vec<std::collections::HashMap<(String, String), Vec<String>>> = Vec::new();
    for p in parts {
        let text = std::fs::read_to_string(p.join(MANIFEST_FILE)).unwrap_or_default();
        let complete = text.rfind('\n').map(|i| i + 1).unwrap_or(0);
        let mut by_run: std::collections::HashMap<(String, String), Vec<String>> =
            std::collections::HashMap::new();
        for line in text[..complete].lines() {
            let v: serde_json::Value = serde_json::from_str(line)
                .map_err(|e| format!("{}: a manifest line is not JSON: {e}", p.display()))?;
            let key = (
                v["plate"].as_str().unwrap_or("").to_owned(),
                v["seed"].as_str().unwrap_or("").to_owned(),
            );
            by_run.entry(key).or_default().push(line.to_owned());
        }
        lines.push(by_run);
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut next: std::collections::HashMap<String, u64> = std::collections::HashMap::new();
    let mut manifest = String::new();
    let mut runs = String::new();
    let mut rep = MergedDataset::default();
    for seed in &seeds {
        for plate in &plates {
            let key = (plate.to_string(), seed.to_string());
            let Some((k, run_line)) = owner.get(&key) else {
                rep.missing.push(key);
                continue;
            };
            for line in lines[*k].get(&key).map(Vec::as_slice).unwrap_or(&[]) {
                let v: serde_json::Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
                let split = v["split"].as_str().unwrap_or("train").to_owned();
                let old = v["index"].as_u64().ok_or("a manifest line has no index")?;
                let n = next.entry(split.clone()).or_insert(0);
                for (sub, ext) in [("images", "jpg"), ("force", "npy"), ("labels", "npy")] {
                    let from = parts[*k]
                        .join(&split)
                        .join(sub)
                        .join(format!("{old:05}.{ext}"));
                    let dir = out.join(&split).join(sub);
                    std::fs::create_dir_all(&dir)
                        .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
                    std::fs::copy(&from, dir.join(format!("{n:05}.{ext}")))
                        .map_err(|e| format!("cannot copy {}: {e}", from.display()))?;
                }
                // Only the index changes: the rest of the line is kept as written, to the
                // last digit.
                let at = format!("\"index\":{old}");
                if !line.contains(&at) {
                    return Err(format!(
                        "a manifest line of {} has no `{at}`",
                        parts[*k].display()
                    ));
                }
                manifest.push_str(&line.replacen(&at, &format!("\"index\":{n}"), 1));
                manifest.push('\n');
                *n += 1;
                rep.records += 1;
            }
            runs.push_str(run_line);
            runs.push('\n');
            rep.runs += 1;
        }
    }
    let write = |name: &str, text: &str| {
        let tmp = out.join(format!(".{name}.tmp"));
        std::fs::write(&tmp, text)
            .and_then(|_| std::fs::rename(&tmp, out.join(name)))
            .map_err(|e| format!("cannot write {}: {e}", out.join(name).display()))
    };
    write(MANIFEST_FILE, &manifest)?;
    write("runs.jsonl", &runs)?;
    write(
        IDENTITY,
        &serde_json::to_string_pretty(&id).map_err(|e| e.to_string())?,
    )?;
    Ok(rep)
}

/// The dataset's manifest (the skills' `manifest.jsonl`).
pub const MANIFEST_FILE: &str = "manifest.jsonl";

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
