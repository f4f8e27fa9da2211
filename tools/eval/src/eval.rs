//! Running an eval: the job list (tree × plate × seed), shards, workers, progress, resume,
//! and merging shard outputs.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tines_engine::run::RunOutcome;
use tines_engine::TreeSource;
use tines_host::{Session, SessionOptions};
use tracing_subscriber::layer::SubscriberExt;

use crate::results::{self, Appender, JobResult};
use crate::session;
use crate::sim_record::{self, Summary};
use crate::sweep;
use crate::trace;

/// What to evaluate.
#[derive(Clone, Debug, Default)]
pub struct EvalOptions {
    pub trees: Vec<PathBuf>,
    /// Plate files (a folder given on the command line is expanded by [`plate_files`]).
    pub plates: Vec<PathBuf>,
    /// Seeds 0..seeds.
    pub seeds: u64,
    pub jobs: usize,
    pub config: Option<PathBuf>,
    pub plugin_path: Vec<PathBuf>,
    /// Further config overrides (`--set`, config flags).
    pub overrides: Vec<(String, String)>,
    pub out: PathBuf,
    pub resume: bool,
    /// `(i, n)`, 1-based: run the jobs whose index is i-1 modulo n.
    pub shard: Option<(usize, usize)>,
    pub max_ticks: Option<u64>,
    pub rate_hz: f64,
    /// Stop after starting this many jobs (what an interruption leaves behind; tests).
    pub max_jobs: Option<usize>,
    pub progress: bool,
    pub bench: bool,
    /// Each job's `trace.jsonl` also holds a line per node tick (its span with the node's
    /// path, status and busy time), as `tines run --trace-json` writes; off, it holds the
    /// log events and tick spans only. The run record has every node tick either way.
    pub trace_nodes: bool,
    /// Set (e.g. by Ctrl-C) to halt running jobs and stop; halted jobs are not recorded.
    pub stop: Option<Arc<AtomicBool>>,
    /// The node names and entries each job's attempt timeline is read from.
    pub anchors: trace::Anchors,
}

/// One tree × plate × seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub index: usize,
    pub method: String,
    pub tree: PathBuf,
    pub plate: String,
    pub plate_file: PathBuf,
    pub seed: u64,
}

