//! What a node sees while it is created ([`Init`]) and ticked ([`Ctx`]).

use nalgebra::Isometry3;
use tines_abi as abi;

use crate::services::Service;
use crate::value::{pose_from_abi, to_abi, view, OwnedValue, TensorView, ValueRef};

/// A node's tick or halt: its ports by index (in declaration order), the clock.
pub struct Ctx {
    pub(crate) host: &'static abi::tines_host_api,
    pub(crate) raw: *mut abi::tines_ctx,
}

impl Ctx {
    /// The value feeding port `i`, borrowed for this call; `None` if unbound or empty.
    pub fn input(&self, i: u32) -> Option<ValueRef<'_>> {
        let mut v = abi::tines_value::zeroed();
        // SAFETY: raw is the live context of this call; the view lives as long.
        unsafe {
            (self.host.get_input)(self.raw, i, &mut v)
                .then(|| view(&v))
                .flatten()
        }
    }

    pub fn f64(&self, i: u32) -> Option<f64> {
        self.input(i)?.as_f64()
    }

    pub fn int(&self, i: u32) -> Option<i64> {
        match self.input(i)? {
            ValueRef::Int(v) => Some(v),
            _ => None,
        }
    }

    pub fn bool(&self, i: u32) -> Option<bool> {
        match self.input(i)? {
            ValueRef::Bool(v) => Some(v),
            _ => None,
        }
    }

    pub fn str(&self, i: u32) -> Option<&str> {
        match self.input(i)? {
            ValueRef::Str(s) => Some(s),
            _ => None,
        }
    }

    pub fn pose(&self, i: u32) -> Option<Isometry3<f64>> {
        match self.input(i)? {
            ValueRef::Pose(p) => Some(pose_from_abi(&p)),
            _ => None,
        }
    }

    /// A tensor input without copying it.
    pub fn tensor(&self, i: u32) -> Option<TensorView<'_>> {
        match self.input(i)? {
            ValueRef::Tensor(t) => Some(t),
            _ => None,
        }
    }

    /// Writes output port `i`; the host copies the value.
    pub fn set(&mut self, i: u32, v: impl Into<OwnedValue>) -> Result<(), String> {
        let owned = v.into();
        let mut keep = Vec::new();
        let raw = to_abi(&owned, &mut keep);
        let mut err = abi::tines_str::EMPTY;
        // SAFETY: raw and its storage (owned, keep) outlive the call.
        let ok = unsafe { (self.host.set_output)(self.raw, i, &raw, &mut err) };
        if ok {
            Ok(())
        } else {
            Err(unsafe { err.to_string_lossy() })
        }
    }

    /// Says why the node fails and returns FAILURE: `return ctx.fail("no item")`.
    pub fn fail(&mut self, reason: impl AsRef<str>) -> crate::Status {
        let r = reason.as_ref();
        unsafe { (self.host.set_failure)(self.raw, abi::tines_str::borrow(r)) };
        crate::Status::Failure
    }

    /// Seconds since the run started on the engine clock.
    pub fn now(&self) -> f64 {
        unsafe { (self.host.ctx_now)(self.raw) }
    }

    pub fn path(&self) -> String {
        unsafe { (self.host.ctx_path)(self.raw).to_string_lossy() }
    }
}

/// A node's or service's creation: literal ports, configuration, services.
pub struct Init {
    pub(crate) host: &'static abi::tines_host_api,
    pub(crate) raw: *mut abi::tines_init,
}

impl Init {
    fn literal_raw(&self, i: u32) -> Option<abi::tines_value> {
        let mut v = abi::tines_value::zeroed();
        unsafe { (self.host.init_literal)(self.raw, i, &mut v).then_some(v) }
    }

    /// The literal (or default) bound to port `i`; `None` if it reads an entry.
    pub fn literal_f64(&self, i: u32) -> Option<f64> {
        unsafe { view(&self.literal_raw(i)?)?.as_f64() }
    }

    pub fn literal_int(&self, i: u32) -> Option<i64> {
        match unsafe { view(&self.literal_raw(i)?)? } {
            ValueRef::Int(v) => Some(v),
            _ => None,
        }
    }

    pub fn literal_bool(&self, i: u32) -> Option<bool> {
        match unsafe { view(&self.literal_raw(i)?)? } {
            ValueRef::Bool(v) => Some(v),
            _ => None,
        }
    }

    pub fn literal_str(&self, i: u32) -> Option<String> {
        match unsafe { view(&self.literal_raw(i)?)? } {
            ValueRef::Str(s) => Some(s.to_owned()),
            _ => None,
        }
    }

    /// The node's tree path, or the service's name.
    pub fn path(&self) -> String {
        unsafe { (self.host.init_path)(self.raw).to_string_lossy() }
    }

    /// The directory of the tree file (nodes) or config file (services) that set this
    /// up: resolve relative paths against it.
    pub fn base_dir(&self) -> std::path::PathBuf {
        std::path::PathBuf::from(unsafe { (self.host.init_base_dir)(self.raw).to_string_lossy() })
    }

    /// `path` resolved against [`Init::base_dir`] unless it is absolute.
    pub fn resolve_path(&self, path: &str) -> std::path::PathBuf {
        let p = std::path::Path::new(path);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir().join(p)
        }
    }

    /// A service's configuration (JSON text; `null` when none was given).
    pub fn config_json(&self) -> String {
        unsafe { (self.host.init_config)(self.raw).to_string_lossy() }
    }

    /// Parses the configuration into `T`, with a message naming what was wrong. A
    /// service configured without `config:` parses as an empty mapping, so a struct whose
    /// fields all have defaults needs none.
    pub fn config<T: serde::de::DeserializeOwned>(&self) -> Result<T, String> {
        let text = self.config_json();
        let text = if text.trim() == "null" || text.trim().is_empty() {
            "{}".to_string()
        } else {
            text
        };
        serde_json_from_str(&text)
    }

    /// A configured service by name, e.g. `init.service::<Robot>("robot")`.
    pub fn service<S: Service>(&self, name: &str) -> Result<S, String> {
        crate::services::lookup(self.host, name)
    }
}

fn serde_json_from_str<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    serde_json::from_str(text).map_err(|e| format!("bad configuration: {e}"))
}
