//! A RON reader that keeps the source position of every value.
//!
//! The `ron` crate deserialises into serde types but drops positions once a value is
//! parsed, and tendon must name file:line:col for every semantic error in a tree file
//! (unknown node kind, mistyped port, ...). So tree files are read by this small parser into
//! a spanned syntax tree ([`Ast`]); rig and world files, whose errors are all serde errors,
//! still go through `ron` directly.
//!
//! The grammar is RON's: `// line` and nested `/* block */` comments, unit/struct/tuple
//! forms `Name`, `Name(a: 1)`, `Name(1, 2)`, `(..)`, lists `[..]`, maps `{k: v}`, strings
//! with escapes and raw strings `r#"..."#`, chars, integers (decimal, `0x`, `0b`, `0o`,
//! underscores), floats (`1.5`, `1e-3`, `inf`, `NaN`), `true`/`false`, trailing commas.
//! One extension: a struct may mix named and positional fields, so that a decorator reads
//! `Retry(attempts: 3, Approach(...))`.

use super::source::{FileId, Span};

/// A value with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ast {
    pub kind: AstKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum AstKind {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Char(char),
    /// A bare identifier: a unit struct, enum variant or node kind without arguments.
    Ident(String),
    /// `Name(...)` or `(...)`.
    Struct {
        name: Option<(String, Span)>,
        fields: Vec<Field>,
    },
    List(Vec<Ast>),
    Map(Vec<(Ast, Ast)>),
}

impl Ast {
    /// The AST as RON text, on one line (a node, a literal, a list of them).
    pub fn to_ron(&self) -> String {
        let mut out = String::new();
        self.write_ron(&mut out, None);
        out
    }

    /// The AST as RON text, one child node per line, indented from `indent` levels.
    pub fn to_ron_pretty(&self, indent: usize) -> String {
        let mut out = String::new();
        self.write_ron(&mut out, Some(indent));
        out
    }

    fn write_ron(&self, out: &mut String, indent: Option<usize>) {
        use std::fmt::Write as _;
        let list = |out: &mut String, items: &[&Ast], indent: Option<usize>| {
            out.push('[');
            match indent {
                Some(d) if !items.is_empty() => {
                    for a in items {
                        out.push('\n');
                        out.push_str(&"    ".repeat(d + 1));
                        a.write_ron(out, Some(d + 1));
                        out.push(',');
                    }
                    out.push('\n');
                    out.push_str(&"    ".repeat(d));
                }
                _ => {
                    for (i, a) in items.iter().enumerate() {
                        if i > 0 {
                            out.push_str(", ");
                        }
                        a.write_ron(out, None);
                    }
                }
            }
            out.push(']');
        };
        match &self.kind {
            AstKind::Bool(b) => write!(out, "{b}").unwrap(),
            AstKind::Int(i) => write!(out, "{i}").unwrap(),
            AstKind::Float(x) => write!(out, "{x:?}").unwrap(),
            AstKind::Str(s) => write!(out, "{s:?}").unwrap(),
            AstKind::Char(c) => write!(out, "{c:?}").unwrap(),
            AstKind::Ident(i) => out.push_str(i),
            AstKind::List(items) => list(out, &items.iter().collect::<Vec<_>>(), indent),
            AstKind::Map(entries) => {
                out.push('{');
                for (i, (k, v)) in entries.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    k.write_ron(out, None);
                    out.push_str(": ");
                    v.write_ron(out, indent);
                }
                out.push('}');
            }
            AstKind::Struct {
                name: Some((n, _)),
                fields,
            } if fields.is_empty() => out.push_str(n),
            AstKind::Struct { name, fields } => {
                if let Some((n, _)) = name {
                    out.push_str(n);
                }
                out.push('(');
                let mut first = true;
                for f in fields {
                    if !first {
                        out.push_str(", ");
                    }
                    first = false;
                    match f {
                        Field::Named { name, value, .. } => {
                            write!(out, "{name}: ").unwrap();
                            value.write_ron(out, indent);
                        }
                        Field::Positional(a) => match &a.kind {
                            AstKind::List(items) => {
                                list(out, &items.iter().collect::<Vec<_>>(), indent)
                            }
                            _ => a.write_ron(out, indent),
                        },
                    }
                }
                out.push(')');
            }
        }
    }
}

