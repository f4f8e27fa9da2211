//! Opening a plugin library and reading its descriptor.
//!
//! Nothing in a library is trusted until its ABI version and struct sizes match ours;
//! a mismatch is refused with the file and both versions named.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use libloading::Library;
use tines_abi as abi;
use tines_engine::{NodeKind, NodeSpec, PortDir, PortSpec, Value, ValueType};

use crate::convert::value_from_abi;

/// A loaded plugin library. Everything it created holds an `Arc` of it, so it stays
/// loaded while any of its nodes or services lives.
pub struct Plugin {
    pub path: PathBuf,
    pub name: String,
    pub version: String,
    pub lib: Arc<Library>,
    pub nodes: Vec<PluginNodeType>,
    pub services: Vec<PluginServiceType>,
}

pub struct PluginNodeType {
    pub spec: NodeSpec,
    pub(crate) raw: *const abi::tines_node_type,
}

pub struct PluginServiceType {
    pub name: String,
    pub interface: String,
    pub doc: String,
    pub(crate) raw: *const abi::tines_service_type,
}

unsafe impl Send for PluginNodeType {}
unsafe impl Sync for PluginNodeType {}
unsafe impl Send for PluginServiceType {}
unsafe impl Sync for PluginServiceType {}

/// Opens `path` and checks it is a tines plugin of our ABI.
pub fn load(path: &Path) -> Result<Plugin, String> {
    let shown = path.display();
    if !path.exists() {
        return Err(format!("{shown}: plugin file not found"));
    }
    // SAFETY: loading a library runs its initialisers; that is what loading a plugin means.
    let lib = unsafe { Library::new(path) }
        .map_err(|e| format!("{shown}: cannot load plugin library: {e}"))?;
    let entry: libloading::Symbol<abi::tines_plugin_entry_fn> = unsafe { lib.get(abi::TINES_ENTRY_SYMBOL) }
        .map_err(|_| format!("{shown}: not a tines plugin: it does not export `tines_plugin_entry` (see core/abi/include/tines_plugin.h)"))?;
    let desc = unsafe { entry() };
    let d = unsafe { desc.as_ref() }
        .ok_or_else(|| format!("{shown}: `tines_plugin_entry` returned NULL"))?;
    if d.abi_version != abi::TINES_ABI_VERSION {
        return Err(format!("{shown}: plugin ABI version {} does not match this tines's ABI version {}; rebuild the plugin against this version's tines_plugin.h", d.abi_version, abi::TINES_ABI_VERSION));
    }
    let got = [
        d.descriptor_size,
        d.node_type_size,
        d.port_spec_size,
        d.value_size,
        d.service_type_size,
        d.host_api_size,
    ];
    let want = abi::expected_sizes();
    if got != want {
        return Err(format!("{shown}: plugin struct sizes {got:?} do not match this tines's {want:?} (same ABI version {}, different header or compiler layout)", d.abi_version));
    }
    let name = unsafe { str_of(d.name) };
    let version = unsafe { str_of(d.version) };
    let lib = Arc::new(lib);
    let mut nodes = Vec::new();
    for i in 0..d.n_nodes {
        let raw = unsafe { d.nodes.add(i) };
        let spec = unsafe { node_spec(&*raw) }.map_err(|e| format!("{shown}: {e}"))?;
        nodes.push(PluginNodeType { spec, raw });
    }
    let mut services = Vec::new();
    for i in 0..d.n_services {
        let raw = unsafe { d.services.add(i) };
        let s = unsafe { &*raw };
        services.push(PluginServiceType {
            name: unsafe { str_of(s.name) },
            interface: unsafe { str_of(s.interface) },
            doc: unsafe { str_of(s.doc) },
            raw,
        });
    }
    Ok(Plugin {
        path: path.to_path_buf(),
        name,
        version,
        lib,
        nodes,
        services,
    })
}

pub(crate) unsafe fn str_of(s: abi::tines_str) -> String {
    s.to_string_lossy()
}

fn value_type(t: abi::tines_type) -> Result<ValueType, String> {
    Ok(match t {
        abi::TINES_TYPE_BOOL => ValueType::Bool,
        abi::TINES_TYPE_INT => ValueType::Int,
        abi::TINES_TYPE_FLOAT => ValueType::Float,
        abi::TINES_TYPE_STRING => ValueType::String,
        abi::TINES_TYPE_POSE => ValueType::Pose,
        abi::TINES_TYPE_TENSOR => ValueType::Tensor,
        abi::TINES_TYPE_LIST => ValueType::List,
        abi::TINES_TYPE_ANY => ValueType::Any,
        other => return Err(format!("unknown port type code {other}")),
    })
}

unsafe fn node_spec(n: &abi::tines_node_type) -> Result<NodeSpec, String> {
    let name = str_of(n.name);
    let kind = match n.kind {
        abi::TINES_KIND_ACTION => NodeKind::Action,
        abi::TINES_KIND_CONDITION => NodeKind::Condition,
        // Plugin decorators would need a child-tick callback; the ABI reserves the code.
        abi::TINES_KIND_DECORATOR => {
            return Err(format!(
            "node type `{name}` is a decorator; plugin decorators are not supported by this host"
        ))
        }
        other => return Err(format!("node type `{name}` has unknown kind code {other}")),
    };
    let mut ports = Vec::new();
    for i in 0..n.n_ports {
        let p = &*n.ports.add(i);
        let pname = str_of(p.name);
        let ty = value_type(p.ty).map_err(|e| format!("port `{pname}` of `{name}`: {e}"))?;
        let dir = match p.dir {
            abi::TINES_DIR_IN => PortDir::Input,
            abi::TINES_DIR_OUT => PortDir::Output,
            abi::TINES_DIR_INOUT => PortDir::InOut,
            other => {
                return Err(format!(
                    "port `{pname}` of `{name}` has unknown direction code {other}"
                ))
            }
        };
        let default: Option<Value> = match p.default_value.as_ref() {
            Some(v) => Some(
                value_from_abi(v)
                    .map_err(|e| format!("default of port `{pname}` of `{name}`: {e}"))?,
            ),
            None => None,
        };
        ports.push(PortSpec {
            name: pname,
            ty,
            dir,
            default,
            optional: p.optional || dir == PortDir::Output,
            doc: str_of(p.doc),
            names_entry: false,
        });
    }
    Ok(NodeSpec::new(&name, kind, &str_of(n.doc), ports))
}
