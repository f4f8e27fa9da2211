//! `tines bench engine`: the engine's per-node-tick cost on the shapes of
//! `tines_engine::bench`, measured side by side in one run with bonsai-bt driven directly
//! and (when built) BehaviorTree.CPP 4.10, rounds interleaved so that the load of a shared
//! machine falls on every side alike; and the peak memory of a 100,000-node tree in each.

use std::io::Write;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use tines_engine::bench::{self as shapes, Reset};

/// Leaves of the memory figure's tree.
const RSS_NODES: usize = 100_000;

fn say(line: String) {
    if writeln!(std::io::stdout(), "{line}").is_err() {
        std::process::exit(0);
    }
}

/// The BehaviorTree.CPP bench program: the flag, the environment, or the default build
/// place, in that order; `None` when none is given and nothing is built.
fn btcpp_program(m: &clap::ArgMatches) -> Result<Option<PathBuf>, String> {
    let given = m
        .get_one::<String>("btcpp")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("TINES_BTCPP_BENCH").map(PathBuf::from));
    if let Some(p) = given {
        return if p.is_file() {
            Ok(Some(p))
        } else {
            Err(format!(
                "--btcpp: {} does not exist (build it with tools/btcpp-bench/build.sh)",
                p.display()
            ))
        };
    }
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    // target/<profile>/tines -> target/btcpp/btcpp-bench
    let default = exe
        .parent()
        .and_then(|d| d.parent())
        .map(|t| t.join("btcpp").join("btcpp-bench"));
    Ok(default.filter(|p| p.is_file()))
}

/// Runs the BehaviorTree.CPP program and reads the one `key value` line it prints.
fn btcpp(program: &PathBuf, args: &[String], key: &str) -> Result<f64, String> {
    let out = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| format!("{}: {e}", program.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.strip_prefix(key).map(|v| v.trim().parse::<f64>()))
        .and_then(Result::ok)
        .ok_or_else(|| {
            format!(
                "{} {}: no `{key}` in its output ({}; stderr: {})",
                program.display(),
                args.join(" "),
                text.trim(),
                String::from_utf8_lossy(&out.stderr).trim()
            )
        })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The figures of one shape, one list per side, one entry per round.
#[derive(Default)]
struct Figures {
    direct_tick: Vec<f64>,
    engine_tick: Vec<f64>,
    direct_reset: Vec<f64>,
    engine_tidy: Vec<f64>,
    btcpp: Vec<f64>,
}

pub fn engine(m: &clap::ArgMatches) -> Result<u8, String> {
    let rounds = *m.get_one::<u32>("rounds").unwrap_or(&5);
    let seconds = *m.get_one::<f64>("seconds").unwrap_or(&0.3);
    if !(1..=1000).contains(&rounds) {
        return Err(format!("--rounds: expected 1 to 1000, got {rounds}"));
    }
    if !(seconds.is_finite() && (0.01..=60.0).contains(&seconds)) {
        return Err(format!("--seconds: expected 0.01 to 60, got {seconds}"));
    }
    let budget = Duration::from_secs_f64(seconds);
    let program = btcpp_program(m)?;
    let mut direct: Vec<_> = shapes::SHAPES
        .iter()
        .map(|&s| shapes::direct_tree(s))
        .collect();
    let mut engine = shapes::SHAPES
        .iter()
        .map(|&s| shapes::engine_tree(s))
        .collect::<Result<Vec<_>, _>>()?;
    let mut figures: Vec<Figures> = shapes::SHAPES.iter().map(|_| Figures::default()).collect();
    say(format!(
        "{rounds} interleaved rounds of {seconds} s per measurement; medians, ns per node-tick{}",
        match &program {
            Some(p) => format!("; BehaviorTree.CPP: {}", p.display()),
            None => "; BehaviorTree.CPP not built (tools/btcpp-bench/build.sh)".into(),
        }
    ));
    for _ in 0..rounds {
        for (i, &shape) in shapes::SHAPES.iter().enumerate() {
            let f = &mut figures[i];
            let (d, e) = (&mut direct[i], &mut engine[i]);
            f.direct_tick
                .push(shapes::time_direct(d, shape, Reset::Untimed, budget));
            f.engine_tick
                .push(shapes::time_engine(e, shape, Reset::Untimed, budget));
            f.direct_reset
                .push(shapes::time_direct(d, shape, Reset::Timed, budget));
            f.engine_tidy
                .push(shapes::time_engine(e, shape, Reset::Timed, budget));
            if let Some(p) = &program {
                let args = ["tick".into(), shape.to_string(), seconds.to_string()];
                f.btcpp.push(btcpp(p, &args, "ns_per_node_tick")?);
            }
        }
    }
    say(format!(
        "{:<6} {:>12} {:>12} {:>7} {:>14} {:>14} {:>7} {:>10} {:>14}",
        "shape",
        "bonsai tick",
        "engine tick",
        "ratio",
        "bonsai +reset",
        "engine +tidy",
        "ratio",
        "BT.CPP",
        "BT.CPP/engine"
    ));
    for (i, shape) in shapes::SHAPES.iter().enumerate() {
        let f = &mut figures[i];
        let (dt, et) = (median(&mut f.direct_tick), median(&mut f.engine_tick));
        let (dr, er) = (median(&mut f.direct_reset), median(&mut f.engine_tidy));
        let bt = if f.btcpp.is_empty() {
            format!("{:>10} {:>14}", "-", "-")
        } else {
            let b = median(&mut f.btcpp);
            format!("{b:>10.1} {:>13.1}x", b / er)
        };
        say(format!(
            "{shape:<6} {dt:>12.1} {et:>12.1} {:>6.2}x {dr:>14.1} {er:>14.1} {:>6.2}x {bt}",
            et / dt,
            er / dr
        ));
    }
    say("(ratio: engine / bonsai; BT.CPP resets a finished tree inside its tick, so it is compared with engine +tidy)".into());
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let args = ["bench".into(), "tree-rss".into(), RSS_NODES.to_string()];
    let ours = btcpp(&exe, &args, "peak_rss_kib")?;
    let line = match &program {
        Some(p) => {
            let theirs = btcpp(p, &["rss".into(), RSS_NODES.to_string()], "peak_rss_kib")?;
            format!(
                "; BehaviorTree.CPP {:.1} MiB; ratio {:.2}",
                theirs / 1024.0,
                ours / theirs
            )
        }
        None => String::new(),
    };
    say(format!(
        "peak RSS, Sequence of {RSS_NODES} AlwaysSuccess loaded and ticked once: tines {:.1} MiB{line}",
        ours / 1024.0
    ));
    Ok(0)
}

/// The child process of the memory figure: loads the tree, ticks it once, prints its peak.
pub fn tree_rss(m: &clap::ArgMatches) -> Result<u8, String> {
    let n = *m.get_one::<usize>("nodes").ok_or("missing NODES")?;
    let mut tree = shapes::compile(&shapes::wide_yaml(n), &shapes::registry(), "rss")?;
    std::hint::black_box(tree.tick(Duration::ZERO));
    let kib = shapes::peak_rss_kib().ok_or("no /proc/self/status here")?;
    say(format!("peak_rss_kib {kib}"));
    Ok(0)
}
