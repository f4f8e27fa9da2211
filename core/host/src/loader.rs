//! Opening a plugin library and reading its descriptor.
//!
//! Nothing in a library is trusted: the file is checked before `dlopen` (see [`crate::elf`]),
//! the ABI version and struct sizes before anything else in the descriptor, and then every
//! field the host will use: tables behind non-zero counts, required function pointers,
//! names (present, UTF-8, usable in a tree file), port types, directions and defaults.
//! Each refusal names the file, and the node type and port where there is one.

use std::ffi::c_void;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use libloading::Library;
use tines_abi as abi;
use tines_engine::{NodeKind, NodeSpec, PortDir, PortSpec, Value, ValueType};

/// A loaded plugin library. Everything it created holds an `Arc` of it, so it stays
/// loaded while any of its nodes or services lives.
pub struct Plugin {
    pub path: PathBuf,
    pub name: String,
    pub version: String,
    pub(crate) backend: Backend,
    pub nodes: Vec<PluginNodeType>,
    pub services: Vec<PluginServiceType>,
    /// Enum names it registers (`tines_plugin_enums`), with their values.
    pub enums: Vec<(String, i64)>,
}

/// A library loaded into this process, with its plugin's `shutdown` hook.
///
/// One library can be loaded by several sessions of one process (eval runs jobs side by
/// side), and `dlopen` hands them all the same code and statics. So the hooks follow the
/// process-wide count of live loads of one descriptor: `init` runs when it goes from 0 to
/// 1, `shutdown` when the last node, service or plugin record of the last load lets go
/// (just before `dlclose`), and a later load runs `init` again.
pub struct LoadedLibrary {
    descriptor: usize,
    shutdown: Option<unsafe extern "C" fn()>,
    // Dropped after `drop` below has run, so the hook runs while the code is mapped.
    _lib: Library,
}

/// Live loads per descriptor address (the same library gives the same address).
static LIVE_LOADS: std::sync::Mutex<Vec<(usize, usize)>> = std::sync::Mutex::new(Vec::new());

impl Drop for LoadedLibrary {
    fn drop(&mut self) {
        let mut live = LIVE_LOADS.lock().unwrap_or_else(|e| e.into_inner());
        let Some(i) = live.iter().position(|(d, _)| *d == self.descriptor) else {
            return;
        };
        live[i].1 -= 1;
        if live[i].1 == 0 {
            live.swap_remove(i);
            if let Some(f) = self.shutdown {
                // SAFETY: the plugin's own hook, called once per init, with the library
                // still loaded and nothing of any load alive.
                unsafe { f() };
            }
        }
    }
}

/// Where a plugin's code runs.
pub(crate) enum Backend {
    /// Loaded into this process.
    InProcess(Arc<LoadedLibrary>),
    /// In a child process (`isolate: process`).
    Isolated(Arc<crate::isolate::Isolated>),
}

impl Plugin {
    /// Whether the plugin runs in a child process.
    pub fn is_isolated(&self) -> bool {
        matches!(self.backend, Backend::Isolated(_))
    }

    /// For an isolated plugin, how many times its process died or hung and was replaced.
    pub fn restarts(&self) -> Option<u64> {
        match &self.backend {
            Backend::Isolated(i) => Some(i.restarts()),
            Backend::InProcess(_) => None,
        }
    }
}

pub struct PluginNodeType {
    pub spec: NodeSpec,
    pub(crate) raw: *const abi::tines_node_type,
}

pub struct PluginServiceType {
    pub name: String,
    pub interface: String,
    /// The interface's version and function-table size as the plugin declared them
    /// (0 and 0 where unknown: an isolated plugin's plugin-defined interface).
    pub interface_version: u32,
    pub vtable_size: u32,
    pub doc: String,
    pub(crate) raw: *const abi::tines_service_type,
}

// SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes); `text`,
// `table`, `node_spec` and `service_type` check every pointer they follow (NULL, alignment,
// readable memory) before reading through it.
unsafe impl Send for PluginNodeType {}
// SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes); `text`,
// `table`, `node_spec` and `service_type` check every pointer they follow (NULL, alignment,
// readable memory) before reading through it.
unsafe impl Sync for PluginNodeType {}
// SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes); `text`,
// `table`, `node_spec` and `service_type` check every pointer they follow (NULL, alignment,
// readable memory) before reading through it.
unsafe impl Send for PluginServiceType {}
// SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes); `text`,
// `table`, `node_spec` and `service_type` check every pointer they follow (NULL, alignment,
// readable memory) before reading through it.
unsafe impl Sync for PluginServiceType {}

