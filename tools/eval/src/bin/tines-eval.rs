//! `tines-eval`: the feeding-specific commands of the `tines` CLI, `eval`, `collect`
//! and `inspect`, kept out of the generic `tines` executable (which runs this one for
//! them, see `tines_cli::external`). Same arguments, help and exit statuses as
//! `tines eval ...` (one argument definition, in `tines_cli::args`); the generic
//! commands run here too, by the same library code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use tines_cli::commands::Cmd;
use tines_cli::{out, signals};
use tines_eval::{collect, eval, inspect, report, results, slurm, tables, trace};

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    match tines_cli::commands::dispatch_with(&argv, &own) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("tines: {e}");
            ExitCode::from(2)
        }
    }
}

/// The commands this executable adds to the generic ones (which `dispatch_with` runs).
fn own(cmd: &str, a: &Cmd) -> Result<u8, String> {
    match cmd {
        "eval" => cmd_eval(a),
        "collect" => cmd_collect(a),
        "inspect" => cmd_inspect(a.m),
        other => Err(format!("unknown command `{other}`")),
    }
}

fn cmd_eval(a: &Cmd) -> Result<u8, String> {
    match a.m.subcommand() {
        Some(("merge", m)) => {
            let out = PathBuf::from(
                m.get_one::<String>("out")
                    .ok_or("eval merge: --out DIR is required")?,
            );
            let dirs: Vec<PathBuf> = m
                .get_many::<String>("dirs")
                .map(|d| d.map(PathBuf::from).collect())
                .unwrap_or_default();
            let merged = eval::merge(&dirs, &out)?;
            eprintln!(
                "merged {} jobs from {} folders into {}{}",
                merged.results.len(),
                dirs.len(),
                out.display(),
                if merged.missing > 0 {
                    format!("; {} jobs of the sweep are in none of them", merged.missing)
                } else {
                    String::new()
                }
            );
            eval_outputs(&out, !m.get_flag("no-report"))
        }
        Some(("report", m)) => {
            let dir = m
                .get_one::<String>("dir")
                .ok_or("eval report: DIR is required")?;
            eval_outputs(Path::new(dir), true)
        }
        Some(("status", m)) => {
            let dir = m
                .get_one::<String>("dir")
                .ok_or("eval status: DIR is required")?;
            let (text, all_done) = slurm::status_report(Path::new(dir), m.get_flag("resubmit"))?;
            out!("{}", text.trim_end());
            Ok(if all_done { 0 } else { 1 })
        }
        _ => {
            let so = a.session_options();
            let trees: Vec<PathBuf> = a
                .value("trees")
                .ok_or("eval: --trees A.yaml,B.yaml is required")?
                .split(',')
                .filter(|s| !s.is_empty())
                .map(PathBuf::from)
                .collect();
            let plates = eval::plate_files(
                a.value("plates")
                    .ok_or("eval: --plates DIR or FILE,... is required")?,
            )?;
            let jobs = match a.get::<usize>("jobs") {
                Some(n) => n,
                None => std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1),
            };
            let stop = Arc::new(AtomicBool::new(false));
            signals::install(
                stop.clone(),
                "finishing the running jobs' halts and stopping; `--resume` continues",
            )?;
            let o = eval::EvalOptions {
                trees,
                plates,
                seeds: a.get("seeds").unwrap_or(1),
                jobs,
                config: so.config,
                plugin_path: so.plugin_path,
                overrides: so.overrides,
                out: PathBuf::from(a.value("out").ok_or("eval: --out DIR is required")?),
                resume: a.switch("resume"),
                shard: a.value("shard").map(eval::parse_shard).transpose()?,
                max_ticks: a.get("max-ticks"),
                rate_hz: a.get("rate").unwrap_or(20.0),
                max_jobs: a.get("max-jobs"),
                progress: true,
                bench: a.switch("bench"),
                trace_nodes: a.switch("trace-nodes"),
                stop: Some(stop),
                anchors: {
                    let mut an = trace::Anchors::default();
                    for kv in a.m.get_many::<String>("anchor").into_iter().flatten() {
                        an.set(kv)?;
                    }
                    an
                },
            };
            if a.switch("slurm") {
                if o.shard.is_some() || o.resume {
                    return Err("--slurm cuts the sweep itself: leave out --shard and --resume (`tines eval status DIR --resubmit` continues a Slurm sweep)".into());
                }
                let (opts, hold) = slurm_opts(a)?;
                let so = slurm::SlurmOptions {
                    shards: a.get::<usize>("shards").unwrap_or(10),
                    hold,
                    opts,
                    dry_run: a.switch("dry-run"),
                };
                out!("{}", slurm::submit(&o, &so)?.trim_end());
                return Ok(0);
            }
            let rep = eval::run(&o)?;
            eprintln!(
                "{} jobs run, {} already done, {} left",
                rep.ran, rep.skipped, rep.remaining
            );
            for e in &rep.errors {
                eprintln!("error: {e}");
            }
            let code = eval_outputs(&o.out, !a.switch("no-report"))?;
            Ok(if !rep.errors.is_empty() {
                1
            } else if rep.interrupted {
                (128 + signals::received().unwrap_or(2)) as u8
            } else {
                code
            })
        }
    }
}

