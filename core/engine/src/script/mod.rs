//! BehaviorTree.CPP's scripting language: `Script`, `ScriptCondition`, `Precondition`
//! and the `_skipIf` / `_onSuccess` / ... conditions on every node.
//!
//! A script is parsed and type-checked when the tree loads: names are resolved to
//! blackboard slots in the scope of the node that wrote them (SubTree remapping
//! included), types are checked against the typed blackboard, and every problem is
//! reported at the line and column of the offending token inside the tree file. What
//! is left to the tick is a small tree of [`eval::Code`] over slot indices, which does
//! not allocate for numeric scripts.
//!
//! The language is BT.CPP 4.10's (see `docs/format.md`, "Scripts"): `:=` creates an
//! entry, `=` assigns an existing one, `+= -= *= /=`, arithmetic, `..` concatenation,
//! comparisons (chainable), `&& || !`, bitwise `& | ^ ~`, `? :`, single-quoted strings,
//! ints, reals, `true`/`false`, and enum names registered with
//! [`crate::Registry::register_enum`].

pub(crate) mod check;
pub(crate) mod eval;
pub(crate) mod fast;
pub(crate) mod lexer;
pub(crate) mod nodes;
pub(crate) mod parser;
pub(crate) mod span;

use std::collections::HashMap;
use std::sync::Arc;

pub use crate::registry::Enums;

pub(crate) use check::{check, infer, Types};
pub(crate) use eval::Program;

/// A byte range inside a script's text.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Span {
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub(crate) fn to(self, other: Span) -> Span {
        Span {
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
}

/// A script error: where in the script text, and what.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ScriptError {
    pub span: Span,
    pub message: String,
}

/// The names a script mentions that are blackboard entries (enum names excluded), in
/// the order first written.
pub(crate) fn entry_names(stmts: &[parser::Ast], enums: &Enums) -> Vec<String> {
    fn walk(a: &parser::Ast, enums: &Enums, out: &mut Vec<String>) {
        use parser::AstKind::*;
        match &a.kind {
            Lit(_) => {}
            Name(n) => {
                if enums.get(n).is_none() && !out.contains(n) {
                    out.push(n.clone());
                }
            }
            Unary(_, _, x) => walk(x, enums, out),
            Binary(_, _, l, r) | Assign(_, _, l, r) => {
                walk(l, enums, out);
                walk(r, enums, out);
            }
            Compare(xs, _) => xs.iter().for_each(|x| walk(x, enums, out)),
            Ternary(c, t, e) => {
                walk(c, enums, out);
                walk(t, enums, out);
                walk(e, enums, out);
            }
        }
    }
    let mut out = Vec::new();
    for s in stmts {
        walk(s, enums, &mut out);
    }
    out
}

/// What a name in a script stands for.
#[derive(Clone, Debug)]
pub(crate) enum Entry {
    Slot(crate::blackboard::SlotId),
    /// A SubTree remapped the name to a literal.
    Literal(crate::value::Value),
}

/// A parsed script waiting for the whole tree to be compiled (so that every entry's
/// type is known) before it is checked.
pub(crate) struct Parsed {
    pub stmts: Vec<parser::Ast>,
    /// Entry name → what it is, resolved in the scope of the node that wrote the script.
    pub slots: HashMap<String, Entry>,
    pub enums: Arc<Enums>,
}
