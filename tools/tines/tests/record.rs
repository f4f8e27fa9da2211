//! The run record and the view from the outside: `tines run --run-record` killed with
//! SIGKILL at random moments leaves a record valid up to its last complete line; a
//! live run followed by a real headless Chromium (Debian's `chromium`, which
//! tools/run-tests installs) shows the tree, its statuses and the blackboard; `tines
//! view FILE` replays a recorded run in the same page; the README's screenshot is
//! taken that way (`TINES_SCREENSHOT=path`).

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn tines() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tines"))
}

fn scratch(name: &str) -> PathBuf {
    tines_scratch::fresh(name)
}

/// A tree with a SubTree, names, a counter on the blackboard and a sleep per cycle;
/// `cycles` -1 runs until killed.
fn counting_tree(dir: &Path, cycles: i64) -> PathBuf {
    let p = dir.join("count.yaml");
    std::fs::write(
        &p,
        format!(
            r#"main: count
trees:
  count:
    Sequence:
      - Script: {{ name: start, code: "n := 0; goal := {cycles}" }}
      - Repeat:
          name: cycles
          num_cycles: {cycles}
          child:
            SubTree: {{ tree: step, n: "{{n}}" }}
      - Log: {{ name: finished, message: "counted to", value: "{{n}}" }}
  step:
    Sequence:
      - Script: {{ name: bump, code: "n := n + 1" }}
      - Log: {{ message: "step", value: "{{n}}" }}
      - Sleep: {{ name: pause, msec: 20 }}
"#
        ),
    )
    .unwrap();
    p
}

#[test]
fn a_run_killed_with_sigkill_leaves_a_record_valid_to_its_last_line() {
    let dir = scratch("kill");
    let tree = counting_tree(&dir, -1);
    // Different moments after the first tick is on disk (start-up time varies with the
    // machine's load), so that some kills land while a tick's lines are written.
    for (i, ms) in [0u64, 13, 77, 210, 433].into_iter().enumerate() {
        let rec = dir.join(format!("run{i}.jsonl"));
        let mut child = tines()
            .args([
                "run",
                tree.to_str().unwrap(),
                "--rate",
                "1000",
                "--run-record",
            ])
            .arg(&rec)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while !std::fs::read_to_string(&rec).is_ok_and(|t| t.contains("{\"k\":\"tick\"")) {
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "no tick recorded in 60 s"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(ms));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let r = tines_record::read(&rec).unwrap_or_else(|e| panic!("kill {i}: {e}"));
        assert!(r.unfinished, "no end line after SIGKILL");
        assert!(!r.nodes().is_empty() && !r.slots().is_empty());
        let ticks = r
            .records
            .iter()
            .filter(|x| matches!(x, tines_record::Record::Tick { .. }))
            .count();
        assert!(ticks > 0, "kill {i} after {ms} ms: no tick recorded");
        // Every line but a cut-short last one is a whole record.
        let text = std::fs::read_to_string(&rec).unwrap();
        let whole = text.lines().count() - usize::from(!text.ends_with('\n'));
        assert_eq!(r.records.len(), whole);
    }
}

