//! Running a checked script against the blackboard.
//!
//! Values are BT.CPP's: numbers, booleans and strings. Arithmetic follows it (`/` is
//! always real division; `+ - *` of two ints stay ints, becoming reals only on
//! overflow, where BT.CPP's doubles would be), `==` between numbers allows
//! `f32::EPSILON`, a string compared with a number is read as one (or as `true`,
//! `false`, or an enum name), and a stored value keeps the type of its entry: a real
//! with no fraction fits an int entry, 2.5 does not.
//!
//! Numeric scripts never allocate: values are 16 bytes, strings are shared `Arc<str>`.

use std::sync::Arc;

use super::fast::{self, Num};
use super::parser::{AssignOp, BinOp, CmpOp, UnOp};
use super::Enums;
use crate::blackboard::{Blackboard, SlotId};
use crate::value::{Value, ValueType};

/// A script value.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum V {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(Arc<str>),
}

/// One checked expression over resolved slots; `u16`s index [`Program::names`].
#[derive(Debug)]
pub(crate) enum Code {
    Const(V),
    Load(SlotId, u16),
    Unary(UnOp, Box<Code>),
    Binary(BinOp, Box<Code>, Box<Code>),
    Compare(Box<[Code]>, Box<[CmpOp]>),
    /// `entry OP number`, the commonest condition, compared without building values.
    CompareEntry {
        slot: SlotId,
        name: u16,
        op: CmpOp,
        k: f64,
    },
    Ternary(Box<Code>, Box<Code>, Box<Code>),
    Assign {
        op: AssignOp,
        slot: SlotId,
        name: u16,
        /// The entry's type once the tree loaded (`Any`: whatever it holds).
        ty: ValueType,
        /// `=` and compound assignments on an entry only scripts create: BT.CPP fails
        /// them until a `:=` has run.
        needs_value: bool,
        rhs: Box<Code>,
    },
}

/// A compiled script: its statements, the last one's value is the result.
#[derive(Debug)]
pub(crate) struct Program {
    pub(crate) stmts: Vec<Code>,
    /// Per statement: whether it runs on the numeric fast path (`fast.rs`).
    pub(crate) fast: Vec<bool>,
    pub(crate) names: Vec<String>,
    pub(crate) enums: Arc<Enums>,
    /// The script text, for runtime messages.
    pub(crate) source: Arc<str>,
}

type R<T> = Result<T, String>;

enum N {
    I(i64),
    F(f64),
}

#[inline]
fn num(v: &V) -> Option<N> {
    match v {
        V::Int(i) => Some(N::I(*i)),
        V::Bool(b) => Some(N::I(*b as i64)),
        V::Float(f) => Some(N::F(*f)),
        V::Str(_) => None,
    }
}

#[inline]
fn f(n: N) -> f64 {
    match n {
        N::I(i) => i as f64,
        N::F(x) => x,
    }
}

pub(crate) fn describe(v: &V) -> String {
    match v {
        V::Int(i) => format!("the int {i}"),
        V::Float(x) => format!("the real {x}"),
        V::Bool(b) => format!("the bool {b}"),
        V::Str(s) => format!("the string '{s}'"),
    }
}

/// A value joined into a string by `..`: reals as C's `%f` (BT.CPP's `std::to_string`).
fn show(v: &V) -> String {
    match v {
        V::Int(i) => i.to_string(),
        V::Float(x) => format!("{x:.6}"),
        V::Bool(b) => (*b as i64).to_string(),
        V::Str(s) => s.to_string(),
    }
}

/// A string read as a number, as BT.CPP does where a string meets a number.
pub(crate) fn str_number(s: &str, enums: &Enums) -> Option<f64> {
    match s {
        "true" => Some(1.0),
        "false" => Some(0.0),
        _ => enums
            .get(s)
            .map(|v| v as f64)
            .or_else(|| s.trim().parse::<f64>().ok()),
    }
}

