//! The plugin's side of an isolated plugin: the `tines-plugin-host` program.
//!
//! It loads one plugin (with the same checks as the host's loader), serves the host's
//! requests one at a time on its stdin and stdout, and gives the plugin a host API of
//! its own: inputs come from the request, outputs and the failure reason go back in the
//! reply, tensors are views into the shared region. If the plugin crashes, only this
//! process dies; the host sees the pipe close and reports it.

use std::collections::HashMap;
use std::ffi::c_void;
use std::fs::File;
use std::io::ErrorKind;
use std::os::fd::FromRawFd;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use tines_abi as abi;
use tines_engine::{PortDir, ValueType};

use super::shm::Shm;
use super::wire::{self, Arena, In, LogRecord, Out};
use crate::loader::{self, Plugin};

/// The engine clock as of the last request, for `now()` and `ctx_now`.
static NOW: AtomicU64 = AtomicU64::new(0);
/// Log records emitted since the last reply, from any of the plugin's threads.
static LOGS: Mutex<Vec<LogRecord>> = Mutex::new(Vec::new());
/// Records kept between replies at most; a plugin logging in a tight loop on its own
/// thread must not grow the child without bound.
const MAX_LOGS: usize = 10_000;

struct Instance {
    ty: *const abi::tines_node_type,
    this: *mut c_void,
    path: String,
    ports: Vec<(PortDir, ValueType, String)>,
}

/// Behind a `tines_ctx*` in the child.
struct ChildCtx<'a> {
    inputs: Vec<Option<abi::tines_value>>,
    ports: &'a [(PortDir, ValueType, String)],
    path: &'a str,
    now: f64,
    shm: &'a Shm,
    cursor: usize,
    outputs: Out,
    n_outputs: u32,
    failure: Option<String>,
    error: String,
}

/// Behind a `tines_init*` in the child.
struct ChildInit {
    literals: Vec<Option<abi::tines_value>>,
    path: String,
    base_dir: String,
    /// A service's configuration (JSON); `null` for a node.
    config: String,
    error: Option<String>,
}

/// A service this child provides.
struct Provided {
    id: u64,
    name: String,
    interface: String,
    interface_version: u32,
    vtable_size: u32,
    vtable: *const c_void,
    /// NULL while only declared (`tines validate` and the like).
    handle: *mut c_void,
    destroy: unsafe extern "C" fn(*mut c_void),
}

// SAFETY: services are thread-safe by the ABI's contract.
unsafe impl Send for Provided {}

/// The services this child provides, in creation order: its own nodes find them here,
/// and the provided-services thread answers the host's calls with them.
static PROVIDED: Mutex<Vec<Provided>> = Mutex::new(Vec::new());

fn provided_lookup(name: &str, interface: &str) -> Option<abi::tines_service_ref> {
    let p = PROVIDED.lock().unwrap_or_else(|e| e.into_inner());
    p.iter()
        .find(|s| s.name == name && s.interface == interface && !s.handle.is_null())
        .map(|s| abi::tines_service_ref {
            vtable: s.vtable,
            handle: s.handle,
        })
}

/// What this child's own nodes get for `name`: its own service, also when only declared,
/// with the interface version and table size its type declared.
fn own_service(name: &str, interface: &str) -> Option<(abi::tines_service_ref, u32, u32)> {
    let p = PROVIDED.lock().unwrap_or_else(|e| e.into_inner());
    p.iter()
        .find(|s| s.name == name && s.interface == interface)
        .map(|s| {
            (
                abi::tines_service_ref {
                    vtable: s.vtable,
                    handle: s.handle,
                },
                s.interface_version,
                s.vtable_size,
            )
        })
}

/// Destroys the child's services, last created first (drivers stop streaming).
fn destroy_provided(id: Option<u64>) {
    let taken: Vec<Provided> = {
        let mut p = PROVIDED.lock().unwrap_or_else(|e| e.into_inner());
        match id {
            Some(id) => match p.iter().position(|s| s.id == id) {
                Some(i) => vec![p.remove(i)],
                None => vec![],
            },
            None => std::mem::take(&mut *p),
        }
    };
    for s in taken.into_iter().rev() {
        if !s.handle.is_null() {
            // SAFETY: made by this type's create, destroyed once.
            unsafe { (s.destroy)(s.handle) };
        }
    }
}