/// The positional fields of a struct (a node's children, in a tree file).
pub fn positional(fields: &[Field]) -> Vec<&Ast> {
    fields
        .iter()
        .filter_map(|f| match f {
            Field::Positional(a) => Some(a),
            _ => None,
        })
        .collect()
}

#[derive(Clone, Debug, PartialEq)]
pub enum Field {
    Named {
        name: String,
        name_span: Span,
        value: Ast,
    },
    Positional(Ast),
}

/// A syntax error at a byte offset.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    pub span: Span,
    pub message: String,
}

/// Nesting deeper than this is refused (keeps the recursive parser off the stack limit).
pub const MAX_DEPTH: usize = 128;

pub fn parse(file: FileId, src: &str) -> Result<Ast, SyntaxError> {
    let mut p = Parser {
        src,
        b: src.as_bytes(),
        pos: 0,
        file,
        depth: 0,
    };
    p.skip_ws()?;
    let v = p.value()?;
    p.skip_ws()?;
    if p.pos < p.b.len() {
        return Err(p.error_here("unexpected text after the end of the file's value"));
    }
    Ok(v)
}

struct Parser<'a> {
    src: &'a str,
    b: &'a [u8],
    pos: usize,
    file: FileId,
    depth: usize,
}

impl<'a> Parser<'a> {
    fn span(&self, start: usize) -> Span {
        Span::new(
            self.file,
            start,
            self.pos.max(start + 1).min(self.b.len().max(start + 1)),
        )
    }

    fn error_at(&self, start: usize, len: usize, message: impl Into<String>) -> SyntaxError {
        SyntaxError {
            span: Span::new(self.file, start, start + len.max(1)),
            message: message.into(),
        }
    }

