//! Every node type the engine knows: the control nodes it builds itself, and leaves
//! made by factories (built-ins now, plugin nodes later), each with its manifest.

use std::collections::HashMap;
use std::sync::Arc;

use crate::builtin;
use crate::compile::{Scope, ScriptPort};
use crate::node::{Condition, NodeFactory, NodeHooks, NodeKind, NodeSpec, PortSpec};
use crate::value::{Value, ValueType};

/// Node types whose behaviour is the engine's own (engine control nodes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlKind {
    Sequence,
    AsyncSequence,
    SequenceWithMemory,
    ReactiveSequence,
    Fallback,
    AsyncFallback,
    ReactiveFallback,
    Parallel,
    ParallelAll,
    IfThenElse,
    WhileDoElse,
    TryCatch,
    /// SwitchN: N cases and a default child.
    Switch(u8),
    Inverter,
    ForceSuccess,
    ForceFailure,
    RetryUntilSuccessful,
    Repeat,
    KeepRunningUntilFailure,
    Timeout,
    Delay,
    RunOnce,
    Precondition,
    SkipUnlessUpdated,
    WaitValueUpdate,
    /// Loop (any list, a tines extension) and LoopInt/LoopDouble/LoopString/LoopBool:
    /// the element type.
    Loop(ValueType),
    SubTree,
}

/// Enum names a plugin or the application registers, each an integer, as
/// BehaviorTree.CPP's `registerScriptingEnum`: an int port given the name reads its
/// value, Switch compares by value, and the scripting language knows them.
#[derive(Clone, Debug, Default)]
pub struct Enums {
    values: HashMap<String, i64>,
}

impl Enums {
    pub fn get(&self, name: &str) -> Option<i64> {
        self.values.get(name).copied()
    }

    pub fn iter(&self) -> impl Iterator<Item = (&str, i64)> {
        self.values.iter().map(|(k, v)| (k.as_str(), *v))
    }
}

/// The scripting language, as the engine sees it: it compiles the pre/post-condition
/// ports of a node into [`NodeHooks`] and Precondition's `if` into a [`Condition`],
/// against the node's blackboard scope, when the tree loads.
pub trait Scripting: Send + Sync {
    /// Every condition port of one node (`_skipIf`, `_while`, `_onSuccess`, ...), in file
    /// order. Problems are reported with [`Scope::error`] (returning `None`).
    fn conditions(
        &self,
        scope: &mut Scope<'_, '_, '_>,
        ports: &[ScriptPort<'_>],
    ) -> Option<Box<dyn NodeHooks>>;

    /// A boolean expression.
    fn condition(
        &self,
        scope: &mut Scope<'_, '_, '_>,
        port: &ScriptPort<'_>,
    ) -> Option<Box<dyn Condition>>;
}

/// How a registered type is instantiated.
#[derive(Clone)]
pub enum Builder {
    Control(ControlKind),
    Leaf(NodeFactory),
    /// A node whose ports hold scripts, compiled by the loader (see `script`).
    Script(crate::script::nodes::ScriptKind),
}

#[derive(Clone)]
pub struct Registered {
    pub spec: NodeSpec,
    pub builder: Builder,
    /// `built-in`, or the plugin file that declared the type.
    pub origin: String,
}

/// The node types available to a load.
#[derive(Clone, Default)]
pub struct Registry {
    types: Vec<Registered>,
    index: HashMap<String, usize>,
    enums: Arc<Enums>,
    scripting: Option<Arc<dyn Scripting>>,
}

impl Registry {
    /// The control nodes and built-in leaves.
    pub fn with_builtins() -> Self {
        let mut r = Registry::default();
        for (kind, spec) in control_specs() {
            r.insert(Registered {
                spec,
                builder: Builder::Control(kind),
                origin: "built-in".into(),
            })
            .expect("built-in names are unique");
        }
        for (kind, spec) in crate::script::nodes::specs() {
            r.insert(Registered {
                spec,
                builder: Builder::Script(kind),
                origin: "built-in".into(),
            })
            .expect("built-in names are unique");
        }
        r.set_scripting(Arc::new(crate::compile::scripts::Language));
        for (spec, factory) in builtin::leaves() {
            r.insert(Registered {
                spec,
                builder: Builder::Leaf(factory),
                origin: "built-in".into(),
            })
            .expect("built-in names are unique");
        }
        r
    }

