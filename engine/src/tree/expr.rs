//! Conditions over blackboard values: a small, typed expression language.
//!
//! Used by the `Condition` leaf and the `Precondition` decorator:
//! `{grip_force} > 2.5 && !{object_dropped}`, `{mode} == Open || {attempts} >= 3`.
//! Blackboard keys are written `{key}` (`{@key}` names the root tree's key); literals are
//! numbers, `true`/`false`, quoted strings and bare enum variants. Operators, loosest first:
//! `||`, `&&`, comparisons (`== != < <= > >=`), `+ -`, `* /`, unary `! -`, parentheses.
//!
//! Expressions are parsed and type-checked when the tree is built; evaluation walks a small
//! AST without allocating.

use super::blackboard::{Blackboard, SlotId};
use super::value::{EnumType, Type, Value};

/// An error in an expression, located by byte offset within the expression text.
#[derive(Debug, Clone, PartialEq)]
pub struct ExprError {
    pub offset: usize,
    pub len: usize,
    pub message: String,
}

/// A compiled, type-checked expression.
#[derive(Debug, Clone)]
pub struct Expr {
    root: Node,
    /// The blackboard keys the expression reads, with their offsets (for validation).
    pub keys: Vec<(String, usize)>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum ScalarTy {
    Bool,
    Int,
    Float,
    Str,
    Enum(&'static EnumType),
}

impl std::fmt::Display for ScalarTy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScalarTy::Bool => f.write_str("bool"),
            ScalarTy::Int => f.write_str("int"),
            ScalarTy::Float => f.write_str("float"),
            ScalarTy::Str => f.write_str("string"),
            ScalarTy::Enum(e) => f.write_str(e.name),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum BinOp {
    Or,
    And,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Add,
    Sub,
    Mul,
    Div,
}

#[derive(Debug, Clone)]
enum Node {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Enum(u16),
    /// A blackboard key, with the type it was compiled against (checked when read).
    Slot(SlotId, ScalarTy),
    Not(Box<Node>),
    Neg(Box<Node>),
    Bin(BinOp, Box<Node>, Box<Node>),
    /// Int operand used where a float is needed.
    ToFloat(Box<Node>),
}

/// A value produced during evaluation; borrows strings rather than copying them.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar<'a> {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(&'a str),
    Enum(u16),
}

/// Why an expression could not be evaluated at run time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("blackboard key `{0}` has no value yet")]
    Unset(String),
    #[error("blackboard key `{key}` holds {found}, but the condition was checked for {expected}")]
    WrongType {
        key: String,
        found: String,
        expected: String,
    },
    #[error("integer overflow in `{0}`")]
    Overflow(&'static str),
    #[error("integer division by zero")]
    DivisionByZero,
    /// Operands whose types the checker did not expect: only reachable if a key changed
    /// type behind the checker's back, which validation rules out.
    #[error("operands of `{0}` have types the condition was not checked for")]
    Mismatch(&'static str),
}

// ---------------------------------------------------------------- lexer

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Key(String, bool),
    Ident(String),
    Int(i64),
    Float(f64),
    Str(String),
    Op(&'static str),
    LParen,
    RParen,
}

fn lex(src: &str) -> Result<Vec<(Tok, usize, usize)>, ExprError> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let err = |offset, len, m: &str| ExprError {
        offset,
        len,
        message: m.to_string(),
    };
    while i < b.len() {
        let c = b[i];
        let start = i;
        match c {
            b' ' | b'\t' | b'\n' | b'\r' => i += 1,
            b'(' => {
                out.push((Tok::LParen, i, 1));
                i += 1
            }
            b')' => {
                out.push((Tok::RParen, i, 1));
                i += 1
            }
            b'{' => {
                let end = src[i..].find('}').ok_or_else(|| {
                    err(i, 1, "unclosed `{`: blackboard keys are written `{key}`")
                })?;
                let inner = src[i + 1..i + end].trim();
                let (root, name) = match inner.strip_prefix('@') {
                    Some(n) => (true, n),
                    None => (false, inner),
                };
                if name.is_empty()
                    || !name
                        .chars()
                        .all(|c| c.is_alphanumeric() || c == '_' || c == '/' || c == '.')
                {
                    return Err(err(i, end + 1, "invalid blackboard key name"));
                }
                out.push((Tok::Key(name.to_string(), root), i, end + 1));
                i += end + 1;
            }
            b'"' | b'\'' => {
                let end = src[i + 1..]
                    .find(c as char)
                    .ok_or_else(|| err(i, 1, "unterminated string"))?;
                out.push((Tok::Str(src[i + 1..i + 1 + end].to_string()), i, end + 2));
                i += end + 2;
            }
            b'0'..=b'9' | b'.' => {
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'.' || b[i] == b'_')
                {
                    // exponent sign
                    if (b[i] == b'e' || b[i] == b'E')
                        && i + 1 < b.len()
                        && (b[i + 1] == b'-' || b[i + 1] == b'+')
                    {
                        i += 1;
                    }
                    i += 1;
                }
                let text: String = src[start..i].chars().filter(|c| *c != '_').collect();
                let tok = if text.contains(['.', 'e', 'E']) {
                    text.parse::<f64>().map(Tok::Float).ok()
                } else {
                    text.parse::<i64>().map(Tok::Int).ok()
                };
                out.push((
                    tok.ok_or_else(|| err(start, i - start, "invalid number"))?,
                    start,
                    i - start,
                ));
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                out.push((Tok::Ident(src[start..i].to_string()), start, i - start));
            }
            _ => {
                // Two-character operators first, so `<=` is not read as `<`.
                const OPS: [&str; 13] = [
                    "||", "&&", "==", "!=", "<=", ">=", "<", ">", "+", "-", "*", "/", "!",
                ];
                let op = OPS
                    .iter()
                    .find(|op| src[i..].starts_with(**op))
                    .ok_or_else(|| {
                        let ch = src[i..].chars().next().unwrap_or('?');
                        err(i, ch.len_utf8(), &format!("unexpected character `{ch}`"))
                    })?;
                out.push((Tok::Op(op), i, op.len()));
                i += op.len();
            }
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------- parser + type checker

/// How the compiler learns the type of a blackboard key.
pub trait KeyResolver {
    /// Resolves `{key}` (or `{@key}` when `root`) to its slot and type.
    fn resolve(&mut self, key: &str, root: bool) -> Result<(SlotId, Type), String>;
}

impl<F: FnMut(&str, bool) -> Result<(SlotId, Type), String>> KeyResolver for F {
    fn resolve(&mut self, key: &str, root: bool) -> Result<(SlotId, Type), String> {
        self(key, root)
    }
}

/// A parsed but not yet typed operand: a bare identifier stays unresolved until the other
/// side of a comparison tells which enum it names.
enum Typed {
    Known(Node, ScalarTy),
    Ident(String, usize, usize),
}

struct Parser<'a, R> {
    toks: Vec<(Tok, usize, usize)>,
    pos: usize,
    src_len: usize,
    resolver: &'a mut R,
    keys: Vec<(String, usize)>,
}

impl Expr {
    /// Parses and type-checks `src`; the result must be a bool.
    pub fn compile<R: KeyResolver>(src: &str, resolver: &mut R) -> Result<Expr, ExprError> {
        let toks = lex(src)?;
        let mut p = Parser {
            toks,
            pos: 0,
            src_len: src.len(),
            resolver,
            keys: Vec::new(),
        };
        if p.toks.is_empty() {
            return Err(ExprError {
                offset: 0,
                len: src.len(),
                message: "empty condition".into(),
            });
        }
        let t = p.or()?;
        if let Some((_, off, len)) = p.toks.get(p.pos) {
            return Err(ExprError {
                offset: *off,
                len: *len,
                message: "unexpected token after the end of the condition".into(),
            });
        }
        let (node, ty) = p.known(t)?;
        if ty != ScalarTy::Bool {
            return Err(ExprError {
                offset: 0,
                len: src.len(),
                message: format!("a condition must be a bool, this is a {ty}"),
            });
        }
        Ok(Expr {
            root: node,
            keys: p.keys,
        })
    }

    /// Evaluates the condition against the blackboard.
    pub fn eval(&self, bb: &Blackboard) -> Result<bool, EvalError> {
        match eval(&self.root, bb)? {
            Scalar::Bool(b) => Ok(b),
            _ => Err(EvalError::Mismatch("condition")),
        }
    }
}

impl<R: KeyResolver> Parser<'_, R> {
    fn peek_op(&self) -> Option<&'static str> {
        match self.toks.get(self.pos) {
            Some((Tok::Op(o), ..)) => Some(o),
            Some((Tok::Ident(w), ..)) if w == "and" => Some("&&"),
            Some((Tok::Ident(w), ..)) if w == "or" => Some("||"),
            _ => None,
        }
    }

