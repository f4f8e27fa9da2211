//! The script leaves: `Script` runs its code and succeeds, `ScriptCondition` succeeds
//! when its code is true. A script that fails while running (an entry not written yet,
//! a value that does not fit its entry) makes the node fail with the reason; BT.CPP
//! throws out of the tick instead.

use super::Program;
use crate::node::{Node, TickCtx};
use crate::node::{NodeKind, NodeSpec, PortSpec};
use crate::status::Status;
use crate::value::ValueType;

pub(crate) struct ScriptNode {
    pub program: Program,
}

impl Node for ScriptNode {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match self.program.run(&mut ctx.env.bb) {
            Ok(_) => Status::Success,
            Err(e) => ctx.fail(self.program.context(e)),
        }
    }
}

pub(crate) struct ScriptCondition {
    pub program: Program,
}

impl Node for ScriptCondition {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match self.program.test(&mut ctx.env.bb) {
            Ok(true) => Status::Success,
            Ok(false) => Status::Failure,
            Err(e) => ctx.fail(self.program.context(e)),
        }
    }
}

/// The node types whose ports are scripts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScriptKind {
    Script,
    ScriptCondition,
}

pub(crate) fn specs() -> Vec<(ScriptKind, NodeSpec)> {
    let code = |doc| vec![PortSpec::input("code", ValueType::String, doc)];
    vec![
        (
            ScriptKind::Script,
            NodeSpec::new(
                "Script",
                NodeKind::Action,
                "Runs a script (BT.CPP's language: `a := 1; b += a * 2`) and succeeds.",
                code("the script, checked when the tree loads"),
            ),
        ),
        (
            ScriptKind::ScriptCondition,
            NodeSpec::new(
                "ScriptCondition",
                NodeKind::Condition,
                "Succeeds when its script is true, fails when it is false.",
                code("a script whose last statement is true or false"),
            ),
        ),
    ]
}
