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
            // SAFETY: the host's table is installed once and lives for the process; its tracing
            // functions take views valid for the call and may be called from any thread.
            unsafe {
                (h.log)(
                    abi::TINES_LEVEL_ERROR,
                    abi::tines_str::from_static("tines::plugin::panic"),
                    abi::tines_str::borrow(&msg),
                    abi::tines_str::EMPTY,
                )
            };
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

/// Host span ids with the number of live handles to each: tracing clones span handles
/// freely, and the host span must close only when the last one goes.
fn refs() -> &'static std::sync::Mutex<std::collections::HashMap<u64, usize>> {
    static REFS: std::sync::OnceLock<std::sync::Mutex<std::collections::HashMap<u64, usize>>> =
        std::sync::OnceLock::new();
    REFS.get_or_init(Default::default)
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
            // SAFETY: the host's table is installed once and lives for the process; its tracing
            // functions take views valid for the call and may be called from any thread.
            .map(|h| unsafe {
                (h.span_new)(
                    level(meta.level()),
                    abi::tines_str::borrow(meta.target()),
                    abi::tines_str::borrow(meta.name()),
                    abi::tines_str::borrow(&f.rest),
                )
            })
            .unwrap_or(0);
        // Id 0 is not a valid tracing id; u64::MAX stands for "the host has no span".
        let id = if id == 0 { u64::MAX } else { id };
        if id != u64::MAX {
            refs()
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .insert(id, 1);
        }
        Id::from_u64(id)
    }

    fn clone_span(&self, id: &Id) -> Id {
        if let Some(n) = refs()
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get_mut(&id.into_u64())
        {
            *n += 1;
        }
        id.clone()
    }

    fn record(&self, _: &Id, _: &Record<'_>) {}

    fn record_follows_from(&self, _: &Id, _: &Id) {}

    fn event(&self, event: &Event<'_>) {
        let Some(h) = crate::host::api() else { return };
        let mut f = Fields::default();
        event.record(&mut f);
        let meta = event.metadata();
        // SAFETY: the host's table is installed once and lives for the process; its tracing
        // functions take views valid for the call and may be called from any thread.
        unsafe {
            (h.log)(
                level(meta.level()),
                abi::tines_str::borrow(meta.target()),
                abi::tines_str::borrow(&f.message),
                abi::tines_str::borrow(&f.rest),
            )
        };
    }

    fn enter(&self, span: &Id) {
        if let Some(h) = crate::host::api() {
            // SAFETY: the host's table is installed once and lives for the process; its tracing
            // functions take views valid for the call and may be called from any thread.
            unsafe { (h.span_enter)(span.into_u64()) };
        }
    }

    fn exit(&self, span: &Id) {
        if let Some(h) = crate::host::api() {
            // SAFETY: the host's table is installed once and lives for the process; its tracing
            // functions take views valid for the call and may be called from any thread.
            unsafe { (h.span_exit)(span.into_u64()) };
        }
    }

    fn try_close(&self, span: Id) -> bool {
        let id = span.into_u64();
        let last = {
            let mut r = refs().lock().unwrap_or_else(|e| e.into_inner());
            match r.get_mut(&id) {
                Some(n) if *n > 1 => {
                    *n -= 1;
                    false
                }
                Some(_) => {
                    r.remove(&id);
                    true
                }
                None => false,
            }
        };
        if last {
            if let Some(h) = crate::host::api() {
                // SAFETY: the host's table is installed once and lives for the process; its tracing
                // functions take views valid for the call and may be called from any thread.
                unsafe { (h.span_close)(id) };
            }
        }
        last
    }
}
