//! Conditions and scripts over blackboard values: a small, typed language.
//!
//! A **condition** (the `Condition` leaf, `Precondition`, `_skipIf` and the other
//! pre-conditions) is a bool expression: `{grip_force} > 2.5 && !{object_dropped}`,
//! `{mode} == Open || {attempts} >= 3`. A **script** (the `Script` leaf, `_onSuccess` and
//! the other post-conditions) is a list of statements separated by `;`, each an assignment
//! or an expression: `{attempts} += 1; {state} := 'retrying'`. A condition may assign too
//! (BT.CPP's ScriptCondition may); its last statement gives the result.
//!
//! Blackboard keys are written `{key}` (`{@key}` names the root tree's key); literals are
//! numbers (`0x1F` in hex), `true`/`false`, quoted strings and bare enum variants.
//! Operators, loosest first: assignment `:= = += -= *= /=`, the ternary `c ? a : b`,
//! `&&` / `||` (not mixed without parentheses), comparisons (chained: `0 < {x} < 1`),
//! `| ^`, `&`, string concatenation `..`, `+ -` (`+` also joins strings), `* /`, unary
//! `! - ~` (`and`, `or`, `not` are accepted for `&&`, `||`, `!`). This is BehaviorTree.CPP's
//! script language, typed: `engine/docs/semantics.md` lists where the two differ.
//!
//! Everything is parsed and type-checked when the tree is built: an int stays an int
//! (overflow and division by zero are errors, never wrapped), a key keeps its type, and an
//! assignment of another type is a validation error. Evaluation walks a small AST and
//! allocates only for strings it builds.

mod eval;
mod lex;
mod parse;

use super::blackboard::{Blackboard, SlotId};
use super::value::{EnumType, Type};
use lex::Tok;
use parse::Parser;

/// An error in an expression, located by byte offset within the expression text.
#[derive(Debug, Clone, PartialEq)]
pub struct ExprError {
    pub offset: usize,
    pub len: usize,
    pub message: String,
}

/// A compiled, type-checked condition or script.
#[derive(Debug, Clone)]
pub struct Expr {
    stmts: Vec<Stmt>,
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
    BitAnd,
    BitOr,
    BitXor,
    Concat,
}

/// An assignment's operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AssignOp {
    /// `:=`
    Create,
    /// `=`
    Set,
    /// `+=`
    Add,
    /// `-=`
    Sub,
    /// `*=`
    Mul,
    /// `/=`
    Div,
}

impl AssignOp {
    fn from_symbol(s: &str) -> Option<AssignOp> {
        Some(match s {
            ":=" => AssignOp::Create,
            "=" => AssignOp::Set,
            "+=" => AssignOp::Add,
            "-=" => AssignOp::Sub,
            "*=" => AssignOp::Mul,
            "/=" => AssignOp::Div,
            _ => return None,
        })
    }

    /// Compound assignments read the key before writing it.
    pub fn reads_target(self) -> bool {
        !matches!(self, AssignOp::Create | AssignOp::Set)
    }

    fn binop(self) -> BinOp {
        match self {
            AssignOp::Add => BinOp::Add,
            AssignOp::Sub => BinOp::Sub,
            AssignOp::Mul => BinOp::Mul,
            _ => BinOp::Div,
        }
    }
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
    BitNot(Box<Node>),
    Bin(BinOp, Box<Node>, Box<Node>),
    Ternary(Box<Node>, Box<Node>, Box<Node>),
    /// Int operand used where a float is needed.
    ToFloat(Box<Node>),
}

#[derive(Debug, Clone)]
enum Stmt {
    Eval(Node, ScalarTy),
    /// `value` is already the key's new value (compound operators read the key in it).
    Assign {
        slot: SlotId,
        ty: ScalarTy,
        value: Node,
    },
}

impl Stmt {
    fn ty(&self) -> ScalarTy {
        match self {
            Stmt::Eval(_, t) | Stmt::Assign { ty: t, .. } => *t,
        }
    }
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
    #[error("{0}")]
    Write(#[from] super::blackboard::TypeMismatch),
}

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

impl Expr {
    /// Parses and type-checks a condition: its last statement must be a bool.
    pub fn compile<R: KeyResolver>(src: &str, resolver: &mut R) -> Result<Expr, ExprError> {
        let e = Expr::compile_script(src, resolver)?;
        match e.stmts.last().map(Stmt::ty) {
            Some(ScalarTy::Bool) => Ok(e),
            ty => Err(ExprError {
                offset: 0,
                len: src.len(),
                message: format!(
                    "a condition must be a bool, this is {}",
                    ty.map(|t| Type::from(t).with_article()).unwrap_or_default()
                ),
            }),
        }
    }

