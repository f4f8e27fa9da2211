//! Type-checking a parsed script against the typed blackboard, and lowering it to
//! [`Code`] over slots.
//!
//! What BT.CPP finds only when a script runs, and always would (a string minus a
//! number, a bool written into a string entry, an assignment to something that is not
//! an entry), is an error here when the tree loads. What depends on values (an entry of type `any`, a real written into an int
//! entry, a string read as a number) is checked when the script runs, as there.

use std::sync::Arc;

use super::eval::{assign_sym, binop, str_number, unop, Code, Program, V};
use super::parser::{AssignOp, Ast, AstKind, BinOp, CmpOp, Lit, UnOp};
use super::{Entry, Parsed, ScriptError, Span};
use crate::blackboard::SlotId;
use crate::value::{Value, ValueType};

/// What the checker needs to know about the entries a script names.
pub(crate) trait Types {
    fn ty(&self, slot: SlotId) -> ValueType;
    /// Whether a port or remap (not only scripts) names it: then it exists from the
    /// start, as in BT.CPP, and `=` may write it before any `:=` ran. Otherwise `=`
    /// fails until something (a `:=`, the application) has written the entry.
    fn named_by_port(&self, slot: SlotId) -> bool;
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    Int,
    Float,
    Bool,
    Str,
    /// An entry of type `any`: known when the script runs.
    Dyn,
}

impl Ty {
    fn name(self) -> &'static str {
        match self {
            Ty::Int => "an int",
            Ty::Float => "a real",
            Ty::Bool => "a bool",
            Ty::Str => "a string",
            Ty::Dyn => "a value of any type",
        }
    }

    fn numeric(self) -> bool {
        matches!(self, Ty::Int | Ty::Float | Ty::Bool | Ty::Dyn)
    }

    fn value_type(self) -> ValueType {
        match self {
            Ty::Int => ValueType::Int,
            Ty::Float => ValueType::Float,
            Ty::Bool => ValueType::Bool,
            Ty::Str => ValueType::String,
            Ty::Dyn => ValueType::Any,
        }
    }
}

struct Builder<'a> {
    parsed: &'a Parsed,
    types: &'a dyn Types,
    names: Vec<String>,
    /// `:=` targets of type `any` and the type their value has.
    learned: Vec<(SlotId, ValueType)>,
}

type B = Result<(Code, Ty), ScriptError>;

fn err(span: Span, message: String) -> ScriptError {
    ScriptError { span, message }
}

