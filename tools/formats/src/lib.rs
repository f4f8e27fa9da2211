//! # tines-formats
//!
//! The formats other behaviour-tree tools speak, for tines trees:
//!
//! - [`schema`]: a JSON Schema of the tree format generated from a [`Registry`] (built-in
//!   nodes and every loaded plugin's), for editors that use yaml-language-server.
//! - [`xml_in`] and [`xml_out`]: BehaviorTree.CPP v4 XML (`BTCPP_format="4"`) to tines YAML
//!   and back, so a lab's existing trees run in tines and tines trees open in Groot2.
//! - [`groot`]: the `TreeNodesModel` XML that Groot2 reads as a node palette.
//!
//! The mapping between the two tree formats, and what does not map, is documented in
//! `docs/format.md` ("BehaviorTree.CPP XML").

pub mod groot;
pub mod schema;
pub mod xml_in;
pub mod xml_out;

use tines_engine::format::yaml::{Yaml, YamlKind};
use tines_engine::{NodeKind, PortDir, Registry, Value, ValueType};

/// The node types BehaviorTree.CPP 4.10's factory registers itself (`bt_factory.cpp`):
/// Groot2 knows them, so a palette or an exported tree need not describe them.
pub const BTCPP_BUILTINS: &[&str] = &[
    "Fallback",
    "AsyncFallback",
    "Sequence",
    "AsyncSequence",
    "SequenceWithMemory",
    "Parallel",
    "ParallelAll",
    "ReactiveSequence",
    "ReactiveFallback",
    "IfThenElse",
    "WhileDoElse",
    "TryCatch",
    "Inverter",
    "RetryUntilSuccessful",
    "KeepRunningUntilFailure",
    "Repeat",
    "Timeout",
    "Delay",
    "RunOnce",
    "ForceSuccess",
    "ForceFailure",
    "AlwaysSuccess",
    "AlwaysFailure",
    "Script",
    "ScriptCondition",
    "SetBlackboard",
    "Sleep",
    "UnsetBlackboard",
    "SubTree",
    "Precondition",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "LoopInt",
    "LoopBool",
    "LoopDouble",
    "LoopString",
    "WasEntryUpdated",
    "SkipUnlessUpdated",
    "WaitValueUpdate",
];

/// The C++ type BehaviorTree.CPP would give a port of this type, as Groot2 shows it.
pub(crate) fn cpp_type(t: ValueType) -> &'static str {
    match t {
        ValueType::Bool => "bool",
        ValueType::Int => "int",
        ValueType::Float => "double",
        ValueType::String => "std::string",
        ValueType::Pose => "tines::Pose",
        ValueType::Tensor => "tines::Tensor",
        ValueType::List => "std::vector<std::string>",
        ValueType::Any => "BT::Any",
    }
}

/// BehaviorTree.CPP's element name for a node kind (`<Action ID=...>` in a palette).
pub(crate) fn kind_element(kind: NodeKind, is_subtree: bool) -> &'static str {
    if is_subtree {
        return "SubTree";
    }
    match kind {
        NodeKind::Action => "Action",
        NodeKind::Condition => "Condition",
        NodeKind::Decorator => "Decorator",
        NodeKind::Control => "Control",
    }
}

pub(crate) fn port_element(dir: PortDir) -> &'static str {
    match dir {
        PortDir::Input => "input_port",
        PortDir::Output => "output_port",
        PortDir::InOut => "inout_port",
    }
}

/// A value as BehaviorTree.CPP writes it in an attribute: numbers and bools plainly,
/// vectors (poses, lists) with `;` between elements.
pub(crate) fn bt_string(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(x) => float_text(*x),
        Value::String(s) => s.to_string(),
        Value::Pose(p) => {
            let t = p.translation.vector;
            let q = p.rotation.quaternion();
            [t.x, t.y, t.z, q.i, q.j, q.k, q.w]
                .iter()
                .map(|x| float_text(*x))
                .collect::<Vec<_>>()
                .join(";")
        }
        Value::Tensor(_) => String::new(),
        Value::List(items) => items.iter().map(bt_string).collect::<Vec<_>>().join(";"),
    }
}

/// A float that reads back as a float (`3.0`, not `3`).
pub(crate) fn float_text(x: f64) -> String {
    let s = x.to_string();
    if x.is_finite() && !s.contains(['.', 'e', 'E']) {
        format!("{s}.0")
    } else {
        s
    }
}

/// A value as JSON, for a schema's `default`.
pub(crate) fn value_json(v: &Value) -> Option<serde_json::Value> {
    use serde_json::json;
    Some(match v {
        Value::Bool(b) => json!(b),
        Value::Int(i) => json!(i),
        Value::Float(x) => json!(x),
        Value::String(s) => json!(s.as_ref()),
        Value::Pose(_) | Value::List(_) => json!(bt_string(v).split(';').collect::<Vec<_>>()),
        Value::Tensor(_) => return None,
    })
}

/// A parsed YAML value as JSON: what a JSON Schema validator checks a tree file against
/// (yaml-language-server does the same conversion).
pub fn yaml_to_json(y: &Yaml) -> serde_json::Value {
    use serde_json::Value as J;
    match &y.kind {
        YamlKind::Null => J::Null,
        YamlKind::Bool(b) => J::Bool(*b),
        YamlKind::Int(i) => J::from(*i),
        YamlKind::Float(x) => serde_json::Number::from_f64(*x).map_or(J::Null, J::Number),
        YamlKind::Str(s) => J::String(s.clone()),
        YamlKind::Seq(items) => J::Array(items.iter().map(yaml_to_json).collect()),
        YamlKind::Map(entries) => J::Object(
            entries
                .iter()
                .map(|(k, v)| (k.name.clone(), yaml_to_json(v)))
                .collect(),
        ),
    }
}

/// Whether a registered type is the SubTree node (its ports are remaps, not declared).
pub(crate) fn is_subtree(reg: &Registry, name: &str) -> bool {
    name == "SubTree" && reg.get(name).is_some_and(|r| r.origin == "built-in")
}
