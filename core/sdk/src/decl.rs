//! Declaring node and service types, and the C trampolines that call them.
//!
//! Each trampoline catches panics: a panicking node returns FAILURE with the panic
//! message as its reason, and the tree and the process go on.

use std::any::Any;
use std::ffi::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};

use tines_abi as abi;

use crate::ctx::{Ctx, Init};
use crate::error::NodeError;
use crate::ports::Declare;
use crate::value::{to_abi, Status, Type, Value};

/// The kind a node type declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Action,
    Condition,
}

/// A node type, with its ports declared once (SDK v2).
///
/// ```ignore
/// #[derive(Clone, Copy)]
/// pub struct EchoPorts { value: Input<f64>, out: Output<f64> }
///
/// pub struct Echo { p: EchoPorts }
///
/// impl Node for Echo {
///     type Ports = EchoPorts;
///     fn declare(d: &mut Declare) -> EchoPorts {
///         EchoPorts {
///             value: d.input::<f64>("value").default(1.0).doc("the value"),
///             out: d.output::<f64>("out").doc("the same value"),
///         }
///     }
///     fn create(_: &Init, p: EchoPorts) -> Result<Self, NodeError> { Ok(Echo { p }) }
///     fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
///         let v = ctx.get(self.p.value)?;
///         ctx.set(self.p.out, v)?;
///         Ok(Status::Success)
///     }
/// }
/// ```
pub trait Node: Send + Sized + 'static {
    /// The node's port handles, as `declare` returns them.
    type Ports: Send + 'static;
    /// Declares every port, once: name, type, default, doc. Must give the same ports
    /// every time it is called (the SDK calls it when the plugin is described and again
    /// for each instance, to hand `create` its handles).
    fn declare(d: &mut Declare) -> Self::Ports;
    /// Called when the tree loads: read literal ports, look services up, load models.
    /// An error here is a load-time error naming the node.
    fn create(init: &Init, ports: Self::Ports) -> Result<Self, NodeError>;
    /// Must not block: return RUNNING and finish later, e.g. on a [`crate::Task`]. An
    /// error makes the node FAILURE with the error as its reason in the trace.
    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError>;
    /// The tree stopped caring about this RUNNING node: cancel what it started. An error
    /// is logged at ERROR level under the node's span (a halted node has no status).
    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        Ok(())
    }
}

/// One port of a node type, as [`Declare`] records it.
pub(crate) struct PortDecl {
    pub(crate) name: &'static str,
    ty: Type,
    dir: u32,
    pub(crate) default: Option<Value>,
    pub(crate) optional: bool,
    pub(crate) doc: &'static str,
}

impl PortDecl {
    pub(crate) fn input(name: &'static str, ty: Type, doc: &'static str) -> Self {
        PortDecl {
            name,
            ty,
            dir: abi::TINES_DIR_IN,
            default: None,
            optional: false,
            doc,
        }
    }

    pub(crate) fn output(name: &'static str, ty: Type, doc: &'static str) -> Self {
        PortDecl {
            name,
            ty,
            dir: abi::TINES_DIR_OUT,
            default: None,
            optional: true,
            doc,
        }
    }

    pub(crate) fn inout(name: &'static str, ty: Type, doc: &'static str) -> Self {
        PortDecl {
            name,
            ty,
            dir: abi::TINES_DIR_INOUT,
            default: None,
            optional: false,
            doc,
        }
    }
}

/// A node type: its manifest and its trampolines.
pub struct NodeDecl {
    name: &'static str,
    kind: Kind,
    doc: &'static str,
    ports: Vec<PortDecl>,
    create: abi::CreateFn,
    tick: unsafe extern "C" fn(*mut c_void, *mut abi::tines_ctx) -> abi::tines_status,
    halt: unsafe extern "C" fn(*mut c_void, *mut abi::tines_ctx),
    destroy: unsafe extern "C" fn(*mut c_void),
}

