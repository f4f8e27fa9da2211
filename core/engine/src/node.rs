//! The node interface: what every leaf implements, built-in or from a plugin.
//!
//! A node sees only its own ports (by index, in manifest order), the clock, and a place
//! to say why it failed. It never sees the tree or other nodes; that keeps plugin nodes
//! and built-ins interchangeable behind one small trait.

use std::sync::Arc;
use std::time::Duration;

use crate::blackboard::Binding;
use crate::status::Status;
use crate::tree::{Env, NodeInfo};
use crate::value::{Tensor, Value, ValueType};

/// What a node type is, for `tines nodes`, for drawing, and for child-count checks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    Action,
    Condition,
    Decorator,
    Control,
}

impl NodeKind {
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::Action => "action",
            NodeKind::Condition => "condition",
            NodeKind::Decorator => "decorator",
            NodeKind::Control => "control",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PortDir {
    Input,
    Output,
    InOut,
}

impl PortDir {
    pub fn name(self) -> &'static str {
        match self {
            PortDir::Input => "in",
            PortDir::Output => "out",
            PortDir::InOut => "inout",
        }
    }

    pub fn writes(self) -> bool {
        self != PortDir::Input
    }
}

/// One port of a node type.
#[derive(Clone, Debug)]
pub struct PortSpec {
    pub name: String,
    pub ty: ValueType,
    pub dir: PortDir,
    /// Used when the tree leaves the port out. An input with no default is required.
    pub default: Option<Value>,
    /// Outputs and inputs may be declared optional; unbound they read as absent.
    pub optional: bool,
    pub doc: String,
}

impl PortSpec {
    pub fn input(name: &str, ty: ValueType, doc: &str) -> Self {
        PortSpec {
            name: name.into(),
            ty,
            dir: PortDir::Input,
            default: None,
            optional: false,
            doc: doc.into(),
        }
    }

    pub fn output(name: &str, ty: ValueType, doc: &str) -> Self {
        PortSpec {
            name: name.into(),
            ty,
            dir: PortDir::Output,
            default: None,
            optional: true,
            doc: doc.into(),
        }
    }

    pub fn inout(name: &str, ty: ValueType, doc: &str) -> Self {
        PortSpec {
            name: name.into(),
            ty,
            dir: PortDir::InOut,
            default: None,
            optional: false,
            doc: doc.into(),
        }
    }

    pub fn with_default(mut self, v: Value) -> Self {
        self.default = Some(v);
        self
    }

    pub fn optional(mut self) -> Self {
        self.optional = true;
        self
    }

    pub fn required(&self) -> bool {
        !self.optional && self.default.is_none()
    }
}

/// The manifest of one node type.
#[derive(Clone, Debug)]
pub struct NodeSpec {
    pub name: String,
    pub kind: NodeKind,
    pub ports: Vec<PortSpec>,
    pub doc: String,
    /// For an output of type `any`: (output index, input index) whose type it copies, so
    /// `SetBlackboard` gives its entry the type of the value it writes.
    pub output_type_from: Option<(usize, usize)>,
}

impl NodeSpec {
    pub fn new(name: &str, kind: NodeKind, doc: &str, ports: Vec<PortSpec>) -> Self {
        NodeSpec {
            name: name.into(),
            kind,
            ports,
            doc: doc.into(),
            output_type_from: None,
        }
    }

    pub fn port(&self, name: &str) -> Option<usize> {
        self.ports.iter().position(|p| p.name == name)
    }
}

/// Construction-time view of a node's ports: literals are known, entries are not.
pub struct NodeInit<'a> {
    pub(crate) spec: &'a NodeSpec,
    pub(crate) bindings: &'a [Binding],
    pub(crate) path: &'a str,
    pub(crate) base_dir: &'a std::path::Path,
}

