//! Trace files: JSON lines (`--trace-json`) and Chrome trace-event JSON
//! (`--trace-chrome`, which Perfetto and chrome://tracing open).

use std::fs::File;
use std::io::{BufWriter, Write};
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

struct ChromeWriter {
    w: BufWriter<File>,
    first: bool,
}

/// Flushes and closes the Chrome trace when dropped (keep it alive for the run).
pub struct ChromeGuard {
    out: Arc<Mutex<ChromeWriter>>,
}

impl Drop for ChromeGuard {
    fn drop(&mut self) {
        if let Ok(mut o) = self.out.lock() {
            let _ = o.w.write_all(b"\n]}\n");
            let _ = o.w.flush();
        }
    }
}

impl ChromeLayer {
    pub fn create(path: &Path) -> std::io::Result<(Self, ChromeGuard)> {
        let mut w = BufWriter::new(File::create(path)?);
        w.write_all(b"{\"traceEvents\":[\n")?;
        let out = Arc::new(Mutex::new(ChromeWriter { w, first: true }));
        Ok((
            ChromeLayer {
                out: out.clone(),
                start: Instant::now(),
            },
            ChromeGuard { out },
        ))
    }

    fn write(&self, ph: &str, name: &str, args: &str) {
        let ts = self.start.elapsed().as_nanos() as f64 / 1000.0;
        let tid = thread_id();
        if let Ok(mut o) = self.out.lock() {
            let sep = if o.first { "" } else { ",\n" };
            o.first = false;
            let _ = write!(o.w, "{sep}{{\"name\":{},\"ph\":\"{ph}\",\"ts\":{ts:.3},\"pid\":1,\"tid\":{tid},\"args\":{{{args}}}}}", json_str(name));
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
