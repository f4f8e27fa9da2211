//! The subcommands.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use tines_engine::run::{self, RunOptions, RunOutcome};
use tines_engine::{LoadError, Loaded, Status, TreeSource};
use tines_host::{Session, SessionOptions};

use crate::args::Args;
use crate::logging::{self, LogOptions};

const USAGE: &str = "usage: tines <command> [options]

commands:
  run TREE.yaml [--rate HZ] [--max-ticks N] [--simulated-time] [--log FILTER]
                [--trace-json FILE] [--trace-chrome FILE]
                            tick the main tree until SUCCESS or FAILURE
  validate TREE.yaml        load without ticking; print every problem as file:line:col
  show TREE.yaml [--format text|dot|mermaid]
                            print the tree
  nodes                     list every node type (built-in and plugin) with its ports
  plugins                   list the plugins found, their files, nodes and services
  bench jitter [--rate HZ] [--seconds S] [--spin-us US]
                            measure tick-period jitter of a real-time loop
  eval --trees A.yaml,B.yaml --plates DIR|FILE,... --seeds N --out DIR [--jobs N]
       [--shard i/n] [--resume] [--max-ticks N] [--bench] [--no-report]
                            every tree x plate x seed as its own session; results,
                            records and traces per job under DIR; tables; report.html
  eval merge DIR1 DIR2 ... --out DIR
                            combine shard outputs (then tables and report)
  eval report DIR           tables and report.html again from DIR's results
  collect TREE.yaml --plates FILE,... --seeds FIRST-LAST --dataset DIR [--max-ticks N]
                            record a dataset: the tree once per (plate, seed); finished
                            runs are skipped, unfinished ones recorded again from the start;
                            exit 1 when a run failed
  inspect RUN [--record FILE] [--export-chrome FILE]
                            a run's trace (trace.jsonl, or an eval job folder): per-attempt
                            timeline, per-node time and status counts, the tree with counts

plugin and service options (all commands but bench):
  --config FILE             services, plugins and plugin_path (e.g. config/sim.yaml)
  --plugin-path DIR         also look for plugins in DIR (repeatable; or TINES_PLUGIN_PATH=a:b)
  --set services.NAME.config.KEY=VALUE
                            override one service setting
  --FLAG VALUE              a flag the config declares under `flags:` (e.g. --plate, --seed)";

/// Prints a line to stdout; a closed pipe (`tines nodes | head`) ends the command
/// quietly instead of panicking.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

const SESSION_FLAGS: [&str; 3] = ["config", "plugin-path", "set"];

pub fn dispatch(argv: &[String]) -> Result<u8, String> {
    let Some((cmd, rest)) = argv.split_first() else {
        out!("{USAGE}");
        return Ok(2);
    };
    match cmd.as_str() {
        "run" => cmd_run(rest),
        "validate" => cmd_validate(rest),
        "show" => cmd_show(rest),
        "nodes" => cmd_nodes(rest),
        "plugins" => cmd_plugins(rest),
        "bench" => cmd_bench(rest),
        "eval" => cmd_eval(rest),
        "collect" => cmd_collect(rest),
        "inspect" => cmd_inspect(rest),
        "help" | "--help" | "-h" => {
            out!("{USAGE}");
            Ok(0)
        }
        other => Err(format!("unknown command `{other}`\n{USAGE}")),
    }
}

fn flags<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v: Vec<&str> = SESSION_FLAGS.to_vec();
    v.extend_from_slice(extra);
    v
}

fn session_options(a: &Args) -> SessionOptions {
    let mut overrides: Vec<(String, String)> = a
        .values("set")
        .into_iter()
        .filter_map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.to_string(), v.to_string()))
        })
        .collect();
    overrides.extend(a.extra.iter().cloned());
    SessionOptions {
        config: a.value("config").map(PathBuf::from),
        plugin_path: a
            .values("plugin-path")
            .into_iter()
            .map(PathBuf::from)
            .collect(),
        extra_plugins: vec![],
        overrides,
    }
}

fn print_errors(e: &LoadError, what: &str) {
    for d in &e.diagnostics {
        eprintln!("{d}");
    }
    let n = e.diagnostics.len();
    eprintln!("{n} problem{} in {what}", if n == 1 { "" } else { "s" });
}

