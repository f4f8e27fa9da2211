//! Reading a run's trace: the JSON lines `tines run --trace-json` writes (and eval keeps
//! per job). Node spans carry `path`, `node_type` and `status`; their close lines carry
//! `time.busy`; `Log` nodes write `"{message} {value}"` under target `tines::log`; plugin
//! events arrive under `tines::plugin` with their fields as `k=v` text.
//!
//! The attempt timeline reads the messages the shipped bite-acquisition trees log
//! (`attempt on item`, `p_vertical`, `p_angled`, `decision`, `skewer stopped by`,
//! `outcome`) and the skills' `probe_contact` event (`probe contact` in older traces).

use std::io::BufRead;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Ticks and time of one node (by path).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NodeStat {
    pub path: String,
    pub node_type: String,
    pub success: u64,
    pub failure: u64,
    pub running: u64,
    /// Time inside the node's ticks (its children's included), ns.
    pub busy_ns: u64,
}

impl NodeStat {
    pub fn ticks(&self) -> u64 {
        self.success + self.failure + self.running
    }
}

/// The probe's contact event.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    pub peak_force: f64,
    pub contact_z: f64,
    pub onset_stamp: f64,
}

/// One attempt as the tree logged it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceAttempt {
    /// The tick at which the attempt began.
    pub tick: u64,
    /// The value logged with `attempt on item` (the detection).
    pub target: String,
    pub probe: Option<Probe>,
    pub p_vertical: Option<f64>,
    pub p_angled: Option<f64>,
    /// The probe's 26-sample force window (N), as the tree logged it.
    #[serde(default)]
    pub force_window: Vec<f64>,
    pub decision: Option<String>,
    pub stopped_by: Option<String>,
    /// `acquired` or `failed`, as logged.
    pub outcome: Option<String>,
    /// The first node failure inside the attempt: "NodeType: reason".
    pub failed: Option<String>,
}

/// What the eval keeps of a trace.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceSummary {
    pub ticks: u64,
    pub nodes: Vec<NodeStat>,
    pub attempts: Vec<TraceAttempt>,
}

/// "57.4µs", "1.20ms", "3.1s", "120ns" → ns.
pub fn parse_duration_ns(s: &str) -> Option<u64> {
    let s = s.trim();
    let split = s.find(|c: char| !(c.is_ascii_digit() || c == '.'))?;
    let (num, unit) = s.split_at(split);
    let v: f64 = num.parse().ok()?;
    let mul = match unit {
        "ns" => 1.0,
        "µs" | "us" => 1e3,
        "ms" => 1e6,
        "s" => 1e9,
        _ => return None,
    };
    Some((v * mul).round() as u64)
}

/// `k=v k2=v2` (as the host forwards plugin fields) → the value of `key`.
pub fn field<'a>(fields: &'a str, key: &str) -> Option<&'a str> {
    fields
        .split_whitespace()
        .find_map(|kv| kv.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
}

fn unquote(s: &str) -> String {
    s.trim().trim_matches('"').to_string()
}

/// The tick number a line belongs to (its outermost `tick` span).
pub fn tick_of(v: &Value) -> Option<u64> {
    if let Some(n) = v.pointer("/span/n").and_then(Value::as_u64) {
        if v.pointer("/span/name").and_then(Value::as_str) == Some("tick") {
            return Some(n);
        }
    }
    v.get("spans")?
        .as_array()?
        .iter()
        .find(|s| s.get("name").and_then(Value::as_str) == Some("tick"))?
        .get("n")?
        .as_u64()
}

/// Folds trace lines into a summary.
#[derive(Default)]
pub struct Reader {
    pub summary: TraceSummary,
    index: std::collections::HashMap<String, usize>,
    tick: u64,
}

impl Reader {
    pub fn line(&mut self, line: &str) {
        let Ok(v) = serde_json::from_str::<Value>(line) else {
            return;
        };
        self.value(&v);
    }