impl Builder<'_> {
    fn name_index(&mut self, n: &str) -> u16 {
        match self.names.iter().position(|m| m == n) {
            Some(i) => i as u16,
            None => {
                self.names.push(n.to_owned());
                (self.names.len() - 1) as u16
            }
        }
    }

    fn slot_ty(&self, name: &str, span: Span) -> Result<(SlotId, Ty), ScriptError> {
        let Some(entry) = self.parsed.slots.get(name) else {
            return Err(err(span, format!("`{name}` is not a usable entry name")));
        };
        let slot = match entry {
            Entry::Slot(s) => *s,
            Entry::Literal(v) => {
                return Err(err(
                    span,
                    format!("`{name}` is remapped to the literal {v} by its SubTree, so it cannot be assigned"),
                ))
            }
        };
        let ty = match self.types.ty(slot) {
            ValueType::Int => Ty::Int,
            ValueType::Float => Ty::Float,
            ValueType::Bool => Ty::Bool,
            ValueType::String => Ty::Str,
            ValueType::Any => Ty::Dyn,
            other => {
                return Err(err(
                    span,
                    format!(
                    "entry `{name}` holds a {other}; scripts work with numbers, bools and strings"
                ),
                ))
            }
        };
        Ok((slot, ty))
    }

    fn build(&mut self, a: &Ast) -> B {
        match &a.kind {
            AstKind::Lit(l) => Ok(match l {
                Lit::Int(i) => (Code::Const(V::Int(*i)), Ty::Int),
                Lit::Float(x) => (Code::Const(V::Float(*x)), Ty::Float),
                Lit::Bool(b) => (Code::Const(V::Bool(*b)), Ty::Bool),
                Lit::Str(s) => (Code::Const(V::Str(Arc::from(s.as_str()))), Ty::Str),
            }),
            AstKind::Name(n) => {
                if let Some(v) = self.parsed.enums.get(n) {
                    return Ok((Code::Const(V::Int(v)), Ty::Int));
                }
                if let Some(Entry::Literal(v)) = self.parsed.slots.get(n) {
                    return match v {
                        Value::Int(i) => Ok((Code::Const(V::Int(*i)), Ty::Int)),
                        Value::Float(x) => Ok((Code::Const(V::Float(*x)), Ty::Float)),
                        Value::Bool(b) => Ok((Code::Const(V::Bool(*b)), Ty::Bool)),
                        Value::String(s) => Ok((Code::Const(V::Str(s.clone())), Ty::Str)),
                        other => Err(err(
                            a.span,
                            format!("`{n}` is remapped to a {} literal; scripts work with numbers, bools and strings", other.ty()),
                        )),
                    };
                }
                let (slot, ty) = self.slot_ty(n, a.span)?;
                Ok((Code::Load(slot, self.name_index(n)), ty))
            }
            AstKind::Unary(op, op_span, x) => {
                let (c, t) = self.build(x)?;
                if t == Ty::Str {
                    return Err(err(
                        *op_span,
                        format!(
                            "`{}` needs a number, but its operand is a string",
                            unop(*op)
                        ),
                    ));
                }
                let ty = match (op, t) {
                    (UnOp::Not, _) => Ty::Bool,
                    (UnOp::BitNot, _) => Ty::Int,
                    (UnOp::Neg, Ty::Bool) => Ty::Int,
                    (UnOp::Neg, t) => t,
                };
                Ok((Code::Unary(*op, Box::new(c)), ty))
            }
            AstKind::Binary(op, op_span, l, r) => {
                let (lc, lt) = self.build(l)?;
                let (rc, rt) = self.build(r)?;
                let ty = binary_type(*op, lt, rt).ok_or_else(|| {
                    err(
                        *op_span,
                        format!(
                            "`{}` cannot combine {} and {}{}",
                            binop(*op),
                            lt.name(),
                            rt.name(),
                            match op {
                                BinOp::Add if lt == Ty::Str || rt == Ty::Str =>
                                    "; `..` joins a string and a number",
                                BinOp::Concat => "; `..` needs a string on one side",
                                _ => "",
                            }
                        ),
                    )
                })?;
                if matches!(op, BinOp::BitAnd | BinOp::BitOr | BinOp::BitXor) {
                    for (c, side) in [(&lc, l), (&rc, r)] {
                        if let Code::Const(V::Float(x)) = c {
                            if x.fract() != 0.0 {
                                return Err(err(
                                    side.span,
                                    format!("`{}` needs integers, not the real {x}", binop(*op)),
                                ));
                            }
                        }
                    }
                }
                Ok((Code::Binary(*op, Box::new(lc), Box::new(rc)), ty))
            }
            AstKind::Compare(xs, ops) => {
                let mut codes = Vec::with_capacity(xs.len());
                let mut tys = Vec::with_capacity(xs.len());
                for x in xs {
                    let (c, t) = self.build(x)?;
                    codes.push(c);
                    tys.push(t);
                }
                for i in 0..ops.len() {
                    let (lt, rt) = (tys[i], tys[i + 1]);
                    // A string literal met by a number must read as one.
                    for (j, other) in [(i, rt), (i + 1, lt)] {
                        if let (Code::Const(V::Str(s)), true) =
                            (&codes[j], other != Ty::Str && other != Ty::Dyn)
                        {
                            if str_number(s, &self.parsed.enums).is_none() {
                                return Err(err(
                                    xs[j].span,
                                    format!("cannot compare the string '{s}' with {}: it is not a number, true/false or a known enum name", other.name()),
                                ));
                            }
                        }
                    }
                }
                if let Some(c) = compare_entry(&codes, &tys, ops) {
                    return Ok((c, Ty::Bool));
                }
                Ok((
                    Code::Compare(
                        codes.into_boxed_slice(),
                        ops.iter().map(|(o, _)| *o).collect(),
                    ),
                    Ty::Bool,
                ))
            }
            AstKind::Ternary(c, t, e) => {
                let (cc, _) = self.build(c)?;
                let (tc, tt) = self.build(t)?;
                let (ec, et) = self.build(e)?;
                let ty = match (tt, et) {
                    (x, y) if x == y => x,
                    (Ty::Dyn, _) | (_, Ty::Dyn) => Ty::Dyn,
                    (Ty::Str, _) | (_, Ty::Str) => Ty::Dyn,
                    (Ty::Float, _) | (_, Ty::Float) => Ty::Float,
                    _ => Ty::Int,
                };
                Ok((Code::Ternary(Box::new(cc), Box::new(tc), Box::new(ec)), ty))
            }
            AstKind::Assign(op, op_span, l, r) => self.assign(*op, *op_span, l, r),
        }
    }

    fn assign(&mut self, op: AssignOp, op_span: Span, l: &Ast, r: &Ast) -> B {
        let sym = assign_sym(op);
        let AstKind::Name(n) = &l.kind else {
            return Err(err(
                l.span,
                format!("the left side of `{sym}` must be an entry name"),
            ));
        };
        if self.parsed.enums.get(n).is_some() {
            return Err(err(
                l.span,
                format!("`{n}` is an enum value, not an entry: it cannot be assigned"),
            ));
        }
        let (slot, ty) = self.slot_ty(n, l.span)?;
        let (rc, rt) = self.build(r)?;
        let bad = |what: String| Err(err(op_span, what));
        match op {
            AssignOp::Create | AssignOp::Existing => match (ty, rt) {
                (Ty::Dyn, _) | (_, Ty::Dyn) => {}
                (Ty::Str, Ty::Str) => {}
                (Ty::Str, t) => {
                    return bad(format!(
                        "entry `{n}` holds strings, but `{sym}` gives it {}",
                        t.name()
                    ))
                }
                (_, Ty::Str) => {
                    if let Code::Const(V::Str(s)) = &rc {
                        let ok = match str_number(s, &self.parsed.enums) {
                            Some(x) => match ty {
                                Ty::Int => x.fract() == 0.0,
                                Ty::Bool => x == 0.0 || x == 1.0,
                                _ => true,
                            },
                            None => false,
                        };
                        if !ok {
                            return bad(format!(
                                "entry `{n}` holds {}, but `{sym}` gives it the string '{s}'",
                                ty.name()
                            ));
                        }
                    }
                }
                (Ty::Bool, Ty::Int) => {
                    if let Code::Const(V::Int(i)) = &rc {
                        if *i != 0 && *i != 1 {
                            return bad(format!(
                                "entry `{n}` holds bools, but `{sym}` gives it the int {i} (only 0 and 1 convert)"
                            ));
                        }
                    }
                }
                (Ty::Int, Ty::Float) => {
                    if let Code::Const(V::Float(x)) = &rc {
                        if x.fract() != 0.0 {
                            return bad(format!(
                                "entry `{n}` holds ints, but `{sym}` gives it the real {x}"
                            ));
                        }
                    }
                }
                _ => {}
            },
            _ => match (ty, rt) {
                (Ty::Str, Ty::Str) if op == AssignOp::Add => {}
                (Ty::Dyn, _) | (_, Ty::Dyn) => {}
                (a, b) if a.numeric() && b.numeric() => {}
                (a, b) => {
                    return bad(format!(
                        "`{sym}` cannot combine entry `{n}` ({}) with {}",
                        a.name(),
                        b.name()
                    ))
                }
            },
        }
        if op == AssignOp::Create && ty == Ty::Dyn && rt != Ty::Dyn {
            self.learned.push((slot, rt.value_type()));
        }
        let result = if ty == Ty::Dyn { rt } else { ty };
        let code = Code::Assign {
            op,
            slot,
            name: self.name_index(n),
            ty: self.types.ty(slot),
            needs_value: op != AssignOp::Create && !self.types.named_by_port(slot),
            rhs: Box::new(rc),
        };
        Ok((code, result))
    }
}

