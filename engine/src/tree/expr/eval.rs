//! Evaluation of compiled statements against the blackboard.

use std::borrow::Cow;

use super::{BinOp, EvalError, Node, ScalarTy, Stmt};
use crate::tree::blackboard::{Blackboard, SlotId};
use crate::tree::value::{Type, Value};

/// A value produced during evaluation; borrows strings rather than copying them.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Scalar<'a> {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(Cow<'a, str>),
    Enum(u16),
}

/// A statement's value, owning its string.
pub(super) type Owned = Scalar<'static>;

impl Scalar<'_> {
    fn into_owned(self) -> Owned {
        match self {
            Scalar::Bool(b) => Scalar::Bool(b),
            Scalar::Int(i) => Scalar::Int(i),
            Scalar::Float(x) => Scalar::Float(x),
            Scalar::Str(s) => Scalar::Str(Cow::Owned(s.into_owned())),
            Scalar::Enum(i) => Scalar::Enum(i),
        }
    }

    fn to_value(&self, ty: ScalarTy) -> Option<Value> {
        Some(match (self, ty) {
            (Scalar::Bool(b), _) => Value::Bool(*b),
            (Scalar::Int(i), _) => Value::Int(*i),
            (Scalar::Float(x), _) => Value::Float(*x),
            (Scalar::Str(s), _) => Value::Str(s.as_ref().into()),
            (Scalar::Enum(i), ScalarTy::Enum(e)) => Value::Enum(e, *i),
            (Scalar::Enum(_), _) => return None,
        })
    }
}

/// Runs one statement; its value (for an assignment, the key's new value).
pub(super) fn statement(s: &Stmt, bb: &mut Blackboard) -> Result<Owned, EvalError> {
    match s {
        Stmt::Eval(n, _) => Ok(eval(n, bb)?.into_owned()),
        Stmt::Assign {
            slot, ty, value, ..
        } => {
            let v = eval(value, bb)?.into_owned();
            let written = v.to_value(*ty).ok_or(EvalError::Mismatch("="))?;
            bb.set(*slot, written)?;
            Ok(v)
        }
    }
}

fn eval<'a>(n: &'a Node, bb: &'a Blackboard) -> Result<Scalar<'a>, EvalError> {
    Ok(match n {
        Node::Bool(b) => Scalar::Bool(*b),
        Node::Int(i) => Scalar::Int(*i),
        Node::Float(x) => Scalar::Float(*x),
        Node::Str(s) => Scalar::Str(Cow::Borrowed(s)),
        Node::Enum(i) => Scalar::Enum(*i),
        Node::Slot(s, expected) => read_slot(bb, *s, *expected)?,
        Node::ToFloat(inner) => match eval(inner, bb)? {
            Scalar::Int(i) => Scalar::Float(i as f64),
            other => other,
        },
        Node::Not(inner) => match eval(inner, bb)? {
            Scalar::Bool(b) => Scalar::Bool(!b),
            _ => return Err(EvalError::Mismatch("!")),
        },
        Node::BitNot(inner) => match eval(inner, bb)? {
            Scalar::Int(i) => Scalar::Int(!i),
            _ => return Err(EvalError::Mismatch("~")),
        },
        Node::Neg(inner) => match eval(inner, bb)? {
            Scalar::Int(i) => Scalar::Int(i.checked_neg().ok_or(EvalError::Overflow("-"))?),
            Scalar::Float(x) => Scalar::Float(-x),
            _ => return Err(EvalError::Mismatch("-")),
        },
        // Short-circuit: only the branch taken is evaluated.
        Node::Bin(BinOp::And, l, r) => Scalar::Bool(truthy(eval(l, bb)?) && truthy(eval(r, bb)?)),
        Node::Bin(BinOp::Or, l, r) => Scalar::Bool(truthy(eval(l, bb)?) || truthy(eval(r, bb)?)),
        Node::Ternary(c, a, b) => match truthy(eval(c, bb)?) {
            true => eval(a, bb)?,
            false => eval(b, bb)?,
        },
        Node::Bin(op, l, r) => binary(*op, eval(l, bb)?, eval(r, bb)?)?,
    })
}