/// Runs the child: serves requests until the host closes the pipe. Never returns.
pub fn main() -> ! {
    let code = match serve() {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("tines-plugin-host: {e}");
            1
        }
    };
    std::process::exit(code)
}

/// The protocol's two ends, moved off stdin and stdout so that a plugin printing to
/// stdout (or reading stdin) cannot corrupt it: its output goes to stderr instead.
fn protocol_files() -> Result<(File, File), String> {
    // SAFETY: dup and dup2 on the standard descriptors; results checked.
    unsafe {
        let rx = libc::dup(0);
        let tx = libc::dup(1);
        if rx < 0 || tx < 0 {
            return Err("cannot duplicate the protocol descriptors".into());
        }
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_RDONLY);
        if null >= 0 {
            libc::dup2(null, 0);
            libc::close(null);
        }
        libc::dup2(2, 1);
        Ok((File::from_raw_fd(rx), File::from_raw_fd(tx)))
    }
}

/// Ends the child when the host is gone, even while the plugin hangs in a call (a
/// closed pipe only ends it between calls).
fn watch_parent() {
    // SAFETY: getppid has no preconditions.
    let parent = unsafe { libc::getppid() };
    std::thread::spawn(move || loop {
        std::thread::sleep(std::time::Duration::from_millis(100));
        // SAFETY: getppid has no preconditions.
        if unsafe { libc::getppid() } != parent {
            // SAFETY: _exit has no preconditions; it ends the process without running the
            // plugin's atexit handlers from this thread.
            unsafe { libc::_exit(1) };
        }
    });
}

fn serve() -> Result<(), String> {
    watch_parent();
    super::services::child_init()?;
    // SAFETY: the host put the pipes at these numbers before exec; nothing else owns them.
    let (calls, replies) = unsafe {
        (
            File::from_raw_fd(super::services::CHILD_PROVIDED_CALLS_FD),
            File::from_raw_fd(super::services::CHILD_PROVIDED_REPLIES_FD),
        )
    };
    super::services::serve_provided(
        calls,
        replies,
        Shm::inherited(super::shm::CHILD_PROVIDED_FD)?,
        provided_lookup,
    );
    let shm = Shm::inherited(super::shm::CHILD_FD)?;
    let (mut rx, mut tx) = protocol_files()?;
    let mut plugin: Option<Plugin> = None;
    let mut instances: HashMap<u64, Instance> = HashMap::new();
    loop {
        let msg = match wire::read_frame(&mut rx) {
            Ok(m) => m,
            Err(e) if e.kind() == ErrorKind::UnexpectedEof => {
                // The host is done with us: services go as they would in its process.
                destroy_provided(None);
                return Ok(());
            }
            Err(e) => return Err(format!("reading a request: {e}")),
        };
        let mut r = In::new(&msg);
        let reply = match r.u8()? {
            wire::LOAD => {
                let path = r.str()?;
                match loader::load(std::path::Path::new(&path)) {
                    Ok(p) => {
                        let reply = loaded(&p, &shm)?;
                        plugin = Some(p);
                        reply
                    }
                    Err(e) => error(&e),
                }
            }
            wire::CREATE => {
                let p = plugin.as_ref().ok_or("CREATE before LOAD")?;
                match create(p, &mut r, &shm) {
                    Ok((id, inst)) => {
                        instances.insert(id, inst);
                        with_logs(wire::CREATED)
                    }
                    Err(e) => error(&e),
                }
            }
            tag @ (wire::TICK | wire::HALT) => {
                let id = r.u64()?;
                let inst = instances
                    .get(&id)
                    .ok_or_else(|| format!("no instance #{id}"))?;
                call(inst, tag == wire::HALT, &mut r, &shm)?
            }
            wire::CREATE_SERVICE => {
                let p = plugin.as_ref().ok_or("CREATE_SERVICE before LOAD")?;
                match create_service(p, &mut r) {
                    Ok(()) => with_logs(wire::CREATED),
                    Err(e) => error(&e),
                }
            }
            wire::DESTROY_SERVICE => {
                destroy_provided(Some(r.u64()?));
                continue;
            }
            wire::DESTROY => {
                let id = r.u64()?;
                if let Some(inst) = instances.remove(&id) {
                    // SAFETY: the instance was made by this type's create and is
                    // destroyed once.
                    unsafe { ((*inst.ty).destroy)(inst.this) };
                }
                continue;
            }
            other => return Err(format!("unknown request {other}")),
        };
        wire::write_frame(&mut tx, &reply.buf).map_err(|e| format!("writing a reply: {e}"))?;
    }
}