/// A value as a bool where one is required (`&&`, a condition). BT.CPP computes in
/// doubles, which convert C-style: any number but 0 is true.
#[inline]
pub(crate) fn truth(v: &V) -> R<bool> {
    match v {
        V::Bool(b) => Ok(*b),
        V::Int(i) => Ok(*i != 0),
        V::Float(x) => Ok(*x != 0.0),
        V::Str(s) => match &**s {
            "true" | "True" | "TRUE" | "1" => Ok(true),
            "false" | "False" | "FALSE" | "0" => Ok(false),
            _ => Err(format!("{} is not a bool", describe(v))),
        },
    }
}

pub(crate) fn int_of(v: &V, what: &str) -> R<i64> {
    match num(v) {
        Some(N::I(i)) => Ok(i),
        Some(N::F(x)) if x.fract() == 0.0 && x >= i64::MIN as f64 && x < i64::MAX as f64 => {
            Ok(x as i64)
        }
        _ => Err(format!(
            "`{what}` needs integers, but one operand is {}",
            describe(v)
        )),
    }
}

#[inline]
fn eps_eq(a: f64, b: f64) -> bool {
    (a - b).abs() <= f32::EPSILON as f64
}

/// Converts `v` for storing in an entry of type `ty`.
pub(crate) fn store(ty: ValueType, v: V, enums: &Enums) -> R<Value> {
    let from_str = |s: &str| {
        str_number(s, enums).ok_or_else(|| {
            format!("the string '{s}' is not a number, true/false or a known enum name")
        })
    };
    if let (ValueType::Int | ValueType::Float | ValueType::Bool, Some(n)) = (ty, Num::of(&v)) {
        return fast::store(ty, n);
    }
    Ok(match (ty, v) {
        (ValueType::Int, V::Str(s)) => {
            let x = from_str(&s)?;
            Value::Int(int_of(&V::Float(x), "=").map_err(|_| {
                format!("the string '{s}' reads as {x}, which does not fit an int entry")
            })?)
        }
        (ValueType::Float, V::Str(s)) => Value::Float(from_str(&s)?),
        (ValueType::Bool, V::Str(s)) => {
            let x = from_str(&s)?;
            Value::Bool(truth(&V::Float(x))?)
        }
        (ValueType::String, V::Str(s)) => Value::String(s),
        (ValueType::String, v) => {
            return Err(format!(
                "the entry holds strings, but the script gives it {}",
                describe(&v)
            ))
        }
        (ValueType::Any, V::Int(i)) => Value::Int(i),
        (ValueType::Any, V::Float(x)) => Value::Float(x),
        (ValueType::Any, V::Bool(b)) => Value::Bool(b),
        (ValueType::Any, V::Str(s)) => Value::String(s),
        (other, v) => {
            return Err(format!(
            "the entry holds {other} values, which scripts cannot write; the script gives it {}",
            describe(&v)
        ))
        }
    })
}

impl Program {
    /// Runs every statement; the value of the last is the result.
    pub(crate) fn run(&self, bb: &mut Blackboard) -> R<V> {
        let mut last = V::Bool(false);
        let mut fault = String::new();
        for (s, fast) in self.stmts.iter().zip(&self.fast) {
            last = if *fast {
                match self.eval_num(s, bb, &mut fault) {
                    Some(n) => n.v(),
                    None => return Err(fault),
                }
            } else {
                self.eval(s, bb)?
            };
        }
        Ok(last)
    }

    /// Runs the script as a condition: its result must be a bool (or a number, true
    /// unless 0, or a string reading as a bool).
    pub(crate) fn test(&self, bb: &mut Blackboard) -> R<bool> {
        let v = self.run(bb)?;
        truth(&v).map_err(|e| format!("the condition's result: {e}"))
    }

    /// Says which script failed, for the node's failure reason.
    pub(crate) fn context(&self, e: String) -> String {
        format!("script `{}`: {e}", self.source.trim())
    }

