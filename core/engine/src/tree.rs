//! A loaded tree and its tick.
//!
//! The tree is a table of engine nodes: leaves, and control nodes with BehaviorTree.CPP's
//! semantics (see `control.rs`) that own their children by id and halt what they abandon
//! at that moment, deepest first.
//!
//! The plain composites (Sequence, Fallback, Inverter, ...) once ran on bonsai-bt. Its
//! Sequence builds a fresh state for each child it moves to (a clone of the child's
//! behaviour, an allocation per composite) and a finished tree restarts by rebuilding
//! its whole state, so the engine's own composites, which only move an index, tick
//! about twice as fast and restart for nothing (`tines bench engine` measures both
//! against bonsai driven directly, side by side).

use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::blackboard::{Binding, Blackboard};
use crate::control::Control;
use crate::node::{HookCtx, Node, NodeHooks, Pre, TickCtx};
use crate::status::Status;
use crate::value::Value;

/// A child of an engine control node: its engine node.
#[derive(Clone, Copy)]
pub(crate) struct Child(pub u32);

impl Child {
    /// Inlined into every composite's loop: a leaf's tick is a handful of loads and
    /// stores around its own call, less than a call of its own.
    #[inline(always)]
    pub(crate) fn tick(&mut self, core: &mut Core) -> Status {
        core.tick_node(self.0)
    }

    /// Whether the child is RUNNING (it returned RUNNING and was not halted since).
    pub(crate) fn is_running(&self, core: &Core) -> bool {
        core.nodes[self.0 as usize].running
    }

    /// Halts the child if it is RUNNING (its own running children first) and returns it
    /// to its initial state.
    pub(crate) fn halt(&mut self, core: &mut Core) {
        core.halt_node(self.0)
    }
}

/// Per-node counters, kept always: they cost an increment, and `inspect` needs them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NodeStats {
    pub success: u64,
    pub failure: u64,
    pub running: u64,
    pub halted: u64,
    pub skipped: u64,
}

/// [`NodeStats`] as the tick keeps them: indexed by status (halts last), so that
/// counting is one increment without a branch.
#[derive(Clone, Copy, Default)]
pub(crate) struct Counts([u64; 5]);

impl Counts {
    const HALTED: usize = 4;

    #[inline]
    fn count(&mut self, s: Status) {
        self.0[s as usize] += 1;
    }

    #[inline]
    fn halted(&mut self) {
        self.0[Self::HALTED] += 1;
    }

    fn stats(self) -> NodeStats {
        let c = |s: Status| self.0[s as usize];
        NodeStats {
            success: c(Status::Success),
            failure: c(Status::Failure),
            running: c(Status::Running),
            halted: self.0[Self::HALTED],
            skipped: c(Status::Skipped),
        }
    }
}

pub(crate) enum Body {
    Leaf(Box<dyn Node>),
    Control(Box<Control>),
    /// A node with pre/post-conditions: its hooks and real body are `Core::hooked[i]`,
    /// out of the way of the plain nodes' tick.
    Hooked(u32),
    /// Placeholder while a control node is being ticked (it is moved out to tick).
    Busy,
}

/// A node's pre/post-conditions and its own body (a leaf or a control node).
pub(crate) struct Hooked {
    pub hooks: Box<dyn NodeHooks>,
    pub body: Body,
}

/// What a node's tick may read of the node itself.
pub struct NodeInfo {
    pub(crate) path: Arc<str>,
    pub(crate) type_name: Arc<str>,
    pub(crate) bindings: Vec<Binding>,
    /// Port names in binding order, for messages.
    pub(crate) port_names: Vec<Arc<str>>,
}

impl NodeInfo {
    /// `port \`name\``, the way messages name port `i`.
    pub(crate) fn port(&self, i: usize) -> String {
        match self.port_names.get(i) {
            Some(n) => format!("port `{n}`"),
            None => format!("port #{i}"),
        }
    }
}

/// What a node's tick may touch outside itself.
pub struct Env {
    pub(crate) bb: Blackboard,
    pub(crate) now: Duration,
    pub(crate) failure: Option<String>,
}