/// Opens the session (config, plugins, services) and compiles the tree in it.
fn load(path: &str, a: &Args) -> Option<(Session, Loaded)> {
    if let (Some((flag, _)), None) = (a.extra.first(), a.value("config")) {
        eprintln!("tines: unknown flag --{flag} (flags beyond the command's own come from a --config file's `flags:`)");
        return None;
    }
    let source = TreeSource::read(Path::new(path));
    if !source.read_errors().is_empty() {
        print_errors(
            &LoadError {
                diagnostics: source.read_errors().to_vec(),
            },
            path,
        );
        return None;
    }
    let session = match Session::open(&session_options(a), Some(&source)) {
        Ok(s) => s,
        Err(e) => {
            print_errors(&e, path);
            return None;
        }
    };
    match session.compile(source) {
        Ok(l) => Some((session, l)),
        Err(e) => {
            print_errors(&e, path);
            None
        }
    }
}

fn cmd_run(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(
        argv,
        &flags(&["rate", "max-ticks", "log", "trace-json", "trace-chrome"]),
        &["simulated-time"],
    )?;
    let file = a.one_file("tree file")?;
    let json = a.value("trace-json").map(PathBuf::from);
    let chrome = a.value("trace-chrome").map(PathBuf::from);
    let _guards = logging::init(&LogOptions {
        filter: a.value("log"),
        trace_json: json.as_deref(),
        trace_chrome: chrome.as_deref(),
    })?;
    let Some((session, mut loaded)) = load(file, &a) else {
        return Ok(2);
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Ctrl-C asks the loop to halt running nodes at the next tick boundary; a second
        // Ctrl-C exits at once, in case a node's tick itself hangs.
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        })
        .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;
    }
    let opts = RunOptions {
        rate_hz: a.parsed("rate")?.unwrap_or(20.0),
        max_ticks: a.parsed("max-ticks")?,
        simulated_time: a.switch("simulated-time"),
        stop: Some(stop),
        ..RunOptions::default()
    };
    let report = session.run(&mut loaded.tree, &opts)?;
    let clock = if opts.simulated_time {
        "simulated"
    } else {
        "elapsed"
    };
    let when = format!(
        "after {} ticks ({:.3} s {clock}, {:.3} s wall)",
        report.ticks,
        report.clock.as_secs_f64(),
        report.wall.as_secs_f64()
    );
    let main = loaded.tree.main_tree().to_string();
    let code = match report.outcome {
        RunOutcome::Finished(s) => {
            out!("{main}: {s} {when}");
            if s == Status::Success {
                0
            } else {
                1
            }
        }
        RunOutcome::TickLimit { halted } => {
            out!("{main}: still RUNNING at the tick limit {when}; halted {halted} running node(s)");
            3
        }
        RunOutcome::Interrupted { halted } => {
            out!("{main}: interrupted {when}; halted {halted} running node(s)");
            130
        }
    };
    // Nodes go before the services they use.
    drop(loaded);
    drop(session);
    Ok(code)
}

fn cmd_validate(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &flags(&[]), &[])?;
    let file = a.one_file("tree file")?;
    Ok(match load(file, &a) {
        Some((_, l)) => {
            out!("{file}: ok (main tree `{}`)", l.tree.main_tree());
            0
        }
        None => 1,
    })
}

fn cmd_show(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &flags(&["format"]), &[])?;
    let file = a.one_file("tree file")?;
    let format = a.value("format").unwrap_or("text");
    if !matches!(format, "text" | "dot" | "mermaid") {
        return Err(format!(
            "unknown format `{format}` (expected text, dot or mermaid)"
        ));
    }
    let Some((_, l)) = load(file, &a) else {
        return Ok(2);
    };
    match format {
        "text" => out!("{}", l.outline.to_text().trim_end()),
        "dot" => out!("{}", l.outline.to_dot().trim_end()),
        _ => out!("{}", l.outline.to_mermaid().trim_end()),
    }
    Ok(0)
}