    pub fn value(&mut self, v: &Value) {
        if let Some(t) = tick_of(v) {
            self.tick = t;
            self.summary.ticks = self.summary.ticks.max(t);
        }
        let target = v.get("target").and_then(Value::as_str).unwrap_or("");
        let msg = v
            .pointer("/fields/message")
            .and_then(Value::as_str)
            .unwrap_or("");
        match (target, msg) {
            ("tines::node", "close") => {
                let (Some(path), Some(ty)) = (
                    v.pointer("/span/path").and_then(Value::as_str),
                    v.pointer("/span/node_type").and_then(Value::as_str),
                ) else {
                    return;
                };
                let i = *self.index.entry(path.to_string()).or_insert_with(|| {
                    self.summary.nodes.push(NodeStat {
                        path: path.to_string(),
                        node_type: ty.to_string(),
                        ..Default::default()
                    });
                    self.summary.nodes.len() - 1
                });
                let n = &mut self.summary.nodes[i];
                match v.pointer("/span/status").and_then(Value::as_str) {
                    Some("SUCCESS") => n.success += 1,
                    Some("FAILURE") => n.failure += 1,
                    Some("RUNNING") => n.running += 1,
                    _ => {}
                }
                // A trace derived from a run record folds RUNNING ticks into one line.
                n.running += v
                    .pointer("/fields/running_ticks")
                    .and_then(Value::as_u64)
                    .unwrap_or(0);
                n.busy_ns += v
                    .pointer("/fields/time.busy")
                    .and_then(Value::as_str)
                    .and_then(parse_duration_ns)
                    .unwrap_or(0);
            }
            ("tines::log", m) => self.log(m),
            // `probe_contact`: the typed event; `probe contact`: the log line before it.
            ("tines::plugin", "probe_contact" | "probe contact") => {
                let f = v
                    .pointer("/fields/fields")
                    .and_then(Value::as_str)
                    .unwrap_or("");
                let num = |k| field(f, k).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN);
                if let Some(a) = self.summary.attempts.last_mut() {
                    a.probe = Some(Probe {
                        peak_force: num("peak_force"),
                        contact_z: num("contact_z"),
                        onset_stamp: num("onset_stamp"),
                    });
                }
            }
            (_, m)
                if m.starts_with("failed: ")
                    && v.get("level").and_then(Value::as_str) == Some("WARN") =>
            {
                let ty = v
                    .pointer("/span/node_type")
                    .and_then(Value::as_str)
                    .unwrap_or("?");
                if let Some(a) = self.summary.attempts.last_mut() {
                    if a.failed.is_none() && a.outcome.is_none() {
                        a.failed = Some(format!("{ty}: {}", &m[8..]));
                    }
                }
            }
            _ => {}
        }
    }

    fn log(&mut self, m: &str) {
        if let Some(t) = m.strip_prefix("attempt on item ") {
            self.summary.attempts.push(TraceAttempt {
                tick: self.tick,
                target: t.to_string(),
                ..Default::default()
            });
            return;
        }
        let Some(a) = self.summary.attempts.last_mut() else {
            return;
        };
        if let Some(x) = m.strip_prefix("force window ") {
            // `tensor[26] [0.120, 0.340, ...]`, the engine's print of a small tensor.
            if let Some(body) = x.rsplit_once('[').map(|(_, b)| b.trim_end_matches(']')) {
                a.force_window = body
                    .split(',')
                    .filter_map(|v| v.trim().parse().ok())
                    .collect();
            }
        } else if let Some(x) = m.strip_prefix("p_vertical ") {
            a.p_vertical = x.trim().parse().ok();
        } else if let Some(x) = m.strip_prefix("p_angled ") {
            a.p_angled = x.trim().parse().ok();
        } else if let Some(x) = m.strip_prefix("decision ") {
            a.decision = Some(unquote(x));
        } else if let Some(x) = m.strip_prefix("skewer stopped by ") {
            a.stopped_by = Some(unquote(x));
        } else if let Some(x) = m.strip_prefix("outcome ") {
            if a.outcome.is_none() {
                a.outcome = Some(unquote(x));
            }
        }
    }
}

