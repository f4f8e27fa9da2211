//! What a node sees while it is created ([`Init`]) and ticked ([`Ctx`]).

use tines_abi as abi;

use crate::error::NodeError;
use crate::ports::{Input, InputPort, PortType, Readable, Writable};
use crate::services::Service;
use crate::value::{to_abi, view, Value, ValueRef};

/// A node's tick or halt: its ports by handle, the clock.
pub struct Ctx {
    pub(crate) host: &'static abi::tines_host_api,
    pub(crate) raw: *mut abi::tines_ctx,
}

impl Ctx {
    /// Reads an input by its handle: `let speed = ctx.get(self.p.speed)?;`. An
    /// [`Input`] gives the value (its default when the tree left it out) or an error
    /// naming the port when its entry is empty or of another type; an
    /// [`crate::ports::OptionalInput`] gives `Option`. Strings and tensors are views,
    /// valid for this call.
    pub fn get<P: Readable>(&self, port: P) -> Result<P::Out<'_>, NodeError> {
        let id = port.id();
        let v = self
            .input(id.index)
            .map_err(|e| NodeError::new(format!("input `{}`: {e}", id.name)))?;
        P::finish(id, v)
    }

    /// Writes an output by its handle: `ctx.set(self.p.pose, target)?`; the host copies
    /// the value. An error (the entry holds another type) names the port.
    pub fn set<P: Writable>(
        &mut self,
        port: P,
        v: impl Into<<P::Value as PortType>::Owned>,
    ) -> Result<(), NodeError> {
        let id = port.id();
        self.set_at(id.index, P::Value::to_value(v.into()))
            .map_err(|e| NodeError::new(format!("writing output `{}`: {e}", id.name)))
    }

    /// The value feeding port `i`, borrowed for this call; `None` if unbound or empty.
    fn input(&self, i: u32) -> Result<Option<ValueRef<'_>>, String> {
        let mut v = abi::tines_value::zeroed();
        // SAFETY: raw is the live context of this call; the view lives as long.
        unsafe {
            if !(self.host.get_input)(self.raw, i, &mut v) {
                return Ok(None);
            }
            view(&v).map(Some)
        }
    }

    fn set_at(&mut self, i: u32, v: impl Into<Value>) -> Result<(), String> {
        let owned = v.into();
        let mut keep = Vec::new();
        let raw = to_abi(&owned, &mut keep);
        let mut err = abi::tines_str::EMPTY;
        // SAFETY: raw and its storage (owned, keep) outlive the call.
        let ok = unsafe { (self.host.set_output)(self.raw, i, &raw, &mut err) };
        if ok {
            Ok(())
        } else {
            // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and
            // lives until it returns; the host's functions take views valid for the call, and what
            // they hand back is read before the next host call.
            Err(unsafe { err.to_string_lossy() })
        }
    }

    /// Says why the node fails and returns FAILURE: `return ctx.fail("no item")`.
    pub fn fail(&mut self, reason: impl AsRef<str>) -> crate::Status {
        let r = reason.as_ref();
        // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and lives
        // until it returns; the host's functions take views valid for the call, and what they hand
        // back is read before the next host call.
        unsafe { (self.host.set_failure)(self.raw, abi::tines_str::borrow(r)) };
        crate::Status::Failure
    }

    /// Seconds since the run started on the engine clock.
    pub fn now(&self) -> f64 {
        // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and lives
        // until it returns; the host's functions take views valid for the call, and what they hand
        // back is read before the next host call.
        unsafe { (self.host.ctx_now)(self.raw) }
    }

    pub fn path(&self) -> String {
        // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and lives
        // until it returns; the host's functions take views valid for the call, and what they hand
        // back is read before the next host call.
        unsafe { (self.host.ctx_path)(self.raw).to_string_lossy() }
    }
}

/// A node's or service's creation: literal ports, configuration, services.
pub struct Init {
    pub(crate) host: &'static abi::tines_host_api,
    pub(crate) raw: *mut abi::tines_init,
}

