//! The two trace files, derived from a run record: JSON lines (`tines run --trace-json`)
//! and Chrome trace-event JSON (`--trace-chrome`, which Perfetto and chrome://tracing
//! open). The record is the one source of truth: a running process feeds its record
//! chunks to [`TraceFiles`] on a thread of their own ([`follow`]), and a recorded file
//! gives the same files afterwards ([`export`], `tines view FILE --export-json OUT
//! --export-chrome OUT`).
//!
//! JSON lines keep the shape of the tracing subscriber's JSON output they replace: a
//! node's result is a `tines::node` "close" line whose `span` holds `path`, `node_type`
//! and `status` (`fields.time.busy` its busy time, `fields.running_ticks` the RUNNING
//! ticks folded into it), a failure reason a WARN line `failed: ...`, an event a line
//! with `fields.message`, its fields, and the node it happened in as `span` (plugin
//! events under `tines::plugin`, their fields also as `k=v` text in `fields.fields`).
//! `spans` lists the `tick`, the node's ancestors and the plugin's own spans.
//!
//! The Chrome trace has one complete (`X`) event per node activation, from the node
//! entering RUNNING (or its single tick) to its result or halt, named by the node's path;
//! an instant event per event. Both files stay valid after any interruption, kill -9
//! included: JSON lines get whole lines per write; the Chrome trace always ends in
//! `]}`, each batch of events written over the trailer with a fresh one, in one
//! positioned write.

use std::fmt::Write as _;
use std::fs::File;
use std::io::Write as _;
use std::os::unix::fs::FileExt;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use serde_json::{json, Map, Value as Json};

use crate::format::{value_text, NodeDef, Record};
use crate::read::RunRecord;

/// Where the derived traces go; either may be absent.
pub struct TraceFiles {
    json: Option<File>,
    chrome: Option<Chrome>,
    nodes: Vec<NodeDef>,
    /// Per node, formatted once: its span object without the closing brace, its
    /// ancestors' spans (`,{..},{..}`, root excluded), and its path as a JSON string.
    span_open: Vec<String>,
    ancestors: Vec<String>,
    path_json: Vec<String>,
    started_unix_s: f64,
    /// Activation start (µs) of each node that entered RUNNING.
    open: std::collections::HashMap<u32, f64>,
    json_buf: String,
    chrome_buf: String,
    /// Chrome events derived so far.
    pub chrome_events: usize,
    /// The first write error; that file is not written past it.
    pub error: Option<String>,
    /// Whether the JSON lines include every node result and halt.
    node_lines: bool,
}

/// The Chrome trace's file: the next event goes at `at`, over the trailer.
struct Chrome {
    file: File,
    at: u64,
    first: bool,
}

const CHROME_HEAD: &str = "{\"traceEvents\":[\n";
const CHROME_TRAILER: &str = "\n],\"displayTimeUnit\":\"ms\"}\n";

