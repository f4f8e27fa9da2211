//! Reading scripts while a tree compiles (a child module of `compile`, kept with the
//! scripting code): names are resolved where the script is written, and every script
//! is checked once the whole tree is built, when each entry's type is final.

use std::collections::HashMap;
use std::sync::{Arc, OnceLock};

use super::{Compiler, Scope, ScriptPort, SlotDef};
use crate::blackboard::{Binding, SlotId};
use crate::diag::Pos;
use crate::format::yaml::{Yaml, YamlKind};
use crate::node::{Condition, HookCtx, NodeHooks, NodeSpec, Pre};
use crate::registry::Scripting;
use crate::script::nodes::{ScriptCondition, ScriptKind, ScriptNode};
use crate::script::{self, parser, span, Entry, Parsed, Program, Types};
use crate::status::Status;
use crate::tree::Body;
use crate::value::ValueType;

/// Where a checked script goes.
pub(super) enum Target {
    Leaf(u32, ScriptKind),
    /// A condition port or Precondition's `if`: the hook holds the other end.
    Cell(Arc<OnceLock<Program>>),
}

pub(super) struct Pending {
    target: Target,
    parsed: Parsed,
    source: String,
    /// Where the YAML string holding the script starts.
    at: Pos,
}

struct SlotTypes<'a>(&'a [SlotDef]);

impl Types for SlotTypes<'_> {
    fn ty(&self, s: SlotId) -> ValueType {
        self.0[s as usize].info.ty
    }
    fn named_by_port(&self, s: SlotId) -> bool {
        self.0[s as usize].from_port
    }
}

impl Compiler<'_, '_> {
    /// `Script` / `ScriptCondition`: reads the `code` port; the node body is filled in by
    /// [`Self::finish_scripts`].
    pub(super) fn script_leaf(
        &mut self,
        kind: ScriptKind,
        id: u32,
        spec: &NodeSpec,
        ports: &[(&str, Pos, &Yaml)],
        node_pos: Pos,
    ) -> Option<()> {
        let Some((_, _, v)) = ports.iter().find(|(n, _, _)| *n == "code") else {
            self.src.error(
                node_pos,
                format!("{} is missing required port `code`", spec.name),
            );
            return None;
        };
        let (parsed, source) = self.read_script(v, &format!("port `code` of {}", spec.name))?;
        self.scripts.push(Pending {
            target: Target::Leaf(id, kind),
            parsed,
            source,
            at: v.pos,
        });
        Some(())
    }

    /// Parses the script in `v` and resolves its names in the current scope.
    pub(super) fn read_script(&mut self, v: &Yaml, what: &str) -> Option<(Parsed, String)> {
        let source = match &v.kind {
            YamlKind::Str(s) => s.clone(),
            // `_skipIf: true` is a script too: YAML read it as a bool or number.
            YamlKind::Bool(b) => b.to_string(),
            YamlKind::Int(i) => i.to_string(),
            YamlKind::Float(x) => x.to_string(),
            _ => {
                self.src.error(
                    v.pos,
                    format!(
                        "{what} is a script, written as a string, not {}",
                        v.describe()
                    ),
                );
                return None;
            }
        };
        if super::entry_key(v, "").is_some() {
            self.src.error(
                v.pos,
                format!("{what} is a script written in the tree, not an entry: scripts are checked when the tree loads"),
            );
            return None;
        }
        let stmts = match parser::parse(&source) {
            Ok(s) => s,
            Err(e) => {
                let at = self.script_pos(v.pos, &source, e.span.start as usize);
                self.src.error(at, format!("in {what}: {}", e.message));
                return None;
            }
        };
        let enums = self.reg.enums().clone();
        let mut slots = HashMap::new();
        for name in script::entry_names(&stmts, &enums) {
            let entry = match self.resolve_name(&name, v.pos) {
                Binding::Slot(s) => Entry::Slot(s),
                Binding::Literal(l) => Entry::Literal(l),
                // The scope already reported why the name is unusable (`@` alone, say).
                Binding::Unbound => return None,
            };
            slots.insert(name, entry);
        }
        Some((
            Parsed {
                stmts,
                slots,
                enums,
            },
            source,
        ))
    }

