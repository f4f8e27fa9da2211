//! Every node type the engine knows: the control nodes it builds itself, and leaves
//! made by factories (built-ins now, plugin nodes later), each with its manifest.

use std::collections::HashMap;

use crate::builtin;
use crate::node::{NodeFactory, NodeKind, NodeSpec, PortSpec};
use crate::script::Enums;
use crate::value::{Value, ValueType};

/// Node types whose behaviour is the engine's own (compiled onto bonsai or run as
/// engine control nodes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlKind {
    Sequence,
    SequenceWithMemory,
    ReactiveSequence,
    Fallback,
    ReactiveFallback,
    Parallel,
    IfThenElse,
    WhileDoElse,
    Inverter,
    ForceSuccess,
    ForceFailure,
    RetryUntilSuccessful,
    Repeat,
    KeepRunningUntilFailure,
    Timeout,
    Delay,
    RunOnce,
    Loop,
    SubTree,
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
    enums: Enums,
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

    /// Adds an enum value scripts and int ports may use by name (BT.CPP's
    /// `registerScriptingEnum`). The same name with another value is refused.
    pub fn register_enum(&mut self, name: &str, value: i64, origin: &str) -> Result<(), String> {
        self.enums.insert(name, value, origin)
    }

    /// The enum values registered so far.
    pub fn enums(&self) -> &Enums {
        &self.enums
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

fn control_specs() -> Vec<(ControlKind, NodeSpec)> {
    use ControlKind as K;
    use NodeKind::{Control, Decorator};
    let c = |k, name, kind, doc, ports| (k, NodeSpec::new(name, kind, doc, ports));
    vec![
        c(K::Sequence, "Sequence", Control, "Ticks children in order; resumes a RUNNING child; fails on the first failure.", vec![]),
        c(K::SequenceWithMemory, "SequenceWithMemory", Control, "Like Sequence, but after a failure it resumes at the failed child instead of the first.", vec![]),
        c(K::ReactiveSequence, "ReactiveSequence", Control, "Re-ticks every child from the first each tick; halts a RUNNING child when an earlier one fails.", vec![]),
        c(K::Fallback, "Fallback", Control, "Ticks children in order until one succeeds; resumes a RUNNING child.", vec![]),
        c(K::ReactiveFallback, "ReactiveFallback", Control, "Re-ticks every child from the first each tick; halts a RUNNING child when an earlier one succeeds.", vec![]),
        c(
            K::Parallel,
            "Parallel",
            Control,
            "Ticks all children each tick; succeeds when success_count succeed, fails when failure_count fail (negative counts are relative to the number of children), halting the rest.",
            vec![int_port("success_count", -1, "children that must succeed (-1: all)"), int_port("failure_count", 1, "children whose failure fails the node")],
        ),
        c(K::IfThenElse, "IfThenElse", Control, "2 or 3 children: if the first succeeds tick the second, else the third (or fail). The condition is not re-checked while a branch runs.", vec![]),
        c(K::WhileDoElse, "WhileDoElse", Control, "2 or 3 children: the condition is ticked every tick; the branch that no longer applies is halted.", vec![]),
        c(K::Inverter, "Inverter", Decorator, "SUCCESS becomes FAILURE and vice versa.", vec![]),
        c(K::ForceSuccess, "ForceSuccess", Decorator, "Returns SUCCESS once the child finishes, whatever it returned.", vec![]),
        c(K::ForceFailure, "ForceFailure", Decorator, "Returns FAILURE once the child finishes, whatever it returned.", vec![]),
        c(K::RetryUntilSuccessful, "RetryUntilSuccessful", Decorator, "Re-ticks a failing child up to num_attempts times in all (-1: forever).", vec![PortSpec::input("num_attempts", ValueType::Int, "attempts in all, -1 for no limit")]),
        c(K::Repeat, "Repeat", Decorator, "Ticks a succeeding child num_cycles times (-1: forever); fails as soon as the child fails.", vec![PortSpec::input("num_cycles", ValueType::Int, "repetitions, -1 for no limit")]),
        c(K::KeepRunningUntilFailure, "KeepRunningUntilFailure", Decorator, "Restarts the child each time it succeeds and returns RUNNING; fails when it fails.", vec![]),
        c(K::Timeout, "Timeout", Decorator, "Halts the child and fails if it is still RUNNING msec after it started.", vec![PortSpec::input("msec", ValueType::Int, "time limit in milliseconds")]),
        c(K::Delay, "Delay", Decorator, "Waits delay_msec (returning RUNNING) before ticking the child.", vec![PortSpec::input("delay_msec", ValueType::Int, "delay in milliseconds")]),
        c(K::RunOnce, "RunOnce", Decorator, "Ticks the child until it first finishes; afterwards returns SUCCESS (then_skip) or the child's first result.", vec![PortSpec::input("then_skip", ValueType::Bool, "after the first run, return SUCCESS instead of the stored result").with_default(Value::Bool(true))]),
        c(
            K::Loop,
            "Loop",
            Decorator,
            "Pops the first element of `queue` into `value` and ticks the child, once per iteration, until the queue is empty (returns if_empty) or the child fails.",
            vec![
                PortSpec::inout("queue", ValueType::List, "the list to consume; an entry is shortened as it is consumed"),
                PortSpec::output("value", ValueType::Any, "the element of this iteration"),
                PortSpec::input("if_empty", ValueType::String, "status when the queue is (or becomes) empty: SUCCESS or FAILURE").with_default(Value::string("SUCCESS")),
            ],
        ),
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
    ]
}