    #[inline]
    fn load(&self, bb: &Blackboard, slot: SlotId, name: u16) -> R<V> {
        match bb.get(slot) {
            Some(Value::Int(i)) => Ok(V::Int(*i)),
            Some(Value::Float(x)) => Ok(V::Float(*x)),
            Some(Value::Bool(b)) => Ok(V::Bool(*b)),
            Some(Value::String(s)) => Ok(V::Str(s.clone())),
            Some(other) => Err(format!(
                "entry `{}` holds a {}, which scripts cannot use",
                self.names[name as usize],
                other.ty()
            )),
            None => Err(format!(
                "entry `{}` holds nothing yet",
                self.names[name as usize]
            )),
        }
    }

    /// An operand: constants and entries are read in place, without a call.
    #[inline(always)]
    fn operand(&self, c: &Code, bb: &mut Blackboard) -> R<V> {
        match c {
            Code::Const(v) => Ok(v.clone()),
            Code::Load(slot, name) => self.load(bb, *slot, *name),
            other => self.eval(other, bb),
        }
    }

    fn eval(&self, c: &Code, bb: &mut Blackboard) -> R<V> {
        match c {
            Code::Const(v) => Ok(v.clone()),
            Code::Load(slot, name) => self.load(bb, *slot, *name),
            Code::Unary(op, x) => {
                let v = self.operand(x, bb)?;
                match Num::of(&v) {
                    Some(n) => fast::unary(*op, n).map(Num::v),
                    None => Err(format!(
                        "`{}` needs a number, but got {}",
                        unop(*op),
                        describe(&v)
                    )),
                }
            }
            Code::Binary(op, l, r) => {
                let a = self.operand(l, bb)?;
                let b = self.operand(r, bb)?;
                self.binary(*op, a, b)
            }
            Code::Compare(xs, ops) => {
                let mut left = self.operand(&xs[0], bb)?;
                for (i, op) in ops.iter().enumerate() {
                    let right = self.operand(&xs[i + 1], bb)?;
                    if !self.compare(*op, &left, &right)? {
                        return Ok(V::Bool(false));
                    }
                    left = right;
                }
                Ok(V::Bool(true))
            }
            Code::CompareEntry { slot, name, op, k } => {
                let x = match bb.get(*slot) {
                    Some(Value::Int(i)) => *i as f64,
                    Some(Value::Float(x)) => *x,
                    Some(Value::Bool(b)) => *b as i64 as f64,
                    // A string, or nothing yet: the general path says what is wrong.
                    _ => {
                        let v = self.load(bb, *slot, *name)?;
                        return self.compare(*op, &v, &V::Float(*k)).map(V::Bool);
                    }
                };
                Ok(V::Bool(compare_numbers(*op, x, *k)))
            }
            Code::Ternary(c, t, e) => {
                let v = self.operand(c, bb)?;
                let yes = match &v {
                    V::Str(s) => !s.is_empty(),
                    other => f(num(other).expect("not a string")) != 0.0,
                };
                self.operand(if yes { t } else { e }, bb)
            }
            Code::Assign {
                op,
                slot,
                name,
                ty,
                needs_value,
                rhs,
            } => self.assign(*op, *slot, *name, *ty, *needs_value, rhs, bb),
        }
    }

    fn binary(&self, op: BinOp, a: V, b: V) -> R<V> {
        if let (Some(x), Some(y)) = (Num::of(&a), Num::of(&b)) {
            return fast::binary(op, x, y).map(Num::v);
        }
        match (op, &a, &b) {
            (BinOp::Add, V::Str(x), V::Str(y)) => Ok(V::Str(format!("{x}{y}").into())),
            (BinOp::Concat, V::Str(_), _) | (BinOp::Concat, _, V::Str(_)) => {
                Ok(V::Str(format!("{}{}", show(&a), show(&b)).into()))
            }
            _ => Err(format!(
                "`{}` cannot combine {} and {}",
                binop(op),
                describe(&a),
                describe(&b)
            )),
        }
    }