pub(crate) struct EngineNode {
    pub info: NodeInfo,
    pub running: bool,
    pub body: Body,
    pub stats: Counts,
}

/// Everything but the root: the node table, the blackboard and the current time.
pub(crate) struct Core {
    pub nodes: Vec<EngineNode>,
    pub env: Env,
    /// Per-node trace path on (tracing spans or an observer wants node results).
    pub trace: bool,
    /// Tracing spans per node (a subscriber wants `tines::node` at debug level).
    pub spans: bool,
    pub observer: Option<Box<dyn crate::observe::Observer>>,
    pub halted_this_tick: usize,
    /// The leaf whose tick or halt runs now (or ran last): what a watchdog names when a
    /// tick overruns its deadline. Only leaves run foreign code, so only they can hang.
    pub current: Arc<AtomicU32>,
    /// A node asked to be ticked again at once (BehaviorTree.CPP's wake-up signal): it
    /// returned RUNNING after a child finished synchronously, so that reactive nodes
    /// above it see a fresh tick before its next attempt.
    pub wake: bool,
    /// Bodies and hooks of the nodes with pre/post-conditions (`Body::Hooked`); `None`
    /// while one is being ticked or halted.
    pub hooked: Vec<Option<Hooked>>,
    /// Enum names usable in ports (Switch cases compare with them).
    pub enums: Arc<crate::registry::Enums>,
}

impl Core {
    #[inline(always)]
    pub(crate) fn tick_node(&mut self, id: u32) -> Status {
        if self.trace {
            self.tick_node_traced(id)
        } else {
            self.tick_node_inner(id)
        }
    }

    #[inline(never)]
    fn tick_node_traced(&mut self, id: u32) -> Status {
        let n = &self.nodes[id as usize];
        let was_running = n.running;
        let span = if self.spans {
            tracing::debug_span!(target: "tines::node", "node", path = %n.info.path, node_type = %n.info.type_name, status = tracing::field::Empty)
        } else {
            tracing::Span::none()
        };
        let _enter = span.enter();
        let started = self.observer.is_some().then(std::time::Instant::now);
        let s = self.tick_node_inner(id);
        span.record("status", s.as_str());
        if let (Some(o), Some(t0)) = (self.observer.as_mut(), started) {
            o.status(id, s, was_running, t0.elapsed(), &self.env.bb);
        }
        s
    }

    #[inline(always)]
    fn tick_node_inner(&mut self, id: u32) -> Status {
        // Borrowed field by field, so the node is looked up once for its tick and flags.
        let Core {
            nodes,
            env,
            current,
            ..
        } = self;
        let n = &mut nodes[id as usize];
        let Body::Leaf(node) = &mut n.body else {
            return self.tick_control(id);
        };
        current.store(id, Ordering::Relaxed);
        let s = node.tick(&mut TickCtx { info: &n.info, env });
        if s == Status::Skipped {
            return self.leaf_skipped_at(id);
        }
        n.running = s == Status::Running;
        n.stats.count(s);
        if s == Status::Failure && env.failure.is_some() {
            self.report_failure(id);
        }
        s
    }

    /// [`Core::leaf_skipped`] for leaf `id`, counted and reported as its failure.
    #[cold]
    #[inline(never)]
    fn leaf_skipped_at(&mut self, id: u32) -> Status {
        let s = self.leaf_skipped();
        let n = &mut self.nodes[id as usize];
        n.running = false;
        n.stats.count(s);
        self.report_failure(id);
        s
    }

    /// Only preconditions and decorators skip: a leaf that returns SKIPPED by itself
    /// would reach composites compiled without SKIPPED handling, so it fails instead.
    #[cold]
    #[inline(never)]
    fn leaf_skipped(&mut self) -> Status {
        self.env.failure = Some(
            "returned SKIPPED, which a leaf cannot (a precondition such as _skipIf skips a node)"
                .into(),
        );
        Status::Failure
    }