    fn here(&self) -> (usize, usize) {
        self.toks
            .get(self.pos)
            .map(|(_, o, l)| (*o, *l))
            .unwrap_or((self.src_len, 0))
    }

    fn err<T>(&self, (offset, len): (usize, usize), message: String) -> Result<T, ExprError> {
        Err(ExprError {
            offset,
            len,
            message,
        })
    }

    fn known(&self, t: Typed) -> Result<(Node, ScalarTy), ExprError> {
        match t {
            Typed::Known(n, ty) => Ok((n, ty)),
            Typed::Ident(name, off, len) => match name.as_str() {
                "true" => Ok((Node::Bool(true), ScalarTy::Bool)),
                "false" => Ok((Node::Bool(false), ScalarTy::Bool)),
                _ => self.err(
                    (off, len),
                    format!("unknown name `{name}`: blackboard keys are written `{{{name}}}`, strings are quoted"),
                ),
            },
        }
    }

    fn bool_operand(&self, t: Typed, at: (usize, usize), op: &str) -> Result<Node, ExprError> {
        let (n, ty) = self.known(t)?;
        if ty != ScalarTy::Bool {
            return self.err(at, format!("`{op}` needs bool operands, found {ty}"));
        }
        Ok(n)
    }

    fn or(&mut self) -> Result<Typed, ExprError> {
        let at = self.here();
        let mut l = self.and()?;
        while self.peek_op() == Some("||") {
            self.pos += 1;
            let rat = self.here();
            let r = self.and()?;
            let ln = self.bool_operand(l, at, "||")?;
            let rn = self.bool_operand(r, rat, "||")?;
            l = Typed::Known(
                Node::Bin(BinOp::Or, Box::new(ln), Box::new(rn)),
                ScalarTy::Bool,
            );
        }
        Ok(l)
    }