/// Longest string the host reads out of a descriptor; anything longer is a garbage length.
const MAX_TEXT: usize = 1 << 20;
/// More node types, services or ports than any real plugin declares; a larger count is
/// garbage and would have the host walk off the end of a table.
const MAX_ENTRIES: usize = 1 << 16;

/// Opens `path` and checks it is a tines plugin of our ABI, then runs its `init` hook
/// with the in-process host API.
pub fn load(path: &Path) -> Result<Plugin, String> {
    load_with_host(path, &crate::api::HOST_API)
}

/// As [`load`], handing `host` to the plugin's `init` hook (an isolated plugin's child
/// process passes its own table).
pub(crate) fn load_with_host(
    path: &Path,
    host: &'static abi::tines_host_api,
) -> Result<Plugin, String> {
    let shown = path.display();
    if !path.exists() {
        return Err(format!("{shown}: plugin file not found"));
    }
    crate::elf::check(path).map_err(|e| format!("{shown}: cannot load plugin library: {e}"))?;
    // dlopen searches the system's library path for a name without a slash: hand it an
    // absolute path so that it opens this file and no other.
    let open_at = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    // SAFETY: loading a library runs its initialisers; that is what loading a plugin
    // means. The file was checked above, so the loader maps no segment past its end.
    let lib = unsafe { Library::new(&open_at) }
        .map_err(|e| format!("{shown}: cannot load plugin library: {}", dl_reason(&e)))?;
    // SAFETY: the symbol's type is the one the ABI defines for it.
    let entry: libloading::Symbol<abi::tines_plugin_entry_fn> = unsafe { lib.get(abi::TINES_ENTRY_SYMBOL) }
        .map_err(|_| format!("{shown}: not a tines plugin: it does not export `tines_plugin_entry` (see core/abi/include/tines_plugin.h)"))?;
    // SAFETY: the entry point takes nothing and returns a pointer, checked next.
    let desc = unsafe { entry() };
    if !desc.is_null() && !desc.is_aligned() {
        return Err(format!(
            "{shown}: `tines_plugin_entry` returned a misaligned pointer"
        ));
    }
    if !desc.is_null() && !readable(desc.cast(), std::mem::size_of::<u32>() * 2) {
        return Err(format!(
            "{shown}: `tines_plugin_entry` returned {desc:p}, which is not readable memory"
        ));
    }
    if !desc.is_null()
        && !readable(
            desc.cast(),
            std::mem::size_of::<abi::tines_plugin_descriptor>(),
        )
    {
        return Err(format!(
            "{shown}: the descriptor at {desc:p} is not readable memory (is it smaller than this ABI's?)"
        ));
    }
    // SAFETY: non-NULL, aligned and readable; the descriptor holds only integers and data
    // pointers, so any bit pattern is a valid value of it.
    let d = unsafe { desc.as_ref() }
        .ok_or_else(|| format!("{shown}: `tines_plugin_entry` returned NULL"))?;
    if d.abi_version == 1 {
        return Err(format!("{shown}: plugin ABI version 1 is no longer supported: this tines needs ABI version {}. Rebuild the plugin against this tines (Rust: the current tines-sdk; C: this version's core/abi/include/tines_plugin.h); docs/plugins.md says what changed", abi::TINES_ABI_VERSION));
    }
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
    // SAFETY (this and the reads below): the descriptor's pointers are checked for NULL
    // against their counts before any element is read; beyond that the ABI says they
    // point at static tables of the plugin.
    // SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes);
    // `text`, `table`, `node_spec` and `service_type` check every pointer they follow (NULL,
    // alignment, readable memory) before reading through it.
    let name = unsafe { text(d.name) }.map_err(|e| format!("{shown}: plugin name {e}"))?;
    check_label(&name).map_err(|e| format!("{shown}: plugin name {e}"))?;
    let version =
        // SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes);
        // `text`, `table`, `node_spec` and `service_type` check every pointer they follow (NULL,
        // alignment, readable memory) before reading through it.
        unsafe { text(d.version) }.map_err(|e| format!("{shown}: plugin `{name}`: version {e}"))?;
    // SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes);
    // `text`, `table`, `node_spec` and `service_type` check every pointer they follow (NULL,
    // alignment, readable memory) before reading through it.
    let nodes_raw = unsafe { table(d.nodes, d.n_nodes) }
        .map_err(|e| format!("{shown}: plugin `{name}`: node table {e}"))?;
    // SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes);
    // `text`, `table`, `node_spec` and `service_type` check every pointer they follow (NULL,
    // alignment, readable memory) before reading through it.
    let services_raw = unsafe { table(d.services, d.n_services) }
        .map_err(|e| format!("{shown}: plugin `{name}`: service table {e}"))?;
    let enums = enums(&lib).map_err(|e| format!("{shown}: plugin `{name}`: {e}"))?;
    let (init, shutdown) = (d.init, d.shutdown);
    let mut nodes: Vec<PluginNodeType> = Vec::new();
    for (i, raw) in nodes_raw.enumerate() {
        // SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes);
        // `text`, `table`, `node_spec` and `service_type` check every pointer they follow (NULL,
        // alignment, readable memory) before reading through it.
        let spec = unsafe { node_spec(raw, i) }.map_err(|e| format!("{shown}: {e}"))?;
        if nodes.iter().any(|n| n.spec.name == spec.name) {
            return Err(format!(
                "{shown}: node type `{}` is declared twice in this plugin",
                spec.name
            ));
        }
        nodes.push(PluginNodeType { spec, raw });
    }
    let mut services: Vec<PluginServiceType> = Vec::new();
    for (i, raw) in services_raw.enumerate() {
        // SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes);
        // `text`, `table`, `node_spec` and `service_type` check every pointer they follow (NULL,
        // alignment, readable memory) before reading through it.
        let s = unsafe { service_type(raw, i) }.map_err(|e| format!("{shown}: {e}"))?;
        if services.iter().any(|o| o.name == s.name) {
            return Err(format!(
                "{shown}: service type `{}` is declared twice in this plugin",
                s.name
            ));
        }
        services.push(s);
    }
    let key = desc as usize;
    let mut live = LIVE_LOADS.lock().unwrap_or_else(|e| e.into_inner());
    match live.iter_mut().find(|(d, _)| *d == key) {
        Some((_, n)) => *n += 1,
        None => {
            if let Some(init) = init {
                let mut err = abi::tines_str::EMPTY;
                // SAFETY: the plugin's own hook, given the host table (static) and an
                // out-parameter alive for the call.
                let ok = unsafe { init(host, &mut err) };
                if !ok {
                    // SAFETY: the plugin's message, read at once as the ABI says.
                    let why = unsafe { text(err) }.unwrap_or_else(|e| format!("(its message {e})"));
                    let why = if why.is_empty() {
                        "no reason given".to_string()
                    } else {
                        why
                    };
                    // Its init did not finish, so its shutdown does not run.
                    return Err(format!("{shown}: plugin `{name}` refused to start: {why}"));
                }
            }
            live.push((key, 1));
        }
    }
    drop(live);
    let lib = Arc::new(LoadedLibrary {
        descriptor: key,
        shutdown,
        _lib: lib,
    });
    Ok(Plugin {
        path: path.to_path_buf(),
        name,
        version,
        backend: Backend::InProcess(lib),
        nodes,
        services,
        enums,
    })
}

