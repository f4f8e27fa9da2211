//! Plugin node types as engine node types: a factory per type, a [`Node`] per instance.

use std::ffi::c_void;
use std::sync::Arc;

use crate::loader::LoadedLibrary;
use tines_abi as abi;
use tines_engine::{Node, NodeFactory, NodeInit, PortDir, Status, TickCtx};

use crate::api::{HostCtx, HostInit, HOST_API};

struct PluginNode {
    ty: *const abi::tines_node_type,
    /// Copied out of the type so a tick is one indirect call.
    tick: unsafe extern "C" fn(*mut c_void, *mut abi::tines_ctx) -> abi::tines_status,
    this: *mut c_void,
    /// Arrays behind list inputs handed to the plugin; kept until the next call.
    scratch: tines_value::c::Scratch,
    /// Direction and name of each port, for the host API's checks.
    ports: Arc<[(PortDir, String)]>,
    _lib: Arc<LoadedLibrary>,
}

// SAFETY: the ABI has node functions called only from the ticking thread; the instance
// moves with its tree, never shared.
unsafe impl Send for PluginNode {}

impl Node for PluginNode {
    #[inline]
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        if !self.scratch.is_empty() {
            self.scratch.clear();
        }
        let mut hc = HostCtx {
            tick: ctx,
            scratch: &mut self.scratch,
            ports: &self.ports,
        };
        // SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`),
        // checked by the loader (every function non-NULL); `this` is the instance its `create`
        // returned, used by one thread at a time and destroyed once, and `hc` lives for the call.
        let s = unsafe { (self.tick)(self.this, (&mut hc as *mut HostCtx).cast()) };
        match Status::from_c(s) {
            Some(s) => s,
            None => hc
                .tick
                .fail(format!("plugin returned an invalid status code {s}")),
        }
    }

    fn halt(&mut self, ctx: &mut TickCtx<'_>) {
        // SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`),
        // checked by the loader (every function non-NULL); `this` is the instance its `create`
        // returned, used by one thread at a time and destroyed once, and `hc` lives for the call.
        let halt = unsafe { (*self.ty).halt };
        self.scratch.clear();
        let mut hc = HostCtx {
            tick: ctx,
            scratch: &mut self.scratch,
            ports: &self.ports,
        };
        // SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`),
        // checked by the loader (every function non-NULL); `this` is the instance its `create`
        // returned, used by one thread at a time and destroyed once, and `hc` lives for the call.
        unsafe { halt(self.this, (&mut hc as *mut HostCtx).cast()) };
    }
}

impl Drop for PluginNode {
    fn drop(&mut self) {
        // SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`),
        // checked by the loader (every function non-NULL); `this` is the instance its `create`
        // returned, used by one thread at a time and destroyed once, and `hc` lives for the call.
        unsafe { ((*self.ty).destroy)(self.this) };
    }
}

struct TypeRef(*const abi::tines_node_type);
// SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`), checked by
// the loader (every function non-NULL); `this` is the instance its `create` returned, used by one
// thread at a time and destroyed once, and `hc` lives for the call.
unsafe impl Send for TypeRef {}
// SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`), checked by
// the loader (every function non-NULL); `this` is the instance its `create` returned, used by one
// thread at a time and destroyed once, and `hc` lives for the call.
unsafe impl Sync for TypeRef {}

impl TypeRef {
    fn get(&self) -> *const abi::tines_node_type {
        self.0
    }
}

/// The engine factory for one plugin node type.
pub(crate) fn factory(ty: *const abi::tines_node_type, lib: Arc<LoadedLibrary>) -> NodeFactory {
    let ty = TypeRef(ty);
    Arc::new(move |init: &NodeInit<'_>| {
        let mut hi = HostInit {
            node: Some(std::ptr::from_ref(init).cast::<NodeInit<'static>>()),
            path: init.path().to_string(),
            config_json: "null".into(),
            base_dir: crate::discovery::absolute(init.base_dir())
                .display()
                .to_string(),
            error: None,
            scratch: Vec::new(),
        };
        let raw = ty.get();
        let ports: Arc<[(PortDir, String)]> = init
            .spec()
            .ports
            .iter()
            .map(|p| (p.dir, p.name.clone()))
            .collect();
        // SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`),
        // checked by the loader (every function non-NULL); `this` is the instance its `create`
        // returned, used by one thread at a time and destroyed once, and `hc` lives for the call.
        let this = unsafe { ((*raw).create)(&HOST_API, (&mut hi as *mut HostInit).cast()) };
        if this.is_null() {
            return Err(hi
                .error
                .unwrap_or_else(|| "the plugin's create returned NULL without saying why".into()));
        }
        Ok(Box::new(PluginNode {
            ty: raw,
            // SAFETY: `ty` points into the descriptor of a library this node keeps loaded (`_lib`),
            // checked by the loader (every function non-NULL); `this` is the instance its `create`
            // returned, used by one thread at a time and destroyed once, and `hc` lives for the
            // call.
            tick: unsafe { (*raw).tick },
            this,
            scratch: Vec::new(),
            ports: ports.clone(),
            _lib: lib.clone(),
        }) as Box<dyn Node>)
    })
}
