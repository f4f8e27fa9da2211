//! Trace files: JSON lines (`--trace-json`) and Chrome trace-event JSON
//! (`--trace-chrome`, which Perfetto and chrome://tracing open).
//!
//! Both stay valid after any interruption: JSON lines are written one record per write,
//! unbuffered; the Chrome trace is rewritten in place so that it always ends in `]}`.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tracing::span::{Attributes, Id};
use tracing::Subscriber;
use tracing_subscriber::layer::Context;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::Layer;

/// Writes one Chrome trace event per span enter/exit and per event.
pub struct ChromeLayer {
    out: Arc<Mutex<ChromeWriter>>,
    start: Instant,
}

/// The file is valid JSON after every write, so a run killed at any moment (kill -9
/// included) leaves a trace that parses: the closing `]}` is always on disk, and each
/// event is written over it, followed by a fresh `]}`, in one positioned write. A
/// single `pwrite` to a regular file is not torn by a signal, so the file is either
/// before or after the event, never between.
struct ChromeWriter {
    file: File,
    /// Where the trailer starts: the next event goes here.
    at: u64,
    first: bool,
    buf: String,
}

const CHROME_HEAD: &str = "{\"traceEvents\":[\n";
const CHROME_TRAILER: &str = "\n]}\n";

/// Keeps the Chrome trace writer alive for the run. Nothing is buffered, so dropping
/// it (or never dropping it, as after kill -9) leaves a complete file.
pub struct ChromeGuard {
    _out: Arc<Mutex<ChromeWriter>>,
}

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

impl ChromeLayer {
    pub fn create(path: &Path) -> std::io::Result<(Self, ChromeGuard)> {
        let file = create_complete(path, format!("{CHROME_HEAD}{CHROME_TRAILER}").as_bytes())?;
        let out = Arc::new(Mutex::new(ChromeWriter {
            file,
            at: CHROME_HEAD.len() as u64,
            first: true,
            buf: String::new(),
        }));
        Ok((
            ChromeLayer {
                out: out.clone(),
                start: Instant::now(),
            },
            ChromeGuard { _out: out },
        ))
    }

    fn write(&self, ph: &str, name: &str, args: &str) {
        use std::fmt::Write as _;
        let ts = self.start.elapsed().as_nanos() as f64 / 1000.0;
        let tid = thread_id();
        if let Ok(mut o) = self.out.lock() {
            let o = &mut *o;
            if o.at == u64::MAX {
                return;
            }
            o.buf.clear();
            if !o.first {
                o.buf.push_str(",\n");
            }
            let _ = write!(o.buf, "{{\"name\":{},\"ph\":\"{ph}\",\"ts\":{ts:.3},\"pid\":1,\"tid\":{tid},\"args\":{{{args}}}}}", json_str(name));
            let event_len = o.buf.len() as u64;
            o.buf.push_str(CHROME_TRAILER);
            // One write of event + trailer; on failure (disk full) the old trailer stays
            // valid only if nothing landed, so stop writing rather than risk a torn file.
            match o.file.write_at(o.buf.as_bytes(), o.at) {
                Ok(n) if n == o.buf.len() => {
                    o.at += event_len;
                    o.first = false;
                }
                _ => o.at = u64::MAX,
            }
        }
    }
}

fn thread_id() -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    std::thread::current().id().hash(&mut h);
    h.finish() % 100_000
}

fn json_str(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

/// A span's display name and its fields as JSON members, kept in the span's extensions.
struct Label {
    name: String,
    args: String,
}

#[derive(Default)]
struct ArgVisitor {
    parts: Vec<String>,
    title: Option<String>,
}

impl tracing::field::Visit for ArgVisitor {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        let v = format!("{value:?}");
        let v = v.trim_matches('"').to_string();
        if matches!(field.name(), "path" | "name") && self.title.is_none() {
            self.title = Some(v.clone());
        }
        self.parts
            .push(format!("{}:{}", json_str(field.name()), json_str(&v)));
    }
}

impl<S: Subscriber + for<'a> LookupSpan<'a>> Layer<S> for ChromeLayer {
    fn on_new_span(&self, attrs: &Attributes<'_>, id: &Id, ctx: Context<'_, S>) {
        let mut v = ArgVisitor::default();
        attrs.record(&mut v);
        if let Some(span) = ctx.span(id) {
            let name = v
                .title
                .take()
                .unwrap_or_else(|| attrs.metadata().name().to_string());
            span.extensions_mut().insert(Label {
                name,
                args: v.parts.join(","),
            });
        }
    }

    fn on_record(&self, id: &Id, values: &tracing::span::Record<'_>, ctx: Context<'_, S>) {
        let mut v = ArgVisitor::default();
        values.record(&mut v);
        if let Some(span) = ctx.span(id) {
            if let Some(l) = span.extensions_mut().get_mut::<Label>() {
                for p in v.parts {
                    if !l.args.is_empty() {
                        l.args.push(',');
                    }
                    l.args.push_str(&p);
                }
            }
        }
    }

    fn on_enter(&self, id: &Id, ctx: Context<'_, S>) {
        if let Some(span) = ctx.span(id) {
            if let Some(l) = span.extensions().get::<Label>() {
                self.write("B", &l.name, "");
            }
        }
    }

    fn on_exit(&self, id: &Id, ctx: Context<'_, S>) {
        if let Some(span) = ctx.span(id) {
            if let Some(l) = span.extensions().get::<Label>() {
                self.write("E", &l.name, &l.args);
            }
        }
    }

    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        let mut v = ArgVisitor::default();
        event.record(&mut v);
        self.write("i", event.metadata().target(), &v.parts.join(","));
    }
}
