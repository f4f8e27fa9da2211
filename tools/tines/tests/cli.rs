//! The `tines` command as a user runs it: exit codes, output, Ctrl-C.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{out, plugin_dir, tines};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = tines_scratch::folder("cli").join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn run_demo_tree_succeeds() {
    let (code, stdout, _) = out(tines().args(["run", "trees/demo.yaml", "--simulated-time"]));
    assert_eq!(code, 0);
    assert!(stdout.starts_with("demo: SUCCESS after "), "{stdout}");
    assert_eq!(stdout.lines().count(), 1, "a one-line result: {stdout}");
}

#[test]
fn run_exit_codes_follow_the_result() {
    let f = write("fail.yaml", "trees:\n  t:\n    AlwaysFailure: {}\n");
    let (code, stdout, _) = out(tines().arg("run").arg(&f));
    assert_eq!(code, 1);
    assert!(stdout.contains("t: FAILURE after 1 ticks"), "{stdout}");
    let f = write("slow.yaml", "trees:\n  t:\n    Sleep: {msec: 100000}\n");
    let (code, stdout, _) =
        out(tines()
            .arg("run")
            .arg(&f)
            .args(["--max-ticks", "5", "--simulated-time"]));
    assert_eq!(code, 3);
    assert!(
        stdout.contains("still RUNNING at the tick limit") && stdout.contains("halted 1"),
        "{stdout}"
    );
}

#[test]
fn simulated_time_advances_one_period_per_tick() {
    let f = write("sleep.yaml", "trees:\n  t:\n    Sleep: {msec: 1000}\n");
    let start = Instant::now();
    let (code, stdout, _) =
        out(tines()
            .arg("run")
            .arg(&f)
            .args(["--simulated-time", "--rate", "10"]));
    assert_eq!(code, 0);
    assert!(
        stdout.contains("after 11 ticks (1.000 s simulated"),
        "{stdout}"
    );
    assert!(
        start.elapsed() < Duration::from_millis(900),
        "faster than real time"
    );
}

#[test]
fn validate_lists_every_problem() {
    let f = write(
        "bad.yaml",
        "trees:\n  t:\n    Sequence:\n      - Slep: {msec: 1}\n      - Sleep: {msec: x}\n",
    );
    let (code, stdout, stderr) = out(tines().arg("validate").arg(&f));
    assert_eq!(code, 1, "{stdout}{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert!(
        lines[0].ends_with("bad.yaml:4:9: unknown node type `Slep`; did you mean `Sleep`?"),
        "{stderr}"
    );
    assert!(
        lines[1].contains("bad.yaml:5:23: port `msec` of Sleep is int"),
        "{stderr}"
    );
    assert!(lines[2].contains("2 problems"), "{stderr}");
    let (code, stdout, _) = out(tines().args(["validate", "trees/demo.yaml"]));
    assert_eq!(code, 0);
    assert!(stdout.contains("ok"));
}

#[test]
fn show_prints_text_dot_and_mermaid() {
    let (code, text, _) = out(tines().args(["show", "trees/demo.yaml"]));
    assert_eq!(code, 0);
    assert!(text.contains("└─ Log message=demo finished"), "{text}");
    assert!(text.contains("SubTree(visit) where={stop}"), "{text}");
    let (_, dot, _) = out(tines().args(["show", "trees/demo.yaml", "--format", "dot"]));
    assert!(
        dot.starts_with("digraph tree {") && dot.contains("->"),
        "{dot}"
    );
    let (_, mm, _) = out(tines().args(["show", "trees/demo.yaml", "--format", "mermaid"]));
    assert!(mm.starts_with("graph TD") && mm.contains("-->"), "{mm}");
    let (code, _, err) = out(tines().args(["show", "trees/demo.yaml", "--format", "svg"]));
    assert_eq!(code, 2);
    assert!(err.contains("invalid value 'svg' for '--format"), "{err}");
}

#[test]
fn nodes_lists_types_with_ports() {
    let (code, stdout, _) = out(tines().arg("nodes"));
    assert_eq!(code, 0);
    for name in [
        "Sequence",
        "ReactiveFallback",
        "Parallel",
        "RetryUntilSuccessful",
        "Timeout",
        "Loop",
        "SubTree",
        "Sleep",
        "Compare",
    ] {
        assert!(stdout.contains(&format!("{name} (")), "{name} missing");
    }
    assert!(
        stdout.contains("num_attempts")
            && stdout.contains("success_count")
            && stdout.contains("= -1"),
        "{stdout}"
    );
}