    /// An error at the current character, naming what was found there.
    fn error_here(&self, message: impl Into<String>) -> SyntaxError {
        let found = self.src[self.pos.min(self.src.len())..].chars().next();
        let len = found.map(char::len_utf8).unwrap_or(1);
        let message = match found {
            Some(c) => format!("{}, found `{c}`", message.into()),
            None => message.into(),
        };
        self.error_at(self.pos, len, message)
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.pos).copied()
    }

    fn skip_ws(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.peek() {
                Some(b' ' | b'\t' | b'\n' | b'\r') => self.pos += 1,
                Some(b'/') if self.b.get(self.pos + 1) == Some(&b'/') => {
                    while !matches!(self.peek(), None | Some(b'\n')) {
                        self.pos += 1;
                    }
                }
                Some(b'/') if self.b.get(self.pos + 1) == Some(&b'*') => {
                    let start = self.pos;
                    self.pos += 2;
                    let mut depth = 1;
                    while depth > 0 {
                        match (self.peek(), self.b.get(self.pos + 1)) {
                            (None, _) => {
                                return Err(self.error_at(start, 2, "unterminated block comment"));
                            }
                            (Some(b'*'), Some(b'/')) => {
                                depth -= 1;
                                self.pos += 2
                            }
                            (Some(b'/'), Some(b'*')) => {
                                depth += 1;
                                self.pos += 2
                            }
                            _ => self.pos += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn expect(&mut self, c: u8, what: &str) -> Result<(), SyntaxError> {
        self.skip_ws()?;
        if self.peek() == Some(c) {
            self.pos += 1;
            Ok(())
        } else if self.peek().is_none() {
            Err(self.error_at(
                self.pos.saturating_sub(1),
                1,
                format!("unexpected end of file: expected {what}"),
            ))
        } else {
            Err(self.error_here(format!("expected {what}")))
        }
    }

    fn value(&mut self) -> Result<Ast, SyntaxError> {
        self.skip_ws()?;
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.error_here(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        let start = self.pos;
        let r = match self.peek() {
            None => Err(self.error_at(
                start.saturating_sub(1),
                1,
                "unexpected end of file: expected a value",
            )),
            Some(b'(') => self.structure(start, None),
            Some(b'[') => self.list(start),
            Some(b'{') => self.map(start),
            Some(b'"') => self.string(start),
            Some(b'r') if matches!(self.b.get(self.pos + 1), Some(b'"' | b'#')) => {
                self.raw_string(start)
            }
            Some(b'\'') => self.char_lit(start),
            Some(c) if c.is_ascii_digit() || c == b'-' || c == b'+' || c == b'.' => {
                self.number(start)
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let name = self.ident();
                let name_span = self.span(start);
                match name.as_str() {
                    "true" => Ok(Ast {
                        kind: AstKind::Bool(true),
                        span: name_span,
                    }),
                    "false" => Ok(Ast {
                        kind: AstKind::Bool(false),
                        span: name_span,
                    }),
                    "inf" | "NaN" => Ok(Ast {
                        kind: AstKind::Float(if name == "inf" {
                            f64::INFINITY
                        } else {
                            f64::NAN
                        }),
                        span: name_span,
                    }),
                    _ => {
                        let after = self.pos;
                        self.skip_ws()?;
                        if self.peek() == Some(b'(') {
                            self.structure(start, Some((name, name_span)))
                        } else {
                            self.pos = after;
                            Ok(Ast {
                                kind: AstKind::Ident(name),
                                span: name_span,
                            })
                        }
                    }
                }
            }
            Some(_) => Err(self.error_here("expected a value")),
        };
        self.depth -= 1;
        r
    }

    fn ident(&mut self) -> String {
        let start = self.pos;
        while matches!(self.peek(), Some(c) if c.is_ascii_alphanumeric() || c == b'_') {
            self.pos += 1;
        }
        self.src[start..self.pos].to_string()
    }

    /// Parses `(...)` after an optional name; fields are `name: value` or values.
    fn structure(
        &mut self,
        start: usize,
        name: Option<(String, Span)>,
    ) -> Result<Ast, SyntaxError> {
        let open = self.pos;
        self.expect(b'(', "`(`")?;
        let mut fields = Vec::new();
        loop {
            self.skip_ws()?;
            match self.peek() {
                Some(b')') => {
                    self.pos += 1;
                    break;
                }
                None => return Err(self.error_at(open, 1, "unclosed `(`")),
                _ => {}
            }
            // `ident :` starts a named field; anything else is positional.
            let field_start = self.pos;
            let mut named = None;
            if matches!(self.peek(), Some(c) if c.is_ascii_alphabetic() || c == b'_') {
                let n = self.ident();
                let n_span = self.span(field_start);
                self.skip_ws()?;
                if self.peek() == Some(b':') {
                    self.pos += 1;
                    named = Some((n, n_span));
                } else {
                    self.pos = field_start;
                }
            }
            let value = self.value()?;
            fields.push(match named {
                Some((name, name_span)) => Field::Named {
                    name,
                    name_span,
                    value,
                },
                None => Field::Positional(value),
            });
            self.skip_ws()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b')') => {}
                None => return Err(self.error_at(open, 1, "unclosed `(`")),
                _ => return Err(self.error_here("expected `,` or `)`")),
            }
        }
        Ok(Ast {
            kind: AstKind::Struct { name, fields },
            span: self.span(start),
        })
    }

    fn list(&mut self, start: usize) -> Result<Ast, SyntaxError> {
        self.pos += 1;
        let mut items = Vec::new();
        loop {
            self.skip_ws()?;
            match self.peek() {
                Some(b']') => {
                    self.pos += 1;
                    break;
                }
                None => return Err(self.error_at(start, 1, "unclosed `[`")),
                _ => {}
            }
            items.push(self.value()?);
            self.skip_ws()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b']') => {}
                None => return Err(self.error_at(start, 1, "unclosed `[`")),
                _ => return Err(self.error_here("expected `,` or `]`")),
            }
        }
        Ok(Ast {
            kind: AstKind::List(items),
            span: self.span(start),
        })
    }

    fn map(&mut self, start: usize) -> Result<Ast, SyntaxError> {
        self.pos += 1;
        let mut entries = Vec::new();
        loop {
            self.skip_ws()?;
            match self.peek() {
                Some(b'}') => {
                    self.pos += 1;
                    break;
                }
                None => return Err(self.error_at(start, 1, "unclosed `{`")),
                _ => {}
            }
            let k = self.value()?;
            self.expect(b':', "`:` after a map key")?;
            let v = self.value()?;
            entries.push((k, v));
            self.skip_ws()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b'}') => {}
                None => return Err(self.error_at(start, 1, "unclosed `{`")),
                _ => return Err(self.error_here("expected `,` or `}`")),
            }
        }
        Ok(Ast {
            kind: AstKind::Map(entries),
            span: self.span(start),
        })
    }

    fn escape(&mut self) -> Result<char, SyntaxError> {
        let at = self.pos;
        self.pos += 1; // backslash
        let c = self
            .peek()
            .ok_or_else(|| self.error_at(at, 1, "unterminated escape"))?;
        self.pos += 1;
        Ok(match c {
            b'n' => '\n',
            b't' => '\t',
            b'r' => '\r',
            b'0' => '\0',
            b'\\' => '\\',
            b'"' => '"',
            b'\'' => '\'',
            b'u' => {
                self.expect(b'{', "`{` in a unicode escape")?;
                let hs = self.pos;
                while matches!(self.peek(), Some(c) if c.is_ascii_hexdigit()) {
                    self.pos += 1;
                }
                let code = u32::from_str_radix(&self.src[hs..self.pos], 16).ok();
                self.expect(b'}', "`}` closing a unicode escape")?;
                code.and_then(char::from_u32)
                    .ok_or_else(|| self.error_at(at, self.pos - at, "invalid unicode escape"))?
            }
            b'x' => {
                let hs = self.pos;
                self.pos = (self.pos + 2).min(self.b.len());
                let v = u8::from_str_radix(self.src.get(hs..self.pos).unwrap_or(""), 16)
                    .ok()
                    .filter(|v| *v < 0x80)
                    .ok_or_else(|| self.error_at(at, self.pos - at, "invalid `\\x` escape"))?;
                v as char
            }
            _ => return Err(self.error_at(at, 2, "unknown escape sequence")),
        })
    }

    fn string(&mut self, start: usize) -> Result<Ast, SyntaxError> {
        self.pos += 1;
        let mut s = String::new();
        loop {
            match self.peek() {
                None => return Err(self.error_at(start, 1, "unterminated string")),
                Some(b'"') => {
                    self.pos += 1;
                    break;
                }
                Some(b'\\') => s.push(self.escape()?),
                Some(_) => {
                    let c = self.src[self.pos..].chars().next().unwrap_or('\u{fffd}');
                    s.push(c);
                    self.pos += c.len_utf8();
                }
            }
        }
        Ok(Ast {
            kind: AstKind::Str(s),
            span: self.span(start),
        })
    }

    fn raw_string(&mut self, start: usize) -> Result<Ast, SyntaxError> {
        self.pos += 1; // r
        let mut hashes = 0;
        while self.peek() == Some(b'#') {
            hashes += 1;
            self.pos += 1;
        }
        if self.peek() != Some(b'"') {
            return Err(self.error_here("expected `\"` in a raw string"));
        }
        self.pos += 1;
        let close = format!("\"{}", "#".repeat(hashes));
        let body_start = self.pos;
        let end = self.src[body_start..]
            .find(&close)
            .ok_or_else(|| self.error_at(start, 1, "unterminated raw string"))?;
        self.pos = body_start + end + close.len();
        Ok(Ast {
            kind: AstKind::Str(self.src[body_start..body_start + end].to_string()),
            span: self.span(start),
        })
    }

    fn char_lit(&mut self, start: usize) -> Result<Ast, SyntaxError> {
        self.pos += 1;
        let c = match self.peek() {
            Some(b'\\') => self.escape()?,
            Some(_) => {
                let c = self.src[self.pos..].chars().next().unwrap_or('\u{fffd}');
                self.pos += c.len_utf8();
                c
            }
            None => return Err(self.error_at(start, 1, "unterminated character")),
        };
        if self.peek() != Some(b'\'') {
            return Err(self.error_at(start, self.pos - start, "unterminated character"));
        }
        self.pos += 1;
        Ok(Ast {
            kind: AstKind::Char(c),
            span: self.span(start),
        })
    }

    fn number(&mut self, start: usize) -> Result<Ast, SyntaxError> {
        let negative = self.peek() == Some(b'-');
        if matches!(self.peek(), Some(b'-' | b'+')) {
            self.pos += 1;
        }
        if self.src[self.pos..].starts_with("inf") {
            self.pos += 3;
            let v = if negative {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            };
            return Ok(Ast {
                kind: AstKind::Float(v),
                span: self.span(start),
            });
        }
        let radix = match (self.peek(), self.b.get(self.pos + 1)) {
            (Some(b'0'), Some(b'x')) => 16,
            (Some(b'0'), Some(b'b')) => 2,
            (Some(b'0'), Some(b'o')) => 8,
            _ => 10,
        };
        if radix != 10 {
            self.pos += 2;
        }
        let body = self.pos;
        let mut is_float = false;
        while let Some(c) = self.peek() {
            let exp_sign = radix == 10
                && matches!(c, b'+' | b'-')
                && matches!(self.b.get(self.pos - 1), Some(b'e' | b'E'));
            if c.is_ascii_alphanumeric() || c == b'_' || exp_sign {
                if radix == 10 && matches!(c, b'e' | b'E') {
                    is_float = true;
                }
                self.pos += 1;
            } else if c == b'.' && radix == 10 && !is_float {
                is_float = true;
                self.pos += 1;
            } else {
                break;
            }
        }
        // `1.2.3`: swallow the rest so the error names the whole token.
        if self.peek() == Some(b'.') {
            while matches!(self.peek(), Some(c) if c.is_ascii_alphanumeric() || c == b'.' || c == b'_')
            {
                self.pos += 1;
            }
            return Err(self.error_at(
                start,
                self.pos - start,
                format!("invalid number `{}`", &self.src[start..self.pos]),
            ));
        }
        let text: String = self.src[body..self.pos]
            .chars()
            .filter(|c| *c != '_')
            .collect();
        let bad = || {
            self.error_at(
                start,
                self.pos - start,
                format!("invalid number `{}`", &self.src[start..self.pos]),
            )
        };
        if text.is_empty() {
            return Err(bad());
        }
        let kind = if is_float {
            let v: f64 = text.parse().map_err(|_| bad())?;
            AstKind::Float(if negative { -v } else { v })
        } else {
            let v = i64::from_str_radix(&text, radix).map_err(|_| bad())?;
            AstKind::Int(if negative { -v } else { v })
        };
        Ok(Ast {
            kind,
            span: self.span(start),
        })
    }
}

