//! Parser and type checker: tokens to a typed program, in one pass.
//!
//! Precedence, loosest first: statements `;`, assignment (`:=  =  +=  -=  *=  /=`), the
//! ternary `c ? a : b`, logic (`&&`, `||`: mixing the two needs parentheses, because
//! BT.CPP gives them one precedence and C gives `&&` a tighter one), comparisons (chained:
//! `a < b < c` is `a < b && b < c`, as in BT.CPP), `|` `^`, `&`, concatenation `..`,
//! `+ -`, `* /`, unary `! - ~`, parentheses.

use super::lex::Tok;
use super::{AssignOp, BinOp, ExprError, KeyResolver, Node, ScalarTy, Stmt};
use crate::tree::value::{EnumType, Type};

/// A parsed but not yet typed operand: a bare identifier stays unresolved until the other
/// side of a comparison (or the key it is assigned to) tells which enum it names.
pub(super) enum Typed {
    Known(Node, ScalarTy),
    Ident(String, usize, usize),
}

pub(super) struct Parser<'a, R> {
    pub toks: Vec<(Tok, usize, usize)>,
    pub pos: usize,
    pub src_len: usize,
    pub resolver: &'a mut R,
    /// The keys read, with their offsets (for validation).
    pub keys: Vec<(String, usize)>,
    /// The type of the key being assigned, while its value is parsed.
    pub hint: Option<ScalarTy>,
}

pub(super) type Result<T> = std::result::Result<T, ExprError>;

