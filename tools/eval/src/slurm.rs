//! Sweeps on a Slurm cluster: `tines eval ... --slurm` writes the sweep's description and
//! two batch scripts into the output folder and submits them with `sbatch`, one array
//! task per shard and a merge job that runs after every task has ended
//! (`--dependency=afterany`); `tines eval status DIR` says which shards are done,
//! running, failed or missing, and re-submits only those that need it.
//!
//! The folder, on the cluster's shared file system:
//!
//! ```text
//! DIR/slurm/sweep.json          the sweep: eval arguments, shard count, jobs per shard
//! DIR/slurm/array.sbatch        one task per shard: tines eval --shard $TASK/N --resume
//! DIR/slurm/merge.sbatch        tines eval merge of every shard into DIR/merged
//! DIR/slurm/submissions.jsonl   every submission: job ids and the tasks it covered
//! DIR/slurm/logs/               each task's and each merge's output
//! DIR/shards/<i>/               shard i's results (its own folder: no two tasks write one file)
//! DIR/merged/                   the merged results, tables and report
//! ```
//!
//! A task that is preempted or killed at its time limit gets SIGTERM, which the eval
//! handles (running jobs end, results so far are kept), and a re-submitted task resumes
//! where it stopped (`--resume`, checked against the shard's sweep manifest). Nothing here
//! is in the engine: the eval tool only writes scripts and calls the scheduler's commands.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use crate::eval::{job_list, shard, EvalOptions};

pub const SLURM_DIR: &str = "slurm";
pub const SHARDS_DIR: &str = "shards";
pub const MERGED_DIR: &str = "merged";
const SWEEP: &str = "sweep.json";
const SUBMISSIONS: &str = "submissions.jsonl";

/// How a sweep is cut and submitted.
#[derive(Clone, Debug, Default)]
pub struct SlurmOptions {
    /// Array tasks (shards); at most the number of jobs.
    pub shards: usize,
    /// `KEY=VALUE` pairs written as `#SBATCH --KEY=VALUE` in both scripts (partition,
    /// time, account, qos, mem, ...). `cpus-per-task` defaults to the eval's `--jobs`.
    pub opts: Vec<(String, String)>,
    /// Print the scripts and commands, submit nothing.
    pub dry_run: bool,
    /// Submit the array held (`sbatch --hold`, released with `scontrol release`); not
    /// written into the scripts, so a re-submission runs at once.
    pub hold: bool,
}

/// `DIR/slurm/sweep.json`: what `status` and a re-submission need.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SlurmSweep {
    /// `eval` (results) or `collect` (a dataset); what the tasks run and merge.
    #[serde(default = "eval_kind")]
    pub kind: String,
    pub shards: usize,
    /// Jobs in each shard, shard 1 first.
    pub shard_jobs: Vec<usize>,
    /// The `tines` executable and the arguments every task passes to `tines eval`.
    pub tines: String,
    pub eval_args: Vec<String>,
    pub opts: Vec<(String, String)>,
}

/// One `sbatch` of the array and its merge.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Submission {
    pub array_job: String,
    pub merge_job: String,
    /// The shards (array task ids) it covered.
    pub tasks: Vec<usize>,
}

fn eval_kind() -> String {
    "eval".into()
}

fn abs(p: &Path) -> Result<PathBuf, String> {
    std::path::absolute(p).map_err(|e| format!("{}: {e}", p.display()))
}

/// Absolute paths, comma-separated (`--trees`, `--plates`).
fn abs_list(ps: &[PathBuf]) -> Result<String, String> {
    Ok(ps
        .iter()
        .map(|p| abs(p).map(|p| p.display().to_string()))
        .collect::<Result<Vec<_>, _>>()?
        .join(","))
}

/// The arguments eval and collect share: config, plugin folders, tick limit, and every
/// override as the user gave it (`--set services...=v`, or a config flag `--plate v`).
fn session_args(
    config: Option<&Path>,
    plugin_path: &[PathBuf],
    max_ticks: Option<u64>,
    overrides: &[(String, String)],
) -> Result<Vec<String>, String> {
    let mut a = Vec::new();
    if let Some(c) = config {
        a.extend(["--config".into(), abs(c)?.display().to_string()]);
    }
    for p in plugin_path {
        a.extend(["--plugin-path".into(), abs(p)?.display().to_string()]);
    }
    if let Some(m) = max_ticks {
        a.extend(["--max-ticks".into(), m.to_string()]);
    }
    for (k, v) in overrides {
        if k.starts_with("services.") {
            a.extend(["--set".into(), format!("{k}={v}")]);
        } else {
            a.extend([format!("--{k}"), v.clone()]);
        }
    }
    Ok(a)
}