/// The trace files are views of the record: what a run writes live with
/// `--trace-json`/`--trace-chrome` is what `tines view FILE --export-...` derives from
/// its record afterwards, byte for byte; and both hold every node result the record has.
#[test]
fn the_live_traces_are_the_ones_derived_from_the_record() {
    let dir = scratch("traces");
    let tree = counting_tree(&dir, 5);
    let (rec, json, chrome) = (dir.join("r.jsonl"), dir.join("t.jsonl"), dir.join("t.json"));
    let out = tines()
        .arg("run")
        .arg(&tree)
        .args(["--rate", "200", "--run-record"])
        .arg(&rec)
        .arg("--trace-json")
        .arg(&json)
        .arg("--trace-chrome")
        .arg(&chrome)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (json2, chrome2) = (dir.join("e.jsonl"), dir.join("e.json"));
    let out = tines()
        .arg("view")
        .arg(&rec)
        .arg("--export-json")
        .arg(&json2)
        .arg("--export-chrome")
        .arg(&chrome2)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(&json), read(&json2), "JSON lines: live == derived");
    assert_eq!(read(&chrome), read(&chrome2), "Chrome: live == derived");
    // Every result line of the record is a close line of the trace, with its path.
    let record = tines_record::RunRecord::parse(&read(&rec), "r").unwrap();
    let results = record
        .records
        .iter()
        .filter(|r| matches!(r, tines_record::Record::Status { .. }))
        .count();
    let lines: Vec<serde_json::Value> = read(&json)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let closes: Vec<_> = lines
        .iter()
        .filter(|v| v["target"] == "tines::node" && v["fields"]["message"] == "close")
        .collect();
    assert_eq!(closes.len(), results);
    // The named Script ran 5 times: 5 SUCCESS close lines at its path, the Log's event
    // under the Log's span each time.
    let bump = closes
        .iter()
        .filter(|v| v["span"]["node_name"] == "bump" && v["span"]["status"] == "SUCCESS")
        .count();
    assert_eq!(bump, 5);
    let steps = lines
        .iter()
        .filter(|v| v["target"] == "tines::log" && v["span"]["node_type"] == "Log")
        .count();
    assert_eq!(steps, 6, "5 steps and `counted to`");
    let c: serde_json::Value = serde_json::from_str(&read(&chrome)).unwrap();
    let spans = c["traceEvents"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| {
            e["ph"] == "X" && e["args"]["status"] == "SUCCESS" && e["args"]["node_type"] == "Sleep"
        })
        .count();
    assert_eq!(spans, 5, "one span per Sleep activation");
}

#[test]
fn a_record_that_is_not_one_is_refused_with_its_line() {
    common::tines_eval_beside();
    let dir = scratch("bad");
    let f = dir.join("bad.jsonl");
    std::fs::write(&f, "{\"k\":\"header\",\"format\":\"tines-run-record\",\"version\":1,\"started_unix_s\":0,\"tree_file\":\"t\",\"main\":\"t\",\"rate_hz\":20,\"simulated_time\":true,\"full_tensors\":false}\n{oops\n{\"k\":\"tick\",\"tick\":1,\"t\":0,\"status\":\"RUNNING\"}\n").unwrap();
    let (code, _, err) =
        common::out(tines().args(["view", f.to_str().unwrap(), "--addr", "127.0.0.1:0"]));
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("bad.jsonl:2:"), "{err}");
    std::fs::write(&f, "hello\n").unwrap();
    let (code, _, err) = common::out(tines().args(["inspect", f.to_str().unwrap()]));
    assert_ne!(code, 0);
    assert!(!err.contains("panicked"), "{err}");
}

/// Chromium from Debian (tools/run-tests installs it).
fn chromium() -> PathBuf {
    for c in ["chromium", "chromium-browser", "google-chrome"] {
        for d in std::env::var("PATH").unwrap_or_default().split(':') {
            let p = Path::new(d).join(c);
            if p.is_file() {
                return p;
            }
        }
    }
    panic!(
        "the view test needs Chromium: `apt-get install chromium` (tools/run-tests installs it)"
    );
}

/// Loads `url` in headless Chromium and returns the DOM after `budget_ms` of virtual time.
fn dump_dom(url: &str, budget_ms: u64, screenshot: Option<&Path>) -> String {
    let profile = scratch(&format!("chromium-{}", budget_ms));
    let mut c = Command::new(chromium());
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--hide-scrollbars",
        "--window-size=1280,860",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .arg(format!("--virtual-time-budget={budget_ms}"));
    match screenshot {
        Some(p) => c.arg(format!("--screenshot={}", p.display())),
        None => c.arg("--dump-dom"),
    };
    c.arg(url);
    let (code, out, err) = common::out(&mut c);
    assert_eq!(code, 0, "chromium failed: {err}");
    out
}

