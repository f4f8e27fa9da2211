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
//! ints, reals, `true`/`false`, and enum names registered with the [`Enums`] table.

pub(crate) mod check;
pub(crate) mod eval;
pub(crate) mod lexer;
pub(crate) mod nodes;
pub(crate) mod parser;
pub(crate) mod span;

use std::collections::HashMap;
use std::sync::Arc;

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

/// Enum names scripts (and int ports) may use, each with its integer value, as
/// BT.CPP's `registerScriptingEnum`. Plugins add theirs through the [`crate::Registry`].
#[derive(Clone, Debug, Default)]
pub struct Enums {
    values: HashMap<String, (i64, String)>,
}

impl Enums {
    /// Adds `name = value`, declared by `origin` (for messages). A name already taken
    /// with another value is refused; the same value again is accepted.
    pub fn insert(&mut self, name: &str, value: i64, origin: &str) -> Result<(), String> {
        if !valid_enum_name(name) {
            return Err(format!(
                "enum name `{name}` is not an identifier (letters, digits and _, not starting with a digit)"
            ));
        }
        if matches!(name, "true" | "false") {
            return Err(format!("`{name}` cannot be an enum name"));
        }
        match self.values.get(name) {
            Some((v, _)) if *v == value => Ok(()),
            Some((v, by)) => Err(format!(
                "enum `{name}` is declared twice: as {v} by {by} and as {value} by {origin}"
            )),
            None => {
                self.values
                    .insert(name.to_owned(), (value, origin.to_owned()));
                Ok(())
            }
        }
    }

    pub fn get(&self, name: &str) -> Option<i64> {
        self.values.get(name).map(|(v, _)| *v)
    }

    /// (name, value), sorted by name.
    pub fn iter(&self) -> impl Iterator<Item = (&str, i64)> {
        let mut v: Vec<(&str, i64)> = self
            .values
            .iter()
            .map(|(k, (v, _))| (k.as_str(), *v))
            .collect();
        v.sort();
        v.into_iter()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

fn valid_enum_name(name: &str) -> bool {
    let mut c = name.chars();
    matches!(c.next(), Some(f) if f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

/// A script error: where in the script text, and what.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ScriptError {
    pub span: Span,
    pub message: String,
}

/// The names a script mentions that are blackboard entries (enum names excluded), in
/// the order first written, and whether each is the target of a `:=`.
pub(crate) fn entry_names(stmts: &[parser::Ast], enums: &Enums) -> Vec<(String, bool)> {
    let mut out: Vec<(String, bool)> = Vec::new();
    fn walk(a: &parser::Ast, enums: &Enums, out: &mut Vec<(String, bool)>, creates: bool) {
        use parser::AstKind::*;
        match &a.kind {
            Lit(_) => {}
            Name(n) => {
                if enums.get(n).is_none() {
                    match out.iter_mut().find(|(m, _)| m == n) {
                        Some(e) => e.1 |= creates,
                        None => out.push((n.clone(), creates)),
                    }
                }
            }
            Unary(_, _, x) => walk(x, enums, out, false),
            Binary(_, _, l, r) => {
                walk(l, enums, out, false);
                walk(r, enums, out, false);
            }
            Compare(xs, _) => xs.iter().for_each(|x| walk(x, enums, out, false)),
            Ternary(c, t, e) => {
                walk(c, enums, out, false);
                walk(t, enums, out, false);
                walk(e, enums, out, false);
            }
            Assign(op, _, l, r) => {
                walk(l, enums, out, *op == parser::AssignOp::Create);
                walk(r, enums, out, false);
            }
        }
    }
    for s in stmts {
        walk(s, enums, &mut out, false);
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
