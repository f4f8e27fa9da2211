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
    /// The port names an entry (`entry: name` or `entry: "{name}"`, as BehaviorTree.CPP's
    /// WasEntryUpdated and UnsetBlackboard take it): it is bound to that entry.
    pub names_entry: bool,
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
            names_entry: false,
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
            names_entry: false,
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
            names_entry: false,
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

    /// Empties the entry bound to port `i` (it reads as never written).
    pub fn clear(&mut self, i: usize) -> Result<(), String> {
        match self.info.bindings.get(i) {
            Some(Binding::Slot(s)) => {
                self.env.bb.clear(*s);
                Ok(())
            }
            _ => Err(format!("port #{i} is not bound to an entry")),
        }
    }

    /// How many times the entry bound to port `i` has been written; `None` while it
    /// holds nothing (or the port is not an entry).
    pub fn writes(&self, i: usize) -> Option<u64> {
        match self.info.bindings.get(i)? {
            Binding::Slot(s) => self.env.bb.sequence(*s),
            _ => None,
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

/// What a per-node hook may touch: the whole blackboard (scripts name any entry of the
/// node's scope, resolved to slots when the tree loads), the clock, and a place to say
/// why something failed.
pub struct HookCtx<'a> {
    pub(crate) info: &'a NodeInfo,
    pub(crate) env: &'a mut Env,
}

impl HookCtx<'_> {
    pub fn now(&self) -> Duration {
        self.env.now
    }

    /// Tree path of the node the hook belongs to.
    pub fn path(&self) -> &str {
        &self.info.path
    }

    pub fn blackboard(&self) -> &crate::Blackboard {
        &self.env.bb
    }

    pub fn blackboard_mut(&mut self) -> &mut crate::Blackboard {
        &mut self.env.bb
    }

    /// Records a problem for the trace (logged as the node's failure reason).
    pub fn fail(&mut self, reason: impl Into<String>) {
        self.env.failure = Some(reason.into());
    }
}

/// What a node's pre-hook decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pre {
    /// Tick the node as usual.
    Tick,
    /// Do not tick it; the node returns this status (SUCCESS, FAILURE or SKIPPED). If
    /// the node is RUNNING, the engine halts it first (running `halted`), as
    /// BehaviorTree.CPP does when `_while` turns false.
    Return(Status),
}

/// Code the engine runs around one node's tick and halt: BehaviorTree.CPP's pre- and
/// post-condition ports (`_skipIf`, `_successIf`, `_failureIf`, `_while`, `_onSuccess`,
/// `_onFailure`, `_onHalted`, `_post`). Any node may have them, leaf or control; the
/// compiler makes a node with hooks an engine node.
pub trait NodeHooks: Send {
    /// Before every tick of the node. `running` says whether it is RUNNING now (it was
    /// RUNNING after its last tick and has not been halted since): BehaviorTree.CPP
    /// checks `_failureIf`, `_successIf` and `_skipIf` only when the node is idle, and
    /// `_while` in both cases.
    fn pre(&mut self, ctx: &mut HookCtx<'_>, running: bool) -> Pre;

    /// After a tick (or a pre-hook short-cut) that ended in SUCCESS or FAILURE; not after
    /// RUNNING or SKIPPED.
    fn post(&mut self, _ctx: &mut HookCtx<'_>, _status: Status) {}

    /// After the node was halted (its own halt, and its children's, have run).
    fn halted(&mut self, _ctx: &mut HookCtx<'_>) {}

    /// Whether `pre` may return SKIPPED: the compiler then gives the node's parent a
    /// SKIPPED-aware implementation.
    fn may_skip(&self) -> bool;
}

/// A boolean expression compiled at load time (Precondition's `if`).
pub trait Condition: Send {
    fn eval(&mut self, ctx: &mut HookCtx<'_>) -> Result<bool, String>;
}