impl Job {
    pub fn key(&self) -> String {
        format!("{}/{}/{}", self.method, self.plate, self.seed)
    }
    /// The job's folder under the output folder.
    pub fn dir(&self) -> String {
        format!("jobs/{}/{}-s{}", self.plate, self.method, self.seed)
    }
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// `--plates`: files, folders (every `*.yaml` in them, sorted), comma-separated.
pub fn plate_files(arg: &str) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for part in arg.split(',').filter(|s| !s.is_empty()) {
        let p = PathBuf::from(part);
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(&p)
                .map_err(|e| format!("cannot read {}: {e}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "yaml" || x == "yml"))
                .collect();
            v.sort();
            out.extend(v);
        } else if p.is_file() {
            out.push(p);
        } else {
            return Err(format!("no plate file or folder {}", p.display()));
        }
    }
    Ok(out)
}

/// The full job list, in its fixed order: tree, then plate, then seed.
pub fn job_list(o: &EvalOptions) -> Result<Vec<Job>, String> {
    let mut jobs = Vec::new();
    let mut methods: Vec<String> = Vec::new();
    for t in &o.trees {
        let m = stem(t);
        if methods.contains(&m) {
            return Err(format!(
                "two trees are named `{m}`; methods are named by file stem"
            ));
        }
        methods.push(m.clone());
        let mut plates: Vec<String> = Vec::new();
        for p in &o.plates {
            let pn = stem(p);
            if plates.contains(&pn) {
                return Err(format!("two plate files are named `{pn}`"));
            }
            plates.push(pn.clone());
            let abs = p
                .canonicalize()
                .map_err(|e| format!("{}: {e}", p.display()))?;
            for seed in 0..o.seeds {
                jobs.push(Job {
                    index: jobs.len(),
                    method: m.clone(),
                    tree: t.clone(),
                    plate: pn.clone(),
                    plate_file: abs.clone(),
                    seed,
                });
            }
        }
    }
    Ok(jobs)
}

/// `i/n` (1-based).
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard: expected i/n with 1 <= i <= n, got `{s}`");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Whether the job at `index` belongs to shard `(i, n)` (1-based): every `n`th from `i - 1`.
pub fn in_shard(index: usize, (i, n): (usize, usize)) -> bool {
    index % n == i - 1
}

/// The jobs of shard `(i, n)`: disjoint, and together the whole list.
pub fn shard(jobs: Vec<Job>, s: Option<(usize, usize)>) -> Vec<Job> {
    match s {
        None => jobs,
        Some(s) => jobs.into_iter().filter(|j| in_shard(j.index, s)).collect(),
    }
}

/// Each job's run record, in its folder (RUN_RECORD), and the outcome's name in it.
pub use tines_cli::commands::{outcome_name, RUN_RECORD};

enum Done {
    Finished(Box<JobResult>),
    Interrupted,
    Error(String),
}

/// Runs one job on the calling thread: its own session, world, trace and record.
fn run_job(o: &EvalOptions, job: &Job, stop: &Arc<AtomicBool>) -> Done {
    let dir = o.out.join(job.dir());
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return Done::Error(format!("cannot create {}: {e}", dir.display()));
    }
    let dir = dir.canonicalize().unwrap_or(dir);
    let record = dir.join("record.jsonl");
    let trace_path = dir.join("trace.jsonl");
    // The JSON-lines trace derives from the run record as it is written.
    let traces = match tines_record::traces::TraceFiles::create(Some(&trace_path), None) {
        // A line per node result was 94% of a job's trace (34 MB a plate) and a fifth of
        // an eval's CPU; the run record beside it keeps every transition.
        Ok(t) if o.trace_nodes => t,
        Ok(t) => t.without_node_lines(),
        Err(e) => return Done::Error(e),
    };
    let run_record = dir.join(RUN_RECORD);
    let record_events = tines_record::recorder::RecordLayer::unbound();
    let start = Instant::now();
    let outcome = tracing::subscriber::with_default(
        tracing_subscriber::registry().with(record_events.clone().filtered()),
        || -> Result<_, String> {
            let mut overrides = o.overrides.clone();
            overrides.extend(sim_record::job_overrides(
                &job.plate_file,
                job.seed,
                &record,
            ));
            let (session, mut loaded) =
                session::open(&o.config, &o.plugin_path, overrides, &job.tree)?;
            let ro = session::run_options(o.rate_hz, o.max_ticks, stop);
            let recorder = tines_record::Recorder::create(
                Some(&run_record),
                &loaded.tree,
                &loaded.outline,
                &tines_record::RecordOptions {
                    tree_file: job.tree.display().to_string(),
                    rate_hz: o.rate_hz,
                    simulated_time: true,
                    ..Default::default()
                },
            )?;
            record_events.bind(&recorder);
            recorder.attach_traces(traces);
            loaded.tree.set_observer(Some(recorder.observer()));
            let report = session.run(&mut loaded.tree, &ro)?;
            recorder.finish(&outcome_name(&report.outcome), report.ticks, report.clock)?;
            // Nodes go before the services they use; the world flushes its record on drop.
            drop(loaded);
            drop(session);
            Ok(report)
        },
    );
    let report = match outcome {
        Ok(r) => r,
        Err(e) => return Done::Error(format!("{} ({}): {e}", job.key(), job.tree.display())),
    };
    let status = match report.outcome {
        RunOutcome::Finished(s) => s.as_str().to_string(),
        RunOutcome::TickLimit { .. } => "TICK_LIMIT".into(),
        RunOutcome::Interrupted { .. } => return Done::Interrupted,
    };
    let attempts = sim_record::read_record(&record);
    let items = match sim_record::job_items(&job.plate_file, &o.overrides) {
        Ok(n) => n,
        Err(e) => return Done::Error(format!("{}: {e}", job.key())),
    };
    let summary = Summary::of(&attempts, items).with_plate(
        &attempts,
        &sim_record::read_plate_record(&record),
        &status,
    );
    if summary.success_with_food_left > 0 {
        eprintln!(
            "warning: {} ended SUCCESS with {} item(s) still on the plate",
            job.key(),
            summary.left_on_plate
        );
    }
    if let Ok(rec) = tines_record::read(&run_record) {
        let ts = trace::from_record(&rec, &o.anchors);
        if let Ok(j) = serde_json::to_string(&ts) {
            let _ = std::fs::write(dir.join("summary.json"), j);
        }
    }
    Done::Finished(Box::new(JobResult {
        job: job.key(),
        index: job.index,
        method: job.method.clone(),
        tree: job.tree.display().to_string(),
        plate: job.plate.clone(),
        seed: job.seed,
        status,
        ticks: report.ticks,
        sim_s: report.clock.as_secs_f64(),
        wall_s: start.elapsed().as_secs_f64(),
        dir: job.dir(),
        summary,
    }))
}