impl NodeDecl {
    /// A node type of SDK v2: its ports are those `T::declare` gives.
    pub fn of<T: Node>(name: &'static str, kind: Kind, doc: &'static str) -> Self {
        let mut d = Declare::default();
        T::declare(&mut d);
        NodeDecl {
            name,
            kind,
            doc,
            ports: d.ports,
            create: create_v2::<T>,
            tick: tick_v2::<T>,
            halt: halt_v2::<T>,
            destroy: destroy_box::<NodeBox<T>>,
        }
    }
}

/// A service type, made by one of the `services::*_service` functions.
pub struct ServiceDecl {
    pub(crate) name: &'static str,
    pub(crate) interface: abi::tines_interface,
    pub(crate) doc: &'static str,
    pub(crate) create: abi::CreateFn,
    pub(crate) vtable: *const c_void,
    pub(crate) destroy: unsafe extern "C" fn(*mut c_void),
}

/// A plugin's own init and shutdown (see `export_plugin!`'s `init:` and `shutdown:`).
#[derive(Clone, Copy, Default)]
pub struct Hooks {
    pub init: Option<fn() -> Result<(), NodeError>>,
    pub shutdown: Option<fn()>,
}

static HOOKS: std::sync::OnceLock<Hooks> = std::sync::OnceLock::new();

unsafe extern "C" fn plugin_init(
    host: *const abi::tines_host_api,
    error: *mut abi::tines_str,
) -> bool {
    crate::host::install(host);
    let Some(f) = HOOKS.get().and_then(|h| h.init) else {
        return true;
    };
    let msg = match catch_unwind(f) {
        Ok(Ok(())) => return true,
        Ok(Err(e)) => e.message().to_owned(),
        Err(p) => format!("panicked in init: {}", panic_message(&*p)),
    };
    // SAFETY: the host passes a writable out-parameter (or NULL) for this call.
    unsafe { crate::services::put_error(error, msg) };
    false
}

extern "C" fn plugin_shutdown() {
    if let Some(f) = HOOKS.get().and_then(|h| h.shutdown) {
        if let Err(p) = catch_unwind(f) {
            crate::host::log_error(&format!("plugin shutdown panicked: {}", panic_message(&*p)));
        }
    }
}

/// The descriptor and everything it points at, built once per process.
pub struct Descriptor {
    raw: abi::tines_plugin_descriptor,
    _nodes: Vec<abi::tines_node_type>,
    _ports: Vec<Vec<abi::tines_port_spec>>,
    _defaults: Vec<abi::tines_value>,
    _owned: Vec<Value>,
    _keep: Vec<Box<[abi::tines_value]>>,
    _services: Vec<abi::tines_service_type>,
}

// SAFETY: the descriptor is immutable once built and points only at data it owns or at
// statics.
unsafe impl Send for Descriptor {}
// SAFETY: the descriptor never changes once built and points only at data it owns or at statics, so
// sharing it shares immutable bytes.
unsafe impl Sync for Descriptor {}

impl Descriptor {
    pub fn build(
        name: &'static str,
        version: &'static str,
        nodes: Vec<NodeDecl>,
        services: Vec<ServiceDecl>,
    ) -> Self {
        Self::build_with_hooks(name, version, Hooks::default(), nodes, services)
    }