#[test]
fn bad_usage_is_a_clear_error() {
    let (code, _, err) = out(tines().args(["run", "--rat", "3", "x.yaml"]));
    assert_eq!(code, 2);
    assert!(err.contains("unknown flag --rat"), "{err}");
    let (code, _, err) = out(tines().args(["frobnicate"]));
    assert_eq!(code, 2);
    assert!(err.contains("unrecognized subcommand"), "{err}");
}

#[test]
fn ctrl_c_halts_running_nodes_before_exit() {
    let f = write(
        "long.yaml",
        "trees:\n  t:\n    Sequence:\n      - AlwaysSuccess: {}\n      - Sleep: {msec: 600000}\n",
    );
    let child = tines()
        .arg("run")
        .arg(&f)
        .args(["--rate", "100", "--log", "tines=debug"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let o = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stdout}{stderr}");
    assert!(
        // The Sleep and the Sequence waiting on it.
        stdout.contains("interrupted") && stdout.contains("halted 2 running node(s)"),
        "{stdout}"
    );
    assert!(
        stderr.contains("halted") && stderr.contains("t/Sequence[1]/Sleep"),
        "{stderr}"
    );
}

/// A plugin's typed event (`ctx.event(..).field(..).emit()`) lands in the run record
/// with its fields typed and the node that sent it.
#[test]
fn typed_plugin_events_keep_their_field_types_in_the_run_record() {
    // The isolated path (`isolate: process`) is tested in core/host/tests/isolate.rs.
    let f = write("typed.yaml", "plugins: [test_plugin]\ntrees:\n  t:\n    Sequence:\n      - Traced: {label: world}\n      - Ping: {}\n");
    let rec = f.with_extension("record.jsonl");
    let (code, stdout, stderr) = out(tines()
        .arg("run")
        .arg(&f)
        .arg("--plugin-path")
        .arg(plugin_dir())
        .arg("--run-record")
        .arg(&rec)
        .arg("--simulated-time"));
    assert_eq!(code, 0, "{stdout}{stderr}");
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&rec)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let nodes = lines.iter().find(|v| v["k"] == "tree").unwrap()["nodes"].clone();
    let ev = lines
        .iter()
        .find(|v| v["k"] == "event" && v["message"] == "traced")
        .unwrap_or_else(|| panic!("no typed event in {lines:?}"));
    let fields = &ev["fields"];
    assert_eq!(fields["label"], "world", "{ev}");
    assert_eq!(fields["answer"], 42);
    assert_eq!(fields["ratio"], 0.5);
    assert_eq!(fields["ok"], true);
    assert_eq!(fields["point"], serde_json::json!([1.0, 2.0]));
    assert_eq!(ev["plugin"], true);
    let node = ev["node"].as_u64().expect("sent by a node") as usize;
    assert_eq!(nodes[node]["type"], "Traced", "{ev}");
    assert_eq!(ev["target"], "t/Sequence[0]/Traced");
}