/// Reads a key's value as the scalar type the condition was compiled for. An int where a
/// float is expected widens; anything else is a [`EvalError::WrongType`], never a panic.
fn read_slot(bb: &Blackboard, s: SlotId, expected: ScalarTy) -> Result<Scalar<'_>, EvalError> {
    let value = bb
        .get(s)
        .ok_or_else(|| EvalError::Unset(bb.name(s).to_string()))?;
    Ok(match (value, expected) {
        (Value::Bool(b), ScalarTy::Bool) => Scalar::Bool(*b),
        (Value::Int(i), ScalarTy::Int) => Scalar::Int(*i),
        (Value::Int(i), ScalarTy::Float) => Scalar::Float(*i as f64),
        (Value::Float(x), ScalarTy::Float) => Scalar::Float(*x),
        (Value::Str(s), ScalarTy::Str) => Scalar::Str(Cow::Borrowed(s)),
        (Value::Enum(t, i), ScalarTy::Enum(e)) if t.name == e.name => Scalar::Enum(*i),
        _ => {
            return Err(EvalError::WrongType {
                key: bb.name(s).to_string(),
                found: value.ty().with_article(),
                expected: Type::from(expected).with_article(),
            });
        }
    })
}

fn truthy(s: Scalar) -> bool {
    matches!(s, Scalar::Bool(true))
}

fn binary<'a>(op: BinOp, l: Scalar<'a>, r: Scalar<'a>) -> Result<Scalar<'a>, EvalError> {
    use std::cmp::Ordering;
    let ord: Option<Ordering> = match (&l, &r) {
        (Scalar::Int(a), Scalar::Int(b)) => Some(a.cmp(b)),
        (Scalar::Float(a), Scalar::Float(b)) => a.partial_cmp(b),
        (Scalar::Str(a), Scalar::Str(b)) => Some(a.cmp(b)),
        (Scalar::Bool(a), Scalar::Bool(b)) => Some(a.cmp(b)),
        (Scalar::Enum(a), Scalar::Enum(b)) => Some(a.cmp(b)),
        _ => None,
    };
    Ok(match op {
        BinOp::Eq => Scalar::Bool(ord == Some(Ordering::Equal)),
        BinOp::Ne => Scalar::Bool(ord != Some(Ordering::Equal)),
        BinOp::Lt => Scalar::Bool(ord == Some(Ordering::Less)),
        BinOp::Le => Scalar::Bool(matches!(ord, Some(Ordering::Less | Ordering::Equal))),
        BinOp::Gt => Scalar::Bool(ord == Some(Ordering::Greater)),
        BinOp::Ge => Scalar::Bool(matches!(ord, Some(Ordering::Greater | Ordering::Equal))),
        BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => match (l, r) {
            (Scalar::Int(a), Scalar::Int(b)) => Scalar::Int(int_arithmetic(op, a, b)?),
            (Scalar::Float(a), Scalar::Float(b)) => Scalar::Float(match op {
                BinOp::Add => a + b,
                BinOp::Sub => a - b,
                BinOp::Mul => a * b,
                _ => a / b,
            }),
            _ => return Err(EvalError::Mismatch(op.symbol())),
        },
        BinOp::BitAnd | BinOp::BitOr | BinOp::BitXor => match (l, r) {
            (Scalar::Int(a), Scalar::Int(b)) => Scalar::Int(match op {
                BinOp::BitAnd => a & b,
                BinOp::BitOr => a | b,
                _ => a ^ b,
            }),
            _ => return Err(EvalError::Mismatch(op.symbol())),
        },
        BinOp::Concat => {
            let mut s = text(l)?.into_owned();
            s.push_str(&text(r)?);
            Scalar::Str(Cow::Owned(s))
        }
        BinOp::And | BinOp::Or => return Err(EvalError::Mismatch(op.symbol())),
    })
}

/// A value as `..` writes it: strings as they are, numbers and bools as Rust prints them
/// (`1.5`, `2`, `true`).
fn text(s: Scalar) -> Result<Cow<str>, EvalError> {
    Ok(match s {
        Scalar::Str(s) => s,
        Scalar::Int(i) => Cow::Owned(i.to_string()),
        Scalar::Float(x) => Cow::Owned(x.to_string()),
        Scalar::Bool(b) => Cow::Borrowed(if b { "true" } else { "false" }),
        Scalar::Enum(_) => return Err(EvalError::Mismatch("..")),
    })
}

/// Checked integer arithmetic: overflow and division by zero are errors, never a wrapped
/// or made-up number.
fn int_arithmetic(op: BinOp, a: i64, b: i64) -> Result<i64, EvalError> {
    let r = match op {
        BinOp::Add => a.checked_add(b),
        BinOp::Sub => a.checked_sub(b),
        BinOp::Mul => a.checked_mul(b),
        _ if b == 0 => return Err(EvalError::DivisionByZero),
        _ => a.checked_div(b),
    };
    r.ok_or(EvalError::Overflow(op.symbol()))
}

impl BinOp {
    fn symbol(self) -> &'static str {
        match self {
            BinOp::Or => "||",
            BinOp::And => "&&",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::BitAnd => "&",
            BinOp::BitOr => "|",
            BinOp::BitXor => "^",
            BinOp::Concat => "..",
        }
    }
}
