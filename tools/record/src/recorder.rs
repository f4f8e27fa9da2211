//! Writing a run record while a tree runs.
//!
//! [`Recorder`] is the handle a caller keeps; [`Recorder::observer`] goes into the tree
//! ([`tines_engine::Tree::set_observer`]) and [`Recorder::layer`] into the tracing
//! subscriber (plugin events and `Log` lines). Both append to one buffer; the end of
//! each tick writes the buffer to the file in one `write` of whole lines, so the file
//! is valid up to its last complete line whenever the process dies (kill -9 included),
//! and a live view gets the same chunk through a channel that never blocks the tick;
//! the trace files' writer ([`crate::traces`]) gets it too, through a bounded channel.

use std::fmt::Write as _;
use std::fs::File;
use std::io::Write as _;
use std::path::Path;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crossbeam_channel::{Sender, TrySendError};
use serde_json::{json, Value as Json};
use tines_engine::{Activity, Blackboard, Observer, Outline, Status, Tree};
use tracing::Subscriber;
use tracing_subscriber::layer::Context;
use tracing_subscriber::Layer;

use crate::format::{self, Record, SlotDef, FORMAT, VERSION};

/// What to record.
#[derive(Clone, Debug, Default)]
pub struct RecordOptions {
    /// Record tensors whole (images included), not only their shape and summary.
    pub full_tensors: bool,
    pub tree_file: String,
    pub rate_hz: f64,
    pub simulated_time: bool,
}

/// Ticks' chunks the trace writer may fall behind by before a tick waits for it
/// (about 50 s of a 20 Hz run; a tree writing thousands of lines per tick at 1 kHz
/// reaches it, and then ticks at the writer's pace).
pub const TRACE_BACKLOG: usize = 1024;

/// Per engine node: what is folded into its next line.
#[derive(Clone, Copy, Default)]
struct Fold {
    runs: u64,
    busy: Duration,
}

struct Inner {
    buf: String,
    file: Option<File>,
    /// The first write error; recording stops there (the run goes on).
    error: Option<String>,
    view: Option<Sender<Arc<str>>>,
    view_lost: u64,
    /// The derived trace files' writer, and its thread. Nothing is dropped: a writer
    /// more than [`TRACE_BACKLOG`] chunks behind makes the tick wait for it (memory
    /// stays bounded; only a run that asked for trace files can wait).
    traces: Option<Sender<Arc<str>>>,
    traces_thread: Option<std::thread::JoinHandle<Option<String>>>,
    /// Which leaf is ticking (events are attributed to it), by engine path.
    activity: Activity,
    by_path: std::collections::HashMap<String, u32>,
    /// The thread ticking the tree, while a tick runs.
    ticking: Option<std::thread::ThreadId>,
    full_tensors: bool,
    /// Record node id of each engine node.
    node_ids: Vec<u32>,
    /// Per record node: its parent, and the entries it binds (engine nodes only).
    parents: Vec<Option<u32>>,
    binds: Vec<Vec<u32>>,
    folds: Vec<Fold>,
    reasons: Vec<Option<String>>,
    /// Each entry's write count as last seen (`None`: empty).
    seen: Vec<Option<u64>>,
    /// Entry names and types.
    slots: Vec<(String, String)>,
    /// The tick running now (the last ended one + 1) and its time.
    tick: u64,
    t: f64,
    /// `tick` and `t` as the status line writes them, formatted once per tick.
    tick_text: String,
    started: Instant,
    /// The header, definitions and initial values: where a live view starts.
    head: Arc<str>,
}

impl Inner {
    fn line(&mut self, r: &Record) {
        if let Ok(s) = serde_json::to_string(r) {
            self.buf.push_str(&s);
            self.buf.push('\n');
        }
    }

