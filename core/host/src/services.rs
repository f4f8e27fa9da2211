//! Configured services: which plugin's implementation serves each name.

use std::ffi::c_void;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock, RwLock};
use std::time::Instant;

use libloading::Library;
use tines_abi as abi;

use crate::api::{with_session, HostInit, HOST_API};
use crate::loader::PluginServiceType;

struct Entry {
    name: String,
    interface: String,
    type_name: String,
    plugin: String,
    vtable: *const c_void,
    handle: *mut c_void,
    destroy: unsafe extern "C" fn(*mut c_void),
    _lib: Arc<Library>,
}

// SAFETY: services are thread-safe by the ABI's contract.
unsafe impl Send for Entry {}
unsafe impl Sync for Entry {}

/// The services of one session, and its engine clock.
pub struct ServiceTable {
    entries: RwLock<Vec<Entry>>,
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

    pub(crate) fn get(&self, name: &str, interface: &str) -> Option<abi::tines_service_ref> {
        let e = self.entries.read().unwrap_or_else(|e| e.into_inner());
        e.iter()
            .find(|s| s.name == name && s.interface == interface)
            .map(|s| abi::tines_service_ref {
                vtable: s.vtable,
                handle: s.handle,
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
        lib: Arc<Library>,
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
        let raw = unsafe { &*ty.raw };
        let mut hi = HostInit {
            node: None,
            path: name.to_string(),
            config_json,
            base_dir: base_dir.display().to_string(),
            error: None,
            scratch: Vec::new(),
        };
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
                type_name: ty.name.clone(),
                plugin: plugin.into(),
                vtable: raw.vtable,
                handle,
                destroy: raw.destroy,
                _lib: lib,
            });
        Ok(())
    }
}

impl Drop for ServiceTable {
    fn drop(&mut self) {
        let entries = std::mem::take(self.entries.get_mut().unwrap_or_else(|e| e.into_inner()));
        // Later services may use earlier ones: destroy in reverse order.
        for e in entries.into_iter().rev() {
            unsafe { (e.destroy)(e.handle) };
        }
    }
}
