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
    started_unix_s: f64,
    /// Activation start (µs) of each node that entered RUNNING.
    open: std::collections::HashMap<u32, f64>,
    json_buf: String,
    chrome_buf: String,
    /// Chrome events derived so far.
    pub chrome_events: usize,
    /// The first write error; that file is not written past it.
    pub error: Option<String>,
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
            started_unix_s: 0.0,
            open: Default::default(),
            json_buf: String::new(),
            chrome_buf: String::new(),
            chrome_events: 0,
            error: None,
        })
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
            Record::Tree { nodes } => self.nodes = nodes.clone(),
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
                        fields,
                        *tick,
                        Some(*node),
                        None,
                        &[],
                    );
                }
                let mut fields = Map::new();
                fields.insert("message".into(), json!("close"));
                let busy = Duration::from_nanos((busy_us * 1e3).round().max(0.0) as u64);
                fields.insert("time.busy".into(), json!(format!("{busy:?}")));
                if *runs > 0 {
                    fields.insert("running_ticks".into(), json!(runs));
                }
                self.json_line(
                    end,
                    "DEBUG",
                    "tines::node",
                    Json::Object(fields),
                    *tick,
                    Some(*node),
                    Some(status),
                    &[],
                );
                if status == "RUNNING" && *runs == 0 {
                    self.open.insert(*node, end - busy_us);
                    return;
                }
                let start = self.open.remove(node).unwrap_or(end - busy_us);
                let args = json!({"path": self.path(*node), "node_type": self.ty(*node),
                    "status": status, "tick": tick, "running_ticks": runs, "busy_us": busy_us,
                    "reason": reason});
                self.chrome_event(&self.path(*node), "X", start, Some(end - start), args);
            }
            Record::Halt {
                tick,
                t,
                node,
                wall_us,
                ..
            } => {
                let end = wall_us.unwrap_or(t * 1e6);
                self.json_line(
                    end,
                    "DEBUG",
                    "tines::node",
                    json!({"message": "halt"}),
                    *tick,
                    Some(*node),
                    Some("HALTED"),
                    &[],
                );
                let start = self.open.remove(node).unwrap_or(end);
                let args = json!({"path": self.path(*node), "node_type": self.ty(*node),
                    "status": "HALTED", "tick": tick});
                self.chrome_event(&self.path(*node), "X", start, Some(end - start), args);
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
                    Json::Object(f),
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

    fn ty(&self, id: u32) -> String {
        self.nodes
            .get(id as usize)
            .map_or_else(String::new, |n| n.ty.clone())
    }

    fn node_span(&self, id: u32) -> Map<String, Json> {
        let mut m = Map::new();
        m.insert("name".into(), json!("node"));
        if let Some(n) = self.nodes.get(id as usize) {
            m.insert("path".into(), json!(n.path));
            m.insert("node_type".into(), json!(n.ty));
            if let Some(name) = &n.name {
                m.insert("node_name".into(), json!(name));
            }
        }
        m
    }

    /// One JSON line: `span` is node `node`'s (with `status` if given), `spans` the
    /// tick, the node's ancestors and itself, then the plugin spans.
    #[allow(clippy::too_many_arguments)]
    fn json_line(
        &mut self,
        at_us: f64,
        level: &str,
        target: &str,
        fields: Json,
        tick: u64,
        node: Option<u32>,
        status: Option<&str>,
        plugin_spans: &[String],
    ) {
        if self.json.is_none() {
            return;
        }
        let mut spans = vec![json!({"name": "tick", "n": tick})];
        let mut span = Json::Null;
        if let Some(id) = node {
            let mut chain = Vec::new();
            let mut at = Some(id);
            while let Some(i) = at {
                chain.push(i);
                at = self.nodes.get(i as usize).and_then(|n| n.parent);
                if chain.len() > self.nodes.len() {
                    break;
                }
            }
            // The root (the main tree's name) and SubTree nodes are not engine nodes.
            for &i in chain.iter().rev().skip(1) {
                spans.push(Json::Object(self.node_span(i)));
            }
            let mut own = self.node_span(id);
            if let Some(s) = status {
                own.insert("status".into(), json!(s));
            }
            if let Some(last) = spans.last_mut() {
                if last.get("path") == own.get("path") {
                    *last = Json::Object(own.clone());
                }
            }
            span = Json::Object(own);
        }
        for s in plugin_spans {
            spans.push(json!({"name": "plugin_span", "span_name": s}));
        }
        let mut line = Map::new();
        line.insert(
            "timestamp".into(),
            json!(rfc3339(self.started_unix_s + at_us * 1e-6)),
        );
        line.insert("level".into(), json!(level));
        line.insert("fields".into(), fields);
        line.insert("target".into(), json!(target));
        if !span.is_null() {
            line.insert("span".into(), span);
        }
        line.insert("spans".into(), Json::Array(spans));
        if let Ok(s) = serde_json::to_string(&Json::Object(line)) {
            self.json_buf.push_str(&s);
            self.json_buf.push('\n');
        }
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
