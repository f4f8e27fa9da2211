//! `tines inspect RUN`: a run's record (`tines run --run-record`, or an eval job folder
//! holding `run-record.jsonl` and the world's `record.jsonl`; a JSON-lines trace of
//! `--trace-json` is still read) as a per-attempt timeline,
//! per-node time and status counts, and the tree drawn with each node's counts; and its
//! export as Chrome trace-event JSON (Perfetto opens it).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::sim_record;
use crate::trace::{self, NodeStat};

/// The file of a run: the file itself, or in a job folder its run record (else, in a
/// folder from before run records, `trace.jsonl`).
pub fn trace_file(run: &Path) -> PathBuf {
    tines_cli::commands::run_record_file(run)
}

/// A run's summary from a run record (read by the node names and entries `anchors`
/// gives) or a JSON-lines trace.
pub fn summary_of(file: &Path, anchors: &trace::Anchors) -> Result<trace::TraceSummary, String> {
    if tines_record::read::is_run_record(file) {
        let rec = tines_record::read(file)?;
        Ok(trace::from_record(&rec, anchors))
    } else {
        let first = std::fs::read_to_string(file)
            .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        let first = first.lines().next().unwrap_or("");
        if serde_json::from_str::<Value>(first).map_or(true, |v| !v.is_object()) {
            return Err(format!(
                "{}:1: neither a run record (tines run --run-record) nor a JSON-lines trace",
                file.display()
            ));
        }
        trace::read(file)
    }
}

fn ms(ns: u64) -> String {
    format!("{:.1} ms", ns as f64 * 1e-6)
}

/// A path segment's sort key: `Name[i]` → (i, Name).
fn seg_key(s: &str) -> (u64, String) {
    match s.rsplit_once('[') {
        Some((n, i)) => (i.trim_end_matches(']').parse().unwrap_or(0), n.to_string()),
        None => (0, s.to_string()),
    }
}

#[derive(Default)]
struct Trie {
    children: BTreeMap<(u64, String), (String, Trie)>,
    stat: Option<NodeStat>,
}

impl Trie {
    fn insert(&mut self, segs: &[&str], stat: &NodeStat) {
        match segs.split_first() {
            None => self.stat = Some(stat.clone()),
            Some((s, rest)) => self
                .children
                .entry(seg_key(s))
                .or_insert_with(|| (s.to_string(), Trie::default()))
                .1
                .insert(rest, stat),
        }
    }

    fn draw(&self, out: &mut String, prefix: &str) {
        let n = self.children.len();
        for (i, (name, t)) in self.children.values().enumerate() {
            let last = i + 1 == n;
            let counts = match &t.stat {
                Some(s) => format!(
                    "  ok {} / fail {} / running {}  ({})",
                    s.success,
                    s.failure,
                    s.running,
                    ms(s.busy_ns)
                ),
                None => String::new(),
            };
            let _ = writeln!(
                out,
                "{prefix}{}{name}{counts}",
                if last { "└─ " } else { "├─ " }
            );
            t.draw(
                out,
                &format!("{prefix}{}", if last { "   " } else { "│  " }),
            );
        }
    }
}

