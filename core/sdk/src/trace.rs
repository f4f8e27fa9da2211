//! Forwards this plugin's `tracing` events and spans to the host.
//!
//! A plugin loaded at run time carries its own copy of `tracing` and so its own global
//! dispatcher, which no subscriber listens to: without this, every event a plugin emits
//! is silently dropped. The forwarding subscriber hands each event and span to the host
//! API, where it lands in the host's subscriber under the current node's span.

use std::fmt::Write;

use tines_abi as abi;
use tracing::field::{Field, Visit};
use tracing::span::{Attributes, Id, Record};
use tracing::{Event, Level, Metadata, Subscriber};

pub(crate) fn install_forwarding() {
    let _ = tracing::subscriber::set_global_default(Forward);
    // Panic messages go to the host's trace too, not just to stderr.
    std::panic::set_hook(Box::new(|info| {
        if let Some(h) = crate::host::api() {
            let msg = info.to_string();
            unsafe { (h.log)(abi::TINES_LEVEL_ERROR, abi::tines_str::from_static("tines::plugin::panic"), abi::tines_str::from_str(&msg), abi::tines_str::EMPTY) };
        }
    }));
}

fn level(l: &Level) -> abi::tines_level {
    match *l {
        Level::ERROR => abi::TINES_LEVEL_ERROR,
        Level::WARN => abi::TINES_LEVEL_WARN,
        Level::INFO => abi::TINES_LEVEL_INFO,
        Level::DEBUG => abi::TINES_LEVEL_DEBUG,
        Level::TRACE => abi::TINES_LEVEL_TRACE,
    }
}

/// Collects `message` and the other fields as `k=v` text.
#[derive(Default)]
struct Fields {
    message: String,
    rest: String,
}

impl Visit for Fields {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            if !self.rest.is_empty() {
                self.rest.push(' ');
            }
            let _ = write!(self.rest, "{}={value:?}", field.name());
        }
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            if !self.rest.is_empty() {
                self.rest.push(' ');
            }
            let _ = write!(self.rest, "{}={value}", field.name());
        }
    }
}

struct Forward;

impl Subscriber for Forward {
    fn enabled(&self, _: &Metadata<'_>) -> bool {
        crate::host::api().is_some()
    }

    fn new_span(&self, attrs: &Attributes<'_>) -> Id {
        let mut f = Fields::default();
        attrs.record(&mut f);
        let meta = attrs.metadata();
        let id = crate::host::api()
            .map(|h| unsafe { (h.span_new)(level(meta.level()), abi::tines_str::from_str(meta.target()), abi::tines_str::from_str(meta.name()), abi::tines_str::from_str(&f.rest)) })
            .unwrap_or(0);
        Id::from_u64(id.max(1))
    }

    fn record(&self, _: &Id, _: &Record<'_>) {}

    fn record_follows_from(&self, _: &Id, _: &Id) {}

    fn event(&self, event: &Event<'_>) {
        let Some(h) = crate::host::api() else { return };
        let mut f = Fields::default();
        event.record(&mut f);
        let meta = event.metadata();
        unsafe { (h.log)(level(meta.level()), abi::tines_str::from_str(meta.target()), abi::tines_str::from_str(&f.message), abi::tines_str::from_str(&f.rest)) };
    }

    fn enter(&self, span: &Id) {
        if let Some(h) = crate::host::api() {
            unsafe { (h.span_enter)(span.into_u64()) };
        }
    }

    fn exit(&self, span: &Id) {
        if let Some(h) = crate::host::api() {
            unsafe { (h.span_exit)(span.into_u64()) };
        }
    }

    fn try_close(&self, span: Id) -> bool {
        if let Some(h) = crate::host::api() {
            unsafe { (h.span_close)(span.into_u64()) };
        }
        true
    }
}