impl<R: KeyResolver> Parser<'_, R> {
    /// `stmt (';' stmt)* ';'?`, to the end of the input.
    pub fn program(&mut self) -> Result<Vec<Stmt>> {
        let mut out = Vec::new();
        loop {
            out.push(self.statement()?);
            match self.toks.get(self.pos) {
                None => return Ok(out),
                Some((Tok::Op(";"), ..)) => {
                    self.pos += 1;
                    if self.pos == self.toks.len() {
                        return Ok(out);
                    }
                }
                Some((Tok::Op(o), off, len)) if AssignOp::from_symbol(o).is_some() => {
                    return self.err(
                        (*off, *len),
                        "an assignment needs a blackboard key on its left: `{key} := value`".into(),
                    );
                }
                Some((_, off, len)) => {
                    return self.err(
                        (*off, *len),
                        "unexpected token: statements are separated by `;`".into(),
                    );
                }
            }
        }
    }

    fn statement(&mut self) -> Result<Stmt> {
        let op = match (self.toks.get(self.pos), self.toks.get(self.pos + 1)) {
            (Some((Tok::Key(..), ..)), Some((Tok::Op(o), ..))) => AssignOp::from_symbol(o),
            _ => None,
        };
        let Some(op) = op else {
            let (node, ty) = self.expression()?;
            return Ok(Stmt::Eval(node, ty));
        };
        let Some((Tok::Key(name, root), off, len)) = self.toks.get(self.pos).cloned() else {
            unreachable!("matched above")
        };
        self.pos += 2;
        let (slot, ty) = self.resolve(&name, root, off, len)?;
        if op.reads_target() {
            self.keys.push((name.clone(), off));
        }
        let at = self.here();
        self.hint = Some(ty);
        let value = self.ternary();
        self.hint = None;
        let value = match op {
            AssignOp::Create | AssignOp::Set => self.coerce(value?, ty, at, assign_to(&name))?,
            _ => {
                let target = Typed::Known(Node::Slot(slot, ty), ty);
                let (n, t) = self.arith(op.binop(), target, value?, at)?;
                self.coerce(Typed::Known(n, t), ty, at, assign_to(&name))?
            }
        };
        Ok(Stmt::Assign { slot, ty, value })
    }

    fn expression(&mut self) -> Result<(Node, ScalarTy)> {
        let t = self.ternary()?;
        self.known(t)
    }

    fn resolve(
        &mut self,
        name: &str,
        root: bool,
        off: usize,
        len: usize,
    ) -> Result<(super::SlotId, ScalarTy)> {
        let (slot, ty) = self.resolver.resolve(name, root).map_err(|m| ExprError {
            offset: off,
            len,
            message: m,
        })?;
        let sty = match ty {
            Type::Bool => ScalarTy::Bool,
            Type::Int => ScalarTy::Int,
            Type::Float => ScalarTy::Float,
            Type::Str => ScalarTy::Str,
            Type::Enum(e) => ScalarTy::Enum(e),
            other => {
                return self.err(
                    (off, len),
                    format!(
                        "`{{{name}}}` is {}; scripts work on bools, numbers, strings and enums",
                        other.with_article()
                    ),
                );
            }
        };
        Ok((slot, sty))
    }

    /// `value` as a value of type `want`: an int widens to a float, a bare name is a variant
    /// of `want`'s enum; anything else is the error `mismatch(found, want)` at `at`.
    fn coerce(
        &self,
        value: Typed,
        want: ScalarTy,
        at: (usize, usize),
        mismatch: impl FnOnce(ScalarTy, ScalarTy) -> String,
    ) -> Result<Node> {
        let value = match (value, want) {
            (Typed::Ident(n, o, l), ScalarTy::Enum(e)) => self.variant(e, &n, o, l)?,
            (v, _) => v,
        };
        let (n, ty) = self.known(value)?;
        match (ty, want) {
            (a, b) if a == b => Ok(n),
            (ScalarTy::Int, ScalarTy::Float) => Ok(Node::ToFloat(Box::new(n))),
            (a, b) => self.err(at, mismatch(a, b)),
        }
    }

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

    pub fn err<T>(&self, (offset, len): (usize, usize), message: String) -> Result<T> {
        Err(ExprError {
            offset,
            len,
            message,
        })
    }

    pub fn known(&self, t: Typed) -> Result<(Node, ScalarTy)> {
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

    fn bool_operand(&self, t: Typed, at: (usize, usize), op: &str) -> Result<Node> {
        let (n, ty) = self.known(t)?;
        if ty != ScalarTy::Bool {
            return self.err(at, format!("`{op}` needs bool operands, found {ty}"));
        }
        Ok(n)
    }

    fn int_operand(&self, t: Typed, at: (usize, usize), op: &str) -> Result<Node> {
        let (n, ty) = self.known(t)?;
        if ty != ScalarTy::Int {
            return self.err(at, format!("`{op}` needs int operands, found {ty}"));
        }
        Ok(n)
    }

    fn ternary(&mut self) -> Result<Typed> {
        let at = self.here();
        let cond = self.logic()?;
        if self.peek_op() != Some("?") {
            return Ok(cond);
        }
        let cond = self.bool_operand(cond, at, "?")?;
        self.pos += 1;
        let then_at = self.here();
        let then = self.ternary()?;
        if self.peek_op() != Some(":") {
            return self.err(self.here(), "expected `:` of the `? :`".into());
        }
        self.pos += 1;
        let else_at = self.here();
        let otherwise = self.ternary()?;
        // A bare name takes the other branch's enum.
        let ty = match (&then, &otherwise) {
            (Typed::Known(_, a), Typed::Known(_, b)) => match (a, b) {
                (ScalarTy::Int, ScalarTy::Float) | (ScalarTy::Float, ScalarTy::Int) => {
                    ScalarTy::Float
                }
                (a, b) if a == b => *a,
                (a, b) => return self.err(else_at, branches_differ(*a, *b)),
            },
            (Typed::Known(_, t), Typed::Ident(..)) | (Typed::Ident(..), Typed::Known(_, t)) => *t,
            // Two bare names: variants of the assigned key's enum, else true/false.
            (Typed::Ident(..), Typed::Ident(..)) => match self.hint {
                Some(t @ ScalarTy::Enum(_)) => t,
                _ => ScalarTy::Bool,
            },
        };
        let then = self.coerce(then, ty, then_at, branches_differ)?;
        let otherwise = self.coerce(otherwise, ty, else_at, branches_differ)?;
        Ok(Typed::Known(
            Node::Ternary(Box::new(cond), Box::new(then), Box::new(otherwise)),
            ty,
        ))
    }

    /// `&&` and `||`; a chain must use one of them, or parentheses.
    fn logic(&mut self) -> Result<Typed> {
        let at = self.here();
        let mut l = self.cmp()?;
        let mut chain: Option<&'static str> = None;
        while let Some(op @ ("&&" | "||")) = self.peek_op() {
            if chain.is_some_and(|c| c != op) {
                return self.err(
                    self.here(),
                    "`&&` and `||` mixed without parentheses: write `(a && b) || c` or `a && (b || c)` (BT.CPP reads `a || b && c` as `(a || b) && c`, C as `a || (b && c)`)".into(),
                );
            }
            chain = Some(op);
            self.pos += 1;
            let rat = self.here();
            let r = self.cmp()?;
            let ln = self.bool_operand(l, at, op)?;
            let rn = self.bool_operand(r, rat, op)?;
            let bin = if op == "&&" { BinOp::And } else { BinOp::Or };
            l = Typed::Known(Node::Bin(bin, Box::new(ln), Box::new(rn)), ScalarTy::Bool);
        }
        Ok(l)
    }

    /// Comparisons; `a < b <= c` means `a < b && b <= c` (BT.CPP's chained comparisons).
    fn cmp(&mut self) -> Result<Typed> {
        let at = self.here();
        let first = self.bit_or()?;
        let mut left = first;
        let mut result: Option<Node> = None;
        loop {
            let op = match self.peek_op() {
                Some("==") => BinOp::Eq,
                Some("!=") => BinOp::Ne,
                Some("<") => BinOp::Lt,
                Some("<=") => BinOp::Le,
                Some(">") => BinOp::Gt,
                Some(">=") => BinOp::Ge,
                _ => break,
            };
            let op_at = self.here();
            self.pos += 1;
            let right = self.bit_or()?;
            let (l, r) = self.pair(left, right)?;
            let ((ln, lt), (rn, rt)) = (l, r);
            let ordered = matches!(op, BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge);
            let (lc, rc) = match (lt, rt) {
                (ScalarTy::Int, ScalarTy::Float) => (Node::ToFloat(Box::new(ln)), rn.clone()),
                (ScalarTy::Float, ScalarTy::Int) => (ln, Node::ToFloat(Box::new(rn.clone()))),
                (a, b) if a == b => {
                    if ordered && matches!(a, ScalarTy::Bool | ScalarTy::Enum(_)) {
                        return self.err(op_at, format!("cannot order values of type {a}"));
                    }
                    (ln, rn.clone())
                }
                (a, b) => return self.err(at, format!("cannot compare {a} with {b}")),
            };
            let this = Node::Bin(op, Box::new(lc), Box::new(rc));
            result = Some(match result {
                None => this,
                Some(prev) => Node::Bin(BinOp::And, Box::new(prev), Box::new(this)),
            });
            left = Typed::Known(rn, rt);
        }
        Ok(match result {
            Some(n) => Typed::Known(n, ScalarTy::Bool),
            None => left,
        })
    }

    /// Both sides of a comparison typed; a bare name on one side is a variant of the other
    /// side's enum.
    fn pair(&self, l: Typed, r: Typed) -> Result<((Node, ScalarTy), (Node, ScalarTy))> {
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
        Ok((self.known(l)?, self.known(r)?))
    }

    fn variant(&self, e: &'static EnumType, name: &str, off: usize, len: usize) -> Result<Typed> {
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

    fn bit_or(&mut self) -> Result<Typed> {
        let at = self.here();
        let mut l = self.bit_and()?;
        while let Some(op @ ("|" | "^")) = self.peek_op() {
            self.pos += 1;
            let rat = self.here();
            let r = self.bit_and()?;
            let ln = self.int_operand(l, at, op)?;
            let rn = self.int_operand(r, rat, op)?;
            let bin = if op == "|" {
                BinOp::BitOr
            } else {
                BinOp::BitXor
            };
            l = Typed::Known(Node::Bin(bin, Box::new(ln), Box::new(rn)), ScalarTy::Int);
        }
        Ok(l)
    }

    fn bit_and(&mut self) -> Result<Typed> {
        let at = self.here();
        let mut l = self.concat()?;
        while self.peek_op() == Some("&") {
            self.pos += 1;
            let rat = self.here();
            let r = self.concat()?;
            let ln = self.int_operand(l, at, "&")?;
            let rn = self.int_operand(r, rat, "&")?;
            l = Typed::Known(
                Node::Bin(BinOp::BitAnd, Box::new(ln), Box::new(rn)),
                ScalarTy::Int,
            );
        }
        Ok(l)
    }

    /// `a .. b`: strings joined; a number or bool on either side is written out.
    fn concat(&mut self) -> Result<Typed> {
        let at = self.here();
        let mut l = self.add()?;
        while self.peek_op() == Some("..") {
            self.pos += 1;
            let r = self.add()?;
            let (ln, lt) = self.known(l)?;
            let (rn, rt) = self.known(r)?;
            let joinable = |t| !matches!(t, ScalarTy::Enum(_));
            if (lt != ScalarTy::Str && rt != ScalarTy::Str) || !joinable(lt) || !joinable(rt) {
                return self.err(
                    at,
                    format!(
                        "`..` joins a string with a string, number or bool, found {lt} and {rt}"
                    ),
                );
            }
            l = Typed::Known(
                Node::Bin(BinOp::Concat, Box::new(ln), Box::new(rn)),
                ScalarTy::Str,
            );
        }
        Ok(l)
    }

    pub fn arith(
        &self,
        op: BinOp,
        l: Typed,
        r: Typed,
        at: (usize, usize),
    ) -> Result<(Node, ScalarTy)> {
        let (ln, lt) = self.known(l)?;
        let (rn, rt) = self.known(r)?;
        let bin = |a, b| Node::Bin(op, Box::new(a), Box::new(b));
        let float = |n| Node::ToFloat(Box::new(n));
        Ok(match (lt, rt) {
            (ScalarTy::Int, ScalarTy::Int) => (bin(ln, rn), ScalarTy::Int),
            (ScalarTy::Float, ScalarTy::Float) => (bin(ln, rn), ScalarTy::Float),
            (ScalarTy::Int, ScalarTy::Float) => (bin(float(ln), rn), ScalarTy::Float),
            (ScalarTy::Float, ScalarTy::Int) => (bin(ln, float(rn)), ScalarTy::Float),
            (ScalarTy::Str, ScalarTy::Str) if op == BinOp::Add => (
                Node::Bin(BinOp::Concat, Box::new(ln), Box::new(rn)),
                ScalarTy::Str,
            ),
            (a, b) => return self.err(at, format!("arithmetic needs numbers, found {a} and {b}")),
        })
    }

    fn add(&mut self) -> Result<Typed> {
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
            let (n, t) = self.arith(op, l, r, at)?;
            l = Typed::Known(n, t);
        }
    }

    fn mul(&mut self) -> Result<Typed> {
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
            let (n, t) = self.arith(op, l, r, at)?;
            l = Typed::Known(n, t);
        }
    }

    fn unary(&mut self) -> Result<Typed> {
        let at = self.here();
        let not_word = matches!(self.toks.get(self.pos), Some((Tok::Ident(w), ..)) if w == "not");
        match self.peek_op() {
            Some("!") => {
                self.pos += 1;
                let t = self.unary()?;
                let n = self.bool_operand(t, at, "!")?;
                Ok(Typed::Known(Node::Not(Box::new(n)), ScalarTy::Bool))
            }
            _ if not_word => {
                self.pos += 1;
                let t = self.unary()?;
                let n = self.bool_operand(t, at, "not")?;
                Ok(Typed::Known(Node::Not(Box::new(n)), ScalarTy::Bool))
            }
            Some("~") => {
                self.pos += 1;
                let t = self.unary()?;
                let n = self.int_operand(t, at, "~")?;
                Ok(Typed::Known(Node::BitNot(Box::new(n)), ScalarTy::Int))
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

    fn primary(&mut self) -> Result<Typed> {
        let Some((tok, off, len)) = self.toks.get(self.pos).cloned() else {
            return self.err((self.src_len, 0), "the expression ends too early".into());
        };
        self.pos += 1;
        Ok(match tok {
            Tok::Int(i) => Typed::Known(Node::Int(i), ScalarTy::Int),
            Tok::Float(x) => Typed::Known(Node::Float(x), ScalarTy::Float),
            Tok::Str(s) => Typed::Known(Node::Str(s), ScalarTy::Str),
            Tok::Ident(name) => Typed::Ident(name, off, len),
            Tok::Key(name, root) => {
                let (slot, ty) = self.resolve(&name, root, off, len)?;
                self.keys.push((name, off));
                Typed::Known(Node::Slot(slot, ty), ty)
            }
            Tok::LParen => {
                let inner = self.ternary()?;
                match self.toks.get(self.pos) {
                    Some((Tok::RParen, ..)) => self.pos += 1,
                    _ => return self.err((off, len), "unclosed `(`".into()),
                }
                inner
            }
            Tok::Op(o) if AssignOp::from_symbol(o).is_some() => {
                return self.err(
                    (off, len),
                    "an assignment needs a blackboard key on its left: `{key} := value`".into(),
                );
            }
            Tok::RParen | Tok::Op(_) => return self.err((off, len), "expected a value".into()),
        })
    }
}

/// The error of an assignment to `key` of a value of another type.
fn assign_to(key: &str) -> impl FnOnce(ScalarTy, ScalarTy) -> String + '_ {
    move |found, want| {
        format!(
            "cannot assign {} to `{{{key}}}`, which is {}",
            Type::from(found).with_article(),
            Type::from(want).with_article()
        )
    }
}

/// The error of a ternary whose branches have different types.
fn branches_differ(a: ScalarTy, b: ScalarTy) -> String {
    format!("the branches of `? :` have different types: {a} and {b}")
}
