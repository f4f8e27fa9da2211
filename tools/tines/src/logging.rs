//! The subscriber: a filtered human log on stderr, plus the run record's event layer.
//!
//! The trace files (`--trace-json`, `--trace-chrome`) are not tracing layers: they
//! derive from the run record (`tines_record::traces`).

use tracing_subscriber::filter::EnvFilter;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::Layer;

pub struct LogOptions<'a> {
    pub filter: Option<&'a str>,
    /// Records events into the run record (bound once the tree is loaded).
    pub record: Option<tines_record::recorder::RecordLayer>,
}

pub fn init(o: &LogOptions) -> Result<(), String> {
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
    tracing_subscriber::registry()
        .with(stderr)
        .with(o.record.clone().map(|l| l.filtered()))
        .try_init()
        .map_err(|e| format!("cannot install the log subscriber: {e}"))
}
