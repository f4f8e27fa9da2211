//! A run record against the engine's own counters, and the reader on cut-short and
//! corrupt files.

use std::time::Duration;

use tines_engine::{Registry, TreeSource};
use tines_record::{Record, RecordOptions, Recorder, RunRecord};

fn scratch(name: &str) -> std::path::PathBuf {
    tines_scratch::folder("record").join(name)
}

const TREE: &str = r#"main: t
trees:
  t:
    Sequence:
      - Script: { name: init, code: "n := 1; f := 0.5; s := 'hi'" }
      - ReactiveSequence:
          - ScriptCondition: { code: "n < 100" }
          - RetryUntilSuccessful:
              num_attempts: 3
              child:
                Sequence:
                  - Script: { name: bump, code: "n += 1" }
                  - Sleep: { name: wait, msec: 100 }
                  - ScriptCondition: { name: odd, code: "n != 2 && n != 3" }
      - Timeout:
          msec: 100
          child:
            Sleep: { msec: 500 }
"#;

fn run(path: &std::path::Path) -> (RunRecord, Vec<(String, tines_engine::NodeStats)>) {
    let tf = scratch("t.yaml");
    std::fs::write(&tf, TREE).unwrap();
    let mut loaded = TreeSource::read(&tf)
        .compile(&Registry::with_builtins())
        .unwrap();
    let rec = Recorder::create(
        Some(path),
        &loaded.tree,
        &loaded.outline,
        &RecordOptions::default(),
    )
    .unwrap();
    loaded.tree.set_observer(Some(rec.observer()));
    let mut t = Duration::ZERO;
    let mut ticks = 0;
    loop {
        ticks += 1;
        let s = loaded.tree.tick(t);
        t += Duration::from_millis(50);
        if s.is_done() || ticks > 200 {
            break;
        }
    }
    loaded.tree.halt();
    rec.finish("done", ticks, t).unwrap();
    let stats = loaded
        .tree
        .node_stats()
        .map(|(p, _, s)| (p.to_string(), s))
        .collect();
    (tines_record::read(path).unwrap(), stats)
}

#[test]
fn counts_in_the_record_are_the_engines() {
    let path = scratch("counts.jsonl");
    let (r, stats) = run(&path);
    assert!(!r.truncated && !r.unfinished);
    let nodes = r.nodes();
    let mut seen = 0;
    for (path, s) in &stats {
        let id = nodes.iter().find(|n| &n.path == path).unwrap().id;
        let (mut ok, mut fail, mut running, mut halts) = (0, 0, 0, 0);
        for x in &r.records {
            match x {
                Record::Status {
                    node, status, runs, ..
                } if *node == id => {
                    running += runs;
                    match status.as_str() {
                        "SUCCESS" => ok += 1,
                        "FAILURE" => fail += 1,
                        "RUNNING" => running += 1,
                        _ => {}
                    }
                }
                Record::Halt { node, runs, .. } if *node == id => {
                    halts += 1;
                    running += runs;
                }
                _ => {}
            }
        }
        assert_eq!(
            (ok, fail, running, halts),
            (s.success, s.failure, s.running, s.halted),
            "{path}"
        );
        seen += 1;
    }
    assert!(seen >= 6);
    // Names and blackboard writes, typed.
    assert!(nodes.iter().any(|n| n.name.as_deref() == Some("bump")));
    let writes: Vec<(&str, &serde_json::Value)> = r
        .records
        .iter()
        .filter_map(|x| match x {
            Record::Write { key, value, .. } => Some((key.as_str(), value)),
            _ => None,
        })
        .collect();
    assert!(writes.contains(&("s", &serde_json::json!("hi"))));
    assert!(writes.contains(&("f", &serde_json::json!(0.5))));
    let n_writes: Vec<i64> = writes
        .iter()
        .filter(|w| w.0 == "n")
        .filter_map(|w| w.1.as_i64())
        .collect();
    assert_eq!(
        n_writes,
        (1..=n_writes.len() as i64).collect::<Vec<_>>(),
        "every write of n, in order"
    );
    // The Timeout's failure reason rides on its status line.
    assert!(r.records.iter().any(
        |x| matches!(x, Record::Status { status, reason: Some(_), .. } if status == "FAILURE")
    ));
    assert!(r.records.iter().any(|x| matches!(x, Record::Halt { .. })));
}

#[test]
fn every_cut_of_a_record_reads_up_to_its_last_whole_line() {
    let path = scratch("cut.jsonl");
    run(&path);
    let text = std::fs::read_to_string(&path).unwrap();
    let full = RunRecord::parse(&text, "x").unwrap().records.len();
    let lines: Vec<usize> = text.match_indices('\n').map(|(i, _)| i + 1).collect();
    // Cut at every byte of the first few kilobytes and at line ends throughout.
    let mut cuts: Vec<usize> = (1..text.len().min(3000)).collect();
    cuts.extend(lines.iter().copied());
    for cut in cuts {
        let part = &text[..cut];
        let whole = part.matches('\n').count();
        match RunRecord::parse(part, "x") {
            Ok(r) => {
                assert_eq!(r.records.len(), whole, "cut at {cut}");
                assert_eq!(r.truncated, !part.ends_with('\n'), "cut at {cut}");
                assert!(r.unfinished || cut == text.len(), "cut at {cut}");
            }
            // Only a cut inside the header leaves nothing to read.
            Err(e) => assert!(whole == 0, "cut at {cut}: {e}"),
        }
    }
    assert!(full > 30, "{full} records");
}

#[test]
fn corrupt_lines_and_foreign_files_are_refused_with_their_line() {
    let path = scratch("corrupt.jsonl");
    run(&path);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[5] = "{\"k\":\"status\",\"tick\":";
    let bad = lines.join("\n") + "\n";
    let e = RunRecord::parse(&bad, "f.jsonl").unwrap_err();
    assert!(e.starts_with("f.jsonl:6:"), "{e}");
    let e = RunRecord::parse("{\"traceEvents\":[]}\n", "g.json").unwrap_err();
    assert!(e.contains("g.json:1: not a tines run record"), "{e}");
    let newer = text.replacen("\"version\":1", "\"version\":99", 1);
    assert!(RunRecord::parse(&newer, "h").unwrap_err().contains("newer"));
    assert!(RunRecord::parse("", "e").unwrap_err().contains("empty"));
}

/// Floats written to a record read back bit for bit (serde_json's default parser may be
/// one unit in the last place off; eval compares values read from records with values
/// from the run itself).
#[test]
fn floats_read_back_from_a_record_are_the_same_bits() {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut values = vec![0.9909750178501001, 0.019428216831994635, 5.4030000000000005];
    for _ in 0..20_000 {
        // xorshift64: doubles of every exponent and mantissa (the finite ones).
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let v = f64::from_bits(x);
        if v.is_finite() {
            values.push(v);
        }
    }
    for v in values {
        let text =
            tines_record::format::value_json(&tines_engine::Value::Float(v), false).to_string();
        let back: f64 = serde_json::from_str(&text).unwrap();
        assert_eq!(
            back.to_bits(),
            v.to_bits(),
            "{v:?} written as {text} read back as {back:?}"
        );
    }
}