/// Reads a whole trace file.
pub fn read(path: &Path) -> Result<TraceSummary, String> {
    let f =
        std::fs::File::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut r = Reader::default();
    for line in std::io::BufReader::new(f).lines() {
        let Ok(line) = line else { break };
        r.line(&line);
    }
    Ok(r.summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration_ns("57.4µs"), Some(57_400));
        assert_eq!(parse_duration_ns("1.5ms"), Some(1_500_000));
        assert_eq!(parse_duration_ns("2s"), Some(2_000_000_000));
        assert_eq!(parse_duration_ns("120ns"), Some(120));
        assert_eq!(parse_duration_ns("x"), None);
    }

    #[test]
    fn reads_nodes_and_attempts() {
        let lines = [
            r#"{"level":"DEBUG","fields":{"message":"close","time.busy":"57.4µs","time.idle":"8.67µs"},"target":"tines::node","span":{"node_type":"TareSensor","path":"t/Sequence[0]/TareSensor","status":"SUCCESS","name":"node"},"spans":[{"n":1,"name":"tick"}]}"#,
            r#"{"level":"INFO","fields":{"message":"attempt on item [1, 2]","node":"t/Log"},"target":"tines::log","spans":[{"n":3,"name":"tick"}]}"#,
            r#"{"level":"INFO","fields":{"message":"probe contact","plugin_target":"tines_skills::skills","fields":"peak_force=0.31 contact_z=0.04 onset_stamp=5.9"},"target":"tines::plugin","spans":[{"n":5,"name":"tick"}]}"#,
            r#"{"level":"INFO","fields":{"message":"p_vertical 0.25","node":"t/Log"},"target":"tines::log","spans":[{"n":5,"name":"tick"}]}"#,
            r#"{"level":"INFO","fields":{"message":"decision \"angled\"","node":"t/Log"},"target":"tines::log","spans":[{"n":5,"name":"tick"}]}"#,
            r#"{"level":"WARN","fields":{"message":"failed: no food on the fork","node":"t/OnFork"},"target":"tines::node","span":{"node_type":"OnFork","path":"t/OnFork","name":"node"},"spans":[{"n":9,"name":"tick"}]}"#,
            r#"{"level":"INFO","fields":{"message":"outcome \"failed\"","node":"t/Log"},"target":"tines::log","spans":[{"n":9,"name":"tick"}]}"#,
            r#"{"level":"DEBUG","fields":{"message":"close","time.busy":"1.00ms","time.idle":"1µs"},"target":"tines::node","span":{"node_type":"TareSensor","path":"t/Sequence[0]/TareSensor","status":"RUNNING","name":"node"},"spans":[{"n":10,"name":"tick"}]}"#,
        ];
        let mut r = Reader::default();
        for l in lines {
            r.line(l);
        }
        let s = r.summary;
        assert_eq!(s.ticks, 10);
        assert_eq!(s.nodes.len(), 1);
        assert_eq!(
            (s.nodes[0].success, s.nodes[0].running, s.nodes[0].busy_ns),
            (1, 1, 1_057_400)
        );
        let a = &s.attempts[0];
        assert_eq!(a.tick, 3);
        assert_eq!(a.probe.as_ref().unwrap().peak_force, 0.31);
        assert_eq!(a.p_vertical, Some(0.25));
        assert_eq!(a.decision.as_deref(), Some("angled"));
        assert_eq!(a.outcome.as_deref(), Some("failed"));
        assert_eq!(a.failed.as_deref(), Some("OnFork: no food on the fork"));
    }
}