#[test]
fn plugin_events_land_in_the_json_trace_under_their_node_span() {
    let f = write("traced.yaml", "plugins: [test_plugin]\ntrees:\n  t:\n    Sequence:\n      - Traced: {label: world}\n      - Ping: {}\n");
    let trace = tines_scratch::folder("cli").join("trace.jsonl");
    let chrome = tines_scratch::folder("cli").join("trace.chrome.json");
    let (code, stdout, stderr) = out(tines()
        .arg("run")
        .arg(&f)
        .arg("--plugin-path")
        .arg(plugin_dir())
        .arg("--trace-json")
        .arg(&trace)
        .arg("--trace-chrome")
        .arg(&chrome)
        .arg("--simulated-time"));
    assert_eq!(code, 0, "{stdout}{stderr}");
    let text = std::fs::read_to_string(&trace).unwrap();
    let event = text
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|v| {
            v["fields"]["message"]
                .as_str()
                .is_some_and(|m| m.contains("plugin says world"))
        })
        .unwrap_or_else(|| panic!("no plugin event in:\n{text}"));
    let spans = event["spans"].as_array().expect("span list");
    // Innermost node span (the list runs from the tick down; the Sequence's is outside).
    let node = spans
        .iter()
        .rev()
        .find(|s| s["name"] == "node")
        .expect("inside a node span");
    assert_eq!(node["node_type"], "Traced");
    assert_eq!(node["path"], "t/Sequence[0]/Traced");
    assert!(
        spans
            .iter()
            .any(|s| s["name"] == "plugin_span" && s["name"] != "node"),
        "the plugin's own span is there too: {spans:?}"
    );
    assert!(event["fields"]["fields"]
        .as_str()
        .unwrap()
        .contains("answer=42"));
    // Node spans themselves are lines too, with their status.
    assert!(
        text.lines().any(|l| l.contains("\"span\":{")
            && l.contains("\"status\":\"SUCCESS\"")
            && l.contains("Ping")),
        "{text}"
    );
    // The Chrome trace is valid JSON with a complete event per node activation, laid
    // out on the wall clock: the Sequence's span holds its children's.
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&chrome).unwrap()).unwrap();
    let evs = c["traceEvents"].as_array().unwrap();
    let span = |path: &str| {
        evs.iter()
            .find(|e| e["ph"] == "X" && e["name"] == path)
            .unwrap_or_else(|| panic!("no span of {path}: {evs:?}"))
    };
    let (seq, traced) = (span("t/Sequence"), span("t/Sequence[0]/Traced"));
    assert_eq!(traced["args"]["status"], "SUCCESS");
    let (s0, s1) = (seq["ts"].as_f64().unwrap(), seq["dur"].as_f64().unwrap());
    let (t0, t1) = (
        traced["ts"].as_f64().unwrap(),
        traced["dur"].as_f64().unwrap(),
    );
    assert!(
        s0 <= t0 && t0 + t1 <= s0 + s1 + 1e-3,
        "{seq} holds {traced}"
    );
    // The plugin's event is an instant inside the node's span.
    let ev = evs
        .iter()
        .find(|e| {
            e["ph"] == "i"
                && e["name"]
                    .as_str()
                    .is_some_and(|m| m.contains("plugin says world"))
        })
        .expect("the plugin event");
    let at = ev["ts"].as_f64().unwrap();
    assert!(t0 <= at && at <= t0 + t1 + 1e-3, "{ev} inside {traced}");
}

#[test]
fn plugins_and_nodes_list_plugin_types() {
    let (code, stdout, stderr) = out(tines()
        .arg("plugins")
        .arg("--plugin-path")
        .arg(plugin_dir()));
    assert!(code == 0 || code == 1, "{stderr}");
    assert!(
        stdout.contains("test-rust")
            && stdout.contains("libtines_test_plugin")
            && stdout.contains("Ping")
            && stdout.contains("FakeRobot (Robot)"),
        "{stdout}"
    );
    let (code, stdout, _) = out(tines().arg("nodes").arg("--plugin-path").arg(plugin_dir()));
    assert_eq!(code, 0);
    assert!(
        stdout.contains("MakeTensor (action, ") && stdout.contains("libtines_test_plugin"),
        "{stdout}"
    );
}

#[test]
fn validate_checks_plugin_ports_without_ticking() {
    let f = write("badplugin.yaml", "plugins: [test_plugin]\ntrees:\n  t:\n    Sequence:\n      - Ping: {idd: 3}\n      - MakeTensor: {n: many}\n");
    let (code, _, stderr) = out(tines()
        .arg("validate")
        .arg(&f)
        .arg("--plugin-path")
        .arg(plugin_dir()));
    assert_eq!(code, 1);
    assert!(
        stderr.contains("badplugin.yaml:5:16: unknown port `idd` of Ping"),
        "{stderr}"
    );
    assert!(
        stderr.contains("badplugin.yaml:6:25: port `n` of MakeTensor is int"),
        "{stderr}"
    );
}