    fn and(&mut self) -> Result<Typed, ExprError> {
        let at = self.here();
        let mut l = self.cmp()?;
        while self.peek_op() == Some("&&") {
            self.pos += 1;
            let rat = self.here();
            let r = self.cmp()?;
            let ln = self.bool_operand(l, at, "&&")?;
            let rn = self.bool_operand(r, rat, "&&")?;
            l = Typed::Known(
                Node::Bin(BinOp::And, Box::new(ln), Box::new(rn)),
                ScalarTy::Bool,
            );
        }
        Ok(l)
    }

    fn cmp(&mut self) -> Result<Typed, ExprError> {
        let at = self.here();
        let l = self.add()?;
        let op = match self.peek_op() {
            Some("==") => BinOp::Eq,
            Some("!=") => BinOp::Ne,
            Some("<") => BinOp::Lt,
            Some("<=") => BinOp::Le,
            Some(">") => BinOp::Gt,
            Some(">=") => BinOp::Ge,
            _ => return Ok(l),
        };
        let op_at = self.here();
        self.pos += 1;
        let r = self.add()?;
        // Bare identifiers name a variant of the other side's enum.
        let (l, r) = match (l, r) {
            (Typed::Ident(n, o, len), Typed::Known(rn, ScalarTy::Enum(e))) => (
                self.variant(e, &n, o, len)?,
                Typed::Known(rn, ScalarTy::Enum(e)),
            ),
            (Typed::Known(ln, ScalarTy::Enum(e)), Typed::Ident(n, o, len)) => (
                Typed::Known(ln, ScalarTy::Enum(e)),
                self.variant(e, &n, o, len)?,
            ),
            other => other,
        };
        let (ln, lt) = self.known(l)?;
        let (rn, rt) = self.known(r)?;
        let ordered = matches!(op, BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge);
        let (ln, rn) = match (lt, rt) {
            (ScalarTy::Int, ScalarTy::Float) => (Node::ToFloat(Box::new(ln)), rn),
            (ScalarTy::Float, ScalarTy::Int) => (ln, Node::ToFloat(Box::new(rn))),
            (a, b) if a == b => {
                if ordered && matches!(a, ScalarTy::Bool | ScalarTy::Enum(_)) {
                    return self.err(op_at, format!("cannot order values of type {a}"));
                }
                (ln, rn)
            }
            (a, b) => return self.err(at, format!("cannot compare {a} with {b}")),
        };
        Ok(Typed::Known(
            Node::Bin(op, Box::new(ln), Box::new(rn)),
            ScalarTy::Bool,
        ))
    }

