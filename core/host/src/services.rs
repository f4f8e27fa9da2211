//! Configured services: which plugin's implementation serves each name.

use std::ffi::c_void;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock, RwLock};
use std::time::Instant;

use tines_abi as abi;

use crate::api::{with_session, HostInit, HOST_API};
use crate::loader::{LoadedLibrary, PluginServiceType};

/// A service of a plugin-defined interface that runs in an isolated plugin's process:
/// only that plugin's nodes can use it (its table cannot cross), so other lookups are
/// answered with why.
struct Elsewhere {
    name: String,
    interface: String,
    plugin: String,
}

struct Entry {
    name: String,
    interface: String,
    interface_version: u32,
    vtable_size: u32,
    type_name: String,
    plugin: String,
    vtable: *const c_void,
    handle: *mut c_void,
    destroy: unsafe extern "C" fn(*mut c_void),
    /// What must outlive the handle: the plugin's library, or an isolated plugin's process.
    _keep: Arc<dyn std::any::Any + Send + Sync>,
}

// SAFETY: services are thread-safe by the ABI's contract.
unsafe impl Send for Entry {}
// SAFETY: services are thread-safe by the ABI's contract, and `ty.raw`, the vtable and the handle
// belong to a loaded library this entry keeps alive; error views are read at once, before the next
// call.
unsafe impl Sync for Entry {}

/// The services of one session, and its engine clock.
pub struct ServiceTable {
    entries: RwLock<Vec<Entry>>,
    elsewhere: RwLock<Vec<Elsewhere>>,
    clock: Arc<AtomicU64>,
}