    /// Writes what the tick recorded: one `write` of whole lines.
    fn flush(&mut self) {
        if self.buf.is_empty() {
            return;
        }
        if let (Some(f), None) = (&mut self.file, &self.error) {
            if let Err(e) = f.write_all(self.buf.as_bytes()) {
                self.error = Some(format!("cannot write the run record: {e}"));
            }
        }
        let chunk: Arc<str> = Arc::from(self.buf.as_str());
        if let Some(t) = &self.traces {
            if t.send(chunk.clone()).is_err() {
                self.traces = None;
            }
        }
        if let Some(v) = &self.view {
            match v.try_send(chunk) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => self.view_lost += 1,
                Err(TrySendError::Disconnected(_)) => self.view = None,
            }
        }
        self.buf.clear();
    }

    /// Which node wrote `slot`, seen when node `n` returned: `n` or the nearest node
    /// above it that binds the entry (a Loop writes its value, then ticks its child).
    fn writer_of(&self, n: u32, slot: u32) -> Option<u32> {
        let mut at = Some(n);
        while let Some(id) = at {
            if self
                .binds
                .get(id as usize)
                .is_some_and(|b| b.contains(&slot))
            {
                return Some(id);
            }
            at = self.parents.get(id as usize).copied().flatten();
        }
        None
    }

    /// Lines for every entry written since last seen; written inside node `node`'s
    /// tick if given.
    fn writes(&mut self, bb: &Blackboard, node: Option<u32>) {
        for slot in 0..self.seen.len() {
            let now = bb.sequence(slot as u32);
            if now == self.seen[slot] {
                continue;
            }
            self.seen[slot] = now;
            let value = bb
                .get(slot as u32)
                .map(|v| format::value_json(v, self.full_tensors))
                .unwrap_or(Json::Null);
            let (key, ty) = self.slots[slot].clone();
            let node = node.and_then(|n| self.writer_of(n, slot as u32));
            let r = Record::Write {
                tick: self.tick,
                t: self.t,
                slot: slot as u32,
                key,
                ty,
                value,
                node,
            };
            self.line(&r);
        }
    }
}

/// The shared state of a recording.
struct Shared(Mutex<Inner>);

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// A run being recorded (to a file, a live view, or both).
#[derive(Clone)]
pub struct Recorder {
    shared: Arc<Shared>,
}

impl Recorder {
    /// Starts a record: `path` is created (truncated) and the header, tree and
    /// blackboard definitions and initial values written at once.
    pub fn create(
        path: Option<&Path>,
        tree: &Tree,
        outline: &Outline,
        opts: &RecordOptions,
    ) -> Result<Self, String> {
        let file = match path {
            Some(p) => Some(
                std::fs::OpenOptions::new()
                    .create(true)
                    .write(true)
                    .truncate(true)
                    .open(p)
                    .map_err(|e| format!("cannot create the run record {}: {e}", p.display()))?,
            ),
            None => None,
        };
        let nodes = format::tree_nodes(outline);
        let by_path: std::collections::HashMap<&str, u32> =
            nodes.iter().map(|n| (n.path.as_str(), n.id)).collect();
        let mut extra = Vec::new();
        let node_ids: Vec<u32> = tree
            .node_paths()
            .map(|(path, ty)| match by_path.get(path) {
                Some(&id) => id,
                None => {
                    // An engine node the outline does not show (none today): listed
                    // under the root so that its lines still name a node.
                    let id = (nodes.len() + extra.len()) as u32;
                    extra.push(format::NodeDef {
                        id,
                        parent: Some(0),
                        ty: ty.to_string(),
                        name: None,
                        path: path.to_string(),
                        ports: vec![],
                    });
                    id
                }
            })
            .collect();
        let mut nodes = nodes;
        nodes.extend(extra);
        let parents: Vec<Option<u32>> = nodes.iter().map(|n| n.parent).collect();
        let mut binds = vec![Vec::new(); nodes.len()];
        for (engine, slots) in tree.node_slots().enumerate() {
            binds[node_ids[engine] as usize] = slots;
        }
        let slots: Vec<(String, String)> = tree
            .blackboard()
            .entries()
            .map(|(k, ty, _)| (k.to_string(), ty.name().to_string()))
            .collect();
        let n = node_ids.len();
        let by_path = tree
            .node_paths()
            .zip(&node_ids)
            .map(|((path, _), &id)| (path.to_string(), id))
            .collect();
        let mut inner = Inner {
            buf: String::new(),
            file,
            error: None,
            view: None,
            view_lost: 0,
            traces: None,
            traces_thread: None,
            activity: tree.activity(),
            by_path,
            ticking: None,
            full_tensors: opts.full_tensors,
            node_ids,
            parents,
            binds,
            folds: vec![Fold::default(); n],
            reasons: vec![None; n],
            seen: vec![None; slots.len()],
            slots: slots.clone(),
            tick: tree.ticks() + 1,
            t: 0.0,
            tick_text: String::new(),
            started: Instant::now(),
            head: Arc::from(""),
        };
        inner.line(&Record::Header {
            format: FORMAT.into(),
            version: VERSION,
            started_unix_s: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
            tree_file: opts.tree_file.clone(),
            main: tree.main_tree().to_string(),
            rate_hz: opts.rate_hz,
            simulated_time: opts.simulated_time,
            full_tensors: opts.full_tensors,
        });
        inner.line(&Record::Tree { nodes });
        inner.line(&Record::Blackboard {
            slots: slots
                .iter()
                .enumerate()
                .map(|(i, (k, ty))| SlotDef {
                    slot: i as u32,
                    key: k.clone(),
                    ty: ty.clone(),
                })
                .collect(),
        });
        // Entries set before the first tick (config, the command line) as tick 0.
        inner.tick = 0;
        inner.writes(tree.blackboard(), None);
        inner.tick = tree.ticks() + 1;
        inner.head = Arc::from(inner.buf.as_str());
        inner.flush();
        if let Some(e) = inner.error.take() {
            return Err(e);
        }
        Ok(Recorder {
            shared: Arc::new(Shared(Mutex::new(inner))),
        })
    }