/// The whole text of `tines inspect`.
pub fn inspect(run: &Path, record: Option<&Path>) -> Result<String, String> {
    let tf = trace_file(run);
    let ts = summary_of(&tf, &trace::Anchors::default())?;
    let rec_path = record.map(Path::to_path_buf).or_else(|| {
        tf.parent()
            .map(|d| d.join("record.jsonl"))
            .filter(|p| p.exists())
    });
    let record = rec_path
        .as_deref()
        .map(sim_record::read_record)
        .unwrap_or_default();
    let rate = 20.0;
    let ticks: Vec<u64> = ts.attempts.iter().map(|a| a.tick).collect();
    let mut judged: Vec<Vec<&sim_record::Attempt>> = vec![Vec::new(); ts.attempts.len()];
    for (r, i) in record.iter().zip(sim_record::pair(&ticks, &record, rate)) {
        if let Some(i) = i {
            judged[i].push(r);
        }
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} ticks, {} attempts{}",
        tf.display(),
        ts.ticks,
        ts.attempts.len(),
        rec_path
            .as_ref()
            .map(|p| format!(", record {}", p.display()))
            .unwrap_or_default()
    );
    let _ = writeln!(s, "\nAttempts (t = simulated seconds at {rate} Hz):");
    for (i, a) in ts.attempts.iter().enumerate() {
        let t = (a.tick.saturating_sub(1)) as f64 / rate;
        let _ = writeln!(s, "  #{i:<3} t={t:7.2}s  item {}", a.target);
        if let Some(p) = &a.probe {
            let _ = writeln!(
                s,
                "        probe: peak {:.3} N, contact z {:.1} mm, onset {:.3} s",
                p.peak_force,
                p.contact_z * 1e3,
                p.onset_stamp
            );
        }
        if a.p_vertical.is_some() || a.decision.is_some() {
            let f = |x: Option<f64>| x.map(|v| format!("{v:.3}")).unwrap_or("-".into());
            let _ = writeln!(
                s,
                "        decision: {} (p_vertical {}, p_angled {}){}",
                a.decision.as_deref().unwrap_or("-"),
                f(a.p_vertical),
                f(a.p_angled),
                a.stopped_by
                    .as_ref()
                    .map(|x| format!(", skewer stopped by {x}"))
                    .unwrap_or_default()
            );
        }
        let _ = writeln!(
            s,
            "        outcome: {}{}",
            a.outcome.as_deref().unwrap_or("-"),
            a.failed
                .as_ref()
                .map(|x| format!(" ({x})"))
                .unwrap_or_default()
        );
        for r in &judged[i] {
            let _ = writeln!(
                s,
                "        judged: {} (true class {}), {} performed: {}",
                r.food,
                r.label.as_deref().unwrap_or("-"),
                r.primitive,
                if r.success {
                    "success".to_string()
                } else {
                    r.failure.clone().unwrap_or("failure".into())
                }
            );
        }
    }
    let _ = writeln!(s, "\nNode types (time includes children):");
    let mut by_type: BTreeMap<&str, NodeStat> = BTreeMap::new();
    for n in &ts.nodes {
        let e = by_type.entry(&n.node_type).or_insert_with(|| NodeStat {
            node_type: n.node_type.clone(),
            ..Default::default()
        });
        e.success += n.success;
        e.failure += n.failure;
        e.running += n.running;
        e.busy_ns += n.busy_ns;
    }
    let mut types: Vec<&NodeStat> = by_type.values().collect();
    types.sort_by_key(|t| std::cmp::Reverse(t.busy_ns));
    let _ = writeln!(
        s,
        "  {:<26} {:>8} {:>8} {:>8} {:>8} {:>12} {:>10}",
        "type", "ticks", "success", "failure", "running", "total", "per tick"
    );
    for t in types {
        let per = t.busy_ns as f64 / t.ticks().max(1) as f64 * 1e-3;
        let _ = writeln!(
            s,
            "  {:<26} {:>8} {:>8} {:>8} {:>8} {:>12} {:>7.1} us",
            t.node_type,
            t.ticks(),
            t.success,
            t.failure,
            t.running,
            ms(t.busy_ns),
            per
        );
    }
    let _ = writeln!(
        s,
        "\nTree (nodes that ticked; ok / fail / running ticks, busy time):"
    );
    let mut trie = Trie::default();
    for n in &ts.nodes {
        let segs: Vec<&str> = n.path.split('/').collect();
        trie.insert(&segs, n);
    }
    trie.draw(&mut s, "  ");
    Ok(s)
}