/// A reply of `tag` that starts with the pending log records.
fn with_logs(tag: u8) -> Out {
    let mut o = Out::new(tag);
    let logs = std::mem::take(&mut *LOGS.lock().unwrap_or_else(|e| e.into_inner()));
    o.u32(logs.len() as u32);
    for l in &logs {
        o.u32(l.level).str(&l.target).str(&l.message).str(&l.fields);
    }
    o
}

fn error(message: &str) -> Out {
    let mut o = with_logs(wire::ERROR);
    o.str(message);
    o
}

fn loaded(p: &Plugin, shm: &Shm) -> Result<Out, String> {
    let mut o = with_logs(wire::LOADED);
    o.str(&p.name).str(&p.version).u32(p.nodes.len() as u32);
    let mut cursor = 0;
    for n in &p.nodes {
        let s = &n.spec;
        o.str(&s.name)
            .u8(match s.kind {
                tines_engine::NodeKind::Condition => 1,
                _ => 0,
            })
            .str(&s.doc)
            .u32(s.ports.len() as u32);
        for port in &s.ports {
            o.str(&port.name)
                .u32(port.ty.to_c())
                .u8(match port.dir {
                    PortDir::Input => 0,
                    PortDir::Output => 1,
                    PortDir::InOut => 2,
                })
                .u8(port.optional as u8)
                .str(&port.doc);
            match &port.default {
                None => {
                    o.none();
                }
                Some(v) => {
                    let mut scratch = Vec::new();
                    let view = tines_value::c::to_c(v, &mut scratch);
                    // SAFETY: a view of a value we own, alive for the call.
                    unsafe { o.value(&view, shm, &mut cursor) }?;
                }
            }
        }
    }
    o.u32(p.services.len() as u32);
    for s in &p.services {
        o.str(&s.name).str(&s.interface).str(&s.doc);
    }
    o.u32(p.enums.len() as u32);
    for (name, value) in &p.enums {
        o.str(name).u64(*value as u64);
    }
    Ok(o)
}

/// Creates (or, when the host only checks, declares) service type `index` as `name`.
fn create_service(p: &Plugin, r: &mut In<'_>) -> Result<(), String> {
    let id = r.u64()?;
    let index = r.u32()? as usize;
    let name = r.str()?;
    let config = r.str()?;
    let base_dir = r.str()?;
    let start = r.u8()? == 1;
    let ty = p
        .services
        .get(index)
        .ok_or_else(|| format!("no service type #{index}"))?;
    // SAFETY: `ty.raw` points into the loaded library's descriptor, which stays loaded.
    let raw = unsafe { &*ty.raw };
    let handle = if start {
        let mut init = ChildInit {
            literals: Vec::new(),
            path: name.clone(),
            base_dir,
            config,
            error: None,
        };
        // SAFETY: the loader checked the type's functions; init outlives the call.
        let h = unsafe { (raw.create)(&CHILD_API, (&mut init as *mut ChildInit).cast()) };
        if h.is_null() {
            return Err(init.error.unwrap_or_else(|| {
                "the service's create returned NULL without saying why".into()
            }));
        }
        h
    } else {
        std::ptr::null_mut()
    };
    PROVIDED
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(Provided {
            id,
            name,
            interface: ty.interface.clone(),
            interface_version: ty.interface_version,
            vtable_size: ty.vtable_size,
            vtable: raw.vtable,
            handle,
            destroy: raw.destroy,
        });
    Ok(())
}

