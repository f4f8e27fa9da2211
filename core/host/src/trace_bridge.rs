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

/// `host->event`: a typed event. Its fields travel as one JSON object (`event_fields`),
/// which the run record keeps as typed fields; the human log shows it as it is.
pub(crate) unsafe extern "C" fn event(
    level: abi::tines_level,
    target: abi::tines_str,
    name: abi::tines_str,
    fields: *const abi::tines_field,
    n_fields: usize,
) {
    // SAFETY: the plugin passes views and a field table valid for the call, as
    // tines_plugin.h documents; `fields_json` checks the table pointer against its count.
    let (t, n, json) = unsafe {
        (
            target.to_string_lossy(),
            name.to_string_lossy(),
            fields_json(fields, n_fields),
        )
    };
    emit_event(level, &t, &n, &json);
}

/// A typed event's fields as a JSON object: each value as the run record writes values
/// (tensors by shape and summary, whole when small). A value that cannot be read is
/// recorded as the reason, under its key.
///
/// # Safety
/// `fields` must point at `n` readable fields (or be NULL), each a valid value.
pub(crate) unsafe fn fields_json(fields: *const abi::tines_field, n: usize) -> String {
    let mut map = serde_json::Map::new();
    if fields.is_null() {
        if n > 0 {
            map.insert(
                "error".into(),
                format!("fields is NULL with {n} fields").into(),
            );
        }
        return serde_json::Value::Object(map).to_string();
    }
    // SAFETY: the caller's contract: `n` readable fields at `fields`, checked for NULL above.
    let fields = unsafe { std::slice::from_raw_parts(fields, n) };
    for f in fields {
        // SAFETY: each field's key is a view valid for the call and its value a valid value
        // (the caller's contract); `from_c` checks the value's own pointers.
        let (key, value) = unsafe { (f.key.to_string_lossy(), tines_value::c::from_c(&f.value)) };
        let v = match value {
            Ok(v) => tines_record::format::value_json(&v, false),
            Err(e) => format!("unreadable value: {e}").into(),
        };
        map.insert(key, v);
    }
    serde_json::Value::Object(map).to_string()
}

/// Emits a typed event into the host's subscriber (target `tines::plugin`).
pub(crate) fn emit_event(level: abi::tines_level, target: &str, name: &str, fields_json: &str) {
    macro_rules! ev {
        ($lvl:expr) => {
            tracing::event!(target: "tines::plugin", $lvl, plugin_target = %target, event_fields = %fields_json, "{name}")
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