    /// The engine observer to attach to the tree.
    pub fn observer(&self) -> Box<dyn Observer> {
        Box::new(RecordObserver {
            shared: self.shared.clone(),
        })
    }

    /// The header and definitions (what a live view starts from).
    pub fn head(&self) -> Arc<str> {
        self.shared.lock().head.clone()
    }

    /// Sends every chunk written from now on to `view` too (never blocking: a full
    /// channel loses the chunk, counted in the end line). Returns the header and
    /// definitions ([`Recorder::head`]), for the view to start from; attach before
    /// the first tick.
    pub fn attach_view(&self, view: Sender<Arc<str>>) {
        self.shared.lock().view = Some(view);
    }

    /// Derives the trace files from this record from now on (see [`crate::traces`]),
    /// on a thread of their own; [`Recorder::finish`] waits for them to be written.
    /// Attach before the first tick.
    pub fn attach_traces(&self, files: crate::traces::TraceFiles) {
        let (tx, rx) = crossbeam_channel::bounded(TRACE_BACKLOG);
        let mut i = self.shared.lock();
        let _ = tx.send(i.head.clone());
        i.traces = Some(tx);
        i.traces_thread = Some(crate::traces::follow(files, rx));
    }

    /// Chunks the live view could not take.
    pub fn view_lost(&self) -> u64 {
        self.shared.lock().view_lost
    }