    /// Adds a leaf type. A name already taken is refused with both origins named.
    pub fn register_leaf(
        &mut self,
        spec: NodeSpec,
        factory: NodeFactory,
        origin: &str,
    ) -> Result<(), String> {
        self.insert(Registered {
            spec,
            builder: Builder::Leaf(factory),
            origin: origin.into(),
        })
    }

    /// Registers an enum name with its value. A name already taken with another value is
    /// refused.
    pub fn register_enum(&mut self, name: &str, value: i64) -> Result<(), String> {
        let valid = name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid {
            return Err(format!(
                "enum name `{name}` is not an identifier (letters, digits, _)"
            ));
        }
        let enums = Arc::make_mut(&mut self.enums);
        match enums.values.get(name) {
            Some(&v) if v != value => Err(format!(
                "enum `{name}` is registered twice, as {v} and as {value}"
            )),
            _ => {
                enums.values.insert(name.to_owned(), value);
                Ok(())
            }
        }
    }

    pub fn enums(&self) -> &Arc<Enums> {
        &self.enums
    }

    /// Installs the scripting language that compiles condition ports and Precondition.
    pub fn set_scripting(&mut self, s: Arc<dyn Scripting>) {
        self.scripting = Some(s);
    }

    pub fn scripting(&self) -> Option<&Arc<dyn Scripting>> {
        self.scripting.as_ref()
    }

    fn insert(&mut self, reg: Registered) -> Result<(), String> {
        if let Some(&i) = self.index.get(&reg.spec.name) {
            return Err(format!(
                "node type `{}` is declared twice: by {} and by {}",
                reg.spec.name, self.types[i].origin, reg.origin
            ));
        }
        self.index.insert(reg.spec.name.clone(), self.types.len());
        self.types.push(reg);
        Ok(())
    }

    pub fn get(&self, name: &str) -> Option<&Registered> {
        self.index.get(name).map(|&i| &self.types[i])
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.types.iter().map(|t| t.spec.name.as_str())
    }