/// `entry OP number` (or `number OP entry`) over a numeric entry, as one instruction.
fn compare_entry(codes: &[Code], tys: &[Ty], ops: &[(CmpOp, Span)]) -> Option<Code> {
    let [(op, _)] = ops else { return None };
    let numeric = |t: Ty| matches!(t, Ty::Int | Ty::Float | Ty::Bool);
    let k = |c: &Code| match c {
        Code::Const(V::Int(i)) => Some(*i as f64),
        Code::Const(V::Float(x)) => Some(*x),
        Code::Const(V::Bool(b)) => Some(*b as i64 as f64),
        _ => None,
    };
    let flip = |op: CmpOp| match op {
        CmpOp::Lt => CmpOp::Gt,
        CmpOp::Gt => CmpOp::Lt,
        CmpOp::Le => CmpOp::Ge,
        CmpOp::Ge => CmpOp::Le,
        other => other,
    };
    match (&codes[0], &codes[1]) {
        (Code::Load(slot, name), c) if numeric(tys[0]) => Some(Code::CompareEntry {
            slot: *slot,
            name: *name,
            op: *op,
            k: k(c)?,
        }),
        (c, Code::Load(slot, name)) if numeric(tys[1]) => Some(Code::CompareEntry {
            slot: *slot,
            name: *name,
            op: flip(*op),
            k: k(c)?,
        }),
        _ => None,
    }
}