pub(crate) fn process_seconds() -> f64 {
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

impl ServiceTable {
    pub fn new() -> Arc<Self> {
        Arc::new(ServiceTable {
            entries: RwLock::new(Vec::new()),
            elsewhere: RwLock::new(Vec::new()),
            clock: Arc::new(AtomicU64::new(0)),
        })
    }

    /// The clock a run loop writes (nanoseconds) and services read.
    pub fn clock(&self) -> Arc<AtomicU64> {
        self.clock.clone()
    }

    pub(crate) fn clock_seconds(&self) -> f64 {
        self.clock.load(Ordering::Acquire) as f64 * 1e-9
    }

    /// Service `name` if it implements `interface` (a core interface, whose version the
    /// loader checked): the host's own proxies use this.
    pub(crate) fn get(&self, name: &str, interface: &str) -> Option<abi::tines_service_ref> {
        let e = self.entries.read().unwrap_or_else(|e| e.into_inner());
        let found = e
            .iter()
            .find(|s| s.name == name && s.interface == interface)
            .map(|s| abi::tines_service_ref {
                vtable: s.vtable,
                handle: s.handle,
            });
        if found.is_none() {
            let away = self.elsewhere.read().unwrap_or_else(|e| e.into_inner());
            if let Some(a) = away
                .iter()
                .find(|a| a.name == name && a.interface == interface)
            {
                tracing::warn!(
                    "service `{name}` ({interface}) runs in the process of isolated plugin `{}`: only that plugin's own nodes can use it (a plugin-defined interface's table cannot cross processes; Robot, Camera and ForceTorque can)",
                    a.plugin
                );
            }
        }
        found
    }

    /// Records a service that only its isolated plugin's own nodes can reach.
    pub(crate) fn elsewhere(&self, name: &str, interface: &str, plugin: &str) {
        self.elsewhere
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .push(Elsewhere {
                name: name.into(),
                interface: interface.into(),
                plugin: plugin.into(),
            });
    }

    /// Service `name`, if it implements `interface` at `version` with a table of
    /// `vtable_size` bytes; otherwise why not, in the words a tree author needs. `None`
    /// when no service has that name.
    pub(crate) fn lookup(
        &self,
        name: &str,
        interface: &str,
        version: u32,
        vtable_size: u32,
    ) -> Option<Result<abi::tines_service_ref, String>> {
        let e = self.entries.read().unwrap_or_else(|e| e.into_inner());
        let Some(s) = e.iter().find(|s| s.name == name) else {
            let away = self.elsewhere.read().unwrap_or_else(|e| e.into_inner());
            return away.iter().find(|a| a.name == name).map(|a| {
                Err(format!(
                    "service `{name}` ({}) runs in the process of isolated plugin `{}`: only that plugin's own nodes can use it (a plugin-defined interface's function table cannot cross processes; Robot, Camera and ForceTorque can)",
                    a.interface, a.plugin
                ))
            });
        };
        Some(if s.interface != interface {
            Err(format!(
                "service `{name}` implements {}, not {interface}",
                s.interface
            ))
        } else if s.interface_version != version || s.vtable_size != vtable_size {
            Err(format!("service `{name}` (type {}) implements {interface} version {} with a {}-byte function table, but the caller was built for version {version} with {vtable_size} bytes: rebuild the two plugins against one tines", s.type_name, s.interface_version, s.vtable_size))
        } else {
            Ok(abi::tines_service_ref {
                vtable: s.vtable,
                handle: s.handle,
            })
        })
    }

    /// (name, interface, type, plugin file) of every service.
    pub fn list(&self) -> Vec<(String, String, String, String)> {
        let e = self.entries.read().unwrap_or_else(|e| e.into_inner());
        e.iter()
            .map(|s| {
                (
                    s.name.clone(),
                    s.interface.clone(),
                    s.type_name.clone(),
                    s.plugin.clone(),
                )
            })
            .collect()
    }

    /// Creates service `name` of type `ty` with `config_json`; it can look up the
    /// services created before it.
    pub(crate) fn create(
        self: &Arc<Self>,
        name: &str,
        ty: &PluginServiceType,
        lib: Arc<LoadedLibrary>,
        plugin: &str,
        config_json: String,
        base_dir: &std::path::Path,
    ) -> Result<(), String> {
        if self
            .entries
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .any(|s| s.name == name)
        {
            return Err(format!("service `{name}` is configured twice"));
        }
        // SAFETY: services are thread-safe by the ABI's contract, and `ty.raw`, the vtable and the
        // handle belong to a loaded library this entry keeps alive; error views are read at once,
        // before the next call.
        let raw = unsafe { &*ty.raw };
        let mut hi = HostInit {
            node: None,
            path: name.to_string(),
            config_json,
            base_dir: base_dir.display().to_string(),
            error: None,
            scratch: Vec::new(),
        };
        // SAFETY: services are thread-safe by the ABI's contract, and `ty.raw`, the vtable and the
        // handle belong to a loaded library this entry keeps alive; error views are read at once,
        // before the next call.
        let handle = with_session(self, || unsafe {
            (raw.create)(&HOST_API, (&mut hi as *mut HostInit).cast())
        });
        if handle.is_null() {
            return Err(hi.error.unwrap_or_else(|| {
                "the service's create returned NULL without saying why".into()
            }));
        }
        self.entries
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .push(Entry {
                name: name.into(),
                interface: ty.interface.clone(),
                interface_version: ty.interface_version,
                vtable_size: ty.vtable_size,
                type_name: ty.name.clone(),
                plugin: plugin.into(),
                vtable: raw.vtable,
                handle,
                destroy: raw.destroy,
                _keep: lib,
            });
        Ok(())
    }

    /// Adds a service made elsewhere: an isolated plugin's, reached through a proxy
    /// (`vtable`, `handle`) that `destroy` frees; `keep` lives as long as the entry.
    pub(crate) fn insert(
        &self,
        name: &str,
        ty: &PluginServiceType,
        plugin: &str,
        sref: abi::tines_service_ref,
        destroy: unsafe extern "C" fn(*mut c_void),
        keep: Arc<dyn std::any::Any + Send + Sync>,
    ) -> Result<(), String> {
        let mut entries = self.entries.write().unwrap_or_else(|e| e.into_inner());
        if entries.iter().any(|s| s.name == name) {
            return Err(format!("service `{name}` is configured twice"));
        }
        // The proxies implement the core's interfaces at this build's versions.
        let (interface_version, vtable_size) = crate::loader::standard_interface(&ty.interface)
            .unwrap_or((ty.interface_version, ty.vtable_size));
        entries.push(Entry {
            name: name.into(),
            interface: ty.interface.clone(),
            interface_version,
            vtable_size,
            type_name: ty.name.clone(),
            plugin: plugin.into(),
            vtable: sref.vtable,
            handle: sref.handle,
            destroy,
            _keep: keep,
        });
        Ok(())
    }
}

/// The "not started" table of a Robot, Camera or ForceTorque service (see
/// [`ServiceTable::declare`]); `None` for other interfaces.
pub(crate) fn unstarted_vtable(interface: &str) -> Option<*const c_void> {
    match interface {
        "Robot" => Some((&unstarted::ROBOT as *const abi::tines_robot_vtable).cast()),
        "Camera" => Some((&unstarted::CAMERA as *const abi::tines_camera_vtable).cast()),
        "ForceTorque" => Some((&unstarted::FT as *const abi::tines_ft_vtable).cast()),
        _ => None,
    }
}

impl ServiceTable {
    /// Records service `name` of type `ty` without creating it (`tines validate`, `nodes`,
    /// `plugins`): nodes can look it up by name and interface, so a tree is checked
    /// against the config, but nothing is opened. Robot, Camera and ForceTorque lookups
    /// get a table whose every call fails with "not started"; other interfaces get the
    /// plugin's own table with a NULL handle, so a node must not call a service while it
    /// is being created (the plugin API says services are for ticks).
    pub(crate) fn declare(
        &self,
        name: &str,
        ty: &PluginServiceType,
        lib: Arc<LoadedLibrary>,
        plugin: &str,
    ) -> Result<(), String> {
        let mut entries = self.entries.write().unwrap_or_else(|e| e.into_inner());
        if entries.iter().any(|s| s.name == name) {
            return Err(format!("service `{name}` is configured twice"));
        }
        // SAFETY: `ty.raw` points into the loaded library's descriptor, kept alive by `lib`.
        let raw = unsafe { &*ty.raw };
        let vtable = unstarted_vtable(&ty.interface).unwrap_or(raw.vtable);
        entries.push(Entry {
            name: name.into(),
            interface: ty.interface.clone(),
            interface_version: ty.interface_version,
            vtable_size: ty.vtable_size,
            type_name: ty.name.clone(),
            plugin: plugin.into(),
            vtable,
            handle: std::ptr::null_mut(),
            destroy: raw.destroy,
            _keep: lib,
        });
        Ok(())
    }

    /// Tells every started Robot service to stop, now, from any thread (services are
    /// thread-safe by the ABI's contract). Returns `(name, error)` of those that refused.
    pub fn stop_robots(&self) -> Vec<(String, String)> {
        let entries = self.entries.read().unwrap_or_else(|e| e.into_inner());
        let mut failed = Vec::new();
        for e in entries
            .iter()
            .filter(|e| e.interface == "Robot" && !e.handle.is_null())
        {
            let vt = e.vtable as *const abi::tines_robot_vtable;
            let mut err = abi::tines_str::EMPTY;
            // SAFETY: a Robot service's vtable is a tines_robot_vtable (the plugin declared
            // the interface), and `handle` is the live service it created.
            let ok = unsafe { ((*vt).stop)(e.handle, &mut err) };
            if !ok {
                // SAFETY: services are thread-safe by the ABI's contract, and `ty.raw`, the vtable
                // and the handle belong to a loaded library this entry keeps alive; error views are
                // read at once, before the next call.
                failed.push((e.name.clone(), unsafe { err.to_string_lossy() }));
            }
        }
        failed
    }

    /// Destroys every service now, last created first (drivers stop: a Net F/T stops
    /// streaming). Later lookups find nothing.
    pub fn shut_down(&self) {
        let entries = std::mem::take(&mut *self.entries.write().unwrap_or_else(|e| e.into_inner()));
        // Later services may use earlier ones: destroy in reverse order.
        for e in entries.into_iter().rev() {
            if !e.handle.is_null() {
                // SAFETY: the handle came from this type's create and is destroyed once.
                unsafe { (e.destroy)(e.handle) };
            }
        }
    }
}

impl Drop for ServiceTable {
    fn drop(&mut self) {
        self.shut_down();
    }
}

/// The tables behind services that `declare` recorded but did not start.
mod unstarted {
    use std::ffi::c_void;
    use tines_abi as abi;

    const WHY: &str = "the service is not started (tines validate, nodes and plugins check the config without opening drivers)";

    unsafe fn say(e: *mut abi::tines_str) {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            if let Some(e) = e.as_mut() {
                *e = abi::tines_str::from_static(WHY);
            }
        }
    }
    unsafe extern "C" fn state(
        _: *mut c_void,
        _: *mut abi::tines_robot_state,
        e: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            say(e);
            false
        }
    }
    unsafe extern "C" fn move_to(
        _: *mut c_void,
        _: *const abi::tines_pose,
        _: f64,
        _: f64,
        _: f64,
        e: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            say(e);
            false
        }
    }
    unsafe extern "C" fn move_velocity(
        _: *mut c_void,
        _: *const abi::tines_twist,
        _: f64,
        _: f64,
        e: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            say(e);
            false
        }
    }
    unsafe extern "C" fn stop(_: *mut c_void, e: *mut abi::tines_str) -> bool {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            say(e);
            false
        }
    }
    unsafe extern "C" fn capture(
        _: *mut c_void,
        _: *mut abi::tines_frame,
        e: *mut abi::tines_str,
    ) -> bool {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            say(e);
            false
        }
    }
    unsafe extern "C" fn release_frame(_: *mut c_void, _: *mut c_void) {}
    unsafe extern "C" fn read(
        _: *mut c_void,
        _: *mut abi::tines_ft_sample,
        _: usize,
        _: f64,
    ) -> usize {
        0
    }
    unsafe extern "C" fn tare(_: *mut c_void, e: *mut abi::tines_str) -> bool {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            say(e);
            false
        }
    }
    unsafe extern "C" fn health(_: *mut c_void, e: *mut abi::tines_str) -> abi::tines_ft_health {
        // SAFETY: the callers are the host's own unstarted tables, called through the ABI with
        // out-parameters that are NULL or writable.
        unsafe {
            say(e);
            abi::TINES_FT_NOT_STARTED
        }
    }
    unsafe extern "C" fn rate_hz(_: *mut c_void) -> f64 {
        0.0
    }

    pub static ROBOT: abi::tines_robot_vtable = abi::tines_robot_vtable {
        struct_size: std::mem::size_of::<abi::tines_robot_vtable>() as u32,
        state,
        move_to,
        move_velocity,
        stop,
    };
    pub static CAMERA: abi::tines_camera_vtable = abi::tines_camera_vtable {
        struct_size: std::mem::size_of::<abi::tines_camera_vtable>() as u32,
        capture,
        release_frame,
    };
    pub static FT: abi::tines_ft_vtable = abi::tines_ft_vtable {
        struct_size: std::mem::size_of::<abi::tines_ft_vtable>() as u32,
        read,
        tare,
        health,
        rate_hz,
    };
}
