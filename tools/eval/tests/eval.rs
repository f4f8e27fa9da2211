//! Eval end to end on a two-item plate: resume after an interruption, shard + merge
//! against an unsharded run, and the HTML report. Kept short: 2 trees × 1 plate × 2
//! seeds, debug build.

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{root, scratch};
use tines_eval::eval::{self, EvalOptions};
use tines_eval::results::{self, JobResult};
use tines_eval::tables::Tables;

fn options(out: &Path) -> EvalOptions {
    let r = root();
    EvalOptions {
        trees: vec![r.join("trees/hapticvis.yaml"), r.join("trees/spanet.yaml")],
        plates: vec![r.join("tools/eval/tests/fixtures/tiny.yaml")],
        seeds: 2,
        jobs: 2,
        config: Some(r.join("config/sim.yaml")),
        out: out.to_path_buf(),
        rate_hz: 20.0,
        max_ticks: Some(4000),
        // The full trace, so the tests below compare it with the run record.
        trace_nodes: true,
        ..EvalOptions::default()
    }
}

/// What must agree between runs of the same jobs: identity, status and every count.
/// Tick counts and simulated times may differ by a tick: Classify runs inline or on a
/// worker thread depending on its wall-clock warm-up latency (`inline_below_ms`), which
/// a loaded machine can push over the limit.
fn comparable(rs: &[JobResult]) -> Vec<JobResult> {
    let mut v: Vec<JobResult> = rs
        .iter()
        .map(|r| JobResult {
            ticks: 0,
            sim_s: 0.0,
            ..r.comparable()
        })
        .collect();
    v.sort_by_key(|r| r.index);
    v
}

/// The unsharded, uninterrupted run everything else is compared with.
fn baseline() -> &'static (PathBuf, Vec<JobResult>) {
    static B: OnceLock<(PathBuf, Vec<JobResult>)> = OnceLock::new();
    B.get_or_init(|| {
        let out = scratch("full");
        let rep = eval::run(&options(&out)).unwrap();
        assert!(rep.errors.is_empty(), "{:?}", rep.errors);
        assert_eq!((rep.ran, rep.skipped, rep.remaining), (4, 0, 0));
        let rs = results::read(&out);
        assert_eq!(rs.len(), 4);
        assert!(
            rs.iter()
                .all(|r| r.summary.attempts > 0 && r.status == "SUCCESS"),
            "{rs:?}"
        );
        (out, rs)
    })
}

type Judged = (
    Option<u32>,
    String,
    String,
    Option<String>,
    Option<String>,
    bool,
);

/// A job's record without judgement times (see [`comparable`]).
fn record(dir: &Path, r: &JobResult) -> Vec<Judged> {
    tines_eval::sim_record::read_record(&dir.join(&r.dir).join("record.jsonl"))
        .into_iter()
        .map(|a| (a.item, a.food, a.primitive, a.label, a.failure, a.success))
        .collect()
}