/// The `tines eval` arguments that reproduce `o` (paths made absolute, so a task runs the
/// same sweep from any directory), without `--out`, `--shard` or `--resume`.
pub fn eval_args(o: &EvalOptions) -> Result<Vec<String>, String> {
    let mut a = vec![
        "--trees".into(),
        abs_list(&o.trees)?,
        "--plates".into(),
        abs_list(&o.plates)?,
        "--seeds".into(),
        o.seeds.to_string(),
        "--jobs".into(),
        o.jobs.to_string(),
        "--rate".into(),
        o.rate_hz.to_string(),
        "--no-report".into(),
    ];
    if o.trace_nodes {
        a.push("--trace-nodes".into());
    }
    a.extend(session_args(
        o.config.as_deref(),
        &o.plugin_path,
        o.max_ticks,
        &o.overrides,
    )?);
    // Each task reads its jobs' attempts by the same node names and entries.
    a.extend(o.anchors.args());
    Ok(a)
}

/// Quotes one word for bash.
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=,:+@%".contains(c))
    {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn sbatch_lines(opts: &[(String, String)], defaults: &[(&str, String)]) -> String {
    let mut map: BTreeMap<String, String> = defaults
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    for (k, v) in opts {
        map.insert(k.clone(), v.clone());
    }
    map.iter()
        .map(|(k, v)| {
            if v.is_empty() {
                format!("#SBATCH --{k}\n") // a flag: `--slurm-opt hold`
            } else {
                format!("#SBATCH --{k}={v}\n")
            }
        })
        .collect()
}

/// The array script: task `$SLURM_ARRAY_TASK_ID` runs shard `$SLURM_ARRAY_TASK_ID/N`.
pub fn array_script(dir: &Path, s: &SlurmSweep) -> String {
    let d = dir.display().to_string();
    let jobs = s
        .eval_args
        .iter()
        .position(|a| a == "--jobs")
        .and_then(|i| s.eval_args.get(i + 1).cloned())
        .unwrap_or_else(|| "1".into());
    let head = sbatch_lines(
        &s.opts,
        &[
            ("job-name", "tines-eval".into()),
            ("cpus-per-task", jobs),
            ("output", format!("{d}/{SLURM_DIR}/logs/shard-%a.out")),
            ("open-mode", "append".into()),
            ("requeue", String::new()),
        ],
    );
    let args: Vec<String> = s.eval_args.iter().map(|a| sh_quote(a)).collect();
    // eval resumes with --resume; collect always resumes by (plate, seed).
    let (verb, into) = if s.kind == "collect" {
        ("collect", "--dataset")
    } else {
        ("eval", "--resume --out")
    };
    format!(
        "#!/bin/bash\n# One shard of a tines {verb} sweep per array task (written by `tines {verb} --slurm`).\n{head}set -euo pipefail\nshard=\"$SLURM_ARRAY_TASK_ID\"\necho \"tines {verb} shard $shard/{n} on $(hostname) at $(date -Is) (job $SLURM_JOB_ID)\"\n# A re-submitted or requeued task continues where it stopped.\nexec {tines} {verb} {args} --shard \"$shard/{n}\" {into} {out}/\"$shard\"\n",
        n = s.shards,
        tines = sh_quote(&s.tines),
        args = args.join(" "),
        out = sh_quote(&format!("{d}/{SHARDS_DIR}")),
    )
}

/// The merge script: every shard folder that exists into `DIR/merged`, replaced whole.
pub fn merge_script(dir: &Path, s: &SlurmSweep) -> String {
    let d = dir.display().to_string();
    let head = sbatch_lines(
        &s.opts
            .iter()
            // The merge waits for the array anyway; holding the array is enough.
            .filter(|(k, _)| !matches!(k.as_str(), "array" | "cpus-per-task" | "hold"))
            .cloned()
            .collect::<Vec<_>>(),
        &[
            ("job-name", "tines-eval-merge".into()),
            ("cpus-per-task", "1".into()),
            ("output", format!("{d}/{SLURM_DIR}/logs/merge-%j.out")),
        ],
    );
    format!(
        "#!/bin/bash\n# Merges the shards of a tines eval sweep (written by `tines eval --slurm`); runs after every\n# array task has ended, however it ended: missing jobs are reported, and `tines eval status`\n# re-submits what failed.\n{head}set -euo pipefail\ncd {dq}\nshopt -s nullglob\nshards=({sh}/*/)\ntmp={mg}.tmp.\"$SLURM_JOB_ID\"\nrm -rf \"$tmp\"\n{tines} {verb} merge \"${{shards[@]}}\" {into} \"$tmp\"\nrm -rf {mg}\nmv \"$tmp\" {mg}\necho \"merged ${{#shards[@]}} shards into {mgd}\"\n",
        dq = sh_quote(&d),
        sh = sh_quote(&format!("{d}/{SHARDS_DIR}")),
        mg = sh_quote(&format!("{d}/{MERGED_DIR}")),
        mgd = dir.join(MERGED_DIR).display(),
        tines = sh_quote(&s.tines),
        verb = if s.kind == "collect" { "collect" } else { "eval" },
        into = if s.kind == "collect" { "--dataset" } else { "--out" },
    )
}

/// Describes the recording of `o` cut into `so.shards` tasks, each recording its share of
/// the (seed, plate) runs into `OUT/shards/i`, and a merge that renumbers them into
/// `OUT/merged` (see [`crate::collect::merge`]); writes `OUT/slurm/` and submits.
pub fn submit_collect(
    o: &crate::collect::CollectOptions,
    out: &Path,
    so: &SlurmOptions,
) -> Result<String, String> {
    let runs = o.seeds.len() * o.plates.len();
    if runs == 0 {
        return Err("collect --slurm: no (plate, seed) runs".into());
    }
    let n = so.shards.clamp(1, runs);
    let shard_jobs: Vec<usize> = (1..=n)
        .map(|i| {
            (0..runs)
                .filter(|&k| crate::eval::in_shard(k, (i, n)))
                .count()
        })
        .collect();
    let mut args = vec![
        abs(&o.tree)?.display().to_string(),
        "--plates".into(),
        abs_list(&o.plates)?,
        "--seeds".into(),
        o.seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(","),
        "--rate".into(),
        o.rate_hz.to_string(),
    ];
    args.extend(session_args(
        o.config.as_deref(),
        &o.plugin_path,
        o.max_ticks,
        &o.overrides,
    )?);
    let sweep = SlurmSweep {
        kind: "collect".into(),
        shards: n,
        shard_jobs,
        tines: tines_exe()?,
        eval_args: args,
        opts: so.opts.clone(),
    };
    submit_sweep(&abs(out)?, sweep, so)
}

fn tines_exe() -> Result<String, String> {
    Ok(std::env::current_exe()
        .map_err(|e| format!("cannot find the tines executable: {e}"))?
        .display()
        .to_string())
}

/// Describes the sweep of `o` cut into `so.shards` tasks, writes `DIR/slurm/`, and
/// submits it (unless `dry_run`). Returns what to print.
pub fn submit(o: &EvalOptions, so: &SlurmOptions) -> Result<String, String> {
    let jobs = job_list(o)?;
    if jobs.is_empty() {
        return Err("eval --slurm: the sweep has no jobs".into());
    }
    let n = so.shards.clamp(1, jobs.len());
    let shard_jobs: Vec<usize> = (1..=n)
        .map(|i| shard(jobs.clone(), Some((i, n))).len())
        .collect();
    let dir = abs(&o.out)?;
    let sweep = SlurmSweep {
        kind: eval_kind(),
        shards: n,
        shard_jobs,
        tines: tines_exe()?,
        eval_args: eval_args(o)?,
        opts: so.opts.clone(),
    };
    submit_sweep(&dir, sweep, so)
}

fn submit_sweep(dir: &Path, sweep: SlurmSweep, so: &SlurmOptions) -> Result<String, String> {
    let dir = dir.to_path_buf();
    let n = sweep.shards;
    let sdir = dir.join(SLURM_DIR);
    if let Some(old) = read_sweep(&dir)? {
        if old != sweep && !so.dry_run {
            return Err(format!(
                "{} already describes another Slurm sweep; use `tines eval status {} --resubmit` to continue it, or choose another --out",
                sdir.join(SWEEP).display(),
                dir.display()
            ));
        }
    }
    let array = array_script(&dir, &sweep);
    let merge = merge_script(&dir, &sweep);
    let tasks: Vec<usize> = (1..=n).collect();
    if so.dry_run {
        return Ok(format!(
            "# {}/array.sbatch\n{array}\n# {}/merge.sbatch\n{merge}\n# would run:\nsbatch --parsable --array={} {}/array.sbatch\nsbatch --parsable --dependency=afterany:<array job> {}/merge.sbatch\n",
            sdir.display(),
            sdir.display(),
            array_spec(&tasks),
            sdir.display(),
            sdir.display()
        ));
    }
    std::fs::create_dir_all(sdir.join("logs"))
        .and_then(|_| std::fs::create_dir_all(dir.join(SHARDS_DIR)))
        .map_err(|e| format!("cannot create {}: {e}", sdir.display()))?;
    write_atomic(
        &sdir.join(SWEEP),
        &serde_json::to_string_pretty(&sweep).map_err(|e| e.to_string())?,
    )?;
    write_atomic(&sdir.join("array.sbatch"), &array)?;
    write_atomic(&sdir.join("merge.sbatch"), &merge)?;
    let sub = sbatch_pair(&dir, &tasks, so.hold)?;
    Ok(followup(&dir, &sub))
}

fn followup(dir: &Path, s: &Submission) -> String {
    format!(
        "submitted array job {a} ({k} tasks: shards {spec}) and merge job {m} (after every task)\nfollow:   squeue -j {a},{m}    sacct -j {a},{m}    tines eval status {d}\nresults:  {d}/{MERGED_DIR}/ once job {m} has run\n",
        a = s.array_job,
        m = s.merge_job,
        k = s.tasks.len(),
        spec = array_spec(&s.tasks),
        d = dir.display()
    )
}

/// `1-3,5,7-8`.
pub fn array_spec(tasks: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < tasks.len() {
        let mut j = i;
        while j + 1 < tasks.len() && tasks[j + 1] == tasks[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            tasks[i].to_string()
        } else {
            format!("{}-{}", tasks[i], tasks[j])
        });
        i = j + 1;
    }
    out.join(",")
}