    fn compare(&self, op: CmpOp, a: &V, b: &V) -> R<bool> {
        let as_num = |v: &V| -> R<f64> {
            match v {
                V::Str(s) => str_number(s, &self.enums)
                    .ok_or_else(|| format!("cannot compare the string '{s}' with a number")),
                other => Ok(f(num(other).expect("a number"))),
            }
        };
        if let (V::Str(x), V::Str(y)) = (a, b) {
            let (x, y) = (&**x, &**y);
            return Ok(match op {
                CmpOp::Eq => x == y,
                CmpOp::Ne => x != y,
                CmpOp::Lt => x < y,
                CmpOp::Gt => x > y,
                CmpOp::Le => x <= y,
                CmpOp::Ge => x >= y,
            });
        }
        let (x, y) = (as_num(a)?, as_num(b)?);
        Ok(compare_numbers(op, x, y))
    }

    #[allow(clippy::too_many_arguments)]
    fn assign(
        &self,
        op: AssignOp,
        slot: SlotId,
        name: u16,
        ty: ValueType,
        needs_value: bool,
        rhs: &Code,
        bb: &mut Blackboard,
    ) -> R<V> {
        let entry = &self.names[name as usize];
        let current = bb.get(slot);
        if needs_value && current.is_none() {
            return Err(format!(
                "entry `{entry}` does not exist yet; `:=` creates it, `{}` only changes it",
                assign_sym(op)
            ));
        }
        // An entry of type any keeps the type of what it holds, as a BT.CPP entry does.
        let ty = match (ty, current) {
            (ValueType::Any, Some(v)) => v.ty(),
            (t, _) => t,
        };
        let value = self.operand(rhs, bb)?;
        let value = match op {
            AssignOp::Create | AssignOp::Existing => value,
            _ => {
                let old = self.load(bb, slot, name)?;
                match (&old, &value, op) {
                    (V::Str(x), V::Str(y), AssignOp::Add) => V::Str(format!("{x}{y}").into()),
                    (V::Str(_), _, _) | (_, V::Str(_), _) => {
                        return Err(format!(
                            "`{}` cannot combine {} and {}",
                            assign_sym(op),
                            describe(&old),
                            describe(&value)
                        ))
                    }
                    _ => {
                        let bin = match op {
                            AssignOp::Add => BinOp::Add,
                            AssignOp::Sub => BinOp::Sub,
                            AssignOp::Mul => BinOp::Mul,
                            _ => BinOp::Div,
                        };
                        self.binary(bin, old, value)?
                    }
                }
            }
        };
        let stored = store(ty, value, &self.enums)
            .map_err(|e| format!("cannot assign to entry `{entry}`: {e}"))?;
        let back = match &stored {
            Value::Int(i) => V::Int(*i),
            Value::Float(x) => V::Float(*x),
            Value::Bool(b) => V::Bool(*b),
            Value::String(s) => V::Str(s.clone()),
            _ => unreachable!("store makes scalars only"),
        };
        bb.put(slot, stored);
        Ok(back)
    }
}

#[inline]
pub(crate) fn compare_numbers(op: CmpOp, x: f64, y: f64) -> bool {
    match op {
        CmpOp::Eq => eps_eq(x, y),
        CmpOp::Ne => !eps_eq(x, y),
        CmpOp::Lt => x < y,
        CmpOp::Gt => x > y,
        CmpOp::Le => x <= y,
        CmpOp::Ge => x >= y,
    }
}

pub(crate) fn unop(op: UnOp) -> &'static str {
    match op {
        UnOp::Neg => "-",
        UnOp::Not => "!",
        UnOp::BitNot => "~",
    }
}

pub(crate) fn binop(op: BinOp) -> &'static str {
    match op {
        BinOp::Add => "+",
        BinOp::Sub => "-",
        BinOp::Mul => "*",
        BinOp::Div => "/",
        BinOp::Concat => "..",
        BinOp::BitAnd => "&",
        BinOp::BitOr => "|",
        BinOp::BitXor => "^",
        BinOp::And => "&&",
        BinOp::Or => "||",
    }
}

pub(crate) fn assign_sym(op: AssignOp) -> &'static str {
    match op {
        AssignOp::Create => ":=",
        AssignOp::Existing => "=",
        AssignOp::Add => "+=",
        AssignOp::Sub => "-=",
        AssignOp::Mul => "*=",
        AssignOp::Div => "/=",
    }
}