    pub fn build_with_hooks(
        name: &'static str,
        version: &'static str,
        hooks: Hooks,
        nodes: Vec<NodeDecl>,
        services: Vec<ServiceDecl>,
    ) -> Self {
        let _ = HOOKS.set(hooks);
        let mut owned: Vec<Value> = Vec::new();
        for n in &nodes {
            for p in &n.ports {
                if let Some(d) = &p.default {
                    owned.push(d.clone());
                }
            }
        }
        let mut keep = Vec::new();
        let defaults: Vec<abi::tines_value> = owned.iter().map(|v| to_abi(v, &mut keep)).collect();
        let mut next_default = 0;
        let mut ports_all = Vec::new();
        let mut raw_nodes = Vec::new();
        for n in &nodes {
            let ports: Vec<abi::tines_port_spec> = n
                .ports
                .iter()
                .map(|p| {
                    let default_value = if p.default.is_some() {
                        let ptr: *const abi::tines_value = &defaults[next_default];
                        next_default += 1;
                        ptr
                    } else {
                        std::ptr::null()
                    };
                    abi::tines_port_spec {
                        name: abi::tines_str::from_static(p.name),
                        ty: p.ty.to_c(),
                        dir: p.dir,
                        default_value,
                        optional: p.optional,
                        doc: abi::tines_str::from_static(p.doc),
                    }
                })
                .collect();
            raw_nodes.push(abi::tines_node_type {
                name: abi::tines_str::from_static(n.name),
                kind: match n.kind {
                    Kind::Action => abi::TINES_KIND_ACTION,
                    Kind::Condition => abi::TINES_KIND_CONDITION,
                },
                doc: abi::tines_str::from_static(n.doc),
                ports: ports.as_ptr(),
                n_ports: ports.len(),
                create: n.create,
                tick: n.tick,
                halt: n.halt,
                destroy: n.destroy,
            });
            ports_all.push(ports);
        }
        let raw_services: Vec<abi::tines_service_type> = services
            .iter()
            .map(|s| abi::tines_service_type {
                name: abi::tines_str::from_static(s.name),
                interface: s.interface,
                doc: abi::tines_str::from_static(s.doc),
                create: s.create,
                vtable: s.vtable,
                destroy: s.destroy,
            })
            .collect();
        let [descriptor_size, node_type_size, port_spec_size, value_size, service_type_size, host_api_size] =
            abi::expected_sizes();
        let raw = abi::tines_plugin_descriptor {
            abi_version: abi::TINES_ABI_VERSION,
            descriptor_size,
            node_type_size,
            port_spec_size,
            value_size,
            service_type_size,
            host_api_size,
            name: abi::tines_str::from_static(name),
            version: abi::tines_str::from_static(version),
            nodes: raw_nodes.as_ptr(),
            n_nodes: raw_nodes.len(),
            services: raw_services.as_ptr(),
            n_services: raw_services.len(),
            init: Some(plugin_init),
            shutdown: Some(plugin_shutdown),
        };
        Descriptor {
            raw,
            _nodes: raw_nodes,
            _ports: ports_all,
            _defaults: defaults,
            _owned: owned,
            _keep: keep,
            _services: raw_services,
        }
    }

    pub fn as_ptr(&self) -> *const abi::tines_plugin_descriptor {
        &self.raw
    }
}

pub(crate) fn panic_message(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic with a non-string payload".into()
    }
}

/// Runs a constructor, turning an error or a panic into `init_error` and NULL.
pub(crate) unsafe fn guarded_create<T>(
    host: *const abi::tines_host_api,
    init: *mut abi::tines_init,
    f: impl FnOnce(&Init) -> Result<T, String>,
) -> *mut c_void {
    // SAFETY: the caller's contract: `host` is the host's table (or NULL) and `init` the creation
    // context of this call.
    unsafe {
        crate::host::install(host);
        let Some(h) = host.as_ref() else {
            return std::ptr::null_mut();
        };
        let init_ref = Init {
            host: &*(h as *const abi::tines_host_api),
            raw: init,
        };
        match catch_unwind(AssertUnwindSafe(|| f(&init_ref))) {
            Ok(Ok(v)) => Box::into_raw(Box::new(v)).cast(),
            Ok(Err(e)) => {
                (h.init_error)(init, abi::tines_str::borrow(&e));
                std::ptr::null_mut()
            }
            Err(p) => {
                let msg = format!("panicked while creating: {}", panic_message(&*p));
                (h.init_error)(init, abi::tines_str::borrow(&msg));
                std::ptr::null_mut()
            }
        }
    }
}

/// A node instance with the host table beside it, so a tick needs no global lookup.
struct NodeBox<T> {
    host: &'static abi::tines_host_api,
    node: T,
}

