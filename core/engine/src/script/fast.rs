//! The numeric fast path: statements whose every value is an int, real or bool (known
//! when the tree loads) run here, on a 16-byte value that stays in registers, with the
//! error message, if any, set aside instead of returned. The general evaluator in
//! `eval.rs` delegates its numeric operations to [`binary`] and [`store`] below, so both
//! paths compute the same thing.

use super::eval::{describe, int_of, truth, Code, Program, V};
use super::parser::{AssignOp, BinOp, UnOp};
use crate::blackboard::{Blackboard, SlotId};
use crate::value::{Value, ValueType};

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Num {
    Int(i64),
    Float(f64),
    Bool(bool),
}

impl Num {
    #[inline]
    pub(crate) fn of(v: &V) -> Option<Num> {
        match v {
            V::Int(i) => Some(Num::Int(*i)),
            V::Float(x) => Some(Num::Float(*x)),
            V::Bool(b) => Some(Num::Bool(*b)),
            V::Str(_) => None,
        }
    }

    #[inline]
    pub(crate) fn v(self) -> V {
        match self {
            Num::Int(i) => V::Int(i),
            Num::Float(x) => V::Float(x),
            Num::Bool(b) => V::Bool(b),
        }
    }

    #[inline]
    fn f64(self) -> f64 {
        match self {
            Num::Int(i) => i as f64,
            Num::Float(x) => x,
            Num::Bool(b) => b as i64 as f64,
        }
    }

    /// An int (a bool counts as 0 or 1), if it is one.
    #[inline]
    fn int(self) -> Option<i64> {
        match self {
            Num::Int(i) => Some(i),
            Num::Bool(b) => Some(b as i64),
            Num::Float(_) => None,
        }
    }

    #[inline]
    fn truth(self) -> bool {
        self.f64() != 0.0
    }
}

/// A binary operator on two numbers.
#[inline]
pub(crate) fn binary(op: BinOp, a: Num, b: Num) -> Result<Num, String> {
    Ok(match op {
        BinOp::Add | BinOp::Sub | BinOp::Mul => match (a.int(), b.int()) {
            (Some(x), Some(y)) => {
                let r = match op {
                    BinOp::Add => x.checked_add(y),
                    BinOp::Sub => x.checked_sub(y),
                    _ => x.checked_mul(y),
                };
                // BT.CPP computes in doubles: an overflowing int becomes a real.
                r.map_or_else(|| Num::Float(arith(op, x as f64, y as f64)), Num::Int)
            }
            _ => Num::Float(arith(op, a.f64(), b.f64())),
        },
        BinOp::Div => Num::Float(a.f64() / b.f64()),
        BinOp::BitAnd | BinOp::BitOr | BinOp::BitXor => {
            let sym = super::eval::binop(op);
            let (x, y) = (int_of(&a.v(), sym)?, int_of(&b.v(), sym)?);
            Num::Int(match op {
                BinOp::BitAnd => x & y,
                BinOp::BitOr => x | y,
                _ => x ^ y,
            })
        }
        BinOp::And => Num::Bool(a.truth() && b.truth()),
        BinOp::Or => Num::Bool(a.truth() || b.truth()),
        BinOp::Concat => {
            return Err(format!(
                "`..` joins strings, but got {} and {}",
                describe(&a.v()),
                describe(&b.v())
            ))
        }
    })
}

fn arith(op: BinOp, x: f64, y: f64) -> f64 {
    match op {
        BinOp::Add => x + y,
        BinOp::Sub => x - y,
        _ => x * y,
    }
}

/// A unary operator on a number.
#[inline]
pub(crate) fn unary(op: UnOp, n: Num) -> Result<Num, String> {
    Ok(match (op, n) {
        (UnOp::Neg, Num::Float(x)) => Num::Float(-x),
        (UnOp::Neg, n) => {
            let i = n.int().expect("not a real");
            i.checked_neg().map_or(Num::Float(-(i as f64)), Num::Int)
        }
        (UnOp::Not, n) => Num::Bool(!n.truth()),
        (UnOp::BitNot, n) => Num::Int(!int_of(&n.v(), "~")?),
    })
}

/// A number converted for an int, real or bool entry.
#[inline]
pub(crate) fn store(ty: ValueType, n: Num) -> Result<Value, String> {
    Ok(match (ty, n) {
        (ValueType::Int, Num::Float(x)) => Value::Int(int_of(&V::Float(x), "=").map_err(|_| {
            format!("the real {x} does not fit an int entry without losing its fraction")
        })?),
        (ValueType::Int, n) => Value::Int(n.int().expect("not a real")),
        (ValueType::Float, n) => Value::Float(n.f64()),
        (ValueType::Bool, n) => Value::Bool(truth(&n.v())?),
        (_, Num::Int(i)) => Value::Int(i),
        (_, Num::Float(x)) => Value::Float(x),
        (_, Num::Bool(b)) => Value::Bool(b),
    })
}

