//! A loaded tree and its tick.
//!
//! The tree is a bonsai-bt `Behavior` whose actions are indices of engine nodes. Leaves
//! are engine nodes; so are the control nodes bonsai cannot express with
//! BehaviorTree.CPP's semantics (see `control.rs`), which own their children as
//! separate bonsai trees. That split is what makes halting exact: bonsai's own
//! composites here (Sequence, Fallback, Inverter, ForceSuccess, IfThenElse) never
//! abandon a RUNNING child, so every abandonment goes through an engine control node,
//! which halts what it abandons at that moment, deepest first.

use std::sync::Arc;
use std::time::Duration;

use bonsai_bt::{Event, BT};

use crate::blackboard::{Binding, Blackboard};
use crate::control::Control;
use crate::node::{Node, TickCtx};
use crate::status::Status;
use crate::value::Value;

pub(crate) type Bt = BT<u32, ()>;

/// A child of an engine control node.
pub(crate) enum Child {
    /// A single engine node, ticked without a bonsai wrapper.
    Node(u32),
    /// A subtree run by bonsai. `lo..hi` are the engine nodes inside it (ids are
    /// assigned in preorder, so a subtree's nodes are contiguous and reverse order
    /// visits the deepest first). `dirty` says its bonsai state may be non-initial.
    Tree { bt: Box<Bt>, lo: u32, hi: u32, dirty: bool },
}

impl Child {
    pub(crate) fn tick(&mut self, core: &mut Core) -> Status {
        match self {
            Child::Node(id) => core.tick_node(*id),
            Child::Tree { bt, dirty, .. } => {
                // A finished bonsai tree must be reset before it can start over.
                if bt.is_finished() {
                    bt.reset_bt();
                }
                *dirty = true;
                let ev = Event::zero_dt_args();
                let (s, _) = bt
                    .tick(&ev, &mut |args, _| (core.tick_node(*args.action).to_bonsai(), args.dt))
                    .expect("bonsai tree was reset before ticking");
                Status::from_bonsai(s)
            }
        }
    }

    /// Halts every RUNNING node in this child, deepest first, and returns the child to
    /// its initial state.
    pub(crate) fn halt(&mut self, core: &mut Core) {
        match self {
            Child::Node(id) => core.halt_node(*id),
            Child::Tree { bt, lo, hi, dirty } => {
                if *dirty {
                    for id in (*lo..*hi).rev() {
                        core.halt_node(id);
                    }
                    // bonsai has no halt; dropping its state is its equivalent.
                    bt.reset_bt();
                    *dirty = false;
                }
            }
        }
    }
}

/// Per-node counters, kept always: they cost an increment, and `inspect` needs them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NodeStats {
    pub success: u64,
    pub failure: u64,
    pub running: u64,
    pub halted: u64,
}

pub(crate) enum Body {
    Leaf(Box<dyn Node>),
    Control(Box<Control>),
    /// Placeholder while a control node is being ticked (it is moved out to tick).
    Busy,
}

pub(crate) struct EngineNode {
    pub path: Arc<str>,
    pub type_name: Arc<str>,
    pub bindings: Vec<Binding>,
    pub running: bool,
    pub body: Body,
    pub stats: NodeStats,
}

/// Everything but the root: the node table, the blackboard and the current time.
pub(crate) struct Core {
    pub nodes: Vec<EngineNode>,
    pub bb: Blackboard,
    pub now: Duration,
    pub failure: Option<String>,
    pub trace: bool,
    pub halted_this_tick: usize,
}

impl Core {
    pub(crate) fn tick_node(&mut self, id: u32) -> Status {
        if self.trace {
            let n = &self.nodes[id as usize];
            let span = tracing::debug_span!(target: "tines::node", "node", path = %n.path, node_type = %n.type_name, status = tracing::field::Empty);
            let _enter = span.enter();
            let s = self.tick_node_inner(id);
            span.record("status", s.as_str());
            s
        } else {
            self.tick_node_inner(id)
        }
    }