    /// A node with pre/post-conditions, as BehaviorTree.CPP's `executeTick`: the
    /// pre-hook may replace the tick; the post-hook follows a SUCCESS or FAILURE.
    #[inline(never)]
    fn tick_hooked(&mut self, id: u32, ix: u32) -> Status {
        let mut h = self.hooked[ix as usize]
            .take()
            .expect("a node is ticked from inside its own tick");
        let running = self.nodes[id as usize].running;
        let pre = h.hooks.pre(
            &mut HookCtx {
                info: &self.nodes[id as usize].info,
                env: &mut self.env,
            },
            running,
        );
        let s = match pre {
            Pre::Tick => match &mut h.body {
                Body::Leaf(node) => {
                    let s = node.tick(&mut TickCtx {
                        info: &self.nodes[id as usize].info,
                        env: &mut self.env,
                    });
                    if s == Status::Skipped {
                        self.leaf_skipped()
                    } else {
                        s
                    }
                }
                Body::Control(c) => c.tick(self, id, running),
                Body::Hooked(_) | Body::Busy => unreachable!("hooks wrap a leaf or a control"),
            },
            Pre::Return(s) => {
                if running {
                    self.halt_hooked(id, &mut h);
                }
                // A pre-hook cannot make a node RUNNING without ticking it.
                if s == Status::Running {
                    Status::Failure
                } else {
                    s
                }
            }
        };
        let n = &mut self.nodes[id as usize];
        n.running = s == Status::Running;
        n.stats.count(s);
        if s.is_completed() {
            h.hooks.post(
                &mut HookCtx {
                    info: &self.nodes[id as usize].info,
                    env: &mut self.env,
                },
                s,
            );
        }
        self.hooked[ix as usize] = Some(h);
        if self.env.failure.is_some() {
            self.report_failure(id);
        }
        s
    }

    /// Halts a hooked node's body, then runs its `halted` hook. The caller has marked
    /// the node not running and counted the halt.
    fn halt_hooked(&mut self, id: u32, h: &mut Hooked) {
        let n = &mut self.nodes[id as usize];
        if n.running {
            n.running = false;
            n.stats.halted();
            self.halted_this_tick += 1;
        }
        match &mut h.body {
            Body::Leaf(node) => node.halt(&mut TickCtx {
                info: &self.nodes[id as usize].info,
                env: &mut self.env,
            }),
            Body::Control(c) => c.halt(self, id),
            Body::Hooked(_) | Body::Busy => unreachable!("hooks wrap a leaf or a control"),
        }
        h.hooks.halted(&mut HookCtx {
            info: &self.nodes[id as usize].info,
            env: &mut self.env,
        });
    }

    #[cold]
    #[inline(never)]
    fn report_failure(&mut self, id: u32) {
        if let Some(reason) = self.env.failure.take() {
            if let Some(o) = self.observer.as_mut() {
                o.failure(id, &reason);
            }
            tracing::warn!(target: "tines::node", node = %self.nodes[id as usize].info.path, "failed: {reason}");
        }
    }