/// Creates `path` holding `head`, in one step as others see it: a kill at any moment
/// leaves no file or a complete one, never an empty one (it is written beside `path`,
/// then renamed over it). A path that exists and is not a regular file (a FIFO,
/// `/dev/stdout`) is opened as it is.
fn create_complete(path: &Path, head: &[u8]) -> std::io::Result<File> {
    let special = std::fs::metadata(path).is_ok_and(|m| !m.is_file());
    let Some(name) = path.file_name().filter(|_| !special) else {
        let file = File::create(path)?;
        file.write_all_at(head, 0)?;
        return Ok(file);
    };
    let tmp = path.with_file_name(format!(
        ".{}.{}.partial",
        name.to_string_lossy(),
        std::process::id()
    ));
    let file = File::create(&tmp)?;
    if let Err(e) = file
        .write_all_at(head, 0)
        .and_then(|()| std::fs::rename(&tmp, path))
    {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    Ok(file)
}

impl TraceFiles {
    /// Creates the files (a JSON-lines file empty, a Chrome trace as an empty valid
    /// trace), so a bad path is refused before the run starts.
    pub fn create(json: Option<&Path>, chrome: Option<&Path>) -> Result<Self, String> {
        let json = match json {
            Some(p) => {
                Some(File::create(p).map_err(|e| format!("cannot create {}: {e}", p.display()))?)
            }
            None => None,
        };
        let chrome = match chrome {
            Some(p) => Some(Chrome {
                file: create_complete(p, format!("{CHROME_HEAD}{CHROME_TRAILER}").as_bytes())
                    .map_err(|e| format!("cannot create {}: {e}", p.display()))?,
                at: CHROME_HEAD.len() as u64,
                first: true,
            }),
            None => None,
        };
        Ok(TraceFiles {
            json,
            chrome,
            nodes: Vec::new(),
            span_open: Vec::new(),
            ancestors: Vec::new(),
            path_json: Vec::new(),
            started_unix_s: 0.0,
            open: Default::default(),
            json_buf: String::new(),
            chrome_buf: String::new(),
            chrome_events: 0,
            error: None,
            node_lines: true,
        })
    }

    /// Leaves the JSON-lines file without its per-node result and halt lines (failures
    /// with their reasons, and every event, stay): eval's default, where those lines were
    /// 94% of a job's trace and the run record beside it holds every transition.
    pub fn without_node_lines(mut self) -> Self {
        self.node_lines = false;
        self
    }

    /// Whether any file is being written.
    pub fn is_empty(&self) -> bool {
        self.json.is_none() && self.chrome.is_none()
    }

    /// Derives the lines of a chunk of record text (whole lines, as the recorder
    /// writes them) and writes them.
    pub fn feed_text(&mut self, chunk: &str) {
        for line in chunk.lines() {
            if let Ok(r) = serde_json::from_str::<Record>(line) {
                self.feed(&r);
            }
        }
        self.write();
    }

    /// Derives one record's trace lines (written by the next [`TraceFiles::write`]).
    pub fn feed(&mut self, r: &Record) {
        match r {
            Record::Header { started_unix_s, .. } => self.started_unix_s = *started_unix_s,
            Record::Tree { nodes } => self.set_nodes(nodes),
            Record::Status {
                tick,
                t,
                node,
                status,
                busy_us,
                runs,
                reason,
                wall_us,
            } => {
                let end = wall_us.unwrap_or(t * 1e6);
                if let Some(reason) = reason {
                    let fields =
                        json!({"message": format!("failed: {reason}"), "node": self.path(*node)});
                    self.json_line(
                        end,
                        "WARN",
                        "tines::node",
                        &fields.to_string(),
                        *tick,
                        Some(*node),
                        None,
                        &[],
                    );
                }
                if self.node_lines {
                    // Hand-formatted (the busiest lines), the same JSON as serde's.
                    let busy = Duration::from_nanos((busy_us * 1e3).round().max(0.0) as u64);
                    let mut fields = format!("{{\"message\":\"close\",\"time.busy\":\"{busy:?}\"");
                    if *runs > 0 {
                        let _ = write!(fields, ",\"running_ticks\":{runs}");
                    }
                    fields.push('}');
                    self.json_line(
                        end,
                        "DEBUG",
                        "tines::node",
                        &fields,
                        *tick,
                        Some(*node),
                        Some(status),
                        &[],
                    );
                }
                if status == "RUNNING" && *runs == 0 {
                    self.open.insert(*node, end - busy_us);
                    return;
                }
                let start = self.open.remove(node).unwrap_or(end - busy_us);
                self.chrome_span(
                    *node,
                    start,
                    end,
                    status,
                    *tick,
                    *runs,
                    *busy_us,
                    reason.as_deref(),
                );
            }
            Record::Halt {
                tick,
                t,
                node,
                wall_us,
                ..
            } => {
                let end = wall_us.unwrap_or(t * 1e6);
                if self.node_lines {
                    self.json_line(
                        end,
                        "DEBUG",
                        "tines::node",
                        r#"{"message":"halt"}"#,
                        *tick,
                        Some(*node),
                        Some("HALTED"),
                        &[],
                    );
                }
                let start = self.open.remove(node).unwrap_or(end);
                self.chrome_span(*node, start, end, "HALTED", *tick, 0, 0.0, None);
            }
            Record::Event {
                tick,
                t,
                level,
                target,
                message,
                fields,
                plugin,
                node,
                spans,
                wall_us,
            } => {
                let at = wall_us.unwrap_or(t * 1e6);
                let mut f = Map::new();
                f.insert("message".into(), json!(message));
                let trace_target = if *plugin {
                    f.insert("plugin_target".into(), json!(target));
                    let text: Vec<String> = fields
                        .iter()
                        .map(|(k, v)| format!("{k}={}", value_text(v)))
                        .collect();
                    if !text.is_empty() {
                        f.insert("fields".into(), json!(text.join(" ")));
                    }
                    "tines::plugin"
                } else {
                    target.as_str()
                };
                for (k, v) in fields {
                    f.entry(k.clone()).or_insert_with(|| v.clone());
                }
                self.json_line(
                    at,
                    level,
                    trace_target,
                    &Json::Object(f).to_string(),
                    *tick,
                    *node,
                    None,
                    spans,
                );
                let args = json!({"level": level, "target": target, "tick": tick,
                    "node": node.map(|n| self.path(n)), "fields": fields});
                self.chrome_event(message, "i", at, None, args);
            }
            _ => {}
        }
    }

    fn path(&self, id: u32) -> String {
        self.nodes
            .get(id as usize)
            .map_or_else(|| format!("node {id}"), |n| n.path.clone())
    }

    /// Formats what every line of a node repeats, once per tree.
    fn set_nodes(&mut self, nodes: &[NodeDef]) {
        self.nodes = nodes.to_vec();
        self.span_open = nodes
            .iter()
            .map(|n| {
                let mut o = format!(
                    "{{\"name\":\"node\",\"path\":{},\"node_type\":{}",
                    json_str(&n.path),
                    json_str(&n.ty)
                );
                if let Some(name) = &n.name {
                    let _ = write!(o, ",\"node_name\":{}", json_str(name));
                }
                o
            })
            .collect();
        self.path_json = nodes.iter().map(|n| json_str(&n.path)).collect();
        self.ancestors = nodes
            .iter()
            .map(|n| {
                let mut chain = Vec::new();
                let mut at = n.parent;
                while let Some(i) = at {
                    chain.push(i);
                    at = nodes.get(i as usize).and_then(|p| p.parent);
                    if chain.len() > nodes.len() {
                        break;
                    }
                }
                // The root (the main tree's name) is not an engine node: left out.
                chain.pop();
                chain
                    .iter()
                    .rev()
                    .filter_map(|&i| self.span_open.get(i as usize))
                    .map(|o| format!(",{o}}}"))
                    .collect()
            })
            .collect();
    }

    /// One JSON line: `span` is node `node`'s (with `status` if given), `spans` the
    /// tick, the node's ancestors and itself, then the plugin spans. `fields` is JSON.
    #[allow(clippy::too_many_arguments)]
    fn json_line(
        &mut self,
        at_us: f64,
        level: &str,
        target: &str,
        fields: &str,
        tick: u64,
        node: Option<u32>,
        status: Option<&str>,
        plugin_spans: &[String],
    ) {
        if self.json.is_none() {
            return;
        }
        let b = &mut self.json_buf;
        let _ = write!(
            b,
            "{{\"timestamp\":\"{}\",\"level\":{},\"fields\":{fields},\"target\":{}",
            rfc3339(self.started_unix_s + at_us * 1e-6),
            json_str(level),
            json_str(target)
        );
        let own = node
            .and_then(|id| self.span_open.get(id as usize).map(|o| (id, o)))
            .map(|(id, open)| {
                let own = match status {
                    Some(s) => format!("{open},\"status\":{}}}", json_str(s)),
                    None => format!("{open}}}"),
                };
                (id, own)
            });
        if let Some((_, o)) = &own {
            b.push_str(",\"span\":");
            b.push_str(o);
        }
        let _ = write!(b, ",\"spans\":[{{\"name\":\"tick\",\"n\":{tick}}}");
        if let Some((id, o)) = &own {
            b.push_str(self.ancestors.get(*id as usize).map_or("", String::as_str));
            b.push(',');
            b.push_str(o);
        }
        for s in plugin_spans {
            let _ = write!(
                b,
                ",{{\"name\":\"plugin_span\",\"span_name\":{}}}",
                json_str(s)
            );
        }
        b.push_str("]}\n");
    }

    /// A node activation's complete event, hand-formatted (one per node result).
    #[allow(clippy::too_many_arguments)]
    fn chrome_span(
        &mut self,
        node: u32,
        start: f64,
        end: f64,
        status: &str,
        tick: u64,
        runs: u64,
        busy_us: f64,
        reason: Option<&str>,
    ) {
        let Some(c) = &self.chrome else {
            return;
        };
        let b = &mut self.chrome_buf;
        if !c.first || !b.is_empty() {
            b.push_str(",\n");
        }
        let path = self
            .path_json
            .get(node as usize)
            .cloned()
            .unwrap_or_else(|| json_str(&format!("node {node}")));
        let ty = self.nodes.get(node as usize).map_or("", |n| n.ty.as_str());
        let _ = write!(
            b,
            "{{\"name\":{path},\"ph\":\"X\",\"ts\":{},\"pid\":1,\"tid\":1,\"args\":{{\"path\":{path},\"node_type\":{},\"status\":{},\"tick\":{tick},\"running_ticks\":{runs},\"busy_us\":{},\"reason\":{}}},\"dur\":{},\"cat\":\"node\"}}",
            num(start),
            json_str(ty),
            json_str(status),
            num(busy_us),
            reason.map_or_else(|| "null".to_string(), json_str),
            num((end - start).max(0.0)),
        );
        self.chrome_events += 1;
    }

    fn chrome_event(&mut self, name: &str, ph: &str, ts: f64, dur: Option<f64>, args: Json) {
        let Some(c) = &mut self.chrome else {
            return;
        };
        if !c.first || !self.chrome_buf.is_empty() {
            self.chrome_buf.push_str(",\n");
        }
        let mut e = json!({"name": name, "ph": ph, "ts": ts, "pid": 1, "tid": 1, "args": args});
        if let Some(d) = dur {
            e["dur"] = json!(d.max(0.0));
            e["cat"] = json!("node");
        } else {
            e["s"] = json!("t");
            e["cat"] = json!("event");
        }
        let _ = write!(self.chrome_buf, "{e}");
        self.chrome_events += 1;
    }

    /// Writes what was derived since the last call: the JSON lines in one write, the
    /// Chrome events with a fresh trailer in one positioned write.
    pub fn write(&mut self) {
        if let (Some(f), false) = (&mut self.json, self.json_buf.is_empty()) {
            if let Err(e) = f.write_all(self.json_buf.as_bytes()) {
                self.error
                    .get_or_insert(format!("cannot write the JSON-lines trace: {e}"));
                self.json = None;
            }
        }
        self.json_buf.clear();
        if let (Some(c), false) = (&mut self.chrome, self.chrome_buf.is_empty()) {
            let events = self.chrome_buf.len() as u64;
            self.chrome_buf.push_str(CHROME_TRAILER);
            // On a failed or short write (disk full) stop writing rather than risk a
            // torn file: the old trailer is still in place unless bytes landed.
            match c.file.write_at(self.chrome_buf.as_bytes(), c.at) {
                Ok(n) if n == self.chrome_buf.len() => {
                    c.at += events;
                    c.first = false;
                }
                Ok(_) | Err(_) => {
                    self.error
                        .get_or_insert("cannot write the Chrome trace".to_string());
                    self.chrome = None;
                }
            }
        }
        self.chrome_buf.clear();
    }
}

/// Follows a running record: every chunk the recorder writes (see
/// [`crate::Recorder::attach_traces`]) is derived and written, on this thread, until
/// the recorder finishes. Join the handle to have every line on disk.
pub fn follow(
    mut files: TraceFiles,
    chunks: crossbeam_channel::Receiver<Arc<str>>,
) -> std::thread::JoinHandle<Option<String>> {
    std::thread::Builder::new()
        .name("tines-traces".into())
        .spawn(move || {
            for chunk in chunks {
                files.feed_text(&chunk);
            }
            files.error
        })
        .unwrap_or_else(|_| std::thread::spawn(|| Some("cannot start the trace writer".into())))
}

/// Writes the traces of a recorded run; returns the number of Chrome events.
pub fn export(
    rec: &RunRecord,
    json: Option<&Path>,
    chrome: Option<&Path>,
) -> Result<usize, String> {
    let mut files = TraceFiles::create(json, chrome)?;
    for r in &rec.records {
        files.feed(r);
        if files.json_buf.len() + files.chrome_buf.len() > 1 << 20 {
            files.write();
        }
    }
    files.write();
    match files.error {
        Some(e) => Err(e),
        None => Ok(files.chrome_events),
    }
}

fn json_str(s: &str) -> String {
    Json::String(s.to_string()).to_string()
}

/// A JSON number (µs are finite; anything else is written as 0).
fn num(x: f64) -> String {
    if x.is_finite() {
        Json::from(x).to_string()
    } else {
        "0".into()
    }
}

/// `2026-12-16T19:01:46.123456Z` for seconds since 1970 (UTC).
fn rfc3339(unix_s: f64) -> String {
    let micros = (unix_s * 1e6).round().max(0.0) as u64;
    let (secs, us) = (micros / 1_000_000, micros % 1_000_000);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Days since 1970-01-01 to a civil date (proleptic Gregorian calendar).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{us:06}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::rfc3339;

    #[test]
    fn timestamps_are_utc_dates() {
        assert_eq!(rfc3339(0.0), "1970-01-01T00:00:00.000000Z");
        assert_eq!(rfc3339(951_782_400.5), "2000-02-29T00:00:00.500000Z");
        assert_eq!(rfc3339(1_797_447_706.25), "2026-12-16T19:01:46.250000Z");
    }
}