fn fmt_secs(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, (s % 3600) / 60)
    } else {
        format!("{}m{:02}s", s / 60, s % 60)
    }
}

/// The progress line: bar, counts, rate, ETA.
pub fn progress_line(done: usize, total: usize, elapsed: f64, done_now: usize) -> String {
    let width = 30;
    let filled = (done * width).checked_div(total).unwrap_or(width);
    let eta = if done_now == 0 {
        "?".to_string()
    } else {
        fmt_secs(elapsed / done_now as f64 * (total - done) as f64)
    };
    let rate = if elapsed > 0.0 {
        done_now as f64 / elapsed * 60.0
    } else {
        0.0
    };
    format!(
        "[{}{}] {done}/{total} jobs  {rate:.1}/min  elapsed {}  ETA {eta}",
        "#".repeat(filled),
        "-".repeat(width - filled),
        fmt_secs(elapsed)
    )
}

/// What an eval did.
#[derive(Debug, Default)]
pub struct EvalReport {
    pub ran: usize,
    pub skipped: usize,
    pub remaining: usize,
    pub wall: Duration,
    pub errors: Vec<String>,
    pub interrupted: bool,
}

/// Runs the eval (or its shard), streaming results to `out`.
pub fn run(o: &EvalOptions) -> Result<EvalReport, String> {
    let all = job_list(o)?;
    let n_jobs = all.len();
    let mine = shard(all, o.shard);
    std::fs::create_dir_all(&o.out)
        .map_err(|e| format!("cannot create {}: {e}", o.out.display()))?;
    let done = results::read(&o.out);
    if !done.is_empty() && !o.resume {
        return Err(format!(
            "{} already holds {} results; pass --resume to continue it, or choose another --out",
            o.out.display(),
            done.len()
        ));
    }
    // The sweep manifest: written when the sweep starts, checked key by key on resume.
    let manifest = sweep::of(o, n_jobs)?;
    match sweep::read(&o.out)? {
        Some(old) if o.resume || !done.is_empty() => {
            let mut diff =
                sweep::differences("the folder", &old.sweep, "this run", &manifest.sweep);
            if old.shard != manifest.shard {
                diff.push(format!(
                    "shard: {} in the folder, {} in this run",
                    old.shard.as_deref().unwrap_or("none"),
                    manifest.shard.as_deref().unwrap_or("none")
                ));
            }
            if !diff.is_empty() {
                return Err(format!(
                    "--resume: {} holds a different sweep; refusing to mix them (choose another --out, or run the same sweep):\n  {}",
                    o.out.display(),
                    diff.join("\n  ")
                ));
            }
        }
        None if !done.is_empty() => {
            return Err(format!(
                "--resume: {} holds {} results but no sweep manifest ({}), so it cannot be checked to be the same sweep; choose another --out",
                o.out.display(),
                done.len(),
                sweep::MANIFEST
            ));
        }
        _ => sweep::write(&o.out, &manifest)?,
    }
    let keys: std::collections::HashSet<String> = done.iter().map(|r| r.job.clone()).collect();
    let mut todo: Vec<Job> = mine
        .iter()
        .filter(|j| !keys.contains(&j.key()))
        .cloned()
        .collect();
    let total = mine.len();
    let mut rep = EvalReport {
        skipped: total - todo.len(),
        ..Default::default()
    };
    if let Some(m) = o.max_jobs {
        todo.truncate(m);
    }
    let mut appender = Appender::open(&o.out)?;
    let stop = o.stop.clone().unwrap_or_default();
    let workers = o.jobs.max(1).min(todo.len().max(1));
    let (job_tx, job_rx) = crossbeam_channel::unbounded::<Job>();
    let (res_tx, res_rx) = crossbeam_channel::unbounded::<(Job, Done)>();
    let n_todo = todo.len();
    for j in todo {
        let _ = job_tx.send(j);
    }
    drop(job_tx);
    // Keeps the plugins the trees name loaded for the whole eval: each job's session
    // unloaded them when it ended and the next job loaded them again, ONNX Runtime and
    // every model's session included (their process-wide caches live in the plugins).
    // Unstarted: no service is created. A tree that does not load here fails in its
    // own jobs, with their messages.
    let _plugins: Vec<Session> = o
        .trees
        .iter()
        .filter_map(|t| {
            let so = SessionOptions {
                config: o.config.clone(),
                plugin_path: o.plugin_path.clone(),
                extra_plugins: vec![],
                overrides: o.overrides.clone(),
            };
            Session::open_unstarted(&so, Some(&TreeSource::read(t))).ok()
        })
        .collect();
    let start = Instant::now();
    let tty = std::io::stderr().is_terminal();
    std::thread::scope(|s| -> Result<(), String> {
        for w in 0..workers {
            let (rx, tx, stop) = (job_rx.clone(), res_tx.clone(), stop.clone());
            std::thread::Builder::new()
                .name(format!("eval-{w}"))
                .spawn_scoped(s, move || {
                    while let Ok(j) = rx.recv() {
                        if stop.load(Ordering::SeqCst) {
                            break;
                        }
                        let d = run_job(o, &j, &stop);
                        if tx.send((j, d)).is_err() {
                            break;
                        }
                    }
                })
                .map_err(|e| format!("cannot start a worker: {e}"))?;
        }
        drop(res_tx);
        let mut last_print = Instant::now();
        let mut show = |ran: usize, force: bool| {
            if !o.progress {
                return;
            }
            let line = progress_line(rep.skipped + ran, total, start.elapsed().as_secs_f64(), ran);
            if tty {
                eprint!("\r\x1b[K{line}");
                let _ = std::io::stderr().flush();
            } else if force || last_print.elapsed() > Duration::from_secs(10) {
                eprintln!("{line}");
                last_print = Instant::now();
            }
        };
        show(0, true);
        loop {
            match res_rx.recv_timeout(Duration::from_millis(500)) {
                Ok((_job, d)) => {
                    match d {
                        Done::Finished(r) => {
                            appender.append(&r)?;
                            rep.ran += 1;
                        }
                        Done::Interrupted => rep.interrupted = true,
                        Done::Error(e) => {
                            // A job that cannot load will not load for the next one either.
                            rep.errors.push(e);
                            stop.store(true, Ordering::SeqCst);
                        }
                    }
                    show(rep.ran, rep.ran == n_todo);
                }
                Err(crossbeam_channel::RecvTimeoutError::Timeout) => show(rep.ran, false),
                Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break,
            }
        }
        Ok(())
    })?;
    if o.progress && tty {
        eprintln!();
    }
    rep.wall = start.elapsed();
    rep.interrupted |= stop.load(Ordering::SeqCst) && rep.errors.is_empty();
    rep.remaining = total - rep.skipped - rep.ran;
    if o.bench && rep.ran > 0 {
        let w = rep.wall.as_secs_f64();
        let mine: Vec<JobResult> = results::read(&o.out)
            .into_iter()
            .filter(|r| mine.iter().any(|j| j.key() == r.job))
            .collect();
        let per_job: f64 = mine.iter().map(|r| r.wall_s).sum::<f64>() / mine.len().max(1) as f64;
        let sim: f64 = mine.iter().map(|r| r.sim_s).sum::<f64>() / mine.len().max(1) as f64;
        println!(
            "bench: {} plates in {w:.1} s wall with {workers} worker(s): {:.2} s per plate, {:.2} plates/min (each plate {per_job:.2} s wall for {sim:.0} s simulated)",
            rep.ran,
            w / rep.ran as f64,
            rep.ran as f64 / w * 60.0
        );
    }
    Ok(rep)
}

fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let t = to.join(e.file_name());
        if e.file_type()?.is_dir() {
            copy_dir(&e.path(), &t)?;
        } else {
            std::fs::copy(e.path(), t)?;
        }
    }
    Ok(())
}

/// What a merge did.
#[derive(Debug)]
pub struct Merged {
    pub results: Vec<JobResult>,
    /// Jobs of the sweep that no shard holds.
    pub missing: usize,
}

/// Combines shard outputs into `out`: each job once (the first folder that has it), job
/// folders copied, results in job-list order. Every folder must hold the same sweep
/// (its manifest, shards aside); the first difference found is named key by key.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged, String> {
    let mut manifests = Vec::new();
    for d in dirs {
        let m = sweep::read(d)?.ok_or_else(|| {
            format!(
                "{} has no sweep manifest ({}); cannot check that it belongs to the same sweep",
                d.display(),
                sweep::MANIFEST
            )
        })?;
        if let Some((d0, m0)) = manifests
            .first()
            .map(|(d, m): &(&PathBuf, sweep::Manifest)| (*d, m))
        {
            let diff = sweep::differences(
                &d0.display().to_string(),
                &m0.sweep,
                &d.display().to_string(),
                &m.sweep,
            );
            if !diff.is_empty() {
                return Err(format!(
                    "eval merge: {} and {} are not shards of the same sweep:\n  {}",
                    d0.display(),
                    d.display(),
                    diff.join("\n  ")
                ));
            }
        }
        manifests.push((d, m));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let out_c = out.canonicalize().map_err(|e| e.to_string())?;
    if !results::read(out).is_empty() {
        return Err(format!(
            "{} already holds results; merge into an empty folder",
            out.display()
        ));
    }
    let mut all: Vec<JobResult> = Vec::new();
    for d in dirs {
        if d.canonicalize().ok().as_ref() == Some(&out_c) {
            return Err(format!("{} is both an input and the output", d.display()));
        }
        let rs = results::read(d);
        if rs.is_empty() && !d.join(results::RESULTS).exists() {
            return Err(format!("{} has no {}", d.display(), results::RESULTS));
        }
        for r in rs {
            if all.iter().any(|a| a.job == r.job) {
                continue;
            }
            let src = d.join(&r.dir);
            if src.is_dir() {
                copy_dir(&src, &out.join(&r.dir))
                    .map_err(|e| format!("cannot copy {}: {e}", src.display()))?;
            }
            all.push(r);
        }
    }
    all.sort_by_key(|r| r.index);
    let mut a = Appender::open(out)?;
    for r in &all {
        a.append(r)?;
    }
    let mut m = manifests
        .first()
        .map(|(_, m)| m.clone())
        .ok_or("eval merge: give the shard folders to merge")?;
    let expected: usize = m
        .sweep
        .get("jobs")
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    m.shard = None;
    m.merged_from = dirs.iter().map(|d| d.display().to_string()).collect();
    sweep::write(out, &m)?;
    Ok(Merged {
        missing: expected.saturating_sub(all.len()),
        results: all,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_job_list() {
        let jobs: Vec<Job> = (0..11)
            .map(|i| Job {
                index: i,
                method: "m".into(),
                tree: "t".into(),
                plate: "p".into(),
                plate_file: "p".into(),
                seed: i as u64,
            })
            .collect();
        let mut seen: Vec<usize> = Vec::new();
        for i in 1..=3 {
            seen.extend(shard(jobs.clone(), Some((i, 3))).iter().map(|j| j.index));
        }
        seen.sort();
        assert_eq!(seen, (0..11).collect::<Vec<_>>());
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        assert!(
            parse_shard("0/3").is_err() && parse_shard("4/3").is_err() && parse_shard("x").is_err()
        );
    }

    #[test]
    fn progress_line_has_eta() {
        let l = progress_line(5, 10, 50.0, 5);
        assert!(l.contains("5/10 jobs") && l.contains("ETA 0m50s"), "{l}");
        assert!(progress_line(0, 10, 0.0, 0).contains("ETA ?"));
    }
}