impl Ast {
    /// A short description of the value's form, for error messages.
    pub fn describe(&self) -> String {
        match &self.kind {
            AstKind::Bool(_) => "a bool".into(),
            AstKind::Int(_) => "an integer".into(),
            AstKind::Float(_) => "a float".into(),
            AstKind::Str(_) => "a string".into(),
            AstKind::Char(_) => "a character".into(),
            AstKind::Ident(n) => format!("`{n}`"),
            AstKind::Struct {
                name: Some((n, _)), ..
            } => format!("`{n}(...)`"),
            AstKind::Struct { name: None, .. } => "a tuple".into(),
            AstKind::List(_) => "a list".into(),
            AstKind::Map(_) => "a map".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<Ast, SyntaxError> {
        parse(FileId(0), s)
    }

    #[test]
    fn parses_structs_lists_maps_and_literals_with_spans() {
        let a = p("Tree(main: \"A\", trees: {\"A\": Sequence([AlwaysSuccess, Wait(seconds: 1.5)])}, n: -0x1F, e: 1e-3)")
            .unwrap();
        let AstKind::Struct { name, fields } = &a.kind else {
            panic!()
        };
        assert_eq!(name.as_ref().unwrap().0, "Tree");
        assert_eq!(fields.len(), 4);
        let Field::Named { value, .. } = &fields[2] else {
            panic!()
        };
        assert_eq!(value.kind, AstKind::Int(-31));
        let Field::Named { value, .. } = &fields[3] else {
            panic!()
        };
        assert_eq!(value.kind, AstKind::Float(1e-3));
        let Field::Named { name_span, .. } = &fields[0] else {
            panic!()
        };
        assert_eq!((name_span.start, name_span.end), (5, 9));
    }

    #[test]
    fn comments_and_trailing_commas_are_allowed() {
        let a = p("// top\n[1, /* a /* nested */ b */ 2,]").unwrap();
        assert_eq!(
            a.kind,
            AstKind::List(vec![
                Ast {
                    kind: AstKind::Int(1),
                    span: Span::new(FileId(0), 8, 9)
                },
                Ast {
                    kind: AstKind::Int(2),
                    span: Span::new(FileId(0), 34, 35)
                },
            ])
        );
    }

    #[test]
    fn strings_escape_and_raw_strings_do_not() {
        assert_eq!(
            p(r#""a\n\u{e9}""#).unwrap().kind,
            AstKind::Str("a\né".into())
        );
        assert_eq!(
            p(r##"r#"{x} > "1""#"##).unwrap().kind,
            AstKind::Str("{x} > \"1\"".into())
        );
    }

    #[test]
    fn mixed_named_and_positional_fields() {
        let a = p("Retry(attempts: 3, Approach(arm: \"arm\"))").unwrap();
        let AstKind::Struct { fields, .. } = a.kind else {
            panic!()
        };
        assert!(matches!(fields[0], Field::Named { .. }));
        assert!(matches!(fields[1], Field::Positional(_)));
    }

    #[test]
    fn errors_are_located() {
        let e = p("Sequence([AlwaysSuccess,, ])").unwrap_err();
        assert_eq!(e.span.start, 24);
        assert_eq!(e.message, "expected a value, found `,`");
        let e = p("Sequence([AlwaysSuccess").unwrap_err();
        assert_eq!(e.message, "unclosed `[`");
        assert_eq!(e.span.start, 9);
        assert!(
            p("\"abc")
                .unwrap_err()
                .message
                .contains("unterminated string")
        );
        assert_eq!(p("1.2.3").unwrap_err().message, "invalid number `1.2.3`");
        assert!(p("(a: 1) x").unwrap_err().message.contains("after the end"));
        let deep = "[".repeat(1000);
        assert!(p(&deep).unwrap_err().message.contains("nesting"));
    }

    #[test]
    fn no_input_panics() {
        for s in [
            "",
            "(",
            ")",
            "r#",
            "'",
            "'ab'",
            "-",
            "0x",
            "\"\\u{110000}\"",
            "\"\\x",
            "é",
            "{1}",
            "(a:",
            "/*",
        ] {
            let _ = p(s);
        }
    }
}
