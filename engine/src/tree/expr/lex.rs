//! Tokens of the condition and script language, with their byte spans.

use super::ExprError;

#[derive(Debug, Clone, PartialEq)]
pub(super) enum Tok {
    /// `{key}` or `{@key}` (root: true).
    Key(String, bool),
    Ident(String),
    Int(i64),
    Float(f64),
    Str(String),
    Op(&'static str),
    LParen,
    RParen,
}

/// Operators, longest first so that `<=` is not read as `<` and `:=` not as `:`.
const OPS: [&str; 27] = [
    ":=", "+=", "-=", "*=", "/=", "||", "&&", "==", "!=", "<=", ">=", "..", "<", ">", "+", "-",
    "*", "/", "!", "&", "|", "^", "~", "?", ":", ";", "=",
];

pub(super) fn lex(src: &str) -> Result<Vec<(Tok, usize, usize)>, ExprError> {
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
            b'\\' if b.get(i + 1) == Some(&b'\n') => i += 2, // BT.CPP's line continuation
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
            b'0' if matches!(b.get(i + 1), Some(b'x' | b'X')) => {
                i += 2;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                let digits: String = src[start + 2..i].chars().filter(|c| *c != '_').collect();
                let v = i64::from_str_radix(&digits, 16)
                    .map_err(|_| err(start, i - start, "invalid hexadecimal number"))?;
                out.push((Tok::Int(v), start, i - start));
            }
            b'0'..=b'9' => {
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_' || b[i] == b'.')
                {
                    // `1..2` is a concatenation, not a number with two dots.
                    if b[i] == b'.' && b.get(i + 1) == Some(&b'.') {
                        break;
                    }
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
                let op = OPS
                    .iter()
                    .find(|op| src[i..].starts_with(**op))
                    .ok_or_else(|| {
                        let ch = src[i..].chars().next().unwrap_or('?');
                        let hint = if ch == '.' {
                            " (a number needs a digit before its point: `0.5`)"
                        } else {
                            ""
                        };
                        err(
                            i,
                            ch.len_utf8(),
                            &format!("unexpected character `{ch}`{hint}"),
                        )
                    })?;
                out.push((Tok::Op(op), i, op.len()));
                i += op.len();
            }
        }
    }
    Ok(out)
}