fn write_atomic(p: &Path, text: &str) -> Result<(), String> {
    let tmp = p.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, p))
        .map_err(|e| format!("cannot write {}: {e}", p.display()))
}

fn run_cmd(c: &mut Command) -> Result<String, String> {
    let shown = format!("{c:?}");
    let o = c.output().map_err(|e| {
        format!("cannot run {shown}: {e} (is Slurm's client installed and on PATH?)")
    })?;
    if !o.status.success() {
        return Err(format!(
            "{shown} failed ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&o.stdout).trim().to_owned())
}

/// `sbatch --parsable` prints `jobid` or `jobid;cluster`.
fn job_id(out: &str) -> String {
    out.split(';').next().unwrap_or("").trim().to_owned()
}

fn sbatch_pair(dir: &Path, tasks: &[usize], hold: bool) -> Result<Submission, String> {
    let sdir = dir.join(SLURM_DIR);
    let array = job_id(&run_cmd(
        Command::new("sbatch")
            .arg("--parsable")
            .args(hold.then_some("--hold"))
            .arg(format!("--array={}", array_spec(tasks)))
            .arg(sdir.join("array.sbatch")),
    )?);
    let merge = job_id(&run_cmd(
        Command::new("sbatch")
            .arg("--parsable")
            .arg(format!("--dependency=afterany:{array}"))
            .arg(sdir.join("merge.sbatch")),
    )?);
    let sub = Submission {
        array_job: array,
        merge_job: merge,
        tasks: tasks.to_vec(),
    };
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(sdir.join(SUBMISSIONS))
        .map_err(|e| format!("cannot record the submission: {e}"))?;
    writeln!(
        f,
        "{}",
        serde_json::to_string(&sub).map_err(|e| e.to_string())?
    )
    .map_err(|e| format!("cannot record the submission: {e}"))?;
    Ok(sub)
}

pub fn read_sweep(dir: &Path) -> Result<Option<SlurmSweep>, String> {
    let p = dir.join(SLURM_DIR).join(SWEEP);
    match std::fs::read_to_string(&p) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| format!("{}: {e}", p.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: {e}", p.display())),
    }
}

fn submissions(dir: &Path) -> Vec<Submission> {
    std::fs::read_to_string(dir.join(SLURM_DIR).join(SUBMISSIONS))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Where a shard stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardState {
    /// Every job of the shard has its result.
    Done,
    /// Queued or running (per `squeue`).
    Running,
    /// Ended (per `sacct`, or its log) without all its results: cancelled, timed out,
    /// preempted, failed.
    Failed,
    /// Never started, or started and left no trace.
    Missing,
}

impl ShardState {
    pub fn name(self) -> &'static str {
        match self {
            ShardState::Done => "done",
            ShardState::Running => "running",
            ShardState::Failed => "failed",
            ShardState::Missing => "missing",
        }
    }
}

#[derive(Clone, Debug)]
pub struct ShardStatus {
    pub shard: usize,
    pub state: ShardState,
    pub results: usize,
    pub jobs: usize,
    /// The scheduler's word, when it had one (`RUNNING`, `CANCELLED`, ...).
    pub scheduler: Option<String>,
}

/// Task states of the array jobs, `shard -> state`, from `squeue` (queued, running) and
/// `sacct` (ended), latest submission last so that it wins. A cluster without
/// accounting has no `sacct`; then ended tasks are simply not listed.
fn scheduler_states(subs: &[Submission]) -> BTreeMap<usize, String> {
    let mut m = BTreeMap::new();
    if subs.is_empty() {
        return m;
    }
    let ids: Vec<&str> = subs.iter().map(|s| s.array_job.as_str()).collect();
    let ids = ids.join(",");
    let mut parse = |text: &str, sep: char| {
        for l in text.lines() {
            let mut parts = l.split(sep).map(str::trim);
            let (Some(id), Some(state)) = (parts.next(), parts.next()) else {
                continue;
            };
            let Some((_, task)) = id.split_once('_') else {
                continue;
            };
            if let Ok(t) = task.parse::<usize>() {
                m.insert(t, state.split_whitespace().next().unwrap_or("").to_owned());
            }
        }
    };
    if let Ok(t) =
        run_cmd(Command::new("sacct").args(["-n", "-P", "-X", "-o", "JobID,State", "-j", &ids]))
    {
        parse(&t, '|');
    }
    if let Ok(t) = run_cmd(Command::new("squeue").args(["-h", "-r", "-o", "%i %T", "-j", &ids])) {
        parse(&t, ' ');
    }
    m
}

/// Every shard's state.
pub fn status(dir: &Path) -> Result<Vec<ShardStatus>, String> {
    let sweep = read_sweep(dir)?.ok_or_else(|| {
        format!(
            "{} is not a Slurm sweep (no {}/{SWEEP}); it was not started with --slurm",
            dir.display(),
            SLURM_DIR
        )
    })?;
    let subs = submissions(dir);
    let sched = scheduler_states(&subs);
    let mut out = Vec::new();
    for (k, &jobs) in sweep.shard_jobs.iter().enumerate() {
        let i = k + 1;
        let part = dir.join(SHARDS_DIR).join(i.to_string());
        let results = if sweep.kind == "collect" {
            crate::collect::finished_runs(&part).len()
        } else {
            crate::results::read(&part).len()
        };
        let word = sched.get(&i).cloned();
        let queued = word.as_deref().is_some_and(|w| {
            matches!(
                w,
                "PENDING"
                    | "RUNNING"
                    | "CONFIGURING"
                    | "COMPLETING"
                    | "REQUEUED"
                    | "RESIZING"
                    | "SUSPENDED"
            )
        });
        let log = dir
            .join(SLURM_DIR)
            .join("logs")
            .join(format!("shard-{i}.out"));
        let state = if results >= jobs {
            ShardState::Done
        } else if queued {
            ShardState::Running
        } else if word.is_some() || results > 0 || log.exists() {
            ShardState::Failed
        } else {
            ShardState::Missing
        };
        out.push(ShardStatus {
            shard: i,
            state,
            results,
            jobs,
            scheduler: word,
        });
    }
    Ok(out)
}

/// The status table, and with `resubmit` a new array of the failed and missing shards and
/// a new merge after it.
pub fn status_report(dir: &Path, resubmit: bool) -> Result<(String, bool), String> {
    let dir = abs(dir)?;
    let st = status(&dir)?;
    let mut text = String::from("shard  state    results  scheduler\n");
    for s in &st {
        text.push_str(&format!(
            "{:>5}  {:<8} {:>3}/{:<4} {}\n",
            s.shard,
            s.state.name(),
            s.results,
            s.jobs,
            s.scheduler.as_deref().unwrap_or("-")
        ));
    }
    let count = |k: ShardState| st.iter().filter(|s| s.state == k).count();
    text.push_str(&format!(
        "{} done, {} running, {} failed, {} missing\n",
        count(ShardState::Done),
        count(ShardState::Running),
        count(ShardState::Failed),
        count(ShardState::Missing)
    ));
    let redo: Vec<usize> = st
        .iter()
        .filter(|s| matches!(s.state, ShardState::Failed | ShardState::Missing))
        .map(|s| s.shard)
        .collect();
    let all_done = count(ShardState::Done) == st.len();
    if resubmit {
        if redo.is_empty() {
            text.push_str("nothing to re-submit\n");
        } else {
            let sub = sbatch_pair(&dir, &redo, false)?;
            text.push_str(&followup(&dir, &sub));
        }
    } else if !redo.is_empty() {
        text.push_str(&format!(
            "re-submit them (they resume where they stopped): tines eval status {} --resubmit\n",
            dir.display()
        ));
    }
    Ok((text, all_done))
}