impl NodeInit<'_> {
    /// The literal (or default) bound to port `i`, if it is not a blackboard entry.
    pub fn literal(&self, i: usize) -> Option<&Value> {
        match self.bindings.get(i)? {
            Binding::Literal(v) => Some(v),
            _ => None,
        }
    }

    pub fn spec(&self) -> &NodeSpec {
        self.spec
    }

    /// The directory of the tree file that wrote this node: relative paths in its ports
    /// (model files, say) are relative to it.
    pub fn base_dir(&self) -> &std::path::Path {
        self.base_dir
    }

    /// Tree path of the instance, e.g. `clear_plate/Sequence[0]/Detect`.
    pub fn path(&self) -> &str {
        self.path
    }
}

/// Everything a node may touch during one tick or halt.
///
/// Two pointers, so that building one per node-tick costs next to nothing.
pub struct TickCtx<'a> {
    pub(crate) info: &'a NodeInfo,
    pub(crate) env: &'a mut Env,
}

impl<'a> TickCtx<'a> {
    /// Time since the run started, from the engine's monotonic (or simulated) clock.
    pub fn now(&self) -> Duration {
        self.env.now
    }

    pub fn path(&self) -> &str {
        &self.info.path
    }

    /// The value feeding port `i`; `None` for an entry not yet written or an unbound port.
    pub fn input(&self, i: usize) -> Option<&Value> {
        match self.info.bindings.get(i)? {
            Binding::Literal(v) => Some(v),
            Binding::Slot(s) => self.env.bb.get(*s),
            Binding::Unbound => None,
        }
    }

    pub fn is_bound(&self, i: usize) -> bool {
        !matches!(self.info.bindings.get(i), None | Some(Binding::Unbound))
    }

    pub fn f64(&self, i: usize) -> Result<f64, String> {
        self.input(i)
            .and_then(Value::as_f64)
            .ok_or_else(|| self.missing(i, "a number"))
    }

    pub fn int(&self, i: usize) -> Result<i64, String> {
        self.input(i)
            .and_then(Value::as_int)
            .ok_or_else(|| self.missing(i, "an int"))
    }

    pub fn bool(&self, i: usize) -> Result<bool, String> {
        self.input(i)
            .and_then(Value::as_bool)
            .ok_or_else(|| self.missing(i, "a bool"))
    }

    pub fn str(&self, i: usize) -> Result<&str, String> {
        self.input(i)
            .and_then(Value::as_str)
            .ok_or_else(|| self.missing(i, "a string"))
    }

    pub fn tensor(&self, i: usize) -> Result<&Arc<Tensor>, String> {
        self.input(i)
            .and_then(Value::as_tensor)
            .ok_or_else(|| self.missing(i, "a tensor"))
    }

    fn missing(&self, i: usize, what: &str) -> String {
        let port = self.info.port(i);
        match self.info.bindings.get(i) {
            Some(Binding::Slot(s)) => format!(
                "{port} wants {what} from entry `{}`, which holds nothing yet",
                self.env.bb.slot_name(*s)
            ),
            _ => format!("{port} wants {what}, and none is bound"),
        }
    }

    /// Writes output port `i`. An unbound optional output is silently skipped: the tree
    /// chose not to keep it.
    pub fn set(&mut self, i: usize, v: Value) -> Result<(), String> {
        match self.info.bindings.get(i) {
            Some(Binding::Slot(s)) => self.env.bb.set(*s, v),
            Some(Binding::Unbound) | None => Ok(()),
            Some(Binding::Literal(_)) => Err(format!(
                "{} is bound to a literal and cannot be written",
                self.info.port(i)
            )),
        }
    }

    /// Records why the node failed and returns FAILURE, so `return ctx.fail(..)` reads well.
    pub fn fail(&mut self, reason: impl Into<String>) -> Status {
        self.env.failure = Some(reason.into());
        Status::Failure
    }
}

/// A leaf node instance.
///
/// `tick` must not block: work longer than a tick returns RUNNING and continues on a
/// worker. `halt` is called exactly once when the tree stops caring about a RUNNING node.
pub trait Node: Send {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status;

    fn halt(&mut self, _ctx: &mut TickCtx<'_>) {}
}

/// Makes node instances of one type.
pub type NodeFactory = Arc<dyn Fn(&NodeInit<'_>) -> Result<Box<dyn Node>, String> + Send + Sync>;