    /// Writes the end line and flushes; returns the first write error, if any.
    pub fn finish(&self, outcome: &str, ticks: u64, clock: Duration) -> Result<(), String> {
        let mut i = self.shared.lock();
        i.flush();
        let r = Record::End {
            tick: ticks,
            t: clock.as_secs_f64(),
            outcome: outcome.into(),
            wall_s: i.started.elapsed().as_secs_f64(),
            view_lost: i.view_lost,
        };
        i.line(&r);
        i.flush();
        if let Some(f) = &mut i.file {
            let _ = f.sync_data();
        }
        i.view = None;
        i.traces = None;
        let traces = i.traces_thread.take();
        let error = i.error.clone();
        drop(i);
        let traces_error =
            traces.and_then(|t| t.join().unwrap_or(Some("the trace writer panicked".into())));
        match error.or(traces_error) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// Microseconds, to the nanosecond.
fn micros(d: Duration) -> f64 {
    d.as_nanos() as f64 / 1e3
}

struct RecordObserver {
    shared: Arc<Shared>,
}

impl Observer for RecordObserver {
    fn status(
        &mut self,
        node: u32,
        status: Status,
        was_running: bool,
        busy: Duration,
        bb: &Blackboard,
    ) {
        let mut i = self.shared.lock();
        let n = node as usize;
        if n >= i.folds.len() {
            return;
        }
        let id = i.node_ids[n];
        i.writes(bb, Some(id));
        i.folds[n].busy += busy;
        if status == Status::Running && was_running {
            i.folds[n].runs += 1;
            return;
        }
        let fold = std::mem::take(&mut i.folds[n]);
        let reason = i.reasons[n].take();
        // Written by hand, not through serde: this line is the one a busy tree writes
        // per node, and this is several times faster (same JSON as `Record::Status`).
        let i = &mut *i;
        if i.tick_text.is_empty() {
            i.tick_text = format!("\"tick\":{},\"t\":{}", i.tick, i.t);
        }
        let ns = fold.busy.as_nanos();
        i.buf.push_str("{\"k\":\"status\",");
        i.buf.push_str(&i.tick_text);
        let _ = write!(
            i.buf,
            ",\"node\":{id},\"status\":\"{}\",\"busy_us\":{}.{:03}",
            status.as_str(),
            ns / 1000,
            ns % 1000
        );
        if fold.runs > 0 {
            let _ = write!(i.buf, ",\"runs\":{}", fold.runs);
        }
        if let Some(r) = reason {
            let _ = write!(i.buf, ",\"reason\":{}", Json::String(r));
        }
        let wall = i.started.elapsed().as_nanos();
        let _ = writeln!(i.buf, ",\"wall_us\":{}.{:03}}}", wall / 1000, wall % 1000);
    }

    fn halted(&mut self, node: u32) {
        let mut i = self.shared.lock();
        let n = node as usize;
        if n >= i.folds.len() {
            return;
        }
        let fold = std::mem::take(&mut i.folds[n]);
        let r = Record::Halt {
            tick: i.tick,
            t: i.t,
            node: i.node_ids[n],
            runs: fold.runs,
            busy_us: micros(fold.busy),
            wall_us: Some(micros(i.started.elapsed())),
        };
        i.line(&r);
    }

    fn failure(&mut self, node: u32, reason: &str) {
        let mut i = self.shared.lock();
        if let Some(r) = i.reasons.get_mut(node as usize) {
            *r = Some(reason.to_string());
        }
    }

    fn tick_end(&mut self, tick: u64, now: Duration, status: Option<Status>, bb: &Blackboard) {
        let mut i = self.shared.lock();
        i.ticking = None;
        i.writes(bb, None);
        if !i.buf.is_empty() {
            let r = Record::Tick {
                tick,
                t: i.t,
                status: status.map_or("HALTED", Status::as_str).into(),
            };
            i.line(&r);
        }
        i.flush();
        // Events between ticks carry the next tick's number and this one's time.
        i.tick = tick + 1;
        i.t = now.as_secs_f64();
        i.tick_text.clear();
    }

    fn tick_start(&mut self, tick: u64, now: Duration) {
        let mut i = self.shared.lock();
        i.tick = tick;
        i.t = now.as_secs_f64();
        i.tick_text.clear();
        i.ticking = Some(std::thread::current().id());
    }
}

/// Records events (info and above, and every plugin event) as `event` lines. Made
/// before the subscriber is installed (the tree is not loaded yet) and bound to the
/// recorder later, with [`RecordLayer::bind`] on a clone; unbound it records nothing.
#[derive(Clone, Default)]
pub struct RecordLayer {
    shared: Arc<std::sync::OnceLock<Arc<Shared>>>,
}

impl RecordLayer {
    pub fn unbound() -> Self {
        Self::default()
    }

    /// Sends this layer's events (and its clones') to `rec` from now on.
    pub fn bind(&self, rec: &Recorder) {
        let _ = self.shared.set(rec.shared.clone());
    }

    /// The layer behind its own filter: the events it records, and of spans only the
    /// plugins' own, so that adding it does not turn the engine's per-node spans on.
    pub fn filtered<S>(self) -> impl Layer<S>
    where
        S: Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
    {
        self.with_filter(tracing_subscriber::filter::filter_fn(|m| {
            (m.is_span() && m.target() == "tines::plugin")
                || (m.is_event()
                    && m.target() != "tines::node"
                    && m.target() != "tines::tick"
                    && (m.target() == "tines::plugin" || *m.level() <= tracing::Level::INFO))
        }))
    }
}

#[derive(Default)]
struct Fields {
    message: String,
    map: serde_json::Map<String, Json>,
    plugin_target: Option<String>,
}

/// A `k=v` value as the host forwards plugin fields: a number or bool where it reads
/// as one, else the text.
fn typed(v: &str) -> Json {
    let v = v.trim_matches('"');
    if let Ok(i) = v.parse::<i64>() {
        return json!(i);
    }
    if let Ok(x) = v.parse::<f64>() {
        if x.is_finite() {
            return json!(x);
        }
    }
    match v {
        "true" => json!(true),
        "false" => json!(false),
        _ => json!(v),
    }
}

impl tracing::field::Visit for Fields {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        let mut s = String::new();
        let _ = write!(s, "{value:?}");
        self.record_str(field, &s);
    }
    fn record_str(&mut self, field: &tracing::field::Field, value: &str) {
        match field.name() {
            "message" => self.message = value.to_string(),
            "plugin_target" => self.plugin_target = Some(value.to_string()),
            // A typed event (the SDK's `ctx.event`): its fields as one JSON object.
            "event_fields" => {
                if let Ok(Json::Object(m)) = serde_json::from_str(value) {
                    self.map.extend(m);
                }
            }
            // Log fields arrive as one `k=v k2=v2` text (the plugin log call).
            "fields" => {
                for kv in value.split_whitespace() {
                    if let Some((k, v)) = kv.split_once('=') {
                        self.map.insert(k.to_string(), typed(v));
                    }
                }
            }
            k => {
                self.map.insert(k.to_string(), json!(value));
            }
        }
    }
    fn record_f64(&mut self, field: &tracing::field::Field, value: f64) {
        self.map.insert(
            field.name().into(),
            format::value_json(&tines_engine::Value::Float(value), false),
        );
    }
    fn record_i64(&mut self, field: &tracing::field::Field, value: i64) {
        self.map.insert(field.name().into(), json!(value));
    }
    fn record_u64(&mut self, field: &tracing::field::Field, value: u64) {
        self.map.insert(field.name().into(), json!(value));
    }
    fn record_bool(&mut self, field: &tracing::field::Field, value: bool) {
        self.map.insert(field.name().into(), json!(value));
    }
}

/// A plugin span's name (its `name` field), kept in the span's extensions.
struct PluginSpanName(String);

struct NameVisitor(Option<String>);

impl tracing::field::Visit for NameVisitor {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        if field.name() == "name" {
            self.0 = Some(format!("{value:?}").trim_matches('"').to_string());
        }
    }
    fn record_str(&mut self, field: &tracing::field::Field, value: &str) {
        if field.name() == "name" {
            self.0 = Some(value.to_string());
        }
    }
}

