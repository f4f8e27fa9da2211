//! The host API table handed to plugins, and the per-call contexts behind its pointers.
//!
//! Functions without a context (`now`, `get_service`) consult the session of the calling
//! thread: each engine (and each eval job) ticks on its own thread, so several can live
//! in one process without sharing a clock or a service table.

use std::cell::RefCell;
use std::sync::Arc;

use tines_abi as abi;
use tines_engine::{NodeInit, PortDir, TickCtx};
use tines_value::c::{self as convert, Scratch};

use crate::services::ServiceTable;
use crate::trace_bridge;

/// Behind a `tines_ctx*`: one node's tick or halt.
pub(crate) struct HostCtx<'a, 'b> {
    pub tick: &'a mut TickCtx<'b>,
    pub scratch: &'a mut Scratch,
    /// The node type's ports, by index: what `get_input` and `set_output` may touch.
    pub ports: &'a [(PortDir, String)],
}

/// Behind a `tines_init*`: one node's or service's creation.
pub(crate) struct HostInit {
    pub node: Option<*const NodeInit<'static>>,
    pub path: String,
    pub config_json: String,
    pub base_dir: String,
    pub error: Option<String>,
    pub scratch: Scratch,
}

thread_local! {
    /// The message behind the last failed `set_output` on this thread.
    static OUTPUT_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
    static SESSION: RefCell<Option<Arc<ServiceTable>>> = const { RefCell::new(None) };
    /// Service names looked up on this thread and not found, since the last
    /// [`take_missed_lookups`]: tells a service that failed because another did not start.
    static MISSED: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// The service names looked up and not found on this thread since the last call.
pub(crate) fn take_missed_lookups() -> Vec<String> {
    MISSED.with(|m| std::mem::take(&mut *m.borrow_mut()))
}

/// The session most recently entered on any thread: what `now()` answers on threads
/// that have none (a node's worker, a driver's thread). Exact with one session per
/// process, as `tines run` has; with several (eval jobs), workers should leave service
/// calls to the tick.
static LAST: std::sync::Mutex<Option<std::sync::Weak<ServiceTable>>> = std::sync::Mutex::new(None);

fn remember(table: &Arc<ServiceTable>) {
    if let Ok(mut l) = LAST.lock() {
        *l = Some(Arc::downgrade(table));
    }
}

/// Makes `table` the calling thread's session while `f` runs.
pub(crate) fn with_session<R>(table: &Arc<ServiceTable>, f: impl FnOnce() -> R) -> R {
    remember(table);
    let prev = SESSION.with(|s| s.replace(Some(table.clone())));
    let r = f();
    SESSION.with(|s| *s.borrow_mut() = prev);
    r
}

/// Makes `table` the calling thread's session until replaced (for a run loop's thread).
pub fn enter_session(table: &Arc<ServiceTable>) {
    remember(table);
    SESSION.with(|s| *s.borrow_mut() = Some(table.clone()));
}

fn current() -> Option<Arc<ServiceTable>> {
    SESSION.with(|s| s.borrow().clone())
}

/// The host context behind a `tines_ctx*`.
///
/// # Safety
/// `c` must be the pointer the adapter passed to this tick or halt (`&mut HostCtx` cast in
/// `adapter.rs`), and the reference must not outlive that call. The lifetimes are the
/// caller's to pick because C carries none; every host function uses the reference only
/// within its own body.
unsafe fn ctx<'x>(c: *mut abi::tines_ctx) -> &'x mut HostCtx<'x, 'x> {
    // SAFETY: by the contract above `c` is a live, exclusive `HostCtx` of the current call
    // (the tick thread is inside the plugin's tick, which passed it back to us), so no
    // other reference to it exists while this one is used.
    unsafe { &mut *(c as *mut HostCtx) }
}

/// The host's creation record behind a `tines_init*`.
///
/// # Safety
/// `i` must be the pointer the host passed to this `create` (a `&mut HostInit` cast in
/// `adapter.rs` or `services.rs`), used only within the call.
unsafe fn init<'x>(i: *mut abi::tines_init) -> &'x mut HostInit {
    // SAFETY: by the contract above, a live `HostInit` of the current creation, which
    // the host does not touch until `create` returns.
    unsafe { &mut *(i as *mut HostInit) }
}

unsafe extern "C" fn get_input(
    c: *mut abi::tines_ctx,
    port: u32,
    out: *mut abi::tines_value,
) -> bool {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe {
        let c = ctx(c);
        // An output-only port or an index past the manifest reads as nothing: the node sees
        // `false`, as for an unbound input, and never another node's entry.
        if out.is_null()
            || !matches!(
                c.ports.get(port as usize),
                Some((PortDir::Input | PortDir::InOut, _))
            )
        {
            return false;
        }
        let Some(v) = c.tick.input(port as usize) else {
            return false;
        };
        let v = convert::to_c(v, c.scratch);
        *out = v;
        true
    }
}

unsafe extern "C" fn set_output(
    c: *mut abi::tines_ctx,
    port: u32,
    value: *const abi::tines_value,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe {
        let c = ctx(c);
        let r = match (c.ports.get(port as usize), value.as_ref()) {
            (None, _) => Err(format!(
                "no such port: this node type has {} ports (#0 to #{})",
                c.ports.len(),
                c.ports.len().saturating_sub(1)
            )),
            // Writing an input would overwrite the entry it reads, which belongs to whoever
            // wrote it.
            (Some((PortDir::Input, name)), _) => {
                Err(format!("`{name}` is an input port and cannot be written"))
            }
            (_, None) => Err("value is NULL".to_string()),
            (Some((_, name)), Some(v)) => convert::from_c(v)
                .and_then(|v| c.tick.set(port as usize, v))
                .map_err(|e| format!("`{name}`: {e}")),
        };
        match r {
            Ok(()) => true,
            Err(e) => {
                OUTPUT_ERROR.with(|slot| {
                    let mut slot = slot.borrow_mut();
                    *slot = format!("port #{port}: {e}");
                    if let Some(o) = error.as_mut() {
                        *o = abi::tines_str::borrow(&slot);
                    }
                });
                false
            }
        }
    }
}

unsafe extern "C" fn set_failure(c: *mut abi::tines_ctx, reason: abi::tines_str) {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe {
        let c = ctx(c);
        let _ = c.tick.fail(reason.to_string_lossy());
    }
}

unsafe extern "C" fn ctx_now(c: *mut abi::tines_ctx) -> f64 {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe { ctx(c).tick.now().as_secs_f64() }
}

unsafe extern "C" fn ctx_path(c: *mut abi::tines_ctx) -> abi::tines_str {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe { abi::tines_str::borrow(ctx(c).tick.path()) }
}

unsafe extern "C" fn init_literal(
    i: *mut abi::tines_init,
    port: u32,
    out: *mut abi::tines_value,
) -> bool {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe {
        let i = init(i);
        let Some(node) = i.node else { return false };
        let Some(v) = (*node).literal(port as usize) else {
            return false;
        };
        *out = convert::to_c(v, &mut i.scratch);
        true
    }
}

unsafe extern "C" fn init_path(i: *mut abi::tines_init) -> abi::tines_str {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe { abi::tines_str::borrow(&init(i).path) }
}

unsafe extern "C" fn init_config(i: *mut abi::tines_init) -> abi::tines_str {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe { abi::tines_str::borrow(&init(i).config_json) }
}

unsafe extern "C" fn init_base_dir(i: *mut abi::tines_init) -> abi::tines_str {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe { abi::tines_str::borrow(&init(i).base_dir) }
}

unsafe extern "C" fn init_error(i: *mut abi::tines_init, message: abi::tines_str) {
    // SAFETY: the plugin calls the host table with the pointers the host handed it for this call (a
    // `tines_ctx`/`tines_init` the host made, live until the call returns) and out-parameters valid
    // for the call, as tines_plugin.h documents.
    unsafe {
        init(i).error = Some(message.to_string_lossy());
    }
}

/// Where `get_service` and `set_output` leave their message for the caller to read.
pub(crate) fn put_error(out: *mut abi::tines_str, msg: String) {
    OUTPUT_ERROR.with(|e| {
        *e.borrow_mut() = msg;
        // SAFETY: the caller passes a writable out-parameter or NULL; the view points
        // into this thread's buffer, valid until the next host call on this thread.
        if let Some(o) = unsafe { out.as_mut() } {
            *o = abi::tines_str::borrow(&e.borrow());
        }
    });
}

unsafe extern "C" fn get_service(
    name: abi::tines_str,
    interface: *const abi::tines_interface,
    out: *mut abi::tines_service_ref,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: the caller passes a valid interface description or NULL.
    let Some(want) = (unsafe { interface.as_ref() }) else {
        put_error(error, "get_service: the interface is NULL".into());
        return false;
    };
    let Some(table) = current() else {
        put_error(error, "get_service: no session on this thread".into());
        return false;
    };
    // SAFETY: views the caller keeps valid for the call.
    let (name, iface) = unsafe { (name.to_string_lossy(), want.name.to_string_lossy()) };
    match table.lookup(&name, &iface, want.version, want.vtable_size) {
        Some(Ok(r)) => {
            // SAFETY: a writable out-parameter or NULL, as the ABI says.
            if let Some(o) = unsafe { out.as_mut() } {
                *o = r;
            }
            true
        }
        Some(Err(why)) => {
            put_error(error, why);
            false
        }
        None => {
            put_error(
                error,
                format!("no service `{name}` implementing {iface} is configured"),
            );
            MISSED.with(|m| m.borrow_mut().push(name));
            false
        }
    }
}

unsafe extern "C" fn now() -> f64 {
    if let Some(t) = current() {
        return t.clock_seconds();
    }
    match LAST
        .lock()
        .ok()
        .and_then(|l| l.as_ref().and_then(std::sync::Weak::upgrade))
    {
        Some(t) => t.clock_seconds(),
        None => crate::services::process_seconds(),
    }
}

/// The table every plugin receives. It lives for the whole process.
pub(crate) static HOST_API: abi::tines_host_api = abi::tines_host_api {
    abi_version: abi::TINES_ABI_VERSION,
    struct_size: std::mem::size_of::<abi::tines_host_api>() as u32,
    get_input,
    set_output,
    set_failure,
    ctx_now,
    ctx_path,
    init_literal,
    init_path,
    init_config,
    init_error,
    get_service,
    now,
    log: trace_bridge::log,
    span_new: trace_bridge::span_new,
    span_enter: trace_bridge::span_enter,
    span_exit: trace_bridge::span_exit,
    span_close: trace_bridge::span_close,
    init_base_dir,
    event: trace_bridge::event,
};