/// Where the attempt timeline is read from in a run record: node names (`name:` in the
/// tree) and blackboard keys, never log text. The defaults are the names the shipped
/// bite-acquisition trees give (see `trees/common/acquire.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Anchors {
    /// A node that finishes (SUCCESS) when an attempt begins.
    pub attempt: String,
    /// Nodes whose SUCCESS says how the attempt ended.
    pub acquired: String,
    pub failed: String,
    /// Blackboard keys: the attempt's target (its value when the attempt begins), and
    /// the values written during it.
    pub target: String,
    pub p_vertical: String,
    pub p_angled: String,
    pub decision: String,
    pub force_window: String,
    pub stopped_by: String,
    /// The plugin event the probe sends on contact, and its fields.
    pub probe_event: String,
}

impl Default for Anchors {
    fn default() -> Self {
        Anchors {
            attempt: "attempt_begins".into(),
            acquired: "attempt_acquired".into(),
            failed: "attempt_failed".into(),
            target: "item".into(),
            p_vertical: "p_vertical".into(),
            p_angled: "p_angled".into(),
            decision: "primitive".into(),
            force_window: "force_window".into(),
            stopped_by: "stopped_by".into(),
            probe_event: "probe_contact".into(),
        }
    }
}

impl Anchors {
    /// Every anchor as `(field, name)`, the field as `--anchor` names it.
    pub fn fields(&self) -> [(&'static str, &str); 10] {
        [
            ("attempt", &self.attempt),
            ("acquired", &self.acquired),
            ("failed", &self.failed),
            ("target", &self.target),
            ("p_vertical", &self.p_vertical),
            ("p_angled", &self.p_angled),
            ("decision", &self.decision),
            ("force_window", &self.force_window),
            ("stopped_by", &self.stopped_by),
            ("probe_event", &self.probe_event),
        ]
    }

    /// The `--anchor FIELD=NAME` arguments that give these anchors (the renamed ones).
    pub fn args(&self) -> Vec<String> {
        let default = Anchors::default();
        self.fields()
            .into_iter()
            .zip(default.fields())
            .filter(|((_, v), (_, d))| v != d)
            .flat_map(|((k, v), _)| ["--anchor".to_string(), format!("{k}={v}")])
            .collect()
    }

    /// Sets one anchor from `field=name` (eval's `--anchor`).
    pub fn set(&mut self, kv: &str) -> Result<(), String> {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("--anchor {kv}: expected FIELD=NAME"))?;
        let slot = match k {
            "attempt" => &mut self.attempt,
            "acquired" => &mut self.acquired,
            "failed" => &mut self.failed,
            "target" => &mut self.target,
            "p_vertical" => &mut self.p_vertical,
            "p_angled" => &mut self.p_angled,
            "decision" => &mut self.decision,
            "force_window" => &mut self.force_window,
            "stopped_by" => &mut self.stopped_by,
            "probe_event" => &mut self.probe_event,
            _ => return Err(format!("--anchor {kv}: unknown field `{k}` (attempt, acquired, failed, target, p_vertical, p_angled, decision, force_window, stopped_by, probe_event)")),
        };
        *slot = v.to_string();
        Ok(())
    }
}

/// A blackboard key matches an anchor by its name, in the root tree or any SubTree.
fn key_is(key: &str, want: &str) -> bool {
    key == want || key.rsplit_once('/').is_some_and(|(_, k)| k == want)
}