    fn variant(
        &self,
        e: &'static EnumType,
        name: &str,
        off: usize,
        len: usize,
    ) -> Result<Typed, ExprError> {
        match e.index_of(name) {
            Some(i) => Ok(Typed::Known(Node::Enum(i), ScalarTy::Enum(e))),
            None => self.err(
                (off, len),
                format!(
                    "`{name}` is not a variant of {} (expected one of {})",
                    e.name,
                    e.variants.join(", ")
                ),
            ),
        }
    }

    fn arith(&self, op: BinOp, l: Typed, r: Typed, at: (usize, usize)) -> Result<Typed, ExprError> {
        let (ln, lt) = self.known(l)?;
        let (rn, rt) = self.known(r)?;
        Ok(match (lt, rt) {
            (ScalarTy::Int, ScalarTy::Int) => {
                Typed::Known(Node::Bin(op, Box::new(ln), Box::new(rn)), ScalarTy::Int)
            }
            (ScalarTy::Float, ScalarTy::Float) => {
                Typed::Known(Node::Bin(op, Box::new(ln), Box::new(rn)), ScalarTy::Float)
            }
            (ScalarTy::Int, ScalarTy::Float) => Typed::Known(
                Node::Bin(op, Box::new(Node::ToFloat(Box::new(ln))), Box::new(rn)),
                ScalarTy::Float,
            ),
            (ScalarTy::Float, ScalarTy::Int) => Typed::Known(
                Node::Bin(op, Box::new(ln), Box::new(Node::ToFloat(Box::new(rn)))),
                ScalarTy::Float,
            ),
            (a, b) => return self.err(at, format!("arithmetic needs numbers, found {a} and {b}")),
        })
    }

    fn add(&mut self) -> Result<Typed, ExprError> {
        let at = self.here();
        let mut l = self.mul()?;
        loop {
            let op = match self.peek_op() {
                Some("+") => BinOp::Add,
                Some("-") => BinOp::Sub,
                _ => return Ok(l),
            };
            self.pos += 1;
            let r = self.mul()?;
            l = self.arith(op, l, r, at)?;
        }
    }

    fn mul(&mut self) -> Result<Typed, ExprError> {
        let at = self.here();
        let mut l = self.unary()?;
        loop {
            let op = match self.peek_op() {
                Some("*") => BinOp::Mul,
                Some("/") => BinOp::Div,
                _ => return Ok(l),
            };
            self.pos += 1;
            let r = self.unary()?;
            l = self.arith(op, l, r, at)?;
        }
    }

    fn unary(&mut self) -> Result<Typed, ExprError> {
        let at = self.here();
        match self.peek_op() {
            Some("!") => {
                self.pos += 1;
                let t = self.unary()?;
                let n = self.bool_operand(t, at, "!")?;
                Ok(Typed::Known(Node::Not(Box::new(n)), ScalarTy::Bool))
            }
            _ if matches!(self.toks.get(self.pos), Some((Tok::Ident(w), ..)) if w == "not") => {
                self.pos += 1;
                let t = self.unary()?;
                let n = self.bool_operand(t, at, "not")?;
                Ok(Typed::Known(Node::Not(Box::new(n)), ScalarTy::Bool))
            }
            Some("-") => {
                self.pos += 1;
                let t = self.unary()?;
                let (n, ty) = self.known(t)?;
                if !matches!(ty, ScalarTy::Int | ScalarTy::Float) {
                    return self.err(at, format!("cannot negate a {ty}"));
                }
                Ok(Typed::Known(Node::Neg(Box::new(n)), ty))
            }
            _ => self.primary(),
        }
    }

    fn primary(&mut self) -> Result<Typed, ExprError> {
        let Some((tok, off, len)) = self.toks.get(self.pos).cloned() else {
            return self.err((self.src_len, 0), "the condition ends too early".into());
        };
        self.pos += 1;
        Ok(match tok {
            Tok::Int(i) => Typed::Known(Node::Int(i), ScalarTy::Int),
            Tok::Float(x) => Typed::Known(Node::Float(x), ScalarTy::Float),
            Tok::Str(s) => Typed::Known(Node::Str(s), ScalarTy::Str),
            Tok::Ident(name) => Typed::Ident(name, off, len),
            Tok::Key(name, root) => {
                let (slot, ty) = self.resolver.resolve(&name, root).map_err(|m| ExprError {
                    offset: off,
                    len,
                    message: m,
                })?;
                self.keys.push((name.clone(), off));
                let sty = match ty {
                    Type::Bool => ScalarTy::Bool,
                    Type::Int => ScalarTy::Int,
                    Type::Float => ScalarTy::Float,
                    Type::Str => ScalarTy::Str,
                    Type::Enum(e) => ScalarTy::Enum(e),
                    other => {
                        return self.err(
                            (off, len),
                            format!("`{{{name}}}` is a {other}; conditions compare bools, numbers, strings and enums"),
                        );
                    }
                };
                Typed::Known(Node::Slot(slot, sty), sty)
            }
            Tok::LParen => {
                let inner = self.or()?;
                match self.toks.get(self.pos) {
                    Some((Tok::RParen, ..)) => self.pos += 1,
                    _ => return self.err((off, len), "unclosed `(`".into()),
                }
                inner
            }
            Tok::RParen | Tok::Op(_) => return self.err((off, len), "expected a value".into()),
        })
    }
}