unsafe extern "C" fn create_v2<T: Node>(
    host: *const abi::tines_host_api,
    init: *mut abi::tines_init,
) -> *mut c_void {
    // SAFETY: the host passes its API table, which lives for the whole process, or NULL.
    let Some(h) = (unsafe { host.as_ref() }) else {
        return std::ptr::null_mut();
    };
    // SAFETY: as above, the table is never freed.
    let h: &'static abi::tines_host_api = unsafe { &*(h as *const abi::tines_host_api) };
    // SAFETY: `init` is the live creation context of this call.
    unsafe {
        guarded_create(host, init, |i| {
            let mut d = Declare::default();
            let ports = T::declare(&mut d);
            T::create(i, ports)
                .map(|node| NodeBox { host: h, node })
                .map_err(String::from)
        })
    }
}

unsafe extern "C" fn tick_v2<T: Node>(
    this: *mut c_void,
    ctx: *mut abi::tines_ctx,
) -> abi::tines_status {
    // SAFETY: `this` is what create_v2 returned for this node type, and the host ticks an
    // instance from one thread at a time.
    let b = unsafe { &mut *(this as *mut NodeBox<T>) };
    let (host, node) = (b.host, &mut b.node);
    let mut c = Ctx { host, raw: ctx };
    let reason = match catch_unwind(AssertUnwindSafe(|| node.tick(&mut c))) {
        Ok(Ok(s)) => return s.to_c(),
        Ok(Err(e)) => String::from(e),
        Err(p) => format!("panicked: {}", panic_message(&*p)),
    };
    // SAFETY: `ctx` is the live context of this tick.
    unsafe { (host.set_failure)(ctx, abi::tines_str::borrow(&reason)) };
    abi::TINES_FAILURE
}

unsafe extern "C" fn halt_v2<T: Node>(this: *mut c_void, ctx: *mut abi::tines_ctx) {
    // SAFETY: as in tick_v2.
    let b = unsafe { &mut *(this as *mut NodeBox<T>) };
    let (host, node) = (b.host, &mut b.node);
    let mut c = Ctx { host, raw: ctx };
    let msg = match catch_unwind(AssertUnwindSafe(|| node.halt(&mut c))) {
        Ok(Ok(())) => return,
        Ok(Err(e)) => format!("halt failed: {e}"),
        Err(p) => format!("panicked while halting: {}", panic_message(&*p)),
    };
    crate::host::log_error(&msg);
}

pub(crate) unsafe extern "C" fn destroy_box<T>(this: *mut c_void) {
    // SAFETY: `this` is what this type's create returned, destroyed once by the host.
    unsafe {
        if !this.is_null() {
            let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(this as *mut T))));
        }
    }
}

/// A plugin's enum table (see [`export_enums!`](crate::export_enums)): names and values,
/// built once, pointed at by the `tines_plugin_enums` symbol.
pub struct EnumTable {
    _names: Vec<String>,
    rows: Vec<abi::tines_enum_value>,
}

// SAFETY: the table never changes after `build`, and its rows point only into `_names`,
// which it owns; sharing it between threads shares immutable bytes.
unsafe impl Sync for EnumTable {}
// SAFETY: as above; moving it moves the owned strings with the pointers into them.
unsafe impl Send for EnumTable {}

impl EnumTable {
    pub fn build(pairs: &[(&str, i64)]) -> Self {
        let names: Vec<String> = pairs.iter().map(|(n, _)| (*n).to_owned()).collect();
        let rows = names
            .iter()
            .zip(pairs)
            .map(|(n, (_, v))| abi::tines_enum_value {
                name: abi::tines_str {
                    ptr: n.as_ptr(),
                    len: n.len(),
                },
                value: *v,
            })
            .collect();
        EnumTable {
            _names: names,
            rows,
        }
    }

    pub fn as_ptr(&self) -> *const abi::tines_enum_value {
        self.rows.as_ptr()
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}
