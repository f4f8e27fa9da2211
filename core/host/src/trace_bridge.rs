//! The host end of plugin tracing: events and spans a plugin forwards land in the host's
//! subscriber. Emitted during a node's tick, they nest under the node's span, because
//! that span is the host thread's current one.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use tines_abi as abi;
use tracing::Span;

fn spans() -> &'static Mutex<HashMap<u64, Span>> {
    static SPANS: OnceLock<Mutex<HashMap<u64, Span>>> = OnceLock::new();
    SPANS.get_or_init(|| Mutex::new(HashMap::new()))
}

static NEXT: AtomicU64 = AtomicU64::new(1);

pub(crate) unsafe extern "C" fn log(
    level: abi::tines_level,
    target: abi::tines_str,
    message: abi::tines_str,
    fields: abi::tines_str,
) {
    // SAFETY: the plugin passes views valid for the call, as tines_plugin.h documents.
    unsafe {
        let (t, m, f) = (
            target.to_string_lossy(),
            message.to_string_lossy(),
            fields.to_string_lossy(),
        );
        macro_rules! ev {
            ($lvl:expr) => {
                if f.is_empty() {
                    tracing::event!(target: "tines::plugin", $lvl, plugin_target = %t, "{m}")
                } else {
                    tracing::event!(target: "tines::plugin", $lvl, plugin_target = %t, fields = %f, "{m}")
                }
            };
        }
        match level {
            abi::TINES_LEVEL_ERROR => ev!(tracing::Level::ERROR),
            abi::TINES_LEVEL_WARN => ev!(tracing::Level::WARN),
            abi::TINES_LEVEL_INFO => ev!(tracing::Level::INFO),
            abi::TINES_LEVEL_DEBUG => ev!(tracing::Level::DEBUG),
            _ => ev!(tracing::Level::TRACE),
        }
    }
}

pub(crate) unsafe extern "C" fn span_new(
    level: abi::tines_level,
    target: abi::tines_str,
    name: abi::tines_str,
    fields: abi::tines_str,
) -> u64 {
    // SAFETY: the plugin passes views valid for the call, as tines_plugin.h documents.
    unsafe {
        let (t, n, f) = (
            target.to_string_lossy(),
            name.to_string_lossy(),
            fields.to_string_lossy(),
        );
        macro_rules! sp {
            ($lvl:expr) => {
                tracing::span!(target: "tines::plugin", $lvl, "plugin_span", name = %n, plugin_target = %t, fields = %f)
            };
        }
        let span = match level {
            abi::TINES_LEVEL_ERROR => sp!(tracing::Level::ERROR),
            abi::TINES_LEVEL_WARN => sp!(tracing::Level::WARN),
            abi::TINES_LEVEL_INFO => sp!(tracing::Level::INFO),
            abi::TINES_LEVEL_DEBUG => sp!(tracing::Level::DEBUG),
            _ => sp!(tracing::Level::TRACE),
        };
        let id = NEXT.fetch_add(1, Ordering::Relaxed);
        spans()
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(id, span);
        id
    }
}

fn with_span(id: u64, f: impl FnOnce(&tracing::Id)) {
    let map = spans().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(sid) = map.get(&id).and_then(Span::id) {
        drop(map);
        f(&sid);
    }
}

pub(crate) unsafe extern "C" fn span_enter(id: u64) {
    with_span(id, |sid| tracing::dispatcher::get_default(|d| d.enter(sid)));
}

pub(crate) unsafe extern "C" fn span_exit(id: u64) {
    with_span(id, |sid| tracing::dispatcher::get_default(|d| d.exit(sid)));
}

pub(crate) unsafe extern "C" fn span_close(id: u64) {
    spans()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .remove(&id);
}