/// dlerror's own words ("invalid ELF header", "undefined symbol: foo"), which libloading
/// keeps as the error's source rather than in its message.
fn dl_reason(e: &libloading::Error) -> String {
    use std::error::Error;
    match e.source() {
        Some(s) => s.to_string(),
        None => e.to_string(),
    }
}

/// A string of the descriptor, refused when NULL with a length, absurdly long, or not
/// UTF-8. Used for every name and doc the host reads.
unsafe fn text(s: abi::tines_str) -> Result<String, String> {
    // SAFETY: the caller's contract: `raw`/`s`/the pointers come from a descriptor whose tables the
    // loader has already checked for NULL, alignment and readable memory (see `table` and
    // `readable`) before this reads them.
    unsafe {
        if s.len == 0 {
            return Ok(String::new());
        }
        if s.ptr.is_null() {
            return Err(format!("is NULL with length {}", s.len));
        }
        if s.len > MAX_TEXT {
            return Err(format!(
                "has length {}, more than the {MAX_TEXT} bytes allowed (an uninitialised field?)",
                s.len
            ));
        }
        if !readable(s.ptr, s.len) {
            return Err(format!(
                "points at {:p}, which is not readable memory (length {})",
                s.ptr, s.len
            ));
        }
        match std::str::from_utf8(s.as_bytes()) {
            Ok(t) => Ok(t.to_string()),
            Err(e) => Err(format!(
                "is not UTF-8 (invalid byte at offset {})",
                e.valid_up_to()
            )),
        }
    }
}