/// "2026-12-12T05:52:36.659325Z" → µs since 1970.
pub fn parse_timestamp_us(t: &str) -> Option<f64> {
    let (date, time) = t.trim_end_matches('Z').split_once('T')?;
    let mut d = date.split('-').map(|x| x.parse::<i64>().ok());
    let (y, m, dd) = (d.next()??, d.next()??, d.next()??);
    let mut hms = time.split(':');
    let (h, mi, sec): (f64, f64, f64) = (
        hms.next()?.parse().ok()?,
        hms.next()?.parse().ok()?,
        hms.next()?.parse().ok()?,
    );
    // Days from civil (proleptic Gregorian).
    let y2 = if m <= 2 { y - 1 } else { y };
    let era = y2.div_euclid(400);
    let yoe = y2 - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + dd - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146097 + doe - 719468;
    Some(((days as f64 * 86400.0) + h * 3600.0 + mi * 60.0 + sec) * 1e6)
}

/// Writes Chrome trace-event JSON. From a run record: the trace `tines run
/// --trace-chrome` writes, derived the same way ([`tines_record::traces`]).
/// From a JSON-lines trace: a complete event per closed node or tick span (its
/// start taken as the close time less busy and idle time), an instant event per log line.
pub fn export_chrome(trace_path: &Path, out: &Path) -> Result<usize, String> {
    if tines_record::read::is_run_record(trace_path) {
        let rec = tines_record::read(trace_path)?;
        return tines_record::traces::export(&rec, None, Some(out));
    }
    let f = std::fs::File::open(trace_path)
        .map_err(|e| format!("cannot read {}: {e}", trace_path.display()))?;
    let mut events: Vec<Value> = Vec::new();
    let mut t0: Option<f64> = None;
    for line in std::io::BufReader::new(f).lines() {
        let Ok(line) = line else { break };
        let Ok(v) = serde_json::from_str::<Value>(&line) else {
            continue;
        };
        let Some(ts) = v
            .get("timestamp")
            .and_then(Value::as_str)
            .and_then(parse_timestamp_us)
        else {
            continue;
        };
        let base = *t0.get_or_insert(ts);
        let msg = v
            .pointer("/fields/message")
            .and_then(Value::as_str)
            .unwrap_or("");
        let target = v.get("target").and_then(Value::as_str).unwrap_or("");
        if msg == "close" {
            let dur = |k: &str| {
                v.pointer(&format!("/fields/{k}"))
                    .and_then(Value::as_str)
                    .and_then(trace::parse_duration_ns)
                    .unwrap_or(0) as f64
                    * 1e-3
            };
            let (busy, idle) = (dur("time.busy"), dur("time.idle"));
            let span = v.get("span").cloned().unwrap_or(Value::Null);
            let name = if target == "tines::tick" {
                format!(
                    "tick {}",
                    span.get("n").and_then(Value::as_u64).unwrap_or(0)
                )
            } else {
                span.get("node_type")
                    .and_then(Value::as_str)
                    .unwrap_or("span")
                    .to_string()
            };
            events.push(json!({"name": name, "cat": target, "ph": "X", "ts": ts - base - busy - idle, "dur": busy + idle, "pid": 1, "tid": 1, "args": span}));
        } else {
            events.push(json!({"name": msg, "cat": target, "ph": "i", "s": "t", "ts": ts - base, "pid": 1, "tid": 1, "args": v.get("fields").cloned().unwrap_or(Value::Null)}));
        }
    }
    let n = events.len();
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?,
    );
    serde_json::to_writer(
        &mut w,
        &json!({"traceEvents": events, "displayTimeUnit": "ms"}),
    )
    .map_err(|e| e.to_string())?;
    w.flush().map_err(|e| e.to_string())?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps() {
        assert_eq!(
            parse_timestamp_us("1970-01-01T00:00:01.5Z"),
            Some(1_500_000.0)
        );
        // 2000-03-01 is day 11017.
        assert_eq!(
            parse_timestamp_us("2000-03-01T00:00:00Z"),
            Some(11017.0 * 86400.0 * 1e6)
        );
    }

    #[test]
    fn segments_sort_by_child_index() {
        assert!(seg_key("Sequence[10]") > seg_key("Sequence[2]"));
        assert_eq!(seg_key("Probe"), (0, "Probe".into()));
    }
}
