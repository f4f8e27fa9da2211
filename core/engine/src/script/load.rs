//! Reading scripts while a tree compiles (a child module of `compile`, kept with the
//! scripting code): names are resolved where the script is written, and every script
//! is checked once the whole tree is built, when each entry's type is final.

use std::collections::HashMap;
use std::sync::Arc;

use super::{Compiler, SlotDef};
use crate::blackboard::{Binding, SlotId};
use crate::diag::Pos;
use crate::format::yaml::{Yaml, YamlKind};
use crate::node::NodeSpec;
use crate::script::nodes::{ScriptCondition, ScriptKind, ScriptNode};
use crate::script::{self, parser, span, Entry, Parsed, Program, Types};
use crate::tree::Body;
use crate::value::{Value, ValueType};

/// Where a checked script goes.
pub(super) enum Target {
    Leaf(u32, ScriptKind),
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
    fn declared(&self, s: SlotId) -> bool {
        let d = &self.0[s as usize];
        d.from_port || d.script_creates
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
        let enums = Arc::new(self.reg.enums().clone());
        let mut slots = HashMap::new();
        for (name, creates) in script::entry_names(&stmts, &enums) {
            let entry = match self.resolve_name(&name, v.pos) {
                Binding::Slot(s) => {
                    self.slots[s as usize].script_creates |= creates;
                    Entry::Slot(s)
                }
                Binding::Literal(l) => Entry::Literal(l),
                Binding::Unbound => continue,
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
        match target {
            Target::Leaf(id, ScriptKind::Script) => {
                self.nodes[id as usize].body = Body::Leaf(Box::new(ScriptNode { program }))
            }
            Target::Leaf(id, ScriptKind::ScriptCondition) => {
                self.nodes[id as usize].body = Body::Leaf(Box::new(ScriptCondition { program }))
            }
        }
    }

    /// An enum name written where a number is expected (`color: Blue` on an int port).
    pub(super) fn enum_literal(&self, v: &Yaml, ty: ValueType) -> Option<Value> {
        let n = self.reg.enums().get(v.as_str()?.trim())?;
        match ty {
            ValueType::Int => Some(Value::Int(n)),
            ValueType::Float => Some(Value::Float(n as f64)),
            _ => None,
        }
    }
}