/// Whether a statement can run on the fast path: every value in it is numeric, and every
/// entry it touches is an int, real or bool entry.
pub(crate) fn numeric(c: &Code, ty: &dyn Fn(SlotId) -> ValueType) -> bool {
    let scalar = |t: ValueType| matches!(t, ValueType::Int | ValueType::Float | ValueType::Bool);
    match c {
        Code::Const(v) => Num::of(v).is_some(),
        Code::Load(slot, _) => scalar(ty(*slot)),
        Code::Unary(_, x) => numeric(x, ty),
        Code::Binary(op, l, r) => *op != BinOp::Concat && numeric(l, ty) && numeric(r, ty),
        Code::Compare(xs, _) => xs.iter().all(|x| numeric(x, ty)),
        Code::CompareEntry { .. } => true,
        Code::Ternary(c, t, e) => numeric(c, ty) && numeric(t, ty) && numeric(e, ty),
        Code::Assign { ty: t, rhs, .. } => scalar(*t) && numeric(rhs, ty),
    }
}

impl Program {
    /// Evaluates a statement [`numeric`] accepted; `None` after an error, whose message
    /// is left in `fault`.
    pub(crate) fn eval_num(
        &self,
        c: &Code,
        bb: &mut Blackboard,
        fault: &mut String,
    ) -> Option<Num> {
        match c {
            Code::Const(v) => Num::of(v),
            Code::Load(slot, name) => match bb.get(*slot) {
                Some(Value::Int(i)) => Some(Num::Int(*i)),
                Some(Value::Float(x)) => Some(Num::Float(*x)),
                Some(Value::Bool(b)) => Some(Num::Bool(*b)),
                _ => fail(
                    fault,
                    format!("entry `{}` holds nothing yet", self.names[*name as usize]),
                ),
            },
            Code::Unary(op, x) => {
                let n = self.eval_num(x, bb, fault)?;
                ok(unary(*op, n), fault)
            }
            Code::Binary(op, l, r) => {
                let a = self.eval_num(l, bb, fault)?;
                let b = self.eval_num(r, bb, fault)?;
                ok(binary(*op, a, b), fault)
            }
            Code::Compare(xs, ops) => {
                let mut left = self.eval_num(&xs[0], bb, fault)?;
                for (i, op) in ops.iter().enumerate() {
                    let right = self.eval_num(&xs[i + 1], bb, fault)?;
                    if !super::eval::compare_numbers(*op, left.f64(), right.f64()) {
                        return Some(Num::Bool(false));
                    }
                    left = right;
                }
                Some(Num::Bool(true))
            }
            Code::CompareEntry { slot, name, op, k } => {
                let x = match bb.get(*slot) {
                    Some(Value::Int(i)) => *i as f64,
                    Some(Value::Float(x)) => *x,
                    Some(Value::Bool(b)) => *b as i64 as f64,
                    _ => {
                        return fail(
                            fault,
                            format!("entry `{}` holds nothing yet", self.names[*name as usize]),
                        )
                    }
                };
                Some(Num::Bool(super::eval::compare_numbers(*op, x, *k)))
            }
            Code::Ternary(c, t, e) => {
                let yes = self.eval_num(c, bb, fault)?.truth();
                self.eval_num(if yes { t } else { e }, bb, fault)
            }
            Code::Assign {
                op,
                slot,
                name,
                ty,
                needs_value,
                rhs,
            } => {
                let entry = &self.names[*name as usize];
                if *needs_value && bb.get(*slot).is_none() {
                    return fail(
                        fault,
                        format!(
                            "entry `{entry}` does not exist yet; `:=` creates it, `{}` only changes it",
                            super::eval::assign_sym(*op)
                        ),
                    );
                }
                let value = self.eval_num(rhs, bb, fault)?;
                let value = match op {
                    AssignOp::Create | AssignOp::Existing => value,
                    _ => {
                        let old = self.eval_num(&Code::Load(*slot, *name), bb, fault)?;
                        let bin = match op {
                            AssignOp::Add => BinOp::Add,
                            AssignOp::Sub => BinOp::Sub,
                            AssignOp::Mul => BinOp::Mul,
                            _ => BinOp::Div,
                        };
                        ok(binary(bin, old, value), fault)?
                    }
                };
                match store(*ty, value) {
                    Ok(v) => {
                        let back = Num::of(&match &v {
                            Value::Int(i) => V::Int(*i),
                            Value::Float(x) => V::Float(*x),
                            Value::Bool(b) => V::Bool(*b),
                            _ => unreachable!("numbers only"),
                        });
                        bb.put(*slot, v);
                        back
                    }
                    Err(e) => fail(fault, format!("cannot assign to entry `{entry}`: {e}")),
                }
            }
        }
    }
}

#[cold]
fn fail(fault: &mut String, e: String) -> Option<Num> {
    *fault = e;
    None
}

#[inline]
fn ok(r: Result<Num, String>, fault: &mut String) -> Option<Num> {
    match r {
        Ok(n) => Some(n),
        Err(e) => fail(fault, e),
    }
}