impl Init {
    /// The literal (or default) bound to an input (an [`Input`], an
    /// [`crate::ports::OptionalInput`] or an [`crate::ports::InOut`]), `None` when the tree
    /// leaves it out without a default or binds it to a blackboard entry (known only while
    /// ticking). An error when it is of another type.
    pub fn literal<P: InputPort>(
        &self,
        port: P,
    ) -> Result<Option<<P::Value as PortType>::View<'_>>, NodeError> {
        let id = port.id();
        let Some(raw) = self.literal_raw(id.index) else {
            return Ok(None);
        };
        // SAFETY: the host's literal stays valid for the creation call, which `&self`
        // outlives.
        let v = unsafe { view(&raw) }
            .map_err(|e| NodeError::new(format!("port `{}`: {e}", id.name)))?;
        let ty = v.type_name();
        P::Value::view(v).map(Some).ok_or_else(|| {
            NodeError::new(format!(
                "port `{}` holds a {ty}, not a {}",
                id.name,
                P::Value::TYPE.name()
            ))
        })
    }

    /// The service that the string input `port` names, which must be a literal (or the
    /// port's default): `init.service_from::<Robot>(p.robot)?`.
    pub fn service_from<S: Service>(&self, port: Input<String>) -> Result<S, NodeError> {
        let name = self.literal(port)?.ok_or_else(|| {
            NodeError::new(format!(
                "port `{}` must name a {} service as a literal, not a blackboard entry",
                port.name(),
                S::INTERFACE
            ))
        })?;
        self.service::<S>(name).map_err(NodeError::from)
    }

    fn literal_raw(&self, i: u32) -> Option<abi::tines_value> {
        let mut v = abi::tines_value::zeroed();
        // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and lives
        // until it returns; the host's functions take views valid for the call, and what they hand
        // back is read before the next host call.
        unsafe { (self.host.init_literal)(self.raw, i, &mut v).then_some(v) }
    }

    /// The node's tree path, or the service's name.
    pub fn path(&self) -> String {
        // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and lives
        // until it returns; the host's functions take views valid for the call, and what they hand
        // back is read before the next host call.
        unsafe { (self.host.init_path)(self.raw).to_string_lossy() }
    }

    /// The directory of the tree file (nodes) or config file (services) that set this
    /// up: resolve relative paths against it.
    pub fn base_dir(&self) -> std::path::PathBuf {
        // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and lives
        // until it returns; the host's functions take views valid for the call, and what they hand
        // back is read before the next host call.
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
        // SAFETY: `raw` is the host's context for this very call (tick, halt or create) and lives
        // until it returns; the host's functions take views valid for the call, and what they hand
        // back is read before the next host call.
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

impl Ctx {
    /// A typed event, recorded with its fields as values (not formatted into text):
    /// `ctx.event("probe_contact").field("peak_force", f).field("contact_z", z).emit()`.
    /// Its target is the node's path; the run record also names the node it came from.
    pub fn event(&self, name: &str) -> Event {
        Event {
            host: self.host,
            target: self.path(),
            name: name.to_string(),
            fields: Vec::new(),
        }
    }
}

/// A typed event being built (see [`Ctx::event`]); nothing is sent until [`Event::emit`].
#[must_use = "an event is sent by `.emit()`"]
pub struct Event {
    host: &'static abi::tines_host_api,
    target: String,
    name: String,
    fields: Vec<(String, Value)>,
}

impl Event {
    /// Adds a field: a number, bool, string, pose, list or tensor ([`Value`]).
    pub fn field(mut self, key: &str, value: impl Into<Value>) -> Self {
        self.fields.push((key.to_string(), value.into()));
        self
    }

    /// Sends the event (at info level). A host older than the `event` entry of the host
    /// API gets it as a log line with `k=v` fields instead.
    pub fn emit(self) {
        let has_event = self.host.struct_size as usize
            >= std::mem::offset_of!(abi::tines_host_api, event) + std::mem::size_of::<usize>();
        if !has_event {
            let text: Vec<String> = self
                .fields
                .iter()
                .map(|(k, v)| match v {
                    Value::Bool(b) => format!("{k}={b}"),
                    Value::Int(i) => format!("{k}={i}"),
                    Value::Float(x) => format!("{k}={x}"),
                    Value::String(s) => format!("{k}={s}"),
                    other => format!("{k}={other:?}"),
                })
                .collect();
            let text = text.join(" ");
            // SAFETY: the table's functions take views valid for the call.
            unsafe {
                (self.host.log)(
                    abi::TINES_LEVEL_INFO,
                    abi::tines_str::borrow(&self.target),
                    abi::tines_str::borrow(&self.name),
                    abi::tines_str::borrow(&text),
                )
            };
            return;
        }
        let mut keep = Vec::new();
        let raw: Vec<abi::tines_field> = self
            .fields
            .iter()
            .map(|(k, v)| abi::tines_field {
                key: abi::tines_str::borrow(k),
                value: to_abi(v, &mut keep),
            })
            .collect();
        // SAFETY: the host's table has `event` (checked against its size above); the
        // strings, the field table and the values' storage (`self.fields`, `keep`) outlive
        // the call, and the host copies what it keeps.
        unsafe {
            (self.host.event)(
                abi::TINES_LEVEL_INFO,
                abi::tines_str::borrow(&self.target),
                abi::tines_str::borrow(&self.name),
                raw.as_ptr(),
                raw.len(),
            )
        };
    }
}