/// The `tines` child's stderr line naming the view's address.
fn view_url(child: &mut Child) -> String {
    let err = child.stderr.take().unwrap();
    let mut lines = BufReader::new(err).lines();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        let Some(Ok(l)) = lines.next() else { break };
        if let Some(u) = l.split("live view at ").nth(1) {
            // Keep draining stderr so the child never blocks on a full pipe.
            std::thread::spawn(move || for _ in lines.by_ref() {});
            return u.trim().to_string();
        }
    }
    panic!("tines run printed no view address");
}

fn row<'a>(dom: &'a str, path_end: &str) -> &'a str {
    let at = dom
        .find(&format!("{path_end}\" data-status"))
        .or_else(|| dom.find(path_end))
        .unwrap_or_else(|| panic!("no node row for {path_end} in\n{dom}"));
    &dom[at..(at + 300).min(dom.len())]
}

#[test]
fn chromium_follows_a_live_run_and_replays_its_record() {
    let dir = scratch("view");
    let tree = counting_tree(&dir, 40);
    let rec = dir.join("run.jsonl");
    // 40 cycles of a 20 ms sleep at 100 Hz: about a second, while the page follows it;
    // the view stays up a while after so a slow Chromium start still sees the end.
    let mut child = tines()
        .args([
            "run",
            tree.to_str().unwrap(),
            "--rate",
            "100",
            "--view",
            "127.0.0.1:0",
            "--view-hold",
            "30",
            "--run-record",
        ])
        .arg(&rec)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let url = view_url(&mut child);
    let dom = dump_dom(&url, 8000, None);
    let _ = child.kill();
    let _ = child.wait();
    for dom in [dom, replay(&rec)] {
        assert!(
            dom.contains("data-state=\"done\""),
            "page did not see the run end:\n{dom}"
        );
        assert!(dom.contains("done: SUCCESS"), "{dom}");
        // The tree: names shown, the SubTree collapsible, final statuses.
        assert!(
            dom.contains("<details open=\"\" class=\"subtree\">"),
            "{dom}"
        );
        for name in ["start", "cycles", "bump", "pause", "finished"] {
            assert!(
                dom.contains(&format!("\"{name}\"")),
                "name {name} missing:\n{dom}"
            );
        }
        assert!(row(&dom, "count/Sequence[2]/finished").contains("SUCCESS"));
        assert!(row(&dom, "count/Sequence[1]/cycles").contains("SUCCESS"));
        // 40 bumps, each its own SUCCESS; the counter's last value on the blackboard.
        let bump = row(&dom, "SubTree/Sequence[0]/bump");
        assert!(bump.contains("ok 40 / fail 0 / running 0"), "{bump}");
        let pause = row(&dom, "SubTree/Sequence[2]/pause");
        // Each 20 ms sleep is RUNNING for a tick or more (real time at 100 Hz).
        assert!(pause.contains("ok 40 / fail 0 / running "), "{pause}");
        let bb = &dom[dom.find("data-key=\"n\"").expect("entry n shown")..];
        assert!(bb[..200].contains("<td>40</td>"), "{}", &bb[..200]);
        assert!(dom.contains("frames lost: <span id=\"lost\">0</span>"));
    }
    if let Ok(p) = std::env::var("TINES_SCREENSHOT") {
        screenshot(&rec, Path::new(&p));
    }
}

/// `tines view FILE` in Chromium: the DOM once the replay has loaded.
fn replay(rec: &Path) -> String {
    view(rec, None)
}

fn screenshot(rec: &Path, out: &Path) {
    view(rec, Some(out));
}

/// Serves `rec` with `tines view` and loads its page in Chromium: the DOM, and a
/// screenshot in `shot` when given.
fn view(rec: &Path, shot: Option<&Path>) -> String {
    let mut child = tines()
        .args(["view", rec.to_str().unwrap(), "--addr", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line
        .split("view at ")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .to_string();
    let dom = dump_dom(&url, 3000, shot);
    let _ = child.kill();
    let _ = child.wait();
    dom
}
