//! How a run ends when it is told to, or when a node hangs: SIGTERM and SIGHUP as
//! Ctrl-C, the per-tick deadline, trace files that stay valid after kill -9, and the
//! argument parser's contract (help everywhere, completions, `--set` checks).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{out, plugin_dir};

fn tines() -> Command {
    let mut c = common::tines();
    c.env("NO_COLOR", "1");
    c
}

fn dir() -> PathBuf {
    tines_scratch::folder("stops")
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A config with the test plugin's FakeRobot as `robot` (it says "FakeRobot: stop" on
/// stderr when told to stop).
fn robot_config(extra: &str) -> PathBuf {
    write(
        &format!("robot{}.yaml", extra.len()),
        &format!("plugins: [test_plugin]\nservices:\n  robot: {{type: FakeRobot}}\n{extra}"),
    )
}

fn spawn(args: &[&str], tree: &Path, config: &Path) -> Child {
    tines()
        .arg("run")
        .arg(tree)
        .arg("--config")
        .arg(config)
        .arg("--plugin-path")
        .arg(plugin_dir())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

fn finish(child: Child, within: Duration) -> (i32, String, String) {
    let start = Instant::now();
    let mut child = child;
    loop {
        if let Some(_s) = child.try_wait().unwrap() {
            break;
        }
        if start.elapsed() > within {
            let _ = child.kill();
            panic!("the run did not end within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

const LONG: &str = "plugins: [test_plugin]\ntrees:\n  t:\n    Sequence:\n      - NeedsRobot: {}\n      - Sleep: {msec: 600000}\n";
const HANG: &str =
    "plugins: [test_plugin]\ntrees:\n  t:\n    Sequence:\n      - NeedsRobot: {}\n      - Hang: {}\n";

#[test]
fn sigterm_and_sighup_halt_stop_the_robot_and_exit_128_plus_the_signal() {
    let tree = write("long.yaml", LONG);
    let cfg = robot_config("");
    for (sig, code) in [("TERM", 143), ("HUP", 129), ("INT", 130)] {
        let child = spawn(&["--rate", "100", "--log", "tines=debug"], &tree, &cfg);
        std::thread::sleep(Duration::from_millis(800));
        signal(&child, sig);
        let (c, stdout, stderr) = finish(child, Duration::from_secs(10));
        assert_eq!(c, code, "SIG{sig}: {stdout}{stderr}");
        assert!(
            stdout.contains(&format!("interrupted by SIG{sig}"))
                // The Sleep and the Sequence waiting on it.
                && stdout.contains("halted 2 running node(s)"),
            "SIG{sig}: {stdout}"
        );
        assert!(
            stderr.contains(&format!("SIG{sig} received: halting the running nodes"))
                && stderr.contains("send it again to exit at once"),
            "the first signal says what it does: {stderr}"
        );
        assert!(
            stderr.contains("halted") && stderr.contains("t/Sequence[1]/Sleep"),
            "{stderr}"
        );
        assert!(
            stderr.contains("FakeRobot: stop"),
            "the robot is told to stop: {stderr}"
        );
    }
}

#[test]
fn a_tick_that_never_returns_is_reported_and_the_run_ends_with_exit_4() {
    let tree = write("hang.yaml", HANG);
    // The deadline from the config; --max-ticks alone could never end this run.
    let cfg = robot_config("engine: {tick_deadline_s: 0.3}\n");
    let start = Instant::now();
    let child = spawn(&["--max-ticks", "3"], &tree, &cfg);
    let (code, stdout, stderr) = finish(child, Duration::from_secs(20));
    assert_eq!(code, 4, "{stdout}{stderr}");
    assert!(start.elapsed() < Duration::from_secs(10));
    assert!(
        stderr.contains("tick deadline overrun: `t/Sequence[1]/Hang`")
            && stderr.contains("deadline 0.300 s"),
        "the overrun names the node: {stderr}"
    );
    assert!(stderr.contains("FakeRobot: stop"), "{stderr}");
    assert!(
        stdout.contains("`t/Sequence[1]/Hang` has not returned from its tick"),
        "{stdout}"
    );
    // The flag overrides the config, and is range-checked by name.
    let (code, _, err) = out(tines()
        .arg("run")
        .arg(&tree)
        .args(["--tick-deadline", "-1", "--config"])
        .arg(&cfg)
        .arg("--plugin-path")
        .arg(plugin_dir()));
    assert_eq!(code, 2);
    assert!(err.contains("--tick-deadline: expected between"), "{err}");
}

#[test]
fn sigterm_still_ends_a_run_whose_tick_hangs() {
    let tree = write("hang2.yaml", HANG);
    let cfg = robot_config("");
    let child = spawn(&["--tick-deadline", "600"], &tree, &cfg);
    std::thread::sleep(Duration::from_millis(800));
    signal(&child, "TERM");
    let (code, stdout, stderr) = finish(child, Duration::from_secs(10));
    assert_eq!(code, 143, "{stdout}{stderr}");
    assert!(
        stdout.contains("SIGTERM received: `t/Sequence[1]/Hang` has not returned"),
        "{stdout}"
    );
    assert!(stderr.contains("FakeRobot: stop"), "{stderr}");
    // A second signal exits at once.
    let child = spawn(&["--tick-deadline", "600"], &tree, &cfg);
    std::thread::sleep(Duration::from_millis(800));
    signal(&child, "INT");
    std::thread::sleep(Duration::from_millis(100));
    signal(&child, "INT");
    let start = Instant::now();
    let (code, _, stderr) = finish(child, Duration::from_secs(10));
    assert_eq!(code, 130, "{stderr}");
    assert!(start.elapsed() < Duration::from_millis(900), "at once");
    assert!(stderr.contains("received again"), "{stderr}");
}

/// A tree that ticks for ever, 1 ms of sleep a cycle.
fn busy_tree(name: &str) -> PathBuf {
    write(
        name,
        "trees:\n  t:\n    Repeat:\n      num_cycles: -1\n      child:\n        Sequence: [AlwaysSuccess: {}, Sleep: {msec: 1}]\n",
    )
}

/// Runs `tree` at 2 kHz with both traces (`tag`.jsonl and `tag`.json) and kills it with
/// -9 after `wait`. Every complete (newline-terminated) line of the JSON-lines trace must
/// parse: a kill arriving inside a write may leave an unterminated fragment at the very
/// end (Linux stops copying a write at a page boundary once the writer is killed), which
/// readers drop. The Chrome trace, when there is one, must parse; it is returned.
fn traces_after_kill_9(tree: &Path, tag: &str, wait: Duration) -> Option<serde_json::Value> {
    let json = dir().join(format!("{tag}.jsonl"));
    let chrome = dir().join(format!("{tag}.json"));
    let child = tines()
        .arg("run")
        .arg(tree)
        .args(["--rate", "2000", "--trace-json"])
        .arg(&json)
        .arg("--trace-chrome")
        .arg(&chrome)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(wait);
    signal(&child, "KILL");
    let _ = finish(child, Duration::from_secs(5));
    if let Ok(text) = std::fs::read_to_string(&json) {
        let complete = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
        for l in complete.lines() {
            serde_json::from_str::<serde_json::Value>(l).unwrap_or_else(|e| {
                panic!("json trace line after kill -9 at {wait:?} does not parse: {e}: {l}")
            });
        }
    }
    let text = std::fs::read_to_string(&chrome).ok()?;
    Some(serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!("chrome trace after kill -9 at {wait:?} does not parse: {e}: {text:?}")
    }))
}

/// Kills runs with -9 at random moments and parses both trace files each time.
#[test]
fn both_trace_files_parse_after_kill_9_at_random_moments() {
    let tree = busy_tree("busy.yaml");
    // A small xorshift: the moments differ run to run, the test stays deterministic in spirit.
    let mut x = (std::process::id() as u64) << 17 | 0x9e37;
    let mut events = 0;
    for i in 0..12 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let wait = Duration::from_millis(x % 400);
        if let Some(v) = traces_after_kill_9(&tree, &format!("k{i}"), wait) {
            events += v["traceEvents"].as_array().unwrap().len();
        }
    }
    assert!(events > 0, "some runs got far enough to trace");
}

#[test]
fn every_subcommand_has_help_and_completions_exist() {
    for sub in [
        "run",
        "validate",
        "show",
        "nodes",
        "plugins",
        "bench",
        "eval",
        "inspect",
        "completions",
    ] {
        let (code, stdout, stderr) = out(tines().args([sub, "--help"]));
        assert_eq!(code, 0, "{sub} --help: {stderr}");
        assert!(stdout.contains("Usage: tines"), "{sub}: {stdout}");
        assert!(!stdout.contains('\x1b'), "no colour off a terminal");
    }
    for shell in ["bash", "zsh", "fish"] {
        let (code, stdout, _) = out(tines().args(["completions", shell]));
        assert_eq!(code, 0);
        assert!(
            stdout.contains("validate") && stdout.contains("trace-chrome"),
            "{shell}"
        );
    }
}

#[test]
fn set_without_equals_and_unknown_flags_are_named() {
    let (code, _, err) = out(tines().args(["validate", "trees/demo.yaml", "--set", "services.x"]));
    assert_eq!(code, 2);
    assert!(
        err.contains("--set `services.x`: expected KEY=VALUE"),
        "{err}"
    );
    let (code, _, err) = out(tines().args(["run", "trees/demo.yaml", "--max-tick", "3"]));
    assert_eq!(code, 2);
    assert!(
        err.contains("unknown flag --max-tick; did you mean --max-ticks?"),
        "{err}"
    );
    let (code, _, err) = out(tines().args(["run", "trees/demo.yaml", "--max-ticks", "-1"]));
    assert_eq!(code, 2);
    assert!(
        err.contains("invalid value '-1' for '--max-ticks <N>'"),
        "{err}"
    );
}

#[test]
fn a_port_reading_an_empty_entry_is_named_by_port_and_entry() {
    let f = write(
        "empty.yaml",
        "trees:\n  t:\n    Repeat: {num_cycles: \"{n}\", child: {AlwaysSuccess: {}}}\n",
    );
    let (code, _, stderr) = out(tines().arg("run").arg(&f).arg("--simulated-time"));
    assert_eq!(code, 1);
    assert!(
        stderr.contains("port `num_cycles` reads the entry `n`, which holds nothing yet"),
        "{stderr}"
    );
}

#[test]
fn validate_nodes_and_plugins_do_not_create_services() {
    // FakeRobot refuses this config when it is created; checks must not create it.
    let cfg = write(
        "badrobot.yaml",
        "plugins: [test_plugin]\nservices:\n  robot: {type: FakeRobot, config: {x: not-a-number}}\n",
    );
    let tree = write(
        "needs.yaml",
        "plugins: [test_plugin]\ntrees:\n  t:\n    NeedsRobot: {}\n",
    );
    let pp = plugin_dir();
    for args in [
        vec!["validate", tree.to_str().unwrap()],
        vec!["show", tree.to_str().unwrap()],
        vec!["nodes"],
        vec!["plugins"],
    ] {
        let (code, stdout, stderr) = out(tines()
            .args(&args)
            .arg("--config")
            .arg(&cfg)
            .arg("--plugin-path")
            .arg(&pp));
        assert_eq!(code, 0, "{args:?}: {stdout}{stderr}");
    }
    let (code, _, stderr) = out(tines()
        .arg("run")
        .arg(&tree)
        .arg("--config")
        .arg(&cfg)
        .arg("--plugin-path")
        .arg(&pp));
    assert_eq!(code, 2, "run does create it: {stderr}");
    assert!(
        stderr.contains("badrobot.yaml:3:") && stderr.contains("service `robot`"),
        "{stderr}"
    );
    // An unknown service type is still caught without starting anything.
    let cfg = write(
        "typo.yaml",
        "plugins: [test_plugin]\nservices:\n  robot: {type: FakeRobott}\n",
    );
    let (code, _, stderr) = out(tines()
        .arg("validate")
        .arg(&tree)
        .arg("--config")
        .arg(&cfg)
        .arg("--plugin-path")
        .arg(&pp));
    assert_eq!(code, 1);
    assert!(
        stderr.contains("unknown service type `FakeRobott`")
            && stderr.contains("did you mean `FakeRobot`?"),
        "{stderr}"
    );
}

/// Three RUNNING leaves at three depths under a Parallel.
const THREE: &str = "plugins: [test_plugin]\ntrees:\n  t:\n    Sequence:\n      - NeedsRobot: {}\n      - Parallel:\n          success_count: -1\n          children:\n            - Sleep: {msec: 600000}\n            - Sequence:\n                - AlwaysSuccess\n                - Sleep: {msec: 600000}\n            - Timeout:\n                msec: 600000\n                child:\n                  Sleep: {msec: 600000}\n";

/// SIGTERM, SIGHUP and SIGINT each halt all three running leaves, every node before its
/// parent, tell the robot to stop, and make the Net F/T driver send stop-streaming to
/// the sensor before the process exits (a UDP stream outlives a process that forgets).
#[test]
fn a_signal_halts_every_running_node_deepest_first_and_stops_the_drivers() {
    use tines_netft::fake::{FakeConfig, FakeNetFt};
    let tree = write("three.yaml", THREE);
    let netft = plugin_dir().join(format!(
        "{}tines_netft{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    for (sig, code) in [("TERM", 143), ("HUP", 129), ("INT", 130)] {
        let fake = FakeNetFt::spawn(FakeConfig::default().with_rate(500.0));
        let cfg = write(
            &format!("netft-{sig}.yaml"),
            &format!(
                "plugins: [test_plugin, {:?}]\nservices:\n  robot: {{type: FakeRobot}}\n  ft:\n    type: NetFt\n    config: {{address: \"{}\"}}\n",
                netft.display().to_string(),
                fake.addr()
            ),
        );
        let child = spawn(&["--rate", "100", "--log", "tines=debug"], &tree, &cfg);
        let until = Instant::now() + Duration::from_secs(20);
        while !fake.stats().streaming && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(
            fake.stats().streaming,
            "SIG{sig}: the sensor streams to the run"
        );
        std::thread::sleep(Duration::from_millis(500));
        signal(&child, sig);
        let (c, stdout, stderr) = finish(child, Duration::from_secs(20));
        assert_eq!(c, code, "SIG{sig}: {stdout}{stderr}");
        assert!(
            stdout.contains(&format!("interrupted by SIG{sig}")),
            "SIG{sig}: {stdout}"
        );
        // The engine logs each halt after the node's children were halted.
        let halted: Vec<&str> = stderr
            .lines()
            .filter(|l| l.contains("halted") && l.contains("node="))
            .filter_map(|l| l.split("node=").nth(1))
            .map(|p| p.split_whitespace().next().unwrap_or(""))
            .collect();
        let sleeps = halted.iter().filter(|p| p.ends_with("/Sleep")).count();
        assert_eq!(
            sleeps, 3,
            "SIG{sig}: all three running leaves: {halted:?}\n{stderr}"
        );
        for (i, a) in halted.iter().enumerate() {
            for b in &halted[i + 1..] {
                assert!(
                    !b.starts_with(&format!("{a}/")),
                    "SIG{sig}: {a} halted before its descendant {b}: {halted:?}"
                );
            }
        }
        assert!(
            halted.contains(&"t/Sequence[1]/Parallel"),
            "SIG{sig}: the parent too: {halted:?}"
        );
        assert!(stderr.contains("FakeRobot: stop"), "SIG{sig}: {stderr}");
        let until = Instant::now() + Duration::from_secs(2);
        while fake.stats().streaming && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(
            !fake.stats().streaming,
            "SIG{sig}: the sensor was told to stop streaming"
        );
    }
}

/// Killed with -9 in its first 300 ms (while it starts, opens its traces, ticks its first
/// ticks), a run leaves each trace file absent or parseable, never empty or cut.
#[test]
fn trace_files_are_absent_or_complete_after_kill_9_while_starting() {
    let tree = busy_tree("busy2.yaml");
    let mut found = 0;
    for i in 0..15u64 {
        let wait = Duration::from_millis(20 * i);
        if let Some(v) = traces_after_kill_9(&tree, &format!("early{i}"), wait) {
            found += 1;
            assert!(v["traceEvents"].is_array());
        }
    }
    assert!(found > 0, "some runs got as far as opening their traces");
}

/// The case: with a node whose tick never returns, the first Ctrl-C alone says
/// what it does and ends the run (after the grace period), with the robot stopped.
#[test]
fn the_first_ctrl_c_ends_a_run_whose_tick_hangs() {
    let tree = write("hang3.yaml", HANG);
    let cfg = robot_config("");
    let child = spawn(&["--tick-deadline", "600"], &tree, &cfg);
    std::thread::sleep(Duration::from_millis(800));
    let start = Instant::now();
    signal(&child, "INT");
    let (code, stdout, stderr) = finish(child, Duration::from_secs(10));
    assert_eq!(code, 130, "{stdout}{stderr}");
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    assert!(
        stderr.contains("SIGINT received: halting the running nodes"),
        "the first Ctrl-C says what it does: {stderr}"
    );
    assert!(
        stdout.contains("SIGINT received: `t/Sequence[1]/Hang` has not returned"),
        "{stdout}"
    );
    assert!(stderr.contains("FakeRobot: stop"), "{stderr}");
}