/// `--slurm-opt KEY=VALUE` pairs (KEY alone for a flag), and whether `hold` was asked.
fn slurm_opts(a: &Cmd) -> Result<(Vec<(String, String)>, bool), String> {
    let mut opts = Vec::new();
    for kv in a.values("slurm-opt") {
        let (k, v) = kv.split_once('=').unwrap_or((kv, ""));
        if k.is_empty() {
            return Err(format!(
                "--slurm-opt {kv}: expected KEY=VALUE, e.g. partition=cpu"
            ));
        }
        opts.push((k.trim_start_matches('-').to_owned(), v.to_owned()));
    }
    let hold = opts.iter().any(|(k, _)| k == "hold");
    opts.retain(|(k, _)| k != "hold");
    Ok((opts, hold))
}

fn cmd_collect(a: &Cmd) -> Result<u8, String> {
    if let Some(("merge", m)) = a.m.subcommand() {
        let out = PathBuf::from(
            m.get_one::<String>("dataset")
                .ok_or("collect merge: --dataset DIR is required")?,
        );
        let parts: Vec<PathBuf> = m
            .get_many::<String>("parts")
            .map(|d| d.map(PathBuf::from).collect())
            .unwrap_or_default();
        let r = collect::merge(&parts, &out)?;
        eprintln!(
            "merged {} runs ({} records) from {} parts into {}{}",
            r.runs,
            r.records,
            parts.len(),
            out.display(),
            if r.missing.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} runs of the collection are in none of them",
                    r.missing.len()
                )
            }
        );
        return Ok(if r.missing.is_empty() { 0 } else { 1 });
    }
    let so = a.session_options();
    let stop = Arc::new(AtomicBool::new(false));
    signals::install(
        stop.clone(),
        "finishing the current run's halts and stopping; run collect again to resume",
    )?;
    let o = collect::CollectOptions {
        tree: PathBuf::from(
            a.value("tree")
                .ok_or("collect: the recording tree is required")?,
        ),
        plates: eval::plate_files(
            a.value("plates")
                .ok_or("collect: --plates FILE,... is required")?,
        )?,
        seeds: collect::parse_seeds(
            a.value("seeds")
                .ok_or("collect: --seeds FIRST-LAST is required")?,
        )?,
        dataset: PathBuf::from(
            a.value("dataset")
                .ok_or("collect: --dataset DIR is required")?,
        ),
        config: so.config,
        plugin_path: so.plugin_path,
        overrides: so.overrides,
        rate_hz: a.get::<f64>("rate").unwrap_or(20.0),
        max_ticks: a.get::<u64>("max-ticks"),
        stop: Some(stop),
        shard: a.value("shard").map(eval::parse_shard).transpose()?,
    };
    if a.switch("slurm") {
        if o.shard.is_some() {
            return Err("--slurm cuts the collection itself: leave out --shard".into());
        }
        let (opts, hold) = slurm_opts(a)?;
        let so = slurm::SlurmOptions {
            shards: a.get::<usize>("shards").unwrap_or(10),
            opts,
            dry_run: a.switch("dry-run"),
            hold,
        };
        out!("{}", slurm::submit_collect(&o, &o.dataset, &so)?.trim_end());
        return Ok(0);
    }
    let rep = collect::run(&o)?;
    let records: u64 = rep.recorded.iter().map(|r| r.2).sum();
    eprintln!(
        "collect: {} runs recorded ({records} records), {} already recorded, {} failed",
        rep.recorded.len(),
        rep.skipped.len(),
        rep.failed.len()
    );
    for (p, s, why) in &rep.failed {
        eprintln!("collect: {p} seed {s} FAILED: {why}");
    }
    Ok(rep.exit_code())
}

/// Prints the tables and writes tables.txt and (unless told not to) the HTML report.
fn eval_outputs(dir: &Path, report: bool) -> Result<u8, String> {
    let rs = results::read(dir);
    let t = tables::Tables::of(&rs);
    let text = t.render();
    out!("{}", text.trim_end());
    std::fs::write(dir.join("tables.txt"), &text)
        .map_err(|e| format!("cannot write tables.txt: {e}"))?;
    if report {
        let p = report::write(dir, &rs)?;
        eprintln!("report: {}", p.display());
    }
    Ok(0)
}

fn cmd_inspect(m: &tines_cli::clap::ArgMatches) -> Result<u8, String> {
    let run = Path::new(
        m.get_one::<String>("run")
            .ok_or("inspect: RUN is required")?,
    );
    let record = m.get_one::<String>("record").map(Path::new);
    let text = inspect::inspect(run, record)?;
    out!("{}", text.trim_end());
    if let Some(f) = m.get_one::<String>("export-chrome") {
        let n = inspect::export_chrome(&inspect::trace_file(run), Path::new(f))?;
        eprintln!("wrote {n} trace events to {f}");
    }
    Ok(0)
}