#[test]
fn eval_and_inspect_are_wired_in() {
    common::tines_eval_beside();
    let (code, _, stderr) = out(tines().args([
        "eval",
        "--plates",
        "config/plates/plate1.yaml",
        "--out",
        "/tmp/x",
    ]));
    assert_eq!(code, 2);
    assert!(stderr.contains("--trees"), "{stderr}");
    let (code, _, stderr) = out(tines().args(["eval", "merge", "--out", "/tmp/x"]));
    assert_eq!(code, 2);
    assert!(stderr.contains("<SHARD_DIR>"), "{stderr}");
    // A run's own trace, inspected.
    let dir = write("inspected.yaml", "trees:\n  t:\n    Sequence:\n      - Log: { message: \"attempt on item\", value: \"7\" }\n      - AlwaysSuccess: {}\n");
    let trace = dir.with_extension("jsonl");
    let (code, _, _) = out(tines().arg("run").arg(&dir).arg("--trace-json").arg(&trace));
    assert_eq!(code, 0);
    let chrome = dir.with_extension("chrome.json");
    let (code, stdout, stderr) = out(tines()
        .arg("inspect")
        .arg(&trace)
        .arg("--export-chrome")
        .arg(&chrome));
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("1 attempts") && stdout.contains("AlwaysSuccess  ok 1 / fail 0"),
        "{stdout}"
    );
    assert!(std::fs::read_to_string(&chrome)
        .unwrap()
        .contains("traceEvents"));
}

#[test]
fn tines_without_tines_eval_says_what_runs_eval_and_how_to_build_it() {
    // A `tines` alone in a folder, with nothing on PATH.
    let alone = Path::new(env!("CARGO_BIN_EXE_tines"))
        .parent()
        .unwrap()
        .join(format!("tines-alone-{}", std::process::id()));
    std::fs::create_dir_all(&alone).unwrap();
    let exe = alone.join("tines");
    let _ = std::fs::remove_file(&exe);
    if std::fs::hard_link(env!("CARGO_BIN_EXE_tines"), &exe).is_err() {
        std::fs::copy(env!("CARGO_BIN_EXE_tines"), &exe).unwrap();
    }
    for cmd in ["eval", "collect", "inspect"] {
        let (code, stdout, stderr) = out(Command::new(&exe).arg(cmd).env("PATH", ""));
        assert_eq!(code, 2, "{cmd}: {stdout}{stderr}");
        assert!(
            stderr.contains(&format!(
                "`tines {cmd}` is run by the `tines-eval` executable"
            )) && stderr.contains("cargo build --release -p tines-eval"),
            "{cmd}: {stderr}"
        );
    }
    // The generic commands need nothing beside it.
    let (code, _, stderr) = out(Command::new(&exe)
        .args(["run", "trees/demo.yaml", "--simulated-time"])
        .current_dir(root())
        .env("PATH", ""));
    assert_eq!(code, 0, "{stderr}");
    let (_, help, _) = out(Command::new(&exe).arg("--help"));
    for cmd in ["eval", "collect", "inspect"] {
        assert!(help.contains(&format!("\n  {cmd} ")), "{help}");
    }
    std::fs::remove_dir_all(&alone).unwrap();
}

/// `tines inspect` becomes the `tines-eval` process itself (exec): same pid, so a
/// signal sent to the pid `tines` was started as reaches the command, and its exit
/// status is the caller's.
#[cfg(target_os = "linux")]
#[test]
fn an_external_command_replaces_the_tines_process() {
    common::tines_eval_beside();
    let fifo = tines_scratch::path("cli-fifo");
    let _ = std::fs::remove_file(&fifo);
    let (code, _, err) = out(Command::new("mkfifo").arg(&fifo));
    assert_eq!(code, 0, "{err}");
    // Opening a FIFO with no writer blocks: the command waits there.
    let mut child = tines()
        .arg("inspect")
        .arg(&fifo)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let exe_link = PathBuf::from(format!("/proc/{}/exe", child.id()));
    let start = Instant::now();
    let mut exe = None;
    while start.elapsed() < Duration::from_secs(20) {
        if let Ok(p) = std::fs::read_link(&exe_link) {
            if p.file_name().is_some_and(|n| n == "tines-eval") {
                exe = Some(p);
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(exe.is_some(), "pid {} never became tines-eval", child.id());
    let (code, _, err) = out(Command::new("kill").args(["-TERM", &child.id().to_string()]));
    assert_eq!(code, 0, "{err}");
    let status = child.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(15), "{status:?}");
    std::fs::remove_file(&fifo).unwrap();
}