    pub fn iter(&self) -> impl Iterator<Item = &Registered> {
        self.types.iter()
    }
}

fn int_port(name: &str, default: i64, doc: &str) -> PortSpec {
    PortSpec::input(name, ValueType::Int, doc).with_default(Value::Int(default))
}

fn status_port(name: &str, default: &str, doc: &str) -> PortSpec {
    PortSpec::input(name, ValueType::String, doc).with_default(Value::string(default))
}

fn entry_port(doc: &str) -> PortSpec {
    PortSpec {
        names_entry: true,
        ..PortSpec::input("entry", ValueType::Any, doc)
    }
}

fn loop_spec(kind: ControlKind, name: &str, elem: ValueType) -> (ControlKind, NodeSpec) {
    let what = match elem {
        ValueType::Any => "a list".to_string(),
        t => format!("a list of {t}, or a string `a;b;c`"),
    };
    (
        kind,
        NodeSpec::new(
            name,
            NodeKind::Decorator,
            "Pops the first element of `queue` into `value` and ticks the child, one element per tick, until the queue is empty (returns if_empty) or the child fails.",
            vec![
                PortSpec::inout("queue", ValueType::List, &format!("the queue to consume: {what}; an entry is shortened as it is consumed")),
                PortSpec::output("value", elem, "the element of this iteration"),
                status_port("if_empty", "SUCCESS", "status when the queue is (or becomes) empty: SUCCESS, FAILURE or SKIPPED"),
            ],
        ),
    )
}

fn switch_spec(cases: u8) -> (ControlKind, NodeSpec) {
    let mut ports =
        vec![PortSpec::input("variable", ValueType::Any, "the value to match").optional()];
    for i in 1..=cases {
        ports.push(
            PortSpec::input(
                &format!("case_{i}"),
                ValueType::Any,
                "a value to match; its child is child #i",
            )
            .optional(),
        );
    }
    (
        ControlKind::Switch(cases),
        NodeSpec::new(
            &format!("Switch{cases}"),
            NodeKind::Control,
            &format!("{cases} cases and a default: ticks the child of the first case_i equal to `variable` (as text, as a number, or as an enum), else the last child; halts a RUNNING child that no longer matches."),
            ports,
        ),
    )
}

fn control_specs() -> Vec<(ControlKind, NodeSpec)> {
    use ControlKind as K;
    use NodeKind::{Control, Decorator};
    let c = |k, name, kind, doc, ports| (k, NodeSpec::new(name, kind, doc, ports));
    let mut v = vec![
        c(K::Sequence, "Sequence", Control, "Ticks children in order; resumes a RUNNING child; fails on the first failure; skips over SKIPPED children.", vec![]),
        c(K::AsyncSequence, "AsyncSequence", Control, "Like Sequence, but returns RUNNING (asking for an immediate re-tick) after each child that succeeds at once, so reactive nodes above re-check in between.", vec![]),
        c(K::SequenceWithMemory, "SequenceWithMemory", Control, "Like Sequence, but after a failure it resumes at the failed child instead of the first; returns RUNNING (asking for an immediate re-tick) between children that succeed at once.", vec![]),
        c(K::ReactiveSequence, "ReactiveSequence", Control, "Re-ticks every child from the first each tick; halts a RUNNING child when an earlier one fails.", vec![]),
        c(K::Fallback, "Fallback", Control, "Ticks children in order until one succeeds; resumes a RUNNING child; skips over SKIPPED children.", vec![]),
        c(K::AsyncFallback, "AsyncFallback", Control, "Like Fallback, but returns RUNNING (asking for an immediate re-tick) after each child that fails at once.", vec![]),
        c(K::ReactiveFallback, "ReactiveFallback", Control, "Re-ticks every child from the first each tick; halts a RUNNING child when an earlier one succeeds.", vec![]),
        c(
            K::Parallel,
            "Parallel",
            Control,
            "Ticks all children each tick; succeeds when success_count succeed, fails when failure_count fail (negative counts are relative to the number of children: -1 all, -2 all but one), halting the rest.",
            vec![int_port("success_count", -1, "children that must succeed (-1: all)"), int_port("failure_count", 1, "children whose failure fails the node (-1: all)")],
        ),
        c(
            K::ParallelAll,
            "ParallelAll",
            Control,
            "Ticks all children until every one has finished; then fails if at least max_failures failed (negative: relative to the number of children), else succeeds.",
            vec![int_port("max_failures", 1, "failures that make the node fail (-1: all)")],
        ),
        c(K::IfThenElse, "IfThenElse", Control, "2 or 3 children: if the first succeeds tick the second, else the third (or fail). The condition is not re-checked while a branch runs.", vec![]),
        c(K::WhileDoElse, "WhileDoElse", Control, "2 or 3 children: the condition is ticked every tick; the branch that no longer applies is halted.", vec![]),
        c(
            K::TryCatch,
            "TryCatch",
            Control,
            "At least 2 children: ticks all but the last as a Sequence; if one fails, ticks the last (the catch) to completion and fails.",
            vec![PortSpec::input("catch_on_halt", ValueType::Bool, "also tick the catch child when halted while trying").with_default(Value::Bool(false))],
        ),
        c(K::Inverter, "Inverter", Decorator, "SUCCESS becomes FAILURE and vice versa; RUNNING and SKIPPED pass through.", vec![]),
        c(K::ForceSuccess, "ForceSuccess", Decorator, "Returns SUCCESS once the child finishes, whatever it returned.", vec![]),
        c(K::ForceFailure, "ForceFailure", Decorator, "Returns FAILURE once the child finishes, whatever it returned.", vec![]),
        c(K::RetryUntilSuccessful, "RetryUntilSuccessful", Decorator, "Re-ticks a failing child up to num_attempts times in all (-1: forever; 0: fails without ticking); between attempts it returns RUNNING and asks for an immediate re-tick.", vec![PortSpec::input("num_attempts", ValueType::Int, "attempts in all, -1 for no limit")]),
        c(K::Repeat, "Repeat", Decorator, "Ticks a succeeding child num_cycles times (-1: forever; 0: succeeds without ticking); fails as soon as the child fails; between cycles it returns RUNNING and asks for an immediate re-tick.", vec![PortSpec::input("num_cycles", ValueType::Int, "repetitions, -1 for no limit")]),
        c(K::KeepRunningUntilFailure, "KeepRunningUntilFailure", Decorator, "Restarts the child each time it succeeds and returns RUNNING; fails when it fails.", vec![]),
        c(K::Timeout, "Timeout", Decorator, "Halts the child and fails if it is still RUNNING msec after it started (0: no limit).", vec![PortSpec::input("msec", ValueType::Int, "time limit in milliseconds")]),
        c(K::Delay, "Delay", Decorator, "Waits delay_msec (returning RUNNING) before ticking the child.", vec![PortSpec::input("delay_msec", ValueType::Int, "delay in milliseconds")]),
        c(K::RunOnce, "RunOnce", Decorator, "Ticks the child until it first finishes; afterwards returns SKIPPED (then_skip) or the child's first result.", vec![PortSpec::input("then_skip", ValueType::Bool, "after the first run, return SKIPPED instead of the stored result").with_default(Value::Bool(true))]),
        c(
            K::Precondition,
            "Precondition",
            Decorator,
            "Ticks the child if the script `if` is true (checked when the child is not RUNNING), else returns `else`.",
            vec![
                PortSpec::input("if", ValueType::String, "a boolean script"),
                status_port("else", "FAILURE", "status when the condition is false: SUCCESS, FAILURE or SKIPPED"),
            ],
        ),
        c(K::SkipUnlessUpdated, "SkipUnlessUpdated", Decorator, "Ticks the child only if `entry` was written since the last time it looked; else SKIPPED.", vec![entry_port("the entry to watch, `name` or `{name}`")]),
        c(K::WaitValueUpdate, "WaitValueUpdate", Decorator, "Ticks the child only if `entry` was written since the last time it looked; else RUNNING.", vec![entry_port("the entry to watch, `name` or `{name}`")]),
        loop_spec(K::Loop(ValueType::Any), "Loop", ValueType::Any),
        loop_spec(K::Loop(ValueType::Int), "LoopInt", ValueType::Int),
        loop_spec(K::Loop(ValueType::Float), "LoopDouble", ValueType::Float),
        loop_spec(K::Loop(ValueType::String), "LoopString", ValueType::String),
        loop_spec(K::Loop(ValueType::Bool), "LoopBool", ValueType::Bool),
        c(
            K::SubTree,
            "SubTree",
            Decorator,
            "Runs another tree of the file in its own blackboard scope. Every other port remaps an entry of the subtree: `inner: \"{outer}\"` or a literal.",
            vec![
                PortSpec::input("tree", ValueType::String, "name of the tree to run"),
                PortSpec::input("_autoremap", ValueType::Bool, "entries not remapped explicitly share the parent's entry of the same name").with_default(Value::Bool(false)),
            ],
        ),
    ];
    v.extend((2..=6).map(switch_spec));
    v
}