impl<S> Layer<S> for RecordLayer
where
    S: Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
{
    fn on_new_span(
        &self,
        attrs: &tracing::span::Attributes<'_>,
        id: &tracing::span::Id,
        ctx: Context<'_, S>,
    ) {
        let mut v = NameVisitor(None);
        attrs.record(&mut v);
        if let (Some(span), Some(name)) = (ctx.span(id), v.0) {
            span.extensions_mut().insert(PluginSpanName(name));
        }
    }

    fn on_event(&self, event: &tracing::Event<'_>, ctx: Context<'_, S>) {
        let meta = event.metadata();
        let target = meta.target();
        // Node results and halts are recorded by the observer, structured.
        if target == "tines::node" || target == "tines::tick" {
            return;
        }
        let plugin = target == "tines::plugin";
        if !plugin && *meta.level() > tracing::Level::INFO {
            return;
        }
        let Some(shared) = self.shared.get() else {
            return;
        };
        let mut f = Fields::default();
        event.record(&mut f);
        let spans: Vec<String> = ctx
            .event_scope(event)
            .map(|scope| {
                scope
                    .from_root()
                    .filter_map(|s| s.extensions().get::<PluginSpanName>().map(|n| n.0.clone()))
                    .collect()
            })
            .unwrap_or_default();
        let mut i = shared.lock();
        // Sent on the ticking thread during a tick: by the leaf ticking (or halting).
        let node = (i.ticking == Some(std::thread::current().id()))
            .then(|| i.by_path.get(i.activity.node()).copied())
            .flatten();
        let r = Record::Event {
            tick: i.tick,
            t: i.t,
            level: meta.level().to_string(),
            target: f.plugin_target.unwrap_or_else(|| target.to_string()),
            message: f.message,
            fields: f.map,
            plugin,
            node,
            spans,
            wall_us: Some(micros(i.started.elapsed())),
        };
        i.line(&r);
    }
}
