//! Built-in leaves: the few BehaviorTree.CPP leaves that need no hardware.

use std::cmp::Ordering;
use std::sync::Arc;
use std::time::Duration;

use crate::node::{Node, NodeFactory, NodeInit, NodeKind, NodeSpec, PortSpec, TickCtx};
use crate::status::Status;
use crate::value::{Value, ValueType};

pub(crate) fn leaves() -> Vec<(NodeSpec, NodeFactory)> {
    let mut set_bb = NodeSpec::new(
        "SetBlackboard",
        NodeKind::Action,
        "Writes `value` (a literal or another entry) into the entry `output_key`.",
        vec![
            PortSpec::input("value", ValueType::Any, "what to write"),
            PortSpec {
                optional: false,
                names_entry: true,
                ..PortSpec::output(
                    "output_key",
                    ValueType::Any,
                    "the entry to write: `name` or `{name}`",
                )
            },
        ],
    );
    set_bb.output_type_from = Some((1, 0));
    vec![
        (NodeSpec::new("AlwaysSuccess", NodeKind::Action, "Returns SUCCESS.", vec![]), fixed(Status::Success)),
        (NodeSpec::new("AlwaysFailure", NodeKind::Action, "Returns FAILURE.", vec![]), fixed(Status::Failure)),
        (
            NodeSpec::new("Sleep", NodeKind::Action, "Returns RUNNING until msec have passed on the engine clock, then SUCCESS.", vec![PortSpec::input("msec", ValueType::Int, "how long to sleep")]),
            Arc::new(|_: &NodeInit| Ok(Box::new(Sleep { until: None }) as Box<dyn Node>)),
        ),
        (set_bb, Arc::new(|_: &NodeInit| Ok(Box::new(SetBlackboard) as Box<dyn Node>))),
        (
            NodeSpec::new(
                "Compare",
                NodeKind::Condition,
                "SUCCESS if `a op b` holds. Numbers compare as numbers, strings as strings; op is equal, not_equal, greater, less, greater_equal or less_equal.",
                vec![
                    PortSpec::input("a", ValueType::Any, "left operand"),
                    PortSpec::input("op", ValueType::String, "comparison").with_default(Value::string("equal")),
                    PortSpec::input("b", ValueType::Any, "right operand"),
                ],
            ),
            Arc::new(|init: &NodeInit| {
                let op = match init.literal(1) {
                    Some(v) => CompareOp::parse(v.as_str().unwrap_or_default())?,
                    None => return Err("`op` must be written in the tree, not read from the blackboard".into()),
                };
                Ok(Box::new(Compare { op }) as Box<dyn Node>)
            }),
        ),
        (
            NodeSpec::new("UnsetBlackboard", NodeKind::Action, "Empties the entry `key`, which then reads as never written; SUCCESS.", vec![PortSpec {
                names_entry: true,
                ..PortSpec::input("key", ValueType::Any, "the entry to empty: `name` or `{name}`")
            }]),
            Arc::new(|_: &NodeInit| Ok(Box::new(UnsetBlackboard) as Box<dyn Node>)),
        ),
        (
            NodeSpec::new("WasEntryUpdated", NodeKind::Condition, "SUCCESS if `entry` was written since this node last looked (the first look: if it was ever written), else FAILURE.", vec![PortSpec {
                names_entry: true,
                ..PortSpec::input("entry", ValueType::Any, "the entry to check: `name` or `{name}`")
            }]),
            Arc::new(|_: &NodeInit| Ok(Box::new(WasEntryUpdated { seen: 0 }) as Box<dyn Node>)),
        ),
        (
            NodeSpec::new("Log", NodeKind::Action, "Writes `message` (and `value`, if bound) to the trace at info level; SUCCESS.", vec![
                PortSpec::input("message", ValueType::String, "text to log"),
                PortSpec::input("value", ValueType::Any, "an entry to print beside it").optional(),
            ]),
            Arc::new(|_: &NodeInit| Ok(Box::new(Log) as Box<dyn Node>)),
        ),
    ]
}

fn fixed(status: Status) -> NodeFactory {
    Arc::new(move |_: &NodeInit| Ok(Box::new(Fixed(status)) as Box<dyn Node>))
}

