//! What the conformance cases share: a tree loaded with the test leaves, a clock, the
//! three ways BehaviorTree.CPP ticks a tree, and a tiny stand-in for the scripting
//! language so that the engine's side of the condition ports (`_skipIf`, `_while`,
//! `_onSuccess`, ...) is tested here; the real language is tested with the scripts.

use std::sync::Arc;
use std::time::Duration;

use tines_engine::{
    Binding, Condition, HookCtx, Node, NodeHooks, NodeInit, NodeKind, NodeSpec, PortSpec, Pos, Pre,
    Registry, Scope, ScriptPort, Scripting, SlotId, Status, TickCtx, Tree, TreeSource, Value,
    ValueType,
};
use tines_tests::Script;

pub use tines_engine::Status::{Failure, Running, Skipped, Success};

/// A loaded tree and its clock.
pub struct Bt {
    pub tree: Tree,
    /// Clock step per tick.
    pub step: Duration,
    now: Duration,
}

/// `body` is the single tree `t`, or a whole file when it starts with `main:` or
/// `trees:`.
pub fn bt(body: &str) -> (Bt, Arc<Script>) {
    let s = Script::new();
    let tree = match load(body, &s) {
        Ok(t) => t,
        Err(e) => panic!("tree did not load:\n{e}\n---\n{}", file_text(body)),
    };
    (
        Bt {
            tree,
            step: Duration::from_millis(10),
            now: Duration::ZERO,
        },
        s,
    )
}

/// The load error's text (panics if the tree loads).
pub fn refused(body: &str) -> String {
    let s = Script::new();
    match load(body, &s) {
        Ok(_) => panic!("tree loaded but should not:\n{}", file_text(body)),
        Err(e) => e,
    }
}

fn file_text(body: &str) -> String {
    if body.starts_with("main:") || body.starts_with("trees:") {
        body.to_string()
    } else {
        let indented: String = body.lines().map(|l| format!("    {l}\n")).collect();
        format!("trees:\n  t:\n{indented}")
    }
}

fn load(body: &str, s: &Arc<Script>) -> Result<Tree, String> {
    let p = tines_tests::write_files("conf", &[("tree.yaml", file_text(body).as_bytes())]);
    TreeSource::read(&p)
        .compile(&registry(s))
        .map(|l| l.tree)
        .map_err(|e| e.to_string())
}

impl Bt {
    /// BehaviorTree.CPP's `tickExactlyOnce`: one root tick.
    pub fn tick_exactly_once(&mut self) -> Status {
        let s = self.tree.tick(self.now);
        self.now += self.step;
        s
    }

    /// BehaviorTree.CPP's `tickOnce`: a root tick, repeated at once while a node asks for
    /// a wake-up.
    pub fn tick_once(&mut self) -> Status {
        let mut s = self.tree.tick(self.now);
        let mut again = 0;
        while s == Running && self.tree.wake_requested() {
            again += 1;
            assert!(again < 10_000, "wake-ups never stop");
            s = self.tree.tick(self.now);
        }
        self.now += self.step;
        s
    }

    /// BehaviorTree.CPP's `tickWhileRunning`: `tick_once` until the tree is done, at
    /// most `max` times.
    pub fn tick_while_running(&mut self, max: usize) -> Status {
        for _ in 0..max {
            let s = self.tick_once();
            if s != Running {
                return s;
            }
        }
        panic!("still RUNNING after {max} ticks");
    }

    pub fn get(&self, name: &str) -> Option<Value> {
        self.tree.blackboard().get_by_name(name).cloned()
    }

    pub fn int(&self, name: &str) -> Option<i64> {
        self.tree
            .blackboard()
            .get_by_name(name)
            .and_then(Value::as_int)
    }

    pub fn set(&mut self, name: &str, v: Value) {
        self.tree.blackboard_mut().set_by_name(name, v).unwrap();
    }

    pub fn halted(&self, path_end: &str) -> u64 {
        self.tree
            .node_stats()
            .filter(|(p, _, _)| p.ends_with(path_end))
            .map(|(_, _, s)| s.halted)
            .sum()
    }
}