// ---------------------------------------------------------------- evaluation

fn eval<'a>(n: &'a Node, bb: &'a Blackboard) -> Result<Scalar<'a>, EvalError> {
    Ok(match n {
        Node::Bool(b) => Scalar::Bool(*b),
        Node::Int(i) => Scalar::Int(*i),
        Node::Float(x) => Scalar::Float(*x),
        Node::Str(s) => Scalar::Str(s),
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
        Node::Neg(inner) => match eval(inner, bb)? {
            Scalar::Int(i) => Scalar::Int(i.checked_neg().ok_or(EvalError::Overflow("-"))?),
            Scalar::Float(x) => Scalar::Float(-x),
            _ => return Err(EvalError::Mismatch("-")),
        },
        Node::Bin(BinOp::And, l, r) => Scalar::Bool(truthy(eval(l, bb)?) && truthy(eval(r, bb)?)),
        Node::Bin(BinOp::Or, l, r) => Scalar::Bool(truthy(eval(l, bb)?) || truthy(eval(r, bb)?)),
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
        (Value::Str(s), ScalarTy::Str) => Scalar::Str(s),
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

impl From<ScalarTy> for Type {
    fn from(t: ScalarTy) -> Type {
        match t {
            ScalarTy::Bool => Type::Bool,
            ScalarTy::Int => Type::Int,
            ScalarTy::Float => Type::Float,
            ScalarTy::Str => Type::Str,
            ScalarTy::Enum(e) => Type::Enum(e),
        }
    }
}

fn truthy(s: Scalar) -> bool {
    matches!(s, Scalar::Bool(true))
}

fn binary<'a>(op: BinOp, l: Scalar<'a>, r: Scalar<'a>) -> Result<Scalar<'a>, EvalError> {
    use std::cmp::Ordering;
    let ord: Option<Ordering> = match (l, r) {
        (Scalar::Int(a), Scalar::Int(b)) => Some(a.cmp(&b)),
        (Scalar::Float(a), Scalar::Float(b)) => a.partial_cmp(&b),
        (Scalar::Str(a), Scalar::Str(b)) => Some(a.cmp(b)),
        (Scalar::Bool(a), Scalar::Bool(b)) => Some(a.cmp(&b)),
        (Scalar::Enum(a), Scalar::Enum(b)) => Some(a.cmp(&b)),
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
        BinOp::And | BinOp::Or => return Err(EvalError::Mismatch(op.symbol())),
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
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static GRIP: EnumType = EnumType {
        name: "Grip",
        variants: &["Open", "Closed"],
    };

    fn board() -> (
        Blackboard,
        impl FnMut(&str, bool) -> Result<(SlotId, Type), String>,
    ) {
        let mut bb = Blackboard::new();
        let f = bb.add_slot("force", Type::Float, Some(Value::Float(3.0)));
        let n = bb.add_slot("attempts", Type::Int, Some(Value::Int(2)));
        let d = bb.add_slot("dropped", Type::Bool, Some(Value::Bool(false)));
        let g = bb.add_slot("grip", Type::Enum(&GRIP), Some(Value::Enum(&GRIP, 1)));
        let p = bb.add_slot("pose", Type::Pose, None);
        let resolve = move |k: &str, _root: bool| match k {
            "force" => Ok((f, Type::Float)),
            "attempts" => Ok((n, Type::Int)),
            "dropped" => Ok((d, Type::Bool)),
            "grip" => Ok((g, Type::Enum(&GRIP))),
            "pose" => Ok((p, Type::Pose)),
            _ => Err(format!("unknown key `{k}`")),
        };
        (bb, resolve)
    }

    fn check(src: &str) -> Result<bool, ExprError> {
        let (bb, mut r) = board();
        Ok(Expr::compile(src, &mut r)?.eval(&bb).unwrap())
    }

    #[test]
    fn comparisons_and_logic_evaluate_on_typed_values() {
        assert!(check("{force} > 2.5 && !{dropped}").unwrap());
        assert!(!check("{force} > 2.5 && {dropped}").unwrap());
        assert!(check("{attempts} >= 3 || {grip} == Closed").unwrap());
        assert!(check("{attempts} * 2 == 4").unwrap());
        assert!(
            check("{attempts} < {force}").unwrap(),
            "int widens to float"
        );
        assert!(check("not ({force} - 1 < 0) and true").unwrap());
        assert!(
            check("(1 + 2) * 3 == 9 && 1 + 2 * 3 == 7").unwrap(),
            "precedence"
        );
    }

    #[test]
    fn type_errors_are_located() {
        let e = check("{force} > 2 && {grip} == Ajar").unwrap_err();
        assert_eq!(e.offset, 25);
        assert!(e.message.contains("not a variant of Grip"), "{}", e.message);
        let e = check("{force} + 1").unwrap_err();
        assert!(e.message.contains("must be a bool"));
        let e = check("{force} == \"heavy\"").unwrap_err();
        assert!(e.message.contains("cannot compare float with string"));
        let e = check("{pose} == 1").unwrap_err();
        assert!(e.message.contains("is a pose"));
        let e = check("{forse} > 1").unwrap_err();
        assert_eq!((e.offset, e.len), (0, 7));
        let e = check("force > 1").unwrap_err();
        assert!(e.message.contains("written `{force}`"));
        assert!(
            check("({force} > 1")
                .unwrap_err()
                .message
                .contains("unclosed")
        );
        assert!(
            check("{force} > ")
                .unwrap_err()
                .message
                .contains("ends too early")
        );
    }

    #[test]
    fn unset_keys_fail_at_run_time_with_their_name() {
        let mut bb = Blackboard::new();
        let s = bb.add_slot("x", Type::Int, None);
        let mut r = |_: &str, _: bool| Ok((s, Type::Int));
        let e = Expr::compile("{x} == 1", &mut r).unwrap();
        assert_eq!(e.eval(&bb), Err(EvalError::Unset("x".into())));
    }

    fn eval_with(src: &str, ty: Type, value: Value) -> Result<bool, EvalError> {
        let mut bb = Blackboard::new();
        let s = bb.add_slot("x", ty.clone(), Some(value));
        let mut r = |_: &str, _: bool| Ok((s, ty.clone()));
        Expr::compile(src, &mut r).unwrap().eval(&bb)
    }

    #[test]
    fn integer_overflow_and_division_by_zero_are_errors_not_wrapped_numbers() {
        let max = Value::Int(i64::MAX);
        assert_eq!(
            eval_with("{x} + 1 > 0", Type::Int, max.clone()),
            Err(EvalError::Overflow("+"))
        );
        assert_eq!(
            eval_with("{x} * 2 > 0", Type::Int, max),
            Err(EvalError::Overflow("*"))
        );
        let min = Value::Int(i64::MIN);
        assert_eq!(
            eval_with("-{x} > 0", Type::Int, min.clone()),
            Err(EvalError::Overflow("-"))
        );
        assert_eq!(
            eval_with("{x} / -1 > 0", Type::Int, min),
            Err(EvalError::Overflow("/"))
        );
        assert_eq!(
            eval_with("1 / {x} == 0", Type::Int, Value::Int(0)),
            Err(EvalError::DivisionByZero)
        );
        assert_eq!(
            eval_with("7 / {x} == 3", Type::Int, Value::Int(2)),
            Ok(true)
        );
        // Floats follow IEEE 754: 1 / 0 is infinite, not an error.
        assert_eq!(
            eval_with("1.0 / {x} > 1e300", Type::Float, Value::Float(0.0)),
            Ok(true)
        );
    }

    #[test]
    fn a_key_holding_another_type_than_checked_is_an_error_not_a_panic() {
        let mut bb = Blackboard::new();
        // A slot of type `any` lets a float in where the condition was compiled for an int.
        let s = bb.add_slot("n", Type::Any, Some(Value::Float(2.5)));
        let mut r = |_: &str, _: bool| Ok((s, Type::Int));
        let e = Expr::compile("{n} + 1 > 0", &mut r).unwrap().eval(&bb);
        assert_eq!(
            e,
            Err(EvalError::WrongType {
                key: "n".into(),
                found: "a float".into(),
                expected: "an int".into()
            })
        );
        assert!(e.unwrap_err().to_string().contains("checked for an int"));
    }
}