/// A name written in tree files (node types, ports, services): a letter or `_`, then
/// letters, digits and `_`.
fn check_identifier(name: &str) -> Result<(), String> {
    let mut chars = name.chars();
    match chars.next() {
        None => Err("is empty".into()),
        Some(c) if !(c.is_ascii_alphabetic() || c == '_') => Err(format!(
            "`{}` must start with a letter or `_`",
            name.escape_debug()
        )),
        _ if chars.all(|c| c.is_ascii_alphanumeric() || c == '_') => Ok(()),
        _ => Err(format!(
            "`{}` may hold only letters, digits and `_`",
            name.escape_debug()
        )),
    }
}

/// A plugin's own name: shown, not parsed, so anything printable without spaces.
fn check_label(name: &str) -> Result<(), String> {
    if name.is_empty() {
        Err("is empty".into())
    } else if name.chars().any(|c| c.is_control() || c.is_whitespace()) {
        Err(format!(
            "`{}` holds spaces or control characters",
            name.escape_debug()
        ))
    } else {
        Ok(())
    }
}

/// The elements of a descriptor table, refused when NULL (or misaligned) with a count.
/// The plugin's enum table, if it exports `tines_plugin_enums`: every name an identifier.
fn enums(lib: &Library) -> Result<Vec<(String, i64)>, String> {
    // SAFETY: the symbol's type is the one the ABI defines for it.
    let Ok(f) = (unsafe { lib.get::<abi::tines_plugin_enums_fn>(abi::TINES_ENUMS_SYMBOL) }) else {
        return Ok(Vec::new());
    };
    let mut n = 0usize;
    // SAFETY: the function takes a pointer to a count it writes, and returns a table.
    let ptr = unsafe { f(&mut n) };
    // SAFETY: `table` checks the pointer against the count (NULL, alignment, readable
    // memory) before any element is read; `text` checks each name the same way.
    let rows = unsafe { table(ptr, n) }.map_err(|e| format!("enum table {e}"))?;
    let mut out: Vec<(String, i64)> = Vec::new();
    for (i, row) in rows.enumerate() {
        // SAFETY: `row` is inside the table `table` checked.
        let e = unsafe { *row };
        // SAFETY: the descriptor was checked above (non-NULL, aligned, readable, this ABI's sizes);
        // `text`, `table`, `node_spec` and `service_type` check every pointer they follow (NULL,
        // alignment, readable memory) before reading through it.
        let name = unsafe { text(e.name) }.map_err(|m| format!("enum #{i}: name {m}"))?;
        let ident = name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ident {
            return Err(format!(
                "enum #{i} `{name}` is not an identifier (letters, digits, _)"
            ));
        }
        match out.iter().find(|(n, _)| *n == name) {
            Some((_, v)) if *v != e.value => {
                return Err(format!(
                    "enum `{name}` is declared twice, as {v} and as {}",
                    e.value
                ))
            }
            Some(_) => {}
            None => out.push((name, e.value)),
        }
    }
    Ok(out)
}

unsafe fn table<T>(ptr: *const T, n: usize) -> Result<impl Iterator<Item = *const T>, String> {
    // SAFETY: the caller's contract: `raw`/`s`/the pointers come from a descriptor whose tables the
    // loader has already checked for NULL, alignment and readable memory (see `table` and
    // `readable`) before this reads them.
    unsafe {
        if n > MAX_ENTRIES {
            return Err(format!(
                "claims {n} entries, more than the {MAX_ENTRIES} allowed (an uninitialised count?)"
            ));
        }
        if n > 0 && ptr.is_null() {
            return Err(format!("is NULL but its count is {n}"));
        }
        if n > 0 && !ptr.is_aligned() {
            return Err("is a misaligned pointer".into());
        }
        if n > 0 && !readable(ptr.cast(), n * std::mem::size_of::<T>()) {
            return Err(format!(
                "at {ptr:p} with {n} entries is not readable memory (a wrong pointer or count?)"
            ));
        }
        Ok((0..n).map(move |i| ptr.add(i)))
    }
}