/// The test registry of `tines_tests` plus `Increment` and the stand-in scripting.
fn registry(s: &Arc<Script>) -> Registry {
    let mut r = tines_tests::registry(s);
    r.register_leaf(
        NodeSpec::new(
            "Increment",
            NodeKind::Action,
            "adds 1 to an int entry (0 when empty)",
            vec![PortSpec::inout("entry", ValueType::Int, "the counter")],
        ),
        Arc::new(|_: &NodeInit| Ok(Box::new(Increment) as Box<dyn Node>)),
        "conformance",
    )
    .unwrap();
    r.register_enum("RED", 1).unwrap();
    r.register_enum("GREEN", 2).unwrap();
    r.set_scripting(Arc::new(Mini));
    r
}

struct Increment;

impl Node for Increment {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let n = ctx.int(0).unwrap_or(0);
        match ctx.set(0, Value::Int(n + 1)) {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

// ---- the stand-in scripting language ----------------------------------------------
//
// Expressions: `true`, `false`, `name`, `!name`, `name OP literal` (OP one of == != < <=
// > >=, literal an int, a bool or a 'string'). Statements: `name = literal` (or `:=`) and
// `name += int`, several separated by `;`. Enough for the engine's side of the condition
// ports.

#[derive(Clone)]
enum Operand {
    Const(Value),
    Entry(SlotId),
}

#[derive(Clone)]
enum Expr {
    Truth(Operand, bool),
    Cmp(Operand, String, Value),
}

fn read(op: &Operand, ctx: &HookCtx<'_>) -> Option<Value> {
    match op {
        Operand::Const(v) => Some(v.clone()),
        Operand::Entry(s) => ctx.blackboard().get(*s).cloned(),
    }
}

fn eval(e: &Expr, ctx: &HookCtx<'_>) -> bool {
    match e {
        Expr::Truth(op, want) => {
            let v = read(op, ctx);
            let truthy = match v {
                Some(Value::Bool(b)) => b,
                Some(Value::Int(i)) => i != 0,
                _ => false,
            };
            truthy == *want
        }
        Expr::Cmp(op, cmp, lit) => {
            let Some(v) = read(op, ctx) else {
                return false;
            };
            let (Some(a), Some(b)) = (num(&v), num(lit)) else {
                return false;
            };
            match cmp.as_str() {
                "==" => a == b,
                "!=" => a != b,
                "<" => a < b,
                "<=" => a <= b,
                ">" => a > b,
                _ => a >= b,
            }
        }
    }
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Bool(b) => Some(*b as i64 as f64),
        other => other.as_f64(),
    }
}

fn lit(text: &str) -> Option<Value> {
    match text {
        "true" => Some(Value::Bool(true)),
        "false" => Some(Value::Bool(false)),
        t if t.len() >= 2 && t.starts_with('\'') && t.ends_with('\'') => {
            Some(Value::string(&t[1..t.len() - 1]))
        }
        t => t.parse::<i64>().ok().map(Value::Int),
    }
}

fn operand(scope: &mut Scope<'_, '_, '_>, name: &str, pos: Pos) -> Option<Operand> {
    if let Some(v) = lit(name) {
        return Some(Operand::Const(v));
    }
    match scope.entry(name, pos) {
        Binding::Slot(s) => Some(Operand::Entry(s)),
        Binding::Literal(v) => Some(Operand::Const(v)),
        Binding::Unbound => None,
    }
}

fn parse_expr(scope: &mut Scope<'_, '_, '_>, text: &str, pos: Pos) -> Option<Expr> {
    let t = text.trim();
    for cmp in ["==", "!=", "<=", ">=", "<", ">"] {
        if let Some((l, r)) = t.split_once(cmp) {
            let Some(v) = lit(r.trim()) else {
                scope.error(pos, format!("mini: `{}` is not a literal", r.trim()));
                return None;
            };
            return Some(Expr::Cmp(operand(scope, l.trim(), pos)?, cmp.into(), v));
        }
    }
    match t.strip_prefix('!') {
        Some(name) => Some(Expr::Truth(operand(scope, name.trim(), pos)?, false)),
        None => Some(Expr::Truth(operand(scope, t, pos)?, true)),
    }
}

fn parse_assign(scope: &mut Scope<'_, '_, '_>, text: &str, pos: Pos) -> Option<Vec<Assign>> {
    let mut out = Vec::new();
    for stmt in text.split(';').map(str::trim).filter(|s| !s.is_empty()) {
        let add = stmt.contains("+=");
        let (l, r) = stmt
            .split_once("+=")
            .or_else(|| stmt.split_once(":="))
            .or_else(|| stmt.split_once('='))
            .unwrap_or((stmt, ""));
        let Some(v) = lit(r.trim()) else {
            scope.error(pos, format!("mini: cannot run `{stmt}`"));
            return None;
        };
        match scope.entry(l.trim(), pos) {
            Binding::Slot(s) => out.push((s, v, add)),
            _ => {
                scope.error(pos, format!("mini: `{}` is not an entry", l.trim()));
                return None;
            }
        }
    }
    Some(out)
}

/// Entry, value, and whether the value is added to the entry.
type Assign = (SlotId, Value, bool);

struct Mini;

#[derive(Default)]
struct MiniHooks {
    failure_if: Option<Expr>,
    success_if: Option<Expr>,
    skip_if: Option<Expr>,
    while_: Option<Expr>,
    on_success: Vec<Assign>,
    on_failure: Vec<Assign>,
    on_halted: Vec<Assign>,
    post: Vec<Assign>,
}

fn run(assign: &[Assign], ctx: &mut HookCtx<'_>) {
    for (s, v, add) in assign {
        let v = match (add, ctx.blackboard().get(*s), v) {
            (true, Some(Value::Int(old)), Value::Int(d)) => Value::Int(old + d),
            _ => v.clone(),
        };
        ctx.blackboard_mut().set(*s, v).unwrap();
    }
}

impl NodeHooks for MiniHooks {
    fn pre(&mut self, ctx: &mut HookCtx<'_>, running: bool) -> Pre {
        // BehaviorTree.CPP's order, whatever the file's.
        if !running {
            let checks = [
                (&self.failure_if, Failure),
                (&self.success_if, Success),
                (&self.skip_if, Skipped),
            ];
            for (cond, status) in checks {
                if cond.as_ref().is_some_and(|c| eval(c, ctx)) {
                    return Pre::Return(status);
                }
            }
        }
        match &self.while_ {
            Some(c) if !eval(c, ctx) => Pre::Return(Skipped),
            _ => Pre::Tick,
        }
    }

