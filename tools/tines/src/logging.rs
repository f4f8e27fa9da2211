//! The subscriber: a filtered human log on stderr, plus optional trace files.
//!
//! Trace files record node spans (debug level under `tines`) whatever the stderr filter
//! says; the engine turns per-node spans on only when some layer wants them, so a plain
//! run pays nothing for them.

use std::path::Path;
use std::sync::Mutex;

use tines_host::trace_out::{ChromeGuard, ChromeLayer};
use tracing_subscriber::filter::{EnvFilter, LevelFilter, Targets};
use tracing_subscriber::fmt::format::FmtSpan;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::Layer;

pub struct LogGuards {
    _chrome: Option<ChromeGuard>,
}

pub struct LogOptions<'a> {
    pub filter: Option<&'a str>,
    pub trace_json: Option<&'a Path>,
    pub trace_chrome: Option<&'a Path>,
    /// Records events into the run record (bound once the tree is loaded).
    pub record: Option<tines_record::recorder::RecordLayer>,
}

fn trace_targets() -> Targets {
    Targets::new()
        .with_default(LevelFilter::INFO)
        .with_target("tines", LevelFilter::DEBUG)
}

pub fn init(o: &LogOptions) -> Result<LogGuards, String> {
    let filter = match o.filter {
        Some(f) => EnvFilter::try_new(f).map_err(|e| format!("bad log filter `{f}`: {e}"))?,
        None => EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")),
    };
    // Colour only on a terminal, and never when NO_COLOR is set (https://no-color.org).
    let colour = std::io::IsTerminal::is_terminal(&std::io::stderr())
        && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    let stderr = tracing_subscriber::fmt::layer()
        .with_ansi(colour)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_filter(filter);
    let json = match o.trace_json {
        Some(p) => {
            let f = std::fs::File::create(p)
                .map_err(|e| format!("cannot create {}: {e}", p.display()))?;
            // Unbuffered: each line is written as it happens, so an interrupted run keeps its trace.
            Some(
                tracing_subscriber::fmt::layer()
                    .json()
                    .with_span_list(true)
                    .with_current_span(true)
                    .with_span_events(FmtSpan::CLOSE)
                    .with_writer(Mutex::new(f))
                    .with_filter(trace_targets()),
            )
        }
        None => None,
    };
    let (chrome, guard) = match o.trace_chrome {
        Some(p) => {
            let (l, g) = ChromeLayer::create(p)
                .map_err(|e| format!("cannot create {}: {e}", p.display()))?;
            (Some(l.with_filter(trace_targets())), Some(g))
        }
        None => (None, None),
    };
    tracing_subscriber::registry()
        .with(stderr)
        .with(json)
        .with(chrome)
        .with(o.record.clone().map(|l| l.filtered()))
        .try_init()
        .map_err(|e| format!("cannot install the log subscriber: {e}"))?;
    Ok(LogGuards { _chrome: guard })
}