/// Whether a function pointer field, read as the address it holds, is NULL. The fields
/// are non-nullable in Rust's types, so they are read as plain addresses before any
/// reference to the struct is made.
unsafe fn null_fn<F>(field: *const F) -> bool {
    // SAFETY: the caller passes a pointer to a function-pointer field inside a readable descriptor
    // table.
    unsafe { field.cast::<*const c_void>().read().is_null() }
}

pub(crate) fn value_type(t: abi::tines_type) -> Result<ValueType, String> {
    ValueType::from_c(t).ok_or_else(|| format!("unknown port type code {t}"))
}

unsafe fn node_spec(raw: *const abi::tines_node_type, index: usize) -> Result<NodeSpec, String> {
    // SAFETY: the caller's contract: `raw`/`s`/the pointers come from a descriptor whose tables the
    // loader has already checked for NULL, alignment and readable memory (see `table` and
    // `readable`) before this reads them.
    unsafe {
        use std::ptr::addr_of;
        let name = text(addr_of!((*raw).name).read())
            .map_err(|e| format!("node type #{index}: name {e}"))?;
        check_identifier(&name).map_err(|e| format!("node type #{index}: name {e}"))?;
        for (missing, field) in [
            (null_fn(addr_of!((*raw).create)), "create"),
            (null_fn(addr_of!((*raw).tick)), "tick"),
            (null_fn(addr_of!((*raw).halt)), "halt"),
            (null_fn(addr_of!((*raw).destroy)), "destroy"),
        ] {
            if missing {
                return Err(format!("node type `{name}`: `{field}` is NULL; create, tick, halt and destroy are all required (an empty halt will do)"));
            }
        }
        // SAFETY: every function pointer was checked non-NULL, so the struct is a valid value.
        let n = &*raw;
        let doc = text(n.doc).map_err(|e| format!("node type `{name}`: doc {e}"))?;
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
        let mut ports: Vec<PortSpec> = Vec::new();
        for (i, p) in table(n.ports, n.n_ports)
            .map_err(|e| format!("node type `{name}`: port table {e}"))?
            .enumerate()
        {
            let p = &*p;
            let pname =
                text(p.name).map_err(|e| format!("node type `{name}`: port #{i}: name {e}"))?;
            check_identifier(&pname)
                .map_err(|e| format!("node type `{name}`: port #{i}: name {e}"))?;
            let here = format!("port `{pname}` of `{name}`");
            if ports.iter().any(|q| q.name == pname) {
                return Err(format!("{here} is declared twice"));
            }
            let ty = value_type(p.ty).map_err(|e| format!("{here}: {e}"))?;
            let dir = match p.dir {
                abi::TINES_DIR_IN => PortDir::Input,
                abi::TINES_DIR_OUT => PortDir::Output,
                abi::TINES_DIR_INOUT => PortDir::InOut,
                other => return Err(format!("{here} has unknown direction code {other}")),
            };
            if !p.default_value.is_null()
                && (!p.default_value.is_aligned()
                    || !readable(
                        p.default_value.cast(),
                        std::mem::size_of::<abi::tines_value>(),
                    ))
            {
                return Err(format!(
                    "default of {here} points at {:p}, which is not readable memory",
                    p.default_value
                ));
            }
            let default: Option<Value> = match p.default_value.as_ref() {
                Some(_) if dir == PortDir::Output => {
                    return Err(format!(
                        "{here} is an output with a default value; only inputs have defaults"
                    ))
                }
                Some(v) => {
                    probe_value(v, 0).map_err(|e| format!("default of {here}: {e}"))?;
                    let v =
                        tines_value::c::from_c(v).map_err(|e| format!("default of {here}: {e}"))?;
                    if !v.ty().fits(ty) {
                        return Err(format!(
                            "default of {here} is {}, but the port is {}",
                            v.ty(),
                            ty
                        ));
                    }
                    Some(v)
                }
                None => None,
            };
            ports.push(PortSpec {
                name: pname,
                ty,
                dir,
                default,
                optional: p.optional || dir == PortDir::Output,
                doc: text(p.doc).map_err(|e| format!("{here}: doc {e}"))?,
                names_entry: false,
            });
        }
        Ok(NodeSpec::new(&name, kind, &doc, ports))
    }
}