    #[inline(never)]
    fn tick_control(&mut self, id: u32) -> Status {
        let n = &mut self.nodes[id as usize];
        if let Body::Hooked(ix) = n.body {
            return self.tick_hooked(id, ix);
        }
        let Body::Control(mut c) = std::mem::replace(&mut n.body, Body::Busy) else {
            unreachable!("a node is ticked from inside its own tick")
        };
        let active = self.nodes[id as usize].running;
        let s = c.tick(self, id, active);
        let n = &mut self.nodes[id as usize];
        n.body = Body::Control(c);
        n.running = s == Status::Running;
        n.stats.count(s);
        if s == Status::Failure && self.env.failure.is_some() {
            self.report_failure(id);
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
        if let Body::Hooked(ix) = n.body {
            let mut h = self.hooked[ix as usize]
                .take()
                .expect("a node is halted from inside its own tick");
            self.halt_hooked(id, &mut h);
            self.hooked[ix as usize] = Some(h);
            self.observe_halt(id);
            return;
        }
        n.running = false;
        n.stats.halted();
        self.halted_this_tick += 1;
        match &mut n.body {
            Body::Leaf(node) => {
                self.current.store(id, Ordering::Relaxed);
                let mut ctx = TickCtx {
                    info: &n.info,
                    env: &mut self.env,
                };
                node.halt(&mut ctx);
            }
            Body::Control(_) => {
                let Body::Control(mut c) = std::mem::replace(&mut n.body, Body::Busy) else {
                    unreachable!()
                };
                c.halt(self, id);
                self.nodes[id as usize].body = Body::Control(c);
            }
            Body::Hooked(_) | Body::Busy => {
                unreachable!("a node is halted from inside its own tick")
            }
        }
        self.observe_halt(id);
    }

    fn observe_halt(&mut self, id: u32) {
        if let Some(o) = self.observer.as_mut() {
            o.halted(id);
        }
        tracing::debug!(target: "tines::node", node = %self.nodes[id as usize].info.path, "halted");
    }

    /// The value bound to port `port` of node `id` (a clone: control ports are small).
    pub(crate) fn input(&self, id: u32, port: usize) -> Option<Value> {
        match self.nodes[id as usize].info.bindings.get(port)? {
            Binding::Literal(v) => Some(v.clone()),
            Binding::Slot(s) => self.env.bb.get(*s).cloned(),
            Binding::Unbound => None,
        }
    }

    /// Whether port `port` of node `id` is fed by a blackboard entry.
    pub(crate) fn is_entry(&self, id: u32, port: usize) -> bool {
        matches!(
            self.nodes[id as usize].info.bindings.get(port),
            Some(Binding::Slot(_))
        )
    }

    /// How many times the entry behind port `port` of node `id` was written; `None`
    /// when it holds nothing.
    pub(crate) fn entry_sequence(&self, id: u32, port: usize) -> Option<u64> {
        match self.nodes[id as usize].info.bindings.get(port)? {
            Binding::Slot(s) => self.env.bb.sequence(*s),
            _ => None,
        }
    }

    pub(crate) fn set_output(&mut self, id: u32, port: usize, v: Value) -> Result<(), String> {
        match self.nodes[id as usize].info.bindings.get(port) {
            Some(Binding::Slot(s)) => self.env.bb.set(*s, v),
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
    ///
    /// One tick exactly: when it returns RUNNING with [`Tree::wake_requested`] set, a node
    /// asked to be ticked again at once (BehaviorTree.CPP's `tickOnce` re-ticks right
    /// away; [`crate::run::run`] does the same).
    pub fn tick(&mut self, now: Duration) -> Status {
        self.core.env.now = now;
        self.core.halted_this_tick = 0;
        self.core.wake = false;
        self.ticks += 1;
        if self.core.trace {
            if let Some(o) = self.core.observer.as_mut() {
                o.tick_start(self.ticks, now);
            }
            let span = tracing::debug_span!(target: "tines::tick", "tick", n = self.ticks, status = tracing::field::Empty);
            let _enter = span.enter();
            let s = self.root.tick(&mut self.core);
            span.record("status", s.as_str());
            if let Some(o) = self.core.observer.as_mut() {
                o.tick_end(self.ticks, now, Some(s), &self.core.env.bb);
            }
            s
        } else {
            self.root.tick(&mut self.core)
        }
    }

    /// Ticks at `now`, and again at once while a node asks for a wake-up, at most
    /// [`crate::run::MAX_WAKEUPS_PER_PERIOD`] more times (BehaviorTree.CPP's `tickOnce`).
    pub fn tick_once(&mut self, now: Duration) -> Status {
        let mut s = self.tick(now);
        let mut again = 0;
        while s == Status::Running && self.core.wake && again < crate::run::MAX_WAKEUPS_PER_PERIOD {
            s = self.tick(now);
            again += 1;
        }
        s
    }

    /// Whether the last tick asked for another tick at once (see [`Tree::tick`]).
    pub fn wake_requested(&self) -> bool {
        self.core.wake
    }

    /// Work a run loop does between ticks, in the slack before the next deadline. There
    /// is none now (restarting a finished tree costs nothing: its control nodes move an
    /// index back), but run loops call it so that any future between-tick upkeep has its
    /// place.
    pub fn tidy(&mut self) {}

    /// Halts every RUNNING node, deepest first. Returns how many were halted.
    pub fn halt(&mut self) -> usize {
        self.core.halted_this_tick = 0;
        self.root.halt(&mut self.core);
        if let Some(o) = self.core.observer.as_mut() {
            o.tick_end(self.ticks, self.core.env.now, None, &self.core.env.bb);
        }
        self.core.halted_this_tick
    }

    /// Number of nodes halted during the last `tick` or `halt`.
    pub fn halted_last(&self) -> usize {
        self.core.halted_this_tick
    }

    pub fn blackboard(&self) -> &Blackboard {
        &self.core.env.bb
    }

    pub fn blackboard_mut(&mut self) -> &mut Blackboard {
        &mut self.core.env.bb
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn main_tree(&self) -> &str {
        &self.main
    }

    /// Paths of the nodes that are RUNNING now.
    pub fn running_nodes(&self) -> Vec<&str> {
        self.core
            .nodes
            .iter()
            .filter(|n| n.running)
            .map(|n| &*n.info.path)
            .collect()
    }

    /// (path, type, counters) of every engine node (leaves and engine control nodes).
    pub fn node_stats(&self) -> impl Iterator<Item = (&str, &str, NodeStats)> {
        self.core
            .nodes
            .iter()
            .map(|n| (&*n.info.path, &*n.info.type_name, n.stats.stats()))
    }

    /// A handle another thread can ask which leaf is ticking (see [`Activity`]).
    pub fn activity(&self) -> Activity {
        Activity {
            current: self.core.current.clone(),
            paths: self
                .core
                .nodes
                .iter()
                .map(|n| n.info.path.clone())
                .collect(),
        }
    }

    /// Turns per-node tracing spans on or off (they are off unless a subscriber wants
    /// `tines::node` at debug level when the tree is built).
    pub fn set_node_tracing(&mut self, on: bool) {
        self.core.spans = on;
        self.core.trace = on || self.core.observer.is_some();
    }

    /// Attaches an observer (a run record, a live view) that hears every node result,
    /// halt and tick end from now on; `None` detaches it and returns the old one.
    pub fn set_observer(
        &mut self,
        observer: Option<Box<dyn crate::observe::Observer>>,
    ) -> Option<Box<dyn crate::observe::Observer>> {
        let old = std::mem::replace(&mut self.core.observer, observer);
        self.core.trace = self.core.spans || self.core.observer.is_some();
        old
    }

    /// The blackboard entries each engine node's ports are bound to, in index order
    /// (an observer tells which node wrote an entry).
    pub fn node_slots(&self) -> impl Iterator<Item = Vec<crate::blackboard::SlotId>> + '_ {
        self.core.nodes.iter().map(|n| {
            n.info
                .bindings
                .iter()
                .filter_map(|b| match b {
                    Binding::Slot(s) => Some(*s),
                    _ => None,
                })
                .collect()
        })
    }

    /// Engine path and type of every engine node, in index order (the ids an
    /// [`crate::observe::Observer`] hears).
    pub fn node_paths(&self) -> impl Iterator<Item = (&str, &str)> {
        self.core
            .nodes
            .iter()
            .map(|n| (&*n.info.path, &*n.info.type_name))
    }
}

/// Which leaf of a tree is ticking, readable from another thread while the tick runs
/// (a watchdog naming the node that overran the tick deadline).
#[derive(Clone)]
pub struct Activity {
    current: Arc<AtomicU32>,
    paths: Vec<Arc<str>>,
}

impl Activity {
    /// Path of the leaf ticking now, or of the last one ticked.
    pub fn node(&self) -> &str {
        let id = self.current.load(Ordering::Relaxed) as usize;
        self.paths.get(id).map_or("?", |p| p)
    }
}