    fn post(&mut self, ctx: &mut HookCtx<'_>, status: Status) {
        if status == Success {
            run(&self.on_success, ctx);
        } else {
            run(&self.on_failure, ctx);
        }
        run(&self.post, ctx);
    }

    fn halted(&mut self, ctx: &mut HookCtx<'_>) {
        run(&self.on_halted, ctx);
    }

    fn may_skip(&self) -> bool {
        self.skip_if.is_some() || self.while_.is_some()
    }
}

struct MiniCondition(Expr);

impl Condition for MiniCondition {
    fn eval(&mut self, ctx: &mut HookCtx<'_>) -> Result<bool, String> {
        Ok(eval(&self.0, ctx))
    }
}

impl Scripting for Mini {
    fn conditions(
        &self,
        scope: &mut Scope<'_, '_, '_>,
        ports: &[ScriptPort<'_>],
    ) -> Option<Box<dyn NodeHooks>> {
        let mut h = MiniHooks::default();
        for p in ports {
            let text = p.value.as_str().unwrap_or_default();
            let pos = p.value.pos;
            match p.name {
                "_failureIf" => h.failure_if = Some(parse_expr(scope, text, pos)?),
                "_successIf" => h.success_if = Some(parse_expr(scope, text, pos)?),
                "_skipIf" => h.skip_if = Some(parse_expr(scope, text, pos)?),
                "_while" => h.while_ = Some(parse_expr(scope, text, pos)?),
                "_onSuccess" => h.on_success = parse_assign(scope, text, pos)?,
                "_onFailure" => h.on_failure = parse_assign(scope, text, pos)?,
                "_onHalted" => h.on_halted = parse_assign(scope, text, pos)?,
                _ => h.post = parse_assign(scope, text, pos)?,
            }
        }
        Some(Box::new(h))
    }

    fn condition(
        &self,
        scope: &mut Scope<'_, '_, '_>,
        port: &ScriptPort<'_>,
    ) -> Option<Box<dyn Condition>> {
        let text = port.value.as_str().unwrap_or_default();
        let e = parse_expr(scope, text, port.value.pos)?;
        Some(Box::new(MiniCondition(e)))
    }
}

pub fn ev(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}