unsafe fn service_type(
    raw: *const abi::tines_service_type,
    index: usize,
) -> Result<PluginServiceType, String> {
    // SAFETY: the caller's contract: `raw`/`s`/the pointers come from a descriptor whose tables the
    // loader has already checked for NULL, alignment and readable memory (see `table` and
    // `readable`) before this reads them.
    unsafe {
        use std::ptr::addr_of;
        let name = text(addr_of!((*raw).name).read())
            .map_err(|e| format!("service type #{index}: name {e}"))?;
        check_identifier(&name).map_err(|e| format!("service type #{index}: name {e}"))?;
        let here = format!("service type `{name}`");
        for (missing, field) in [
            (null_fn(addr_of!((*raw).create)), "create"),
            (null_fn(addr_of!((*raw).destroy)), "destroy"),
        ] {
            if missing {
                return Err(format!("{here}: `{field}` is NULL"));
            }
        }
        // SAFETY: both function pointers were checked non-NULL.
        let s = &*raw;
        let interface = text(s.interface.name).map_err(|e| format!("{here}: interface {e}"))?;
        // Plugin-defined interfaces carry their plugin's name (`tines-sim/World`).
        check_label(&interface).map_err(|e| format!("{here}: interface {e}"))?;
        let doc = text(s.doc).map_err(|e| format!("{here}: doc {e}"))?;
        let (version, vtable_size) = (s.interface.version, s.interface.vtable_size);
        if let Some((want_version, want_size)) = standard_interface(&interface) {
            if (version, vtable_size) != (want_version, want_size) {
                // Robot version 1 moved a fork by roll and pitch; say what replaced it.
                let why = if interface == "Robot" && version == 1 {
                    " (Robot version 2 takes a Cartesian tool pose and a twist instead of the fork's roll and pitch; docs/plugins.md, \"Moving from Robot version 1\")"
                } else {
                    ""
                };
                return Err(format!("{here}: implements {interface} version {version} with a {vtable_size}-byte table; this tines has {interface} version {want_version} ({want_size} bytes): rebuild the plugin against this tines{why}"));
            }
        } else if vtable_size == 0 {
            return Err(format!(
                "{here}: interface `{interface}` declares a function table of 0 bytes"
            ));
        }
        check_vtable(&interface, s.vtable).map_err(|e| format!("{here}: {e}"))?;
        Ok(PluginServiceType {
            name,
            interface,
            interface_version: version,
            vtable_size,
            doc,
            raw,
        })
    }
}

/// Version and function-table size of the core's interfaces; `None` for a plugin-defined one.
pub(crate) fn standard_interface(name: &str) -> Option<(u32, u32)> {
    use std::mem::size_of;
    Some(match name {
        "Robot" => (
            abi::TINES_ROBOT_VERSION,
            size_of::<abi::tines_robot_vtable>() as u32,
        ),
        "Camera" => (
            abi::TINES_CAMERA_VERSION,
            size_of::<abi::tines_camera_vtable>() as u32,
        ),
        "ForceTorque" => (
            abi::TINES_FT_VERSION,
            size_of::<abi::tines_ft_vtable>() as u32,
        ),
        _ => return None,
    })
}

/// The function table of a service of a standard interface: its size and every entry.
/// A plugin-defined interface is checked only for a table being there.
unsafe fn check_vtable(interface: &str, vtable: *const c_void) -> Result<(), String> {
    // SAFETY: the caller's contract: `raw`/`s`/the pointers come from a descriptor whose tables the
    // loader has already checked for NULL, alignment and readable memory (see `table` and
    // `readable`) before this reads them.
    unsafe {
        use std::mem::size_of;
        if vtable.is_null() {
            return Err("vtable is NULL".into());
        }
        if !vtable.cast::<usize>().is_aligned()
            || !readable(vtable.cast(), std::mem::size_of::<u32>())
        {
            return Err(format!("vtable {vtable:p} is not readable memory"));
        }
        let (size, fn_names): (usize, &[&str]) = match interface {
            "Robot" => (
                size_of::<abi::tines_robot_vtable>(),
                &["state", "move_to", "move_velocity", "stop"],
            ),
            "Camera" => (
                size_of::<abi::tines_camera_vtable>(),
                &["capture", "release_frame"],
            ),
            "ForceTorque" => (
                size_of::<abi::tines_ft_vtable>(),
                &["read", "tare", "health", "rate_hz"],
            ),
            _ => return Ok(()),
        };
        let got = vtable.cast::<u32>().read();
        if got as usize != size {
            return Err(format!(
                "{interface} vtable has struct_size {got}, expected {size}"
            ));
        }
        if !readable(vtable.cast(), size) {
            return Err(format!(
                "{interface} vtable {vtable:p} is not readable memory"
            ));
        }
        // Every one of these tables is a u32 size followed by function pointers.
        let fns = vtable
            .cast::<u8>()
            .add(size_of::<usize>())
            .cast::<*const c_void>();
        for (i, f) in fn_names.iter().enumerate() {
            if fns.add(i).read().is_null() {
                return Err(format!("{interface} vtable: `{f}` is NULL"));
            }
        }
        Ok(())
    }
}