struct Fixed(Status);

impl Node for Fixed {
    fn tick(&mut self, _: &mut TickCtx<'_>) -> Status {
        self.0
    }
}

struct Sleep {
    until: Option<Duration>,
}

impl Node for Sleep {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let until = match self.until {
            Some(u) => u,
            None => {
                let ms = match ctx.int(0) {
                    Ok(ms) => ms,
                    Err(e) => return ctx.fail(e),
                };
                if ms <= 0 {
                    return Status::Success;
                }
                let u = ctx.now() + Duration::from_millis(ms as u64);
                self.until = Some(u);
                return Status::Running;
            }
        };
        if ctx.now() >= until {
            self.until = None;
            Status::Success
        } else {
            Status::Running
        }
    }

    fn halt(&mut self, _: &mut TickCtx<'_>) {
        self.until = None;
    }
}

struct SetBlackboard;

impl Node for SetBlackboard {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let Some(v) = ctx.input(0).cloned() else {
            return ctx.fail("`value` reads an entry that holds nothing yet");
        };
        match ctx.set(1, v) {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

struct UnsetBlackboard;

impl Node for UnsetBlackboard {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match ctx.clear(0) {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

struct WasEntryUpdated {
    /// The entry's write count when this node last looked.
    seen: u64,
}

impl Node for WasEntryUpdated {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match ctx.writes(0) {
            Some(n) if n != self.seen => {
                self.seen = n;
                Status::Success
            }
            _ => Status::Failure,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CompareOp {
    Equal,
    NotEqual,
    Greater,
    Less,
    GreaterEqual,
    LessEqual,
}

impl CompareOp {
    fn parse(s: &str) -> Result<Self, String> {
        Ok(match s {
            "equal" | "==" => CompareOp::Equal,
            "not_equal" | "!=" => CompareOp::NotEqual,
            "greater" | ">" => CompareOp::Greater,
            "less" | "<" => CompareOp::Less,
            "greater_equal" | ">=" => CompareOp::GreaterEqual,
            "less_equal" | "<=" => CompareOp::LessEqual,
            other => return Err(format!("unknown comparison `{other}` (expected equal, not_equal, greater, less, greater_equal or less_equal)")),
        })
    }

    fn holds(self, o: Ordering) -> bool {
        match self {
            CompareOp::Equal => o == Ordering::Equal,
            CompareOp::NotEqual => o != Ordering::Equal,
            CompareOp::Greater => o == Ordering::Greater,
            CompareOp::Less => o == Ordering::Less,
            CompareOp::GreaterEqual => o != Ordering::Less,
            CompareOp::LessEqual => o != Ordering::Greater,
        }
    }
}

struct Compare {
    op: CompareOp,
}

fn order(a: &Value, b: &Value) -> Result<Ordering, String> {
    match (a, b) {
        (Value::String(x), Value::String(y)) => Ok(x.cmp(y)),
        (Value::Bool(x), Value::Bool(y)) => Ok(x.cmp(y)),
        (Value::Int(x), Value::Int(y)) => Ok(x.cmp(y)),
        _ => match (a.as_f64(), b.as_f64()) {
            (Some(x), Some(y)) => x
                .partial_cmp(&y)
                .ok_or_else(|| "cannot order NaN".to_string()),
            _ => Err(format!("cannot compare {} with {}", a.ty(), b.ty())),
        },
    }
}

impl Node for Compare {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let (Some(a), Some(b)) = (ctx.input(0), ctx.input(2)) else {
            return ctx.fail("an operand reads an entry that holds nothing yet");
        };
        match order(a, b) {
            Ok(o) if self.op.holds(o) => Status::Success,
            Ok(_) => Status::Failure,
            Err(e) => ctx.fail(e),
        }
    }
}

struct Log;

impl Node for Log {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let msg = ctx.str(0).unwrap_or("");
        match ctx.input(1) {
            Some(v) => tracing::info!(target: "tines::log", node = ctx.path(), "{msg} {v}"),
            None => tracing::info!(target: "tines::log", node = ctx.path(), "{msg}"),
        }
        Status::Success
    }
}