fn create(p: &Plugin, r: &mut In<'_>, shm: &Shm) -> Result<(u64, Instance), String> {
    let id = r.u64()?;
    let index = r.u32()? as usize;
    let path = r.str()?;
    let base_dir = r.str()?;
    let n = r.u32()? as usize;
    let mut arena = Arena::default();
    let literals = (0..n)
        .map(|_| r.value(shm, &mut arena))
        .collect::<Result<Vec<_>, _>>()?;
    let ty = p
        .nodes
        .get(index)
        .ok_or_else(|| format!("no node type #{index}"))?;
    let ports = ty
        .spec
        .ports
        .iter()
        .map(|p| (p.dir, p.ty, p.name.clone()))
        .collect();
    let mut init = ChildInit {
        literals,
        path: path.clone(),
        base_dir,
        config: "null".into(),
        error: None,
    };
    // SAFETY: the loader checked the type's function pointers; init outlives the call.
    let this = unsafe { ((*ty.raw).create)(&CHILD_API, (&mut init as *mut ChildInit).cast()) };
    if this.is_null() {
        return Err(init
            .error
            .unwrap_or_else(|| "the plugin's create returned NULL without saying why".into()));
    }
    Ok((
        id,
        Instance {
            ty: ty.raw,
            this,
            path,
            ports,
        },
    ))
}

fn call(inst: &Instance, halt: bool, r: &mut In<'_>, shm: &Shm) -> Result<Out, String> {
    let now = r.f64()?;
    NOW.store(now.to_bits(), Ordering::Release);
    let cursor = r.u64()? as usize;
    let n = r.u32()? as usize;
    let mut arena = Arena::default();
    let inputs = (0..n)
        .map(|_| r.value(shm, &mut arena))
        .collect::<Result<Vec<_>, _>>()?;
    let mut ctx = ChildCtx {
        inputs,
        ports: &inst.ports,
        path: &inst.path,
        now,
        shm,
        cursor,
        outputs: Out { buf: Vec::new() },
        n_outputs: 0,
        failure: None,
        error: String::new(),
    };
    let c = (&mut ctx as *mut ChildCtx).cast();
    // SAFETY: functions checked by the loader; the instance is live; ctx outlives the call.
    let status = unsafe {
        if halt {
            ((*inst.ty).halt)(inst.this, c);
            abi::TINES_SUCCESS
        } else {
            ((*inst.ty).tick)(inst.this, c)
        }
    };
    let mut o = with_logs(wire::DONE);
    o.u32(status);
    match &ctx.failure {
        Some(f) => o.u8(1).str(f),
        None => o.u8(0),
    };
    o.u32(ctx.n_outputs);
    o.buf.extend_from_slice(&ctx.outputs.buf);
    Ok(o)
}

// ---- The host API as the plugin sees it inside the child ----------------------------

/// The call's context behind the plugin's handle.
///
/// # Safety
/// `c` must be the `tines_ctx` this child passed to the tick or halt still running.
unsafe fn ctx<'x>(c: *mut abi::tines_ctx) -> &'x mut ChildCtx<'x> {
    // SAFETY: the caller's contract: `c` is a live `ChildCtx`, used by this call only.
    unsafe { &mut *(c as *mut ChildCtx) }
}

/// The creation's context behind the plugin's handle.
///
/// # Safety
/// `i` must be the `tines_init` this child passed to the create still running.
unsafe fn init<'x>(i: *mut abi::tines_init) -> &'x mut ChildInit {
    // SAFETY: the caller's contract: `i` is a live `ChildInit`, used by this call only.
    unsafe { &mut *(i as *mut ChildInit) }
}

unsafe extern "C" fn get_input(
    c: *mut abi::tines_ctx,
    port: u32,
    out: *mut abi::tines_value,
) -> bool {
    // SAFETY: the plugin passes back the context of the tick it is in.
    let c = unsafe { ctx(c) };
    if out.is_null()
        || !matches!(
            c.ports.get(port as usize),
            Some((PortDir::Input | PortDir::InOut, _, _))
        )
    {
        return false;
    }
    match c.inputs.get(port as usize) {
        Some(Some(v)) => {
            // SAFETY: `out` is not NULL (checked above) and points at the plugin's value slot.
            unsafe { *out = *v };
            true
        }
        _ => false,
    }
}