/// Whether `len` bytes at `ptr` can be read without a fault. The kernel copies them with
/// `process_vm_readv` on this very process, which answers EFAULT for an unmapped address
/// instead of a SIGSEGV. Used at load time only, on the descriptor's pointers, so a table
/// or string pointer that is garbage (an uninitialised field, a stale address) is refused
/// with the field named. Where the call is not allowed (a sandbox), nothing is refused.
fn readable(ptr: *const u8, len: usize) -> bool {
    if len == 0 {
        return true;
    }
    if ptr.is_null() {
        return false;
    }
    let mut buf = vec![0u8; len.min(1 << 16)];
    let mut at = 0usize;
    while at < len {
        let n = (len - at).min(buf.len());
        let local = libc::iovec {
            iov_base: buf.as_mut_ptr().cast(),
            iov_len: n,
        };
        let remote = libc::iovec {
            iov_base: (ptr as usize + at) as *mut c_void,
            iov_len: n,
        };
        // SAFETY: the kernel reads `remote` (possibly invalid: that is the question) and
        // writes into our own buffer of `n` bytes.
        let got = unsafe { libc::process_vm_readv(libc::getpid(), &local, 1, &remote, 1, 0) };
        if got < 0 {
            let e = std::io::Error::last_os_error().raw_os_error();
            return !matches!(e, Some(libc::EFAULT) | Some(libc::ENOMEM));
        }
        if got == 0 {
            return false;
        }
        at += got as usize;
    }
    true
}

/// Checks that what a default value points at (string bytes, tensor shape and data, list
/// items) is readable, before the value is copied.
unsafe fn probe_value(v: &abi::tines_value, depth: usize) -> Result<(), String> {
    // SAFETY: the caller's contract: `raw`/`s`/the pointers come from a descriptor whose tables the
    // loader has already checked for NULL, alignment and readable memory (see `table` and
    // `readable`) before this reads them.
    unsafe {
        if depth > 32 {
            return Err("lists nested more than 32 deep".into());
        }
        let bad = |what: &str| Err(format!("its {what} is not readable memory"));
        match v.ty {
            abi::TINES_TYPE_STRING => {
                let s = v.as_.s;
                if s.len > MAX_TEXT {
                    return Err(format!("string of length {}", s.len));
                }
                if !s.ptr.is_null() && !readable(s.ptr, s.len) {
                    return bad("string");
                }
            }
            abi::TINES_TYPE_TENSOR => {
                let t = v.as_.tensor;
                let elem = if t.dtype == abi::TINES_DTYPE_F32 {
                    4
                } else {
                    1
                };
                if t.ndim > 64 {
                    return Err(format!("tensor of {} dimensions", t.ndim));
                }
                if !t.shape.is_null()
                    && !readable(t.shape.cast(), t.ndim * std::mem::size_of::<usize>())
                {
                    return bad("tensor shape");
                }
                let bytes = t.len.checked_mul(elem).ok_or("tensor length overflows")?;
                if !t.data.is_null() && !readable(t.data.cast(), bytes) {
                    return bad("tensor data");
                }
            }
            abi::TINES_TYPE_LIST => {
                let l = v.as_.list;
                if l.len > MAX_ENTRIES {
                    return Err(format!("list of {} items", l.len));
                }
                if !l.items.is_null() {
                    if !readable(
                        l.items.cast(),
                        l.len * std::mem::size_of::<abi::tines_value>(),
                    ) {
                        return bad("list items");
                    }
                    for item in std::slice::from_raw_parts(l.items, l.len) {
                        probe_value(item, depth + 1)?;
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }
}