fn binary_type(op: BinOp, l: Ty, r: Ty) -> Option<Ty> {
    use Ty::*;
    let dyn_ = l == Dyn || r == Dyn;
    match op {
        BinOp::Add if l == Str && r == Str => Some(Str),
        BinOp::Add if dyn_ && (l == Str || r == Str) => Some(Str),
        BinOp::Add | BinOp::Sub | BinOp::Mul if l.numeric() && r.numeric() => Some(if dyn_ {
            Dyn
        } else if l == Float || r == Float {
            Float
        } else {
            Int
        }),
        BinOp::Div if l.numeric() && r.numeric() => Some(Float),
        BinOp::BitAnd | BinOp::BitOr | BinOp::BitXor if l.numeric() && r.numeric() => Some(Int),
        BinOp::And | BinOp::Or if l.numeric() && r.numeric() => Some(Bool),
        BinOp::Concat if l == Str || r == Str || dyn_ => Some(Str),
        _ => None,
    }
}

/// The types `:=` gives entries of type `any` in this script, given what is known now.
pub(crate) fn infer(parsed: &Parsed, types: &dyn Types) -> Vec<(SlotId, ValueType)> {
    let mut b = Builder {
        parsed,
        types,
        names: Vec::new(),
        learned: Vec::new(),
    };
    for s in &parsed.stmts {
        let _ = b.build(s);
    }
    b.learned
}