unsafe extern "C" fn set_output(
    c: *mut abi::tines_ctx,
    port: u32,
    value: *const abi::tines_value,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: the plugin passes back the context of the tick it is in.
    let c = unsafe { ctx(c) };
    // SAFETY: `value` is the plugin's value for this call, or NULL (answered below).
    let r = match (c.ports.get(port as usize), unsafe { value.as_ref() }) {
        (None, _) => Err(format!(
            "no such port: this node type has {} ports",
            c.ports.len()
        )),
        (Some((PortDir::Input, _, name)), _) => {
            Err(format!("`{name}` is an input port and cannot be written"))
        }
        (_, None) => Err("value is NULL".to_string()),
        // Checked all through as the host checks a value in process (`tines_value::c`), list
        // items included, then typed.
        // SAFETY: the plugin's value, valid for this call; `view` checks its pointers.
        (Some((_, want, name)), Some(v)) => match unsafe { tines_value::c::view(v) } {
            Err(e) => Err(format!("`{name}`: {e}")),
            Ok(v) => {
                let mut one = Out { buf: Vec::new() };
                one.u32(port);
                let cursor = c.cursor;
                match one.value_ref(v, c.shm, &mut c.cursor) {
                    Err(e) => Err(format!("`{name}`: {e}")),
                    Ok(()) if !v.ty().fits(*want) => {
                        c.cursor = cursor;
                        Err(format!("`{name}` is {want}, not {}", v.ty()))
                    }
                    Ok(()) => {
                        c.outputs.buf.extend_from_slice(&one.buf);
                        c.n_outputs += 1;
                        Ok(())
                    }
                }
            }
        },
    };
    match r {
        Ok(()) => true,
        Err(e) => {
            c.error = format!("port #{port}: {e}");
            // SAFETY: `error` is the plugin's out-parameter for this call, or NULL.
            if let Some(o) = unsafe { error.as_mut() } {
                *o = abi::tines_str::borrow(&c.error);
            }
            false
        }
    }
}

unsafe extern "C" fn set_failure(c: *mut abi::tines_ctx, reason: abi::tines_str) {
    // SAFETY: the plugin passes back the context of its tick and a string view valid for
    // the call, copied here.
    unsafe { ctx(c).failure = Some(reason.to_string_lossy()) };
}

unsafe extern "C" fn ctx_now(c: *mut abi::tines_ctx) -> f64 {
    // SAFETY: the plugin passes back the context of the tick it is in.
    unsafe { ctx(c).now }
}

unsafe extern "C" fn ctx_path(c: *mut abi::tines_ctx) -> abi::tines_str {
    // SAFETY: the plugin passes back the context of the tick it is in; the path it views
    // outlives the tick.
    abi::tines_str::borrow(unsafe { ctx(c).path })
}

unsafe extern "C" fn init_literal(
    i: *mut abi::tines_init,
    port: u32,
    out: *mut abi::tines_value,
) -> bool {
    // SAFETY: the plugin passes back the context of the create it is in.
    let literals = unsafe { &init(i).literals };
    match (literals.get(port as usize), out.is_null()) {
        (Some(Some(v)), false) => {
            // SAFETY: `out` is not NULL (matched above) and points at the plugin's slot.
            unsafe { *out = *v };
            true
        }
        _ => false,
    }
}

unsafe extern "C" fn init_path(i: *mut abi::tines_init) -> abi::tines_str {
    // SAFETY: the plugin passes back the context of the create it is in; the view lives as
    // long as that context.
    abi::tines_str::borrow(&unsafe { init(i) }.path)
}

unsafe extern "C" fn init_config(i: *mut abi::tines_init) -> abi::tines_str {
    // SAFETY: the plugin passes back the context of the create it is in; the view lives as
    // long as that context.
    abi::tines_str::borrow(&unsafe { init(i) }.config)
}

unsafe extern "C" fn init_base_dir(i: *mut abi::tines_init) -> abi::tines_str {
    // SAFETY: the plugin passes back the context of the create it is in; the view lives as
    // long as that context.
    abi::tines_str::borrow(&unsafe { init(i) }.base_dir)
}

unsafe extern "C" fn init_error(i: *mut abi::tines_init, message: abi::tines_str) {
    // SAFETY: the plugin passes back the context of its create and a string view valid for
    // the call, copied here.
    unsafe { init(i).error = Some(message.to_string_lossy()) };
}