/// A session with every plugin on the search path loaded, for listing.
fn everything(a: &Args) -> Result<(Session, Vec<String>), String> {
    let mut opts = session_options(a);
    let search = tines_host::SearchPath::new(&opts.plugin_path, &[]);
    let (found, bad) = tines_host::scan(&search);
    opts.extra_plugins = found
        .into_iter()
        .map(|p| p.path.canonicalize().unwrap_or(p.path))
        .collect();
    let s = Session::open(&opts, None).map_err(|e| e.to_string())?;
    Ok((s, bad))
}

fn cmd_nodes(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &flags(&[]), &[])?;
    let (session, bad) = everything(&a)?;
    for r in session.registry.iter() {
        let s = &r.spec;
        out!("{} ({}, {}) — {}", s.name, s.kind.name(), r.origin, s.doc);
        for p in &s.ports {
            let default = match (&p.default, p.required()) {
                (Some(d), _) => format!(" = {d}"),
                (None, true) => " (required)".into(),
                (None, false) => " (optional)".into(),
            };
            out!(
                "    {:<5} {:<16} {:<7}{default}  {}",
                p.dir.name(),
                p.name,
                p.ty.name(),
                p.doc
            );
        }
    }
    for b in bad {
        eprintln!("warning: {b}");
    }
    Ok(0)
}

fn cmd_plugins(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &flags(&[]), &[])?;
    let (session, bad) = everything(&a)?;
    if session.plugins.is_empty() {
        out!("no plugins found; searched:");
        for (d, why) in &session.search.dirs {
            out!("  {} ({why})", d.display());
        }
    }
    for p in &session.plugins {
        out!("{} {} — {}", p.name, p.version, p.path.display());
        let nodes: Vec<&str> = p.nodes.iter().map(|n| n.spec.name.as_str()).collect();
        out!(
            "    nodes: {}",
            if nodes.is_empty() {
                "-".into()
            } else {
                nodes.join(", ")
            }
        );
        let svcs: Vec<String> = p
            .services
            .iter()
            .map(|s| format!("{} ({})", s.name, s.interface))
            .collect();
        out!(
            "    services: {}",
            if svcs.is_empty() {
                "-".into()
            } else {
                svcs.join(", ")
            }
        );
    }
    for b in &bad {
        eprintln!("warning: {b}");
    }
    Ok(if bad.is_empty() { 0 } else { 1 })
}

fn cmd_bench(argv: &[String]) -> Result<u8, String> {
    let Some((what, rest)) = argv.split_first() else {
        return Err("usage: tines bench jitter [--rate HZ] [--seconds S]".into());
    };
    if what != "jitter" {
        return Err(format!("unknown benchmark `{what}` (expected jitter)"));
    }
    let a = Args::parse(rest, &["rate", "seconds", "spin-us"], &[])?;
    let rate: f64 = a.parsed("rate")?.unwrap_or(1000.0);
    let seconds: f64 = a.parsed("seconds")?.unwrap_or(10.0);
    let spin = a
        .parsed::<u64>("spin-us")?
        .map(std::time::Duration::from_micros)
        .unwrap_or(RunOptions::default().spin);
    let r = run::measure_jitter(rate, seconds, spin)?;
    out!(
        "tick-period jitter at {rate} Hz over {seconds} s ({} ticks): p50 {:.1} us, p99 {:.1} us, max {:.1} us late against absolute deadlines; {} deadlines skipped",
        r.ticks, r.p50_us, r.p99_us, r.max_us, r.overruns
    );
    Ok(0)
}