    fn script_pos(&self, at: Pos, source: &str, offset: usize) -> Pos {
        match self.src.text(at.file) {
            Some(text) => span::locate(&text, at, source, offset),
            None => at,
        }
    }

    /// Gives `:=` targets their types (repeating while one script's result types
    /// another's entry), then checks every script and installs it.
    pub(super) fn finish_scripts(&mut self) {
        for _ in 0..=self.slots.len() {
            let mut changed = false;
            for p in &self.scripts {
                for (s, ty) in script::infer(&p.parsed, &SlotTypes(&self.slots)) {
                    let slot = &mut self.slots[s as usize];
                    if slot.info.ty == ValueType::Any {
                        slot.info.ty = ty;
                        slot.typed_at = Some(p.at);
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let pending = std::mem::take(&mut self.scripts);
        for p in pending {
            match script::check(&p.parsed, &SlotTypes(&self.slots), &p.source) {
                Ok(program) => self.install(p.target, program),
                Err(errors) => {
                    for e in errors {
                        let at = self.script_pos(p.at, &p.source, e.span.start as usize);
                        self.src.error(at, e.message);
                    }
                }
            }
        }
    }

    fn install(&mut self, target: Target, program: Program) {
        let leaf = |kind, program| -> Body {
            match kind {
                ScriptKind::Script => Body::Leaf(Box::new(ScriptNode { program })),
                ScriptKind::ScriptCondition => Body::Leaf(Box::new(ScriptCondition { program })),
            }
        };
        match target {
            Target::Leaf(id, kind) => {
                // A script node with condition ports keeps its body beside its hooks.
                let at = match self.nodes[id as usize].body {
                    Body::Hooked(ix) => {
                        &mut self.hooked[ix as usize]
                            .as_mut()
                            .expect("hooks are in place while compiling")
                            .body
                    }
                    _ => &mut self.nodes[id as usize].body,
                };
                *at = leaf(kind, program);
            }
            Target::Cell(cell) => {
                let _ = cell.set(program);
            }
        }
    }
}

/// The scripting language the registry installs: BT.CPP's, from `crate::script`.
pub(crate) struct Language;

impl Compiler<'_, '_> {
    /// Reads one script for a hook; the program arrives in the cell once checked.
    fn hook_script(&mut self, port: &ScriptPort<'_>) -> Option<Arc<OnceLock<Program>>> {
        let (parsed, source) = self.read_script(port.value, &format!("`{}`", port.name))?;
        let cell = Arc::new(OnceLock::new());
        self.scripts.push(Pending {
            target: Target::Cell(cell.clone()),
            parsed,
            source,
            at: port.value.pos,
        });
        Some(cell)
    }
}

impl Scripting for Language {
    fn conditions(
        &self,
        scope: &mut Scope<'_, '_, '_>,
        ports: &[ScriptPort<'_>],
    ) -> Option<Box<dyn NodeHooks>> {
        let mut h = ScriptHooks::default();
        let mut ok = true;
        for p in ports {
            let Some(cell) = scope.c.hook_script(p) else {
                ok = false;
                continue;
            };
            let at = match p.name {
                "_failureIf" => &mut h.failure_if,
                "_successIf" => &mut h.success_if,
                "_skipIf" => &mut h.skip_if,
                "_while" => &mut h.while_true,
                "_onSuccess" => &mut h.on_success,
                "_onFailure" => &mut h.on_failure,
                "_onHalted" => &mut h.on_halted,
                "_post" => &mut h.post,
                other => unreachable!("`{other}` is not a condition port"),
            };
            *at = Some(Hook(cell));
        }
        ok.then(|| Box::new(h) as Box<dyn NodeHooks>)
    }

    fn condition(
        &self,
        scope: &mut Scope<'_, '_, '_>,
        port: &ScriptPort<'_>,
    ) -> Option<Box<dyn Condition>> {
        let cell = scope.c.hook_script(port)?;
        Some(Box::new(Hook(cell)))
    }
}

/// One compiled script of a hook.
struct Hook(Arc<OnceLock<Program>>);

impl Hook {
    fn program(&self) -> &Program {
        self.0
            .get()
            .expect("a tree is built only once its scripts are checked")
    }

    fn test(&self, ctx: &mut HookCtx<'_>) -> Result<bool, String> {
        let p = self.program();
        p.test(ctx.blackboard_mut()).map_err(|e| p.context(e))
    }

    /// Runs a post-condition: a failure cannot change the node's status, so it is
    /// reported as the node's failure reason.
    fn run(&self, ctx: &mut HookCtx<'_>) {
        let p = self.program();
        if let Err(e) = p.run(ctx.blackboard_mut()) {
            ctx.fail(p.context(e));
        }
    }
}

impl Condition for Hook {
    fn eval(&mut self, ctx: &mut HookCtx<'_>) -> Result<bool, String> {
        self.test(ctx)
    }
}

/// BehaviorTree.CPP's pre- and post-condition ports of one node (`executeTick`,
/// `checkPreConditions`, `checkPostConditions`, `haltNode`).
#[derive(Default)]
struct ScriptHooks {
    failure_if: Option<Hook>,
    success_if: Option<Hook>,
    skip_if: Option<Hook>,
    while_true: Option<Hook>,
    on_success: Option<Hook>,
    on_failure: Option<Hook>,
    on_halted: Option<Hook>,
    post: Option<Hook>,
}

impl NodeHooks for ScriptHooks {
    fn pre(&mut self, ctx: &mut HookCtx<'_>, running: bool) -> Pre {
        // A script that cannot run fails the node (BT.CPP throws out of the tick).
        let check = |h: &Option<Hook>, ctx: &mut HookCtx<'_>| match h {
            Some(h) => h.test(ctx).map(Some),
            None => Ok(None),
        };
        let outcome = (|| -> Result<Pre, String> {
            if running {
                // Only `_while` is checked while the node runs; false halts it.
                return Ok(match check(&self.while_true, ctx)? {
                    Some(false) => Pre::Return(Status::Skipped),
                    _ => Pre::Tick,
                });
            }
            // In BT.CPP's order: _failureIf, _successIf, _skipIf, _while.
            if check(&self.failure_if, ctx)? == Some(true) {
                return Ok(Pre::Return(Status::Failure));
            }
            if check(&self.success_if, ctx)? == Some(true) {
                return Ok(Pre::Return(Status::Success));
            }
            if check(&self.skip_if, ctx)? == Some(true) {
                return Ok(Pre::Return(Status::Skipped));
            }
            if check(&self.while_true, ctx)? == Some(false) {
                return Ok(Pre::Return(Status::Skipped));
            }
            Ok(Pre::Tick)
        })();
        outcome.unwrap_or_else(|e| {
            ctx.fail(e);
            Pre::Return(Status::Failure)
        })
    }

    fn post(&mut self, ctx: &mut HookCtx<'_>, status: Status) {
        let first = match status {
            Status::Success => &self.on_success,
            Status::Failure => &self.on_failure,
            _ => &None,
        };
        if let Some(h) = first {
            h.run(ctx);
        }
        if let Some(h) = &self.post {
            h.run(ctx);
        }
    }

    fn halted(&mut self, ctx: &mut HookCtx<'_>) {
        if let Some(h) = &self.on_halted {
            h.run(ctx);
        }
    }

    fn may_skip(&self) -> bool {
        self.skip_if.is_some() || self.while_true.is_some()
    }
}