/// A service this process provides, directly; else the host's Robot, Camera and
/// ForceTorque services, through proxies; anything else is answered false, with the
/// reason logged.
unsafe extern "C" fn get_service(
    name: abi::tines_str,
    interface: *const abi::tines_interface,
    out: *mut abi::tines_service_ref,
    error: *mut abi::tines_str,
) -> bool {
    // SAFETY: the caller passes a valid interface description or NULL.
    let Some(want) = (unsafe { interface.as_ref() }) else {
        return false;
    };
    // SAFETY: views the caller keeps valid for the call.
    let (name, interface) = unsafe { (name.to_string_lossy(), want.name.to_string_lossy()) };
    // This process's own services first (any interface, the provider's own table); the
    // proxies implement the core's interfaces at this build's versions.
    let checked = match own_service(&name, &interface) {
        Some((r, version, size)) if (version, size) == (want.version, want.vtable_size) => Ok(r),
        Some((_, version, size)) => Err(format!("service `{name}` implements {interface} version {version} with a {size}-byte function table, but the caller was built for version {} with {} bytes: rebuild the plugin", want.version, want.vtable_size)),
        None => match crate::loader::standard_interface(&interface) {
            Some(v) if v != (want.version, want.vtable_size) => Err(format!("{interface} version {} ({} bytes) is not this tines's version {} ({} bytes): rebuild the plugin", want.version, want.vtable_size, v.0, v.1)),
            _ => super::services::lookup(&name, &interface),
        },
    };
    match checked {
        Ok(r) => {
            // SAFETY: `out` is the caller's out-parameter for this call, or NULL.
            if let Some(o) = unsafe { out.as_mut() } {
                *o = r;
            }
            true
        }
        Err(e) => {
            // The message stays in this thread's slot until the next lookup.
            LOOKUP_ERROR.with(|slot| {
                *slot.borrow_mut() = e.clone();
                // SAFETY: `error` is the caller's out-parameter for this call, or NULL; the
                // view points into this thread's slot, which keeps it until the next lookup.
                if let Some(o) = unsafe { error.as_mut() } {
                    *o = abi::tines_str::borrow(&slot.borrow());
                }
            });
            let mut logs = LOGS.lock().unwrap_or_else(|e| e.into_inner());
            if logs.len() < MAX_LOGS {
                logs.push(LogRecord {
                    level: abi::TINES_LEVEL_WARN,
                    target: "tines::isolate".into(),
                    message: e,
                    fields: String::new(),
                });
            }
            false
        }
    }
}

thread_local! {
    static LOOKUP_ERROR: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

unsafe extern "C" fn now() -> f64 {
    f64::from_bits(NOW.load(Ordering::Acquire))
}

unsafe extern "C" fn log(
    level: abi::tines_level,
    target: abi::tines_str,
    message: abi::tines_str,
    fields: abi::tines_str,
) {
    let mut logs = LOGS.lock().unwrap_or_else(|e| e.into_inner());
    if logs.len() < MAX_LOGS {
        // SAFETY: the plugin's string views are valid for this call; they are copied here.
        let (target, message, fields) = unsafe {
            (
                target.to_string_lossy(),
                message.to_string_lossy(),
                fields.to_string_lossy(),
            )
        };
        logs.push(LogRecord {
            level,
            target,
            message,
            fields,
        });
    }
}

/// A typed event: its fields become JSON here (the values are views valid only for this
/// call) and go back with the next reply, like a log record.
unsafe extern "C" fn event(
    level: abi::tines_level,
    target: abi::tines_str,
    name: abi::tines_str,
    fields: *const abi::tines_field,
    n_fields: usize,
) {
    let mut logs = LOGS.lock().unwrap_or_else(|e| e.into_inner());
    if logs.len() < MAX_LOGS {
        // SAFETY: the plugin's views and field table are valid for this call (the ABI's
        // rule); `fields_json` checks the table pointer against its count; all is copied.
        let (target, message, fields) = unsafe {
            (
                target.to_string_lossy(),
                name.to_string_lossy(),
                crate::trace_bridge::fields_json(fields, n_fields),
            )
        };
        logs.push(LogRecord {
            level: level | wire::TYPED_EVENT,
            target,
            message,
            fields,
        });
    }
}

/// Spans are not carried across: the node's own span in the host covers the call.
unsafe extern "C" fn span_new(
    _: abi::tines_level,
    _: abi::tines_str,
    _: abi::tines_str,
    _: abi::tines_str,
) -> u64 {
    0
}

unsafe extern "C" fn span_noop(_: u64) {}

static CHILD_API: abi::tines_host_api = abi::tines_host_api {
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
    log,
    span_new,
    span_enter: span_noop,
    span_exit: span_noop,
    span_close: span_noop,
    init_base_dir,
    event,
};