#[test]
fn interrupted_eval_resumes_without_losing_or_duplicating_jobs() {
    let (full_dir, full) = baseline();
    let out = scratch("resumed");
    // The interruption: one job finished, a torn results line, and a half-written job
    // folder of a job that never finished.
    let rep = eval::run(&EvalOptions {
        max_jobs: Some(1),
        ..options(&out)
    })
    .unwrap();
    assert_eq!((rep.ran, rep.remaining), (1, 3));
    std::fs::OpenOptions::new()
        .append(true)
        .open(out.join("results.jsonl"))
        .and_then(|mut f| std::io::Write::write_all(&mut f, br#"{"job":"spanet/ti"#))
        .unwrap();
    let stale = out.join("jobs/tiny/spanet-s1");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("record.jsonl"), "{\"torn\n").unwrap();
    // Without --resume the folder is refused.
    assert!(eval::run(&options(&out)).unwrap_err().contains("--resume"));
    let rep = eval::run(&EvalOptions {
        resume: true,
        ..options(&out)
    })
    .unwrap();
    assert_eq!((rep.ran, rep.skipped, rep.remaining), (3, 1, 0));
    let rs = results::read(&out);
    let text = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    assert_eq!(
        text.lines()
            .filter(|l| l.starts_with("{\"job\":\"") && l.ends_with('}'))
            .count(),
        4,
        "no duplicate lines:\n{text}"
    );
    assert_eq!(comparable(&rs), comparable(full));
    for r in &rs {
        assert_eq!(record(&out, r), record(full_dir, r), "{}", r.job);
    }
    // Resuming a finished eval runs nothing.
    let rep = eval::run(&EvalOptions {
        resume: true,
        ..options(&out)
    })
    .unwrap();
    assert_eq!((rep.ran, rep.skipped), (0, 4));
    assert_eq!(results::read(&out).len(), 4);
}

#[test]
fn shards_merged_equal_the_unsharded_run() {
    let (full_dir, full) = baseline();
    let (a, b) = (scratch("shard1"), scratch("shard2"));
    for (d, s) in [(&a, (1, 2)), (&b, (2, 2))] {
        let rep = eval::run(&EvalOptions {
            shard: Some(s),
            jobs: 1,
            ..options(d)
        })
        .unwrap();
        assert_eq!(rep.ran, 2);
    }
    let ra = results::read(&a);
    let rb = results::read(&b);
    assert!(
        ra.iter().all(|x| !rb.iter().any(|y| y.job == x.job)),
        "disjoint shards"
    );
    let merged = scratch("merged");
    let m = eval::merge(&[a, b], &merged).unwrap();
    assert_eq!((m.results.len(), m.missing), (4, 0));
    assert_eq!(comparable(&results::read(&merged)), comparable(full));
    assert_eq!(
        Tables::of(&results::read(&merged)).render(),
        Tables::of(full).render()
    );
    for r in full {
        assert_eq!(record(&merged, r), record(full_dir, r), "{}", r.job);
        assert!(merged.join(&r.dir).join("trace.jsonl").is_file());
    }
}

#[test]
fn report_contains_every_plot_and_inspect_reads_a_job() {
    let (dir, rs) = baseline();
    let p = tines_eval::report::write(dir, rs).unwrap();
    let html = std::fs::read_to_string(&p).unwrap();
    assert!(html.contains("Table 1: items acquired / total attempts"));
    for (id, _) in tines_eval::report::PLOTS {
        assert!(html.contains(&format!("<figure id=\"{id}\">")), "{id}");
        let svg = std::fs::read_to_string(dir.join("plots").join(format!("{id}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("</svg>"), "{id}");
    }
    assert_eq!(
        html.matches("<svg").count(),
        tines_eval::report::PLOTS.len()
    );
    assert!(!html.contains("src=\"http"), "self-contained");
    // Every hapticvis probe made it into the probe data.
    let data = tines_eval::report::collect(dir, rs);
    assert!(data
        .probes
        .iter()
        .any(|p| p.method == "hapticvis" && p.p_vertical.is_some() && p.label.is_some()));
    assert!(data.node_time.contains_key("Probe"));
    assert!(
        data.probes.iter().any(|p| p.window.len() == 26),
        "probe force windows reach the report from the trace"
    );
    let hv = rs.iter().find(|r| r.method == "hapticvis").unwrap();
    let text = tines_eval::inspect::inspect(&dir.join(&hv.dir), None).unwrap();
    assert!(
        text.contains("probe: peak")
            && text.contains("decision:")
            && text.contains("judged:")
            && text.contains("└─ clear_plate"),
        "{text}"
    );
    let chrome = dir.join("chrome.json");
    let n = tines_eval::inspect::export_chrome(&dir.join(&hv.dir).join("trace.jsonl"), &chrome)
        .unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&chrome).unwrap()).unwrap();
    assert_eq!(v["traceEvents"].as_array().unwrap().len(), n);
}

/// The `Attempts` part of `tines inspect` (the rest holds wall-clock times).
fn timeline(text: &str) -> String {
    text.lines()
        .skip_while(|l| !l.starts_with("Attempts"))
        .take_while(|l| !l.starts_with("Node types"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Copies the shipped trees (`trees/`, `trees/common/`) to `dir/trees`, each file's text
/// through `rewrite` (which returns the new text and how many places it changed), and
/// links `dir/models` to the models (the trees name them relative to themselves). Returns
/// the changes counted over all files.
fn copy_trees(dir: &Path, mut rewrite: impl FnMut(String) -> (String, usize)) -> usize {
    let src = root().join("trees");
    let mut changed = 0;
    for sub in ["", "common"] {
        std::fs::create_dir_all(dir.join("trees").join(sub)).unwrap();
        for e in std::fs::read_dir(src.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "yaml") {
                continue;
            }
            let (text, n) = rewrite(std::fs::read_to_string(&p).unwrap());
            changed += n;
            std::fs::write(
                dir.join("trees").join(sub).join(p.file_name().unwrap()),
                text,
            )
            .unwrap();
        }
    }
    std::os::unix::fs::symlink(root().join("models"), dir.join("models")).unwrap();
    changed
}

/// Copies the trees with every `message:` of every `Log` replaced (see [`copy_trees`]).
fn trees_with_other_log_messages(dir: &Path) -> usize {
    let mut changed = 0;
    copy_trees(dir, |text| {
        let mut out = String::new();
        let mut n = 0;
        for (i, piece) in text.split("message: \"").enumerate() {
            if i == 0 {
                out.push_str(piece);
                continue;
            }
            let (_, rest) = piece.split_once('"').unwrap();
            changed += 1;
            n += 1;
            out.push_str(&format!("message: \"renamed log line {changed}\"{rest}"));
        }
        (out, n)
    })
}

/// The same jobs, counts and tables, the tree paths aside (the two runs read their trees
/// from different folders).
fn assert_same_results_but_tree(got: &[JobResult], want: &[JobResult]) {
    let same_tree = |v: Vec<JobResult>| -> Vec<JobResult> {
        v.into_iter()
            .map(|r| JobResult {
                tree: String::new(),
                ..r
            })
            .collect()
    };
    assert_eq!(same_tree(comparable(got)), same_tree(comparable(want)));
    assert_eq!(Tables::of(got).render(), Tables::of(want).render());
}

#[test]
fn renaming_every_log_message_changes_no_table_report_or_timeline() {
    let (dir, rs) = baseline();
    let renamed = scratch("renamed-logs");
    let n = trees_with_other_log_messages(&renamed);
    assert!(n >= 15, "only {n} Log messages rewritten");
    let out = renamed.join("eval");
    let o = options(&out);
    let rep = eval::run(&EvalOptions {
        trees: o
            .trees
            .iter()
            .map(|t| renamed.join("trees").join(t.file_name().unwrap()))
            .collect(),
        ..o
    })
    .unwrap();
    assert!(rep.errors.is_empty(), "{:?}", rep.errors);
    let rs2 = results::read(&out);
    assert_same_results_but_tree(&rs2, rs);
    let (d1, d2) = (
        tines_eval::report::collect(dir, rs),
        tines_eval::report::collect(&out, &rs2),
    );
    assert!(!d1.probes.is_empty());
    assert_eq!(format!("{:?}", d2.probes), format!("{:?}", d1.probes));
    assert_eq!(
        d2.node_time.keys().collect::<Vec<_>>(),
        d1.node_time.keys().collect::<Vec<_>>()
    );
    for r in rs {
        let a = tines_eval::inspect::inspect(&dir.join(&r.dir), None).unwrap();
        let b = tines_eval::inspect::inspect(&out.join(&r.dir), None).unwrap();
        assert!(timeline(&a).contains("outcome: "), "{a}");
        assert_eq!(timeline(&b), timeline(&a), "{}", r.job);
    }
    // The run record's timeline is the one the old log-text reader saw in the same run
    // (the log printed force windows to 3 decimals; the record keeps every digit).
    for r in rs {
        let job = dir.join(&r.dir);
        let from_logs = tines_eval::trace::read(&job.join("trace.jsonl")).unwrap();
        let rec = tines_record::read(&job.join(eval::RUN_RECORD)).unwrap();
        let from_record = tines_eval::trace::from_record(&rec, &Default::default());
        let key = |s: &tines_eval::trace::TraceSummary| {
            s.attempts
                .iter()
                .map(|a| {
                    let window: Vec<i64> = a
                        .force_window
                        .iter()
                        .map(|x| (x * 1e3).round() as i64)
                        .collect();
                    (
                        a.tick,
                        a.outcome.clone(),
                        a.p_vertical,
                        a.probe.clone(),
                        window,
                    )
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&from_record), key(&from_logs), "{}", r.job);
    }
}

/// By default a job's trace.jsonl leaves out the line per node tick (the run record has
/// them) and still gives the same attempt timeline as the run record.
#[test]
fn default_trace_has_no_node_lines_and_the_same_timeline() {
    let out = scratch("no-node-trace");
    let o = options(&out);
    let rep = eval::run(&EvalOptions {
        trees: vec![root().join("trees/hapticvis.yaml")],
        seeds: 1,
        jobs: 1,
        trace_nodes: false,
        ..o
    })
    .unwrap();
    assert!(rep.errors.is_empty(), "{:?}", rep.errors);
    let rs = results::read(&out);
    let (full_dir, full) = baseline();
    let r = &rs[0];
    let job = out.join(&r.dir);
    let text = std::fs::read_to_string(job.join("trace.jsonl")).unwrap();
    assert!(
        !text
            .lines()
            .any(|l| l.contains(r#""message":"close""#) && l.contains(r#""target":"tines::node""#)),
        "node lines in the default trace"
    );
    assert!(text.contains(r#""target":"tines::log""#), "Log events kept");
    let from_logs = tines_eval::trace::read(&job.join("trace.jsonl")).unwrap();
    let rec = tines_record::read(&job.join(eval::RUN_RECORD)).unwrap();
    let from_record = tines_eval::trace::from_record(&rec, &Default::default());
    let key = |s: &tines_eval::trace::TraceSummary| {
        s.attempts
            .iter()
            .map(|a| (a.tick, a.outcome.clone(), a.p_vertical, a.probe.clone()))
            .collect::<Vec<_>>()
    };
    assert!(!from_record.attempts.is_empty());
    assert_eq!(key(&from_logs), key(&from_record));
    // The same job with the full trace: the same record.
    let same = full.iter().find(|f| f.job == r.job).unwrap();
    assert_eq!(record(&out, r), record(full_dir, same));
}

/// The shipped trees with the attempt's node names and the decision's entry renamed:
/// read with the defaults they have no attempts; read with `--anchor` they give the
/// tables, report data and timelines of the shipped trees. A Slurm sweep's tasks get
/// the same `--anchor` arguments (the array script reruns `tines eval` with them).
#[test]
fn renamed_anchors_read_with_anchor_flags_give_the_same_tables_locally_and_on_slurm() {
    let (dir, rs) = baseline();
    let renamed = scratch("renamed-anchors");
    let renames = [
        ("name: attempt_begins", "name: begins_here"),
        ("name: attempt_acquired", "name: got_it"),
        ("name: attempt_failed", "name: missed_it"),
    ];
    let changed = copy_trees(&renamed, |mut text| {
        let mut n = 0;
        for (from, to) in renames {
            n += text.matches(from).count();
            text = text.replace(from, to);
        }
        (text, n)
    });
    assert!(changed >= 3, "only {changed} names renamed");
    let mut anchors = tines_eval::trace::Anchors::default();
    for kv in ["attempt=begins_here", "acquired=got_it", "failed=missed_it"] {
        anchors.set(kv).unwrap();
    }
    let out = renamed.join("eval");
    let o = options(&out);
    let o = EvalOptions {
        trees: o
            .trees
            .iter()
            .map(|t| renamed.join("trees").join(t.file_name().unwrap()))
            .collect(),
        anchors: anchors.clone(),
        ..o
    };
    // The Slurm path: the task's arguments carry the anchors, and parse back to them.
    let args = tines_eval::slurm::eval_args(&o).unwrap();
    let mut back = tines_eval::trace::Anchors::default();
    for w in args.windows(2).filter(|w| w[0] == "--anchor") {
        back.set(&w[1]).unwrap();
    }
    assert_eq!(back, anchors, "{args:?}");
    let script = tines_eval::slurm::array_script(
        &out,
        &tines_eval::slurm::SlurmSweep {
            kind: "eval".into(),
            shards: 2,
            shard_jobs: vec![2, 2],
            tines: "tines".into(),
            eval_args: args,
            opts: vec![],
        },
    );
    assert!(script.contains("--anchor attempt=begins_here"), "{script}");
    // The local path.
    let rep = eval::run(&o).unwrap();
    assert!(rep.errors.is_empty(), "{:?}", rep.errors);
    let rs2 = results::read(&out);
    assert_same_results_but_tree(&rs2, rs);
    for r in rs {
        let rec = tines_record::read(&out.join(&r.dir).join(eval::RUN_RECORD)).unwrap();
        let with_defaults = tines_eval::trace::from_record(&rec, &Default::default());
        assert!(
            with_defaults.attempts.is_empty(),
            "the defaults no longer match"
        );
        let renamed = tines_eval::trace::from_record(&rec, &anchors);
        let base = tines_record::read(&dir.join(&r.dir).join(eval::RUN_RECORD)).unwrap();
        let base = tines_eval::trace::from_record(&base, &Default::default());
        assert_eq!(renamed.attempts.len(), base.attempts.len(), "{}", r.job);
        assert!(!renamed.attempts.is_empty());
    }
}