fn cmd_eval(argv: &[String]) -> Result<u8, String> {
    match argv.first().map(String::as_str) {
        Some("merge") => {
            let a = Args::parse(&argv[1..], &["out"], &["no-report"])?;
            let out = PathBuf::from(a.value("out").ok_or("eval merge: --out DIR is required")?);
            let dirs: Vec<PathBuf> = a.positional.iter().map(PathBuf::from).collect();
            if dirs.is_empty() {
                return Err("eval merge: give the shard folders to merge".into());
            }
            let m = tines_eval::eval::merge(&dirs, &out)?;
            eprintln!(
                "merged {} jobs from {} folders into {}{}",
                m.results.len(),
                dirs.len(),
                out.display(),
                if m.missing > 0 {
                    format!("; {} jobs of the sweep are in none of them", m.missing)
                } else {
                    String::new()
                }
            );
            eval_outputs(&out, !a.switch("no-report"))
        }
        Some("report") => {
            let a = Args::parse(&argv[1..], &[], &[])?;
            eval_outputs(Path::new(a.one_file("eval folder")?), true)
        }
        _ => {
            let a = Args::parse(
                argv,
                &flags(&[
                    "trees",
                    "plates",
                    "seeds",
                    "jobs",
                    "out",
                    "shard",
                    "max-ticks",
                    "rate",
                    "max-jobs",
                ]),
                &["resume", "bench", "no-report"],
            )?;
            let so = session_options(&a);
            let trees: Vec<PathBuf> = a
                .value("trees")
                .ok_or("eval: --trees A.yaml,B.yaml is required")?
                .split(',')
                .filter(|s| !s.is_empty())
                .map(PathBuf::from)
                .collect();
            let plates = tines_eval::eval::plate_files(
                a.value("plates")
                    .ok_or("eval: --plates DIR or FILE,... is required")?,
            )?;
            let jobs = match a.parsed::<usize>("jobs")? {
                Some(n) => n,
                None => std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1),
            };
            let stop = Arc::new(AtomicBool::new(false));
            {
                let stop = stop.clone();
                ctrlc::set_handler(move || {
                    if stop.swap(true, Ordering::SeqCst) {
                        std::process::exit(130);
                    }
                })
                .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;
            }
            let o = tines_eval::eval::EvalOptions {
                trees,
                plates,
                seeds: a.parsed("seeds")?.unwrap_or(1),
                jobs,
                config: so.config,
                plugin_path: so.plugin_path,
                overrides: so.overrides,
                out: PathBuf::from(a.value("out").ok_or("eval: --out DIR is required")?),
                resume: a.switch("resume"),
                shard: a
                    .value("shard")
                    .map(tines_eval::eval::parse_shard)
                    .transpose()?,
                max_ticks: a.parsed("max-ticks")?,
                rate_hz: a.parsed("rate")?.unwrap_or(20.0),
                max_jobs: a.parsed("max-jobs")?,
                progress: true,
                bench: a.switch("bench"),
                stop: Some(stop),
            };
            let rep = tines_eval::eval::run(&o)?;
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
                130
            } else {
                code
            })
        }
    }
}

fn cmd_collect(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(
        argv,
        &flags(&["plates", "seeds", "dataset", "max-ticks", "rate"]),
        &[],
    )?;
    let so = session_options(&a);
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        })
        .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;
    }
    let o = tines_eval::collect::CollectOptions {
        tree: PathBuf::from(a.one_file("recording tree")?),
        plates: tines_eval::eval::plate_files(
            a.value("plates")
                .ok_or("collect: --plates FILE,... is required")?,
        )?,
        seeds: tines_eval::collect::parse_seeds(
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
        rate_hz: a.parsed("rate")?.unwrap_or(20.0),
        max_ticks: a.parsed("max-ticks")?,
        stop: Some(stop),
    };
    let rep = tines_eval::collect::run(&o)?;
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
    let rs = tines_eval::results::read(dir);
    let t = tines_eval::tables::Tables::of(&rs);
    let text = t.render();
    out!("{}", text.trim_end());
    std::fs::write(dir.join("tables.txt"), &text)
        .map_err(|e| format!("cannot write tables.txt: {e}"))?;
    if report {
        let p = tines_eval::report::write(dir, &rs)?;
        eprintln!("report: {}", p.display());
    }
    Ok(0)
}

fn cmd_inspect(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &["record", "export-chrome"], &[])?;
    let run = Path::new(a.one_file("trace file or job folder")?);
    let text = tines_eval::inspect::inspect(run, a.value("record").map(Path::new))?;
    out!("{}", text.trim_end());
    if let Some(f) = a.value("export-chrome") {
        let n = tines_eval::inspect::export_chrome(
            &tines_eval::inspect::trace_file(run),
            Path::new(f),
        )?;
        eprintln!("wrote {n} trace events to {f}");
    }
    Ok(0)
}