/// The summary of a run record: node counts and times from its status lines, attempts
/// from the nodes and entries `anchors` names.
pub fn from_record(rec: &tines_record::RunRecord, anchors: &Anchors) -> TraceSummary {
    use tines_record::format::{value_numbers, value_text};
    use tines_record::Record;
    let defs = rec.nodes();
    let named = |name: &str| -> Vec<bool> {
        defs.iter()
            .map(|n| n.name.as_deref() == Some(name))
            .collect()
    };
    let (is_attempt, is_acquired, is_failed) = (
        named(&anchors.attempt),
        named(&anchors.acquired),
        named(&anchors.failed),
    );
    let flag = |v: &[bool], id: u32| v.get(id as usize).copied().unwrap_or(false);
    let mut s = TraceSummary::default();
    let mut index: std::collections::HashMap<u32, usize> = Default::default();
    let mut target: Option<String> = None;
    for r in &rec.records {
        match r {
            Record::Status {
                tick,
                node,
                status,
                busy_us,
                runs,
                reason,
                ..
            } => {
                s.ticks = s.ticks.max(*tick);
                let def = defs.get(*node as usize);
                let i = *index.entry(*node).or_insert_with(|| {
                    s.nodes.push(NodeStat {
                        path: def.map(|d| d.path.clone()).unwrap_or_default(),
                        node_type: def.map(|d| d.ty.clone()).unwrap_or_default(),
                        ..Default::default()
                    });
                    s.nodes.len() - 1
                });
                let n = &mut s.nodes[i];
                n.running += runs;
                n.busy_ns += (busy_us * 1e3).round() as u64;
                match status.as_str() {
                    "SUCCESS" => n.success += 1,
                    "FAILURE" => n.failure += 1,
                    "RUNNING" => n.running += 1,
                    _ => {}
                }
                if status == "SUCCESS" && flag(&is_attempt, *node) {
                    s.attempts.push(TraceAttempt {
                        tick: *tick,
                        target: target.clone().unwrap_or_default(),
                        ..Default::default()
                    });
                    continue;
                }
                let Some(a) = s.attempts.last_mut() else {
                    continue;
                };
                if status == "SUCCESS" && a.outcome.is_none() {
                    if flag(&is_acquired, *node) {
                        a.outcome = Some("acquired".into());
                    } else if flag(&is_failed, *node) {
                        a.outcome = Some("failed".into());
                    }
                }
                if let (Some(why), true, None, None) =
                    (reason, status == "FAILURE", &a.failed, &a.outcome)
                {
                    let ty = def.map_or("?", |d| d.ty.as_str());
                    a.failed = Some(format!("{ty}: {why}"));
                }
            }
            Record::Halt {
                tick,
                node,
                runs,
                busy_us,
                ..
            } => {
                s.ticks = s.ticks.max(*tick);
                if let Some(&i) = index.get(node) {
                    s.nodes[i].running += runs;
                    s.nodes[i].busy_ns += (busy_us * 1e3).round() as u64;
                }
            }
            Record::Write {
                key, value, tick, ..
            } => {
                s.ticks = s.ticks.max(*tick);
                if key_is(key, &anchors.target) {
                    target = Some(value_text(value));
                }
                let Some(a) = s.attempts.last_mut() else {
                    continue;
                };
                if key_is(key, &anchors.p_vertical) {
                    a.p_vertical = value.as_f64();
                } else if key_is(key, &anchors.p_angled) {
                    a.p_angled = value.as_f64();
                } else if key_is(key, &anchors.decision) {
                    a.decision = Some(value_text(value));
                } else if key_is(key, &anchors.force_window) {
                    a.force_window = value_numbers(value);
                } else if key_is(key, &anchors.stopped_by) {
                    a.stopped_by = Some(value_text(value));
                }
            }
            Record::Event {
                message,
                fields,
                tick,
                ..
            } if *message == anchors.probe_event => {
                s.ticks = s.ticks.max(*tick);
                let num = |k: &str| fields.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
                if let Some(a) = s.attempts.last_mut() {
                    a.probe = Some(Probe {
                        peak_force: num("peak_force"),
                        contact_z: num("contact_z"),
                        onset_stamp: num("onset_stamp"),
                    });
                }
            }
            Record::Tick { tick, .. } | Record::End { tick, .. } => s.ticks = s.ticks.max(*tick),
            _ => {}
        }
    }
    s
}