/// Checks the script and lowers it to a program; every statement's first error.
pub(crate) fn check(
    parsed: &Parsed,
    types: &dyn Types,
    source: &str,
) -> Result<Program, Vec<ScriptError>> {
    let mut b = Builder {
        parsed,
        types,
        names: Vec::new(),
        learned: Vec::new(),
    };
    let mut stmts = Vec::with_capacity(parsed.stmts.len());
    let mut errors = Vec::new();
    for s in &parsed.stmts {
        match b.build(s) {
            Ok((c, _)) => stmts.push(c),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let fast = stmts
        .iter()
        .map(|c| super::fast::numeric(c, &|s| types.ty(s)))
        .collect();
    Ok(Program {
        stmts,
        fast,
        names: b.names,
        enums: parsed.enums.clone(),
        source: Arc::from(source),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    //! The language on its own, against a bare blackboard: BT.CPP's parser tests in
    //! tines' words.
    use std::collections::HashMap;

    use super::*;
    use crate::blackboard::{Blackboard, SlotInfo};
    use crate::script::{entry_names, parser, Enums};

    /// A blackboard whose entries scripts create as they go, like BT.CPP's tests.
    pub(crate) struct Env {
        pub bb: Blackboard,
        pub slots: HashMap<String, SlotId>,
        pub types: Vec<ValueType>,
        pub from_port: Vec<bool>,
        pub enums: Arc<Enums>,
    }

    impl Types for Env {
        fn ty(&self, s: SlotId) -> ValueType {
            self.types[s as usize]
        }
        fn named_by_port(&self, s: SlotId) -> bool {
            self.from_port[s as usize]
        }
    }

    impl Env {
        pub fn new() -> Self {
            Env {
                bb: Blackboard::new(vec![]),
                slots: HashMap::new(),
                types: vec![],
                from_port: vec![],
                enums: Arc::new(Enums::default()),
            }
        }

        /// An entry typed by a port, empty.
        pub fn port(&mut self, name: &str, ty: ValueType) {
            self.add(name, ty, true);
        }

        fn add(&mut self, name: &str, ty: ValueType, from_port: bool) -> SlotId {
            let s = self.types.len() as SlotId;
            self.slots.insert(name.to_owned(), s);
            self.types.push(ty);
            self.from_port.push(from_port);
            self.rebuild();
            s
        }

        fn rebuild(&mut self) {
            let mut names: Vec<(&String, &SlotId)> = self.slots.iter().collect();
            names.sort_by_key(|(_, s)| **s);
            let info = names
                .iter()
                .map(|(n, s)| SlotInfo {
                    name: (*n).clone(),
                    ty: self.types[**s as usize],
                })
                .collect();
            let old: Vec<Option<Value>> = (0..self.types.len())
                .map(|s| self.bb.get(s as SlotId).cloned())
                .collect();
            self.bb = Blackboard::new(info);
            for (s, v) in old.into_iter().enumerate() {
                if let Some(v) = v {
                    self.bb.set(s as SlotId, v).unwrap();
                }
            }
        }

        /// Parses, checks and runs `src`; entries a `:=` names are created first,
        /// typed by what it assigns, as a loading tree would.
        pub fn run(&mut self, src: &str) -> Result<V, String> {
            let stmts = parser::parse(src).map_err(|e| e.message)?;
            for n in entry_names(&stmts, &self.enums) {
                if !self.slots.contains_key(&n) {
                    self.add(&n, ValueType::Any, false);
                }
            }
            let parsed = Parsed {
                stmts,
                slots: self
                    .slots
                    .iter()
                    .map(|(k, v)| (k.clone(), Entry::Slot(*v)))
                    .collect(),
                enums: self.enums.clone(),
            };
            let mut changed = true;
            while changed {
                changed = false;
                for (s, t) in infer(&parsed, self) {
                    if self.types[s as usize] == ValueType::Any {
                        self.types[s as usize] = t;
                        changed = true;
                    }
                }
                if changed {
                    self.rebuild();
                }
            }
            let prog = check(&parsed, self, src).map_err(|e| {
                e.into_iter()
                    .map(|e| e.message)
                    .collect::<Vec<_>>()
                    .join("; ")
            })?;
            prog.run(&mut self.bb)
        }

        pub fn get(&self, name: &str) -> Option<&Value> {
            self.bb.get(self.slots[name])
        }

        pub fn set_value(&mut self, name: &str, v: Value) {
            self.bb.set(self.slots[name], v).unwrap();
        }
    }

    fn num(v: V) -> f64 {
        match v {
            V::Int(i) => i as f64,
            V::Float(x) => x,
            V::Bool(b) => b as i64 as f64,
            V::Str(s) => panic!("expected a number, got '{s}'"),
        }
    }

    fn s(v: V) -> String {
        match v {
            V::Str(s) => s.to_string(),
            other => panic!("expected a string, got {other:?}"),
        }
    }

    #[test]
    fn literals_read_as_in_bt_cpp() {
        let mut e = Env::new();
        assert_eq!(e.run("628").unwrap(), V::Int(628));
        assert_eq!(e.run("-628").unwrap(), V::Int(-628));
        assert_eq!(e.run("0x100").unwrap(), V::Int(256));
        assert_eq!(e.run("0X100").unwrap(), V::Int(256));
        assert_eq!(e.run("2.75").unwrap(), V::Float(2.75));
        assert_eq!(e.run("-2.75").unwrap(), V::Float(-2.75));
        assert_eq!(e.run("3.14e2").unwrap(), V::Float(314.0));
        assert_eq!(e.run("3.14e-2").unwrap(), V::Float(0.0314));
        assert_eq!(e.run("3e2").unwrap(), V::Float(300.0));
        assert_eq!(e.run("3e-2").unwrap(), V::Float(0.03));
        assert_eq!(s(e.run("'hello world '").unwrap()), "hello world ");
        assert_eq!(num(e.run("true").unwrap()), 1.0);
        assert_eq!(num(e.run("false").unwrap()), 0.0);
        assert_eq!(s(e.run(" 'true' ").unwrap()), "true");
        // A name nothing writes is found missing when the script runs.
        assert!(e.run("foo").unwrap_err().contains("holds nothing yet"));
    }

    #[test]
    fn arithmetic_and_assignment_operators() {
        let mut e = Env::new();
        assert_eq!(num(e.run("x:= 3; y:=5; x+y").unwrap()), 8.0);
        assert_eq!(e.get("x"), Some(&Value::Int(3)));
        assert_eq!(e.get("y"), Some(&Value::Int(5)));
        assert_eq!(num(e.run("x+=1").unwrap()), 4.0);
        assert_eq!(num(e.run("x += 1").unwrap()), 5.0);
        assert_eq!(num(e.run("x-=1").unwrap()), 4.0);
        assert_eq!(num(e.run("x -= 1").unwrap()), 3.0);
        assert_eq!(num(e.run("x*=2").unwrap()), 6.0);
        assert_eq!(e.get("x"), Some(&Value::Int(6)));
        assert_eq!(num(e.run("-x").unwrap()), -6.0);
        assert_eq!(num(e.run("x/=2").unwrap()), 3.0);
        assert_eq!(e.get("x"), Some(&Value::Int(3)));
        assert_eq!(num(e.run("y/2").unwrap()), 2.5);
        assert_eq!(num(e.run("y*2").unwrap()), 10.0);
        assert_eq!(num(e.run("y-x").unwrap()), 2.0);
        assert_eq!(num(e.run("y & x").unwrap()), (5 & 3) as f64);
        assert_eq!(num(e.run("y | x").unwrap()), (5 | 3) as f64);
        assert_eq!(num(e.run("y ^ x").unwrap()), (5 ^ 3) as f64);
        assert!(e.run("y ^ 5.1").is_err());
        // x holds an int: 3 / 2 has a fraction, so it does not fit.
        assert!(e.run("x /= 2").unwrap_err().contains("fraction"));
        assert_eq!(e.get("x"), Some(&Value::Int(3)));
        // Left-associative, * before +.
        assert_eq!(num(e.run("5 - 2 + 1").unwrap()), 4.0);
        assert_eq!(num(e.run("10 - 3 - 2").unwrap()), 5.0);
        assert_eq!(num(e.run("12 / 3 / 2").unwrap()), 2.0);
        assert_eq!(num(e.run("12 / 3 * 2").unwrap()), 8.0);
        assert_eq!(num(e.run("2 + 3 * 4 - 1").unwrap()), 13.0);
        assert_eq!(num(e.run("(2 + 3) * 4").unwrap()), 20.0);
        assert_eq!(num(e.run("2 * (3 + 4)").unwrap()), 14.0);
        assert_eq!(num(e.run("10 + -3").unwrap()), 7.0);
        assert_eq!(num(e.run("-(3 + 2)").unwrap()), -5.0);
        assert_eq!(e.run("~0").unwrap(), V::Int(!0));
        assert_eq!(num(e.run("6 | 3 & 5").unwrap()), 7.0);
    }

    #[test]
    fn strings_and_types_stay_put() {
        let mut e = Env::new();
        assert_eq!(
            s(e.run("A:='hello'; B:=' '; C:='world'; A+B+C").unwrap()),
            "hello world"
        );
        e.run("A= '   right'; B= ' center '; C= 'left    '  ")
            .unwrap();
        assert_eq!(e.get("A"), Some(&Value::string("   right")));
        assert_eq!(e.get("B"), Some(&Value::string(" center ")));
        assert_eq!(e.get("C"), Some(&Value::string("left    ")));
        e.run("x := 3").unwrap();
        // An entry keeps its type: these are refused when the script loads.
        for bad in [
            "x=A",
            "x='msg'",
            "A=1.0",
            " 'hello' = 'world' ",
            " 'hello' = 2.0 ",
            " 3.0 = 2.0 ",
        ] {
            assert!(e.run(bad).is_err(), "{bad}");
        }
        assert_eq!(e.get("x"), Some(&Value::Int(3)));
        // `=` does not create.
        let before = e.slots.len();
        assert!(e
            .run("new_var=69")
            .unwrap_err()
            .contains("does not exist yet"));
        assert!(e.get("new_var").is_none());
        assert!(e.slots.len() <= before + 1);
        assert_eq!(
            s(e.run("A:='hello'; B:=' world'; A .. B").unwrap()),
            "hello world"
        );
        assert_eq!(s(e.run("A .. ' ' .. B").unwrap()), "hello  world");
        assert_eq!(s(e.run("A:='65'; B:='66'; A..B").unwrap()), "6566");
        assert_eq!(s(e.run("'n=' .. 3").unwrap()), "n=3");
        assert_eq!(s(e.run("'x=' .. 2.5 .. ';'").unwrap()), "x=2.500000;");
        assert!(e.run("A - B").is_err());
        assert!(e.run("A + 1").is_err());
        assert!(e.run("-A").is_err());
        assert!(e.run("A += 1").is_err());
        assert_eq!(s(e.run("A += '!'").unwrap()), "65!");
        assert!(e.run("A *= 'x'").is_err());
    }

    #[test]
    fn comparisons_logic_and_ternary() {
        let mut e = Env::new();
        e.run("x := 3; y := 5").unwrap();
        assert_eq!(e.run("x < y").unwrap(), V::Bool(true));
        assert_eq!(e.run("y > x").unwrap(), V::Bool(true));
        assert_eq!(e.run("y != x").unwrap(), V::Bool(true));
        assert_eq!(e.run("y == x").unwrap(), V::Bool(false));
        assert_eq!(e.run(" 'hello' == 'hello'").unwrap(), V::Bool(true));
        assert_eq!(e.run(" 'hello' != 'world'").unwrap(), V::Bool(true));
        assert_eq!(e.run(" 'hello' < 'world'").unwrap(), V::Bool(true));
        assert_eq!(e.run(" 'hello' > 'world'").unwrap(), V::Bool(false));
        assert_eq!(s(e.run("y == x ? 'T' : 'F'").unwrap()), "F");
        assert_eq!(s(e.run("y != x ? 'T' : 'F'").unwrap()), "T");
        assert_eq!(e.run("y == 5").unwrap(), V::Bool(true));
        assert_eq!(e.run("x == 3").unwrap(), V::Bool(true));
        e.run("v1:= true; v2:= false").unwrap();
        assert_eq!(e.get("v1"), Some(&Value::Bool(true)));
        assert_eq!(e.get("v2"), Some(&Value::Bool(false)));
        assert_eq!(e.run(" v2 = true ").unwrap(), V::Bool(true));
        assert_eq!(e.run(" v2 = !false ").unwrap(), V::Bool(true));
        assert_eq!(e.run(" v2 = !v2 ").unwrap(), V::Bool(false));
        assert_eq!(e.run("v1 && v2").unwrap(), V::Bool(false));
        assert_eq!(e.run("v1 || v2").unwrap(), V::Bool(true));
        assert_eq!(e.run("(y == x) && (x == 3)").unwrap(), V::Bool(false));
        assert_eq!(e.run("(y == x) || (x == 3)").unwrap(), V::Bool(true));
        assert_eq!(e.run(" y == x  &&  x == 3 ").unwrap(), V::Bool(false));
        assert_eq!(e.run(" y == x  ||  x == 3 ").unwrap(), V::Bool(true));
        // A string meeting a number is read as one.
        assert_eq!(
            e.run(" par1:='3'; par2:=3; par1==par2").unwrap(),
            V::Bool(true)
        );
        assert_eq!(
            e.run(" par1:='3'; par2:=4; par1!=par2").unwrap(),
            V::Bool(true)
        );
        // Chains.
        assert_eq!(e.run("1 < 2 < 3").unwrap(), V::Bool(true));
        assert_eq!(e.run("3 > 2 > 1").unwrap(), V::Bool(true));
        assert_eq!(e.run("1 < 2 > 3").unwrap(), V::Bool(false));
        assert_eq!(e.run("5 == 5 == 5").unwrap(), V::Bool(true));
        assert_eq!(e.run("5 == 5 != 3").unwrap(), V::Bool(true));
        assert_eq!(e.run("1 <= 2 <= 3").unwrap(), V::Bool(true));
        assert_eq!(e.run("3 >= 2 >= 1").unwrap(), V::Bool(true));
        // Negative literals.
        assert_eq!(e.run("A:=0; A!=-1").unwrap(), V::Bool(true));
        assert_eq!(e.run("A:=-1; A!=-1").unwrap(), V::Bool(false));
        assert_eq!(e.run("A:=0; A==-1").unwrap(), V::Bool(false));
        assert_eq!(e.run("A:=0; A>-1").unwrap(), V::Bool(true));
        assert_eq!(e.run("A:=0; A<-1").unwrap(), V::Bool(false));
        // Logic, unary.
        assert_eq!(e.run("!true").unwrap(), V::Bool(false));
        assert_eq!(e.run("!!true").unwrap(), V::Bool(true));
        assert_eq!(e.run("false || true && true").unwrap(), V::Bool(true));
        assert_eq!(e.run("false && true || true").unwrap(), V::Bool(true));
        assert_eq!(e.run("true && (6 | 0)").unwrap(), V::Bool(true));
        assert_eq!(num(e.run("true ? 1 : 2").unwrap()), 1.0);
        assert_eq!(num(e.run("false ? 1 : 2").unwrap()), 2.0);
        assert_eq!(num(e.run("true ? 2 + 3 : 10").unwrap()), 5.0);
        assert_eq!(num(e.run("false ? 10 : 2 + 3").unwrap()), 5.0);
        assert_eq!(s(e.run("3 > 2 ? 'yes' : 'no'").unwrap()), "yes");
        assert_eq!(s(e.run("3 < 2 ? 'yes' : 'no'").unwrap()), "no");
        // Reals compare equal within f32 epsilon, as BT.CPP.
        assert_eq!(
            e.run("F1:=1.1; F2:=(1.0+0.1); F1==F2").unwrap(),
            V::Bool(true)
        );
        assert!(e.run("'abc' < 3").is_err());
    }

    #[test]
    fn several_statements_and_the_last_value() {
        let mut e = Env::new();
        e.run("a:=1;;; b:=2;;").unwrap();
        assert_eq!(e.get("a"), Some(&Value::Int(1)));
        assert_eq!(e.get("b"), Some(&Value::Int(2)));
        assert_eq!(num(e.run("a:=10; b:=20; a+b").unwrap()), 30.0);
        e.run("A:=5;\nB:=6").unwrap();
        assert_eq!(e.get("B"), Some(&Value::Int(6)));
    }

    #[test]
    fn entries_of_ports_start_empty() {
        let mut e = Env::new();
        e.port("x", ValueType::Int);
        for src in ["x < 0", "x == 0", "x > 0", "x + 1", "x += 1"] {
            assert!(e.run(src).unwrap_err().contains("nothing yet"), "{src}");
        }
        // `=` writes a port's entry before any `:=` ran.
        assert_eq!(e.run("x = 4").unwrap(), V::Int(4));
        e.port("flag", ValueType::Bool);
        assert!(e.run("flag = 2").is_err());
        assert_eq!(e.run("flag = 1").unwrap(), V::Bool(true));
        e.port("pose", ValueType::Pose);
        assert!(e.run("pose + 1").unwrap_err().contains("pose"));
    }

    #[test]
    fn enums_are_numbers_by_name() {
        let mut e = Env::new();
        let mut reg = crate::Registry::default();
        reg.register_enum("RED", 1).unwrap();
        reg.register_enum("BLUE", 3).unwrap();
        reg.register_enum("GREEN", 5).unwrap();
        assert!(reg.register_enum("RED", 2).is_err());
        e.enums = reg.enums().clone();
        e.run("A:=RED; B:=RED; C:=BLUE").unwrap();
        assert_eq!(e.run("A==B").unwrap(), V::Bool(true));
        assert_eq!(e.run("A!=C").unwrap(), V::Bool(true));
        assert_eq!(e.get("A"), Some(&Value::Int(1)));
        assert_eq!(e.get("C"), Some(&Value::Int(3)));
        // A string holding an enum name reads as its value where a number is wanted.
        e.run("s := 'GREEN'").unwrap();
        assert_eq!(e.run("s == 5").unwrap(), V::Bool(true));
        assert_eq!(e.run("A = 'BLUE'").unwrap(), V::Int(3));
        assert!(e.run("RED := 2").is_err());
    }

    #[test]
    fn random_token_soup_never_panics() {
        // Scripts built from the language's own tokens in random order: each must parse,
        // check and run, or be refused with a message; nothing may panic or hang.
        let vocab = [
            "a",
            "b",
            "@r",
            ":=",
            "=",
            "+=",
            "-=",
            "*=",
            "/=",
            "+",
            "-",
            "*",
            "/",
            "..",
            "(",
            ")",
            "?",
            ":",
            "&&",
            "||",
            "!",
            "~",
            "&",
            "|",
            "^",
            "==",
            "!=",
            "<",
            ">=",
            ";",
            "1",
            "0",
            "-9223372036854775808",
            "9223372036854775807",
            "2.5",
            "1e308",
            "'s'",
            "''",
            "true",
            "false",
            "0x",
            "3e",
            "'",
            "\u{e9}",
            " ",
        ];
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let mut e = Env::new();
        let (mut ran, mut refused) = (0, 0);
        for _ in 0..3000 {
            let n = 1 + (next() % 12) as usize;
            let src: Vec<&str> = (0..n)
                .map(|_| vocab[(next() % vocab.len() as u64) as usize])
                .collect();
            match e.run(&src.join(" ")) {
                Ok(_) => ran += 1,
                Err(m) => {
                    assert!(!m.is_empty());
                    refused += 1
                }
            }
        }
        assert!(ran > 20 && refused > 100, "ran {ran}, refused {refused}");
    }

    #[test]
    fn the_fast_path_and_the_general_one_agree() {
        // Typed entries run on the numeric fast path; the same values in entries of type
        // any take the general path. Both must give the same results and failures.
        let exprs = [
            "i + j",
            "i - j * 2",
            "i / j",
            "f * 2",
            "i * 9223372036854775807",
            "-i",
            "~i",
            "!b",
            "i & j",
            "i | 6",
            "i ^ j",
            "f & 1",
            "b && i",
            "b || false",
            "i < j <= 10",
            "f == 2.5",
            "i != j",
            "b ? i : f",
            "i > 2 ? 1 : 0",
            "z := i * 2 + 1; z / 2",
            "i += 1",
            "i -= j",
            "i *= 3",
            "i /= 2",
            "f /= 0",
            "b = 1",
            "i = f",
            "n + 1",
        ];
        let fill = |e: &mut Env| {
            e.set_value("i", Value::Int(3));
            e.set_value("j", Value::Int(4));
            e.set_value("f", Value::Float(2.5));
            e.set_value("b", Value::Bool(true));
        };
        let mut typed = Env::new();
        for (n, t) in [
            ("i", ValueType::Int),
            ("j", ValueType::Int),
            ("f", ValueType::Float),
            ("b", ValueType::Bool),
            ("n", ValueType::Int),
        ] {
            typed.port(n, t);
        }
        let mut dynamic = Env::new();
        for n in ["i", "j", "f", "b", "n"] {
            dynamic.port(n, ValueType::Any);
        }
        for x in exprs {
            fill(&mut typed);
            fill(&mut dynamic);
            let (a, b) = (typed.run(x), dynamic.run(x));
            match (&a, &b) {
                (Ok(p), Ok(q)) => assert_eq!(p, q, "{x}"),
                (Err(_), Err(_)) => {}
                _ => panic!("{x}: typed {a:?}, any {b:?}"),
            }
            assert_eq!(typed.get("i"), dynamic.get("i"), "{x}");
        }
    }
}
