//! The subcommands.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use tines_engine::run::{self, RunOptions, RunOutcome};
use tines_engine::{Loaded, Registry, Status, TreeSource};

use crate::args::Args;

const USAGE: &str = "usage: tines <command> [options]

commands:
  run TREE.yaml [--rate HZ] [--max-ticks N] [--simulated-time] [--log FILTER]
                            tick the main tree until SUCCESS or FAILURE
  validate TREE.yaml        load without ticking; print every problem as file:line:col
  show TREE.yaml [--format text|dot|mermaid]
                            print the tree
  nodes                     list every node type with its ports
  bench jitter [--rate HZ] [--seconds S]
                            measure tick-period jitter of a real-time loop";

pub fn dispatch(argv: &[String]) -> Result<u8, String> {
    let Some((cmd, rest)) = argv.split_first() else {
        println!("{USAGE}");
        return Ok(2);
    };
    match cmd.as_str() {
        "run" => cmd_run(rest),
        "validate" => cmd_validate(rest),
        "show" => cmd_show(rest),
        "nodes" => cmd_nodes(rest),
        "bench" => cmd_bench(rest),
        "help" | "--help" | "-h" => {
            println!("{USAGE}");
            Ok(0)
        }
        other => Err(format!("unknown command `{other}`\n{USAGE}")),
    }
}

fn init_logging(filter: Option<&str>) {
    use tracing_subscriber::EnvFilter;
    let filter = match filter {
        Some(f) => EnvFilter::try_new(f).unwrap_or_else(|e| {
            eprintln!("tines: bad log filter `{f}` ({e}); using `info`");
            EnvFilter::new("info")
        }),
        None => EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")),
    };
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_target(false).try_init();
}

/// Loads a tree, printing every problem; `None` if there were any.
fn load(path: &str) -> Option<Loaded> {
    let registry = Registry::with_builtins();
    match TreeSource::read(Path::new(path)).compile(&registry) {
        Ok(l) => Some(l),
        Err(e) => {
            for d in &e.diagnostics {
                eprintln!("{d}");
            }
            eprintln!("{} problem{} in {path}", e.diagnostics.len(), if e.diagnostics.len() == 1 { "" } else { "s" });
            None
        }
    }
}

fn cmd_run(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &["rate", "max-ticks", "log"], &["simulated-time"])?;
    let file = a.one_file("tree file")?;
    init_logging(a.value("log"));
    let Some(mut loaded) = load(file) else { return Ok(2) };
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
    let report = run::run(&mut loaded.tree, &opts)?;
    let clock = if opts.simulated_time { "simulated" } else { "elapsed" };
    let when = format!("after {} ticks ({:.3} s {clock}, {:.3} s wall)", report.ticks, report.clock.as_secs_f64(), report.wall.as_secs_f64());
    let main = loaded.tree.main_tree().to_string();
    Ok(match report.outcome {
        RunOutcome::Finished(s) => {
            println!("{main}: {s} {when}");
            if s == Status::Success {
                0
            } else {
                1
            }
        }
        RunOutcome::TickLimit { halted } => {
            println!("{main}: still RUNNING at the tick limit {when}; halted {halted} running node(s)");
            3
        }
        RunOutcome::Interrupted { halted } => {
            println!("{main}: interrupted {when}; halted {halted} running node(s)");
            130
        }
    })
}

fn cmd_validate(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &[], &[])?;
    let file = a.one_file("tree file")?;
    Ok(match load(file) {
        Some(l) => {
            println!("{file}: ok (main tree `{}`)", l.tree.main_tree());
            0
        }
        None => 1,
    })
}

fn cmd_show(argv: &[String]) -> Result<u8, String> {
    let a = Args::parse(argv, &["format"], &[])?;
    let file = a.one_file("tree file")?;
    let Some(l) = load(file) else { return Ok(2) };
    match a.value("format").unwrap_or("text") {
        "text" => print!("{}", l.outline.to_text()),
        "dot" => print!("{}", l.outline.to_dot()),
        "mermaid" => print!("{}", l.outline.to_mermaid()),
        other => return Err(format!("unknown format `{other}` (expected text, dot or mermaid)")),
    }
    Ok(0)
}

fn cmd_nodes(argv: &[String]) -> Result<u8, String> {
    let _ = Args::parse(argv, &[], &[])?;
    let registry = Registry::with_builtins();
    for r in registry.iter() {
        let s = &r.spec;
        println!("{} ({}, {}) — {}", s.name, s.kind.name(), r.origin, s.doc);
        for p in &s.ports {
            let default = match (&p.default, p.required()) {
                (Some(d), _) => format!(" = {d}"),
                (None, true) => " (required)".into(),
                (None, false) => " (optional)".into(),
            };
            println!("    {:<4} {:<14} {:<7}{default}  {}", p.dir.name(), p.name, p.ty.name(), p.doc);
        }
    }
    Ok(0)
}

fn cmd_bench(argv: &[String]) -> Result<u8, String> {
    let Some((what, rest)) = argv.split_first() else { return Err("usage: tines bench jitter [--rate HZ] [--seconds S]".into()) };
    if what != "jitter" {
        return Err(format!("unknown benchmark `{what}` (expected jitter)"));
    }
    let a = Args::parse(rest, &["rate", "seconds"], &[])?;
    let rate: f64 = a.parsed("rate")?.unwrap_or(1000.0);
    let seconds: f64 = a.parsed("seconds")?.unwrap_or(10.0);
    let r = run::measure_jitter(rate, seconds)?;
    println!(
        "tick-period jitter at {rate} Hz over {seconds} s ({} ticks): p50 {:.1} us, p99 {:.1} us, max {:.1} us late against absolute deadlines; {} deadlines skipped",
        r.ticks, r.p50_us, r.p99_us, r.max_us, r.overruns
    );
    Ok(0)
}