    #[inline]
    fn tick_node_inner(&mut self, id: u32) -> Status {
        let n = &mut self.nodes[id as usize];
        let s = match &mut n.body {
            Body::Leaf(node) => {
                let mut ctx = TickCtx { bindings: &n.bindings, bb: &mut self.bb, now: self.now, path: &n.path, failure: &mut self.failure };
                node.tick(&mut ctx)
            }
            Body::Control(_) => {
                let Body::Control(mut c) = std::mem::replace(&mut n.body, Body::Busy) else { unreachable!() };
                let s = c.tick(self, id);
                self.nodes[id as usize].body = Body::Control(c);
                s
            }
            Body::Busy => unreachable!("a node is ticked from inside its own tick"),
        };
        let n = &mut self.nodes[id as usize];
        n.running = s == Status::Running;
        match s {
            Status::Success => n.stats.success += 1,
            Status::Running => n.stats.running += 1,
            Status::Failure => {
                n.stats.failure += 1;
                if let Some(reason) = self.failure.take() {
                    tracing::warn!(target: "tines::node", node = %n.path, "failed: {reason}");
                }
            }
        }
        s
    }

    /// Halts node `id` if it is RUNNING; a node that is not running is left alone, which
    /// is what makes "halted exactly once" hold when several parents reset children.
    pub(crate) fn halt_node(&mut self, id: u32) {
        let n = &mut self.nodes[id as usize];
        if !n.running {
            return;
        }
        n.running = false;
        n.stats.halted += 1;
        self.halted_this_tick += 1;
        match &mut n.body {
            Body::Leaf(node) => {
                let mut ctx = TickCtx { bindings: &n.bindings, bb: &mut self.bb, now: self.now, path: &n.path, failure: &mut self.failure };
                node.halt(&mut ctx);
            }
            Body::Control(_) => {
                let Body::Control(mut c) = std::mem::replace(&mut n.body, Body::Busy) else { unreachable!() };
                c.halt(self);
                self.nodes[id as usize].body = Body::Control(c);
            }
            Body::Busy => unreachable!("a node is halted from inside its own tick"),
        }
        tracing::debug!(target: "tines::node", node = %self.nodes[id as usize].path, "halted");
    }

    /// The value bound to port `port` of node `id` (a clone: control ports are small).
    pub(crate) fn input(&self, id: u32, port: usize) -> Option<Value> {
        match self.nodes[id as usize].bindings.get(port)? {
            Binding::Literal(v) => Some(v.clone()),
            Binding::Slot(s) => self.bb.get(*s).cloned(),
            Binding::Unbound => None,
        }
    }

    pub(crate) fn set_output(&mut self, id: u32, port: usize, v: Value) -> Result<(), String> {
        match self.nodes[id as usize].bindings.get(port) {
            Some(Binding::Slot(s)) => self.bb.set(*s, v),
            // An inout port fed a literal works on a private copy (Loop over a literal list).
            _ => Ok(()),
        }
    }
}

/// A loaded, runnable tree.
pub struct Tree {
    pub(crate) core: Core,
    pub(crate) root: Child,
    pub(crate) ticks: u64,
    pub(crate) main: String,
}

impl Tree {
    /// Ticks the root once at time `now` (time since the run started).
    pub fn tick(&mut self, now: Duration) -> Status {
        self.core.now = now;
        self.core.halted_this_tick = 0;
        self.ticks += 1;
        if self.core.trace {
            let span = tracing::debug_span!(target: "tines::tick", "tick", n = self.ticks, status = tracing::field::Empty);
            let _enter = span.enter();
            let s = self.root.tick(&mut self.core);
            span.record("status", s.as_str());
            s
        } else {
            self.root.tick(&mut self.core)
        }
    }

    /// Halts every RUNNING node, deepest first. Returns how many were halted.
    pub fn halt(&mut self) -> usize {
        self.core.halted_this_tick = 0;
        self.root.halt(&mut self.core);
        self.core.halted_this_tick
    }

    /// Number of nodes halted during the last `tick` or `halt`.
    pub fn halted_last(&self) -> usize {
        self.core.halted_this_tick
    }

    pub fn blackboard(&self) -> &Blackboard {
        &self.core.bb
    }

    pub fn blackboard_mut(&mut self) -> &mut Blackboard {
        &mut self.core.bb
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn main_tree(&self) -> &str {
        &self.main
    }

    /// Paths of the nodes that are RUNNING now.
    pub fn running_nodes(&self) -> Vec<&str> {
        self.core.nodes.iter().filter(|n| n.running).map(|n| &*n.path).collect()
    }

    /// (path, type, counters) of every engine node (leaves and engine control nodes).
    pub fn node_stats(&self) -> impl Iterator<Item = (&str, &str, NodeStats)> {
        self.core.nodes.iter().map(|n| (&*n.path, &*n.type_name, n.stats))
    }

    /// Turns per-node tracing spans on or off (they are off unless a subscriber wants
    /// `tines::node` at debug level when the tree is built).
    pub fn set_node_tracing(&mut self, on: bool) {
        self.core.trace = on;
    }
}