    /// Parses and type-checks a script: statements of any type.
    pub fn compile_script<R: KeyResolver>(src: &str, resolver: &mut R) -> Result<Expr, ExprError> {
        let toks = lex::lex(src)?;
        if toks.is_empty() {
            return Err(ExprError {
                offset: 0,
                len: src.len(),
                message: "empty expression".into(),
            });
        }
        let mut p = Parser {
            toks,
            pos: 0,
            src_len: src.len(),
            resolver,
            keys: Vec::new(),
            hint: None,
        };
        let stmts = p.program()?;
        Ok(Expr {
            stmts,
            keys: p.keys,
        })
    }

    /// Runs the statements and returns the last one's value as a condition's result.
    pub fn eval(&self, bb: &mut Blackboard) -> Result<bool, EvalError> {
        match self.run(bb)? {
            Some(eval::Owned::Bool(b)) => Ok(b),
            _ => Err(EvalError::Mismatch("condition")),
        }
    }

    /// Runs the statements (a script); the value of the last one, if any.
    fn run(&self, bb: &mut Blackboard) -> Result<Option<eval::Owned>, EvalError> {
        let mut last = None;
        for s in &self.stmts {
            last = Some(eval::statement(s, bb)?);
        }
        Ok(last)
    }

    /// Runs a script for its assignments.
    pub fn execute(&self, bb: &mut Blackboard) -> Result<(), EvalError> {
        self.run(bb).map(|_| ())
    }

    /// Whether the expression assigns to a key.
    pub fn assigns(&self) -> bool {
        self.stmts.iter().any(|s| matches!(s, Stmt::Assign { .. }))
    }
}

/// An assignment found by [`shape`], before any key is typed.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// The key as written between the braces (`@name` for a root key).
    pub key: String,
    pub op: AssignOp,
    /// Byte range of the key, and of the assigned value, in the source.
    pub key_at: std::ops::Range<usize>,
    pub value_at: std::ops::Range<usize>,
}

/// What a condition or script reads and writes, from its tokens alone (for planning,
/// before any key has a type).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Shape {
    /// Keys read, as written between the braces (`@name` for a root key).
    pub reads: Vec<String>,
    pub assignments: Vec<Assignment>,
}

/// The keys an expression reads and the assignments it makes; an expression that does not
/// lex has the error (reported again when it is compiled).
pub fn shape(src: &str) -> Result<Shape, ExprError> {
    let toks = lex::lex(src)?;
    let mut out = Shape::default();
    let name = |k: &str, root: bool| if root { format!("@{k}") } else { k.to_string() };
    let mut start = 0;
    while start < toks.len() {
        let end = toks[start..]
            .iter()
            .position(|(t, ..)| *t == Tok::Op(";"))
            .map(|i| start + i)
            .unwrap_or(toks.len());
        let stmt = &toks[start..end];
        let mut rest = stmt;
        if let [(Tok::Key(k, root), ko, kl), (Tok::Op(o), ..), value @ ..] = stmt
            && let Some(op) = AssignOp::from_symbol(o)
        {
            if op.reads_target() {
                out.reads.push(name(k, *root));
            }
            let value_at = match (value.first(), value.last()) {
                (Some((_, a, _)), Some((_, b, l))) => *a..b + l,
                _ => src.len()..src.len(),
            };
            out.assignments.push(Assignment {
                key: name(k, *root),
                op,
                key_at: *ko..ko + kl,
                value_at,
            });
            rest = value;
        }
        for (t, ..) in rest {
            if let Tok::Key(k, root) = t {
                out.reads.push(name(k, *root));
            }
        }
        start = end + 1;
    }
    Ok(out)
}

/// The type of a single expression (an assignment's value), if it can be typed with the
/// keys `resolver` knows.
pub fn type_of<R: KeyResolver>(src: &str, resolver: &mut R) -> Result<Type, ExprError> {
    let mut p = Parser {
        toks: lex::lex(src)?,
        pos: 0,
        src_len: src.len(),
        resolver,
        keys: Vec::new(),
        hint: None,
    };
    match p.program()?.as_slice() {
        [s] => Ok(s.ty().into()),
        _ => p.err((0, src.len()), "not a single expression".into()),
    }
}

#[cfg(test)]
mod tests;
