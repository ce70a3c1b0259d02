//! File paths in driver configs, resolved against the rig file that names them.
//!
//! A rig file is written once and run from anywhere, so a relative path in it (a simulated
//! world, a calibration file) must mean the same whatever the working directory. Only the
//! driver knows which of its config fields are paths: it says so in its `CONFIG_SCHEMA`,
//! writing their type as `Path` (`(world: Path, seed: u64, device: String)`). The host
//! rewrites those fields' relative strings to paths joined to the rig file's directory before
//! the driver opens; the driver still receives a plain string and checks its config as before.
//!
//! Why by hand: the config is raw RON text checked by the plugin, and parsing it into a
//! `ron::Value` and printing it again would lose struct syntax and the positions that config
//! errors are reported at. This scans the config's outermost struct for the named fields and
//! replaces their string literals, touching nothing else.

use std::path::Path;

/// The top-level fields of `schema` whose type is `Path`.
pub fn path_fields(schema: &str) -> Vec<String> {
    let inner = schema
        .trim()
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .unwrap_or("");
    let mut fields = Vec::new();
    let mut depth = 0usize;
    let mut start = 0;
    for (i, c) in inner.char_indices().chain([(inner.len(), ',')]) {
        match c {
            '(' | '[' | '{' | '<' => depth += 1,
            ')' | ']' | '}' | '>' => depth = depth.saturating_sub(1),
            ',' if depth == 0 => {
                if let Some((name, ty)) = inner[start..i].split_once(':') {
                    let ty = ty.trim();
                    if ty == "Path" || ty == "Option<Path>" {
                        fields.push(name.trim().to_string());
                    }
                }
                start = i + 1;
            }
            _ => {}
        }
    }
    fields
}

/// `config` with the string value of each of `fields` in its outermost struct joined to
/// `base` when it is a relative path. Anything else (absolute paths, other fields, nested
/// structs, text that is not RON) is returned as it was: the driver's own check reports it.
pub fn resolve(config: &str, fields: &[String], base: &Path) -> String {
    if fields.is_empty() {
        return config.to_string();
    }
    let mut out = String::with_capacity(config.len());
    let mut depth = 0usize;
    let mut rest = config;
    while let Some(c) = rest.chars().next() {
        // Text that is not code is copied as it is: strings, raw strings, chars, comments.
        if let Some(skipped) = skip_literal_or_comment(rest) {
            out.push_str(&rest[..skipped]);
            rest = &rest[skipped..];
            continue;
        }
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            c if depth == 1 && (c.is_alphabetic() || c == '_') => {
                let end = rest
                    .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .unwrap_or(rest.len());
                let (name, after) = rest.split_at(end);
                out.push_str(name);
                rest = after;
                if fields.iter().any(|f| f == name) {
                    rest = resolve_value(rest, base, &mut out);
                }
                continue;
            }
            _ => {}
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

/// After a field's name: copies `: "value"` to `out` with the value resolved, and returns
/// the text after it (or after whatever was there instead, copied as it was).
fn resolve_value<'a>(rest: &'a str, base: &Path, out: &mut String) -> &'a str {
    let after_colon = rest.trim_start().strip_prefix(':');
    let Some(value) = after_colon.map(str::trim_start) else {
        return rest;
    };
    // `Some("...")`, for an optional path written with its `Some`.
    let (value, close) = match value.strip_prefix("Some(") {
        Some(inner) => (inner.trim_start(), ")"),
        None => (value, ""),
    };
    let Some(unquoted) = value.strip_prefix('"') else {
        return rest;
    };
    let (literal, after) = split_string(value);
    if literal.len() < 2 || !literal.ends_with('"') || !after.trim_start().starts_with(close) {
        return rest;
    }
    // Plain strings only: a path with escapes is left for the driver as written.
    let text = &unquoted[..literal.len() - 2];
    if text.contains('\\') {
        return rest;
    }
    out.push_str(&rest[..rest.len() - value.len()]);
    let path = Path::new(text);
    if path.is_relative() && !base.as_os_str().is_empty() {
        let joined = base.join(path);
        out.push_str(&format!("{:?}", joined.to_string_lossy()));
    } else {
        out.push_str(literal);
    }
    // Past `Some(...)`'s parenthesis too: its opening one was copied with the prefix, so the
    // scanner's depth must not see the closing one alone.
    match after.find(close) {
        Some(at) if !close.is_empty() => {
            let end = at + close.len();
            out.push_str(&after[..end]);
            &after[end..]
        }
        _ => after,
    }
}

/// The length of the string, raw string, char literal or comment `text` starts with.
fn skip_literal_or_comment(text: &str) -> Option<usize> {
    if text.starts_with('"') {
        return Some(split_string(text).0.len());
    }
    if let Some(rest) = text.strip_prefix("//") {
        return Some(2 + rest.find('\n').unwrap_or(rest.len()));
    }
    if let Some(rest) = text.strip_prefix("/*") {
        return Some(rest.find("*/").map_or(text.len(), |end| 2 + end + 2));
    }
    if let Some(rest) = text.strip_prefix('r') {
        let hashes = rest.len() - rest.trim_start_matches('#').len();
        if rest[hashes..].starts_with('"') {
            let close = format!("\"{}", "#".repeat(hashes));
            let body = &rest[hashes + 1..];
            return Some(
                body.find(&close)
                    .map_or(text.len(), |end| 1 + hashes + 1 + end + close.len()),
            );
        }
    }
    if let Some(rest) = text.strip_prefix('\'') {
        // 'c' or '\c' (the escape's second char may be multi-byte).
        let mut chars = rest.char_indices();
        let end = match chars.next() {
            Some((_, '\\')) => chars.nth(1).filter(|(_, c)| *c == '\''),
            Some(_) => chars.next().filter(|(_, c)| *c == '\''),
            None => None,
        };
        return end.map(|(i, _)| 1 + i + 1);
    }
    None
}

/// Splits a string literal (from its opening quote to its closing one, escapes honoured) off
/// the front of `text`; an unterminated literal is the whole text.
fn split_string(text: &str) -> (&str, &str) {
    let mut escaped = false;
    for (i, c) in text.char_indices().skip(1) {
        match c {
            '\\' if !escaped => escaped = true,
            '"' if !escaped => return text.split_at(i + 1),
            _ => escaped = false,
        }
    }
    (text, "")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_schema_names_its_path_fields() {
        assert_eq!(
            path_fields("(world: Path, seed: u64, device: String)"),
            ["world"]
        );
        assert_eq!(
            path_fields("(a: Option<Path>, b: (x: Path, y: u8), c: Vec<Path>, d: Path)"),
            ["a", "d"]
        );
        assert!(path_fields("(max_aperture_m: f64)").is_empty());
        assert!(path_fields("free text").is_empty());
    }

    #[test]
    fn relative_path_fields_resolve_against_the_rig_and_nothing_else_changes() {
        let fields = vec!["world".to_string()];
        let base = Path::new("/lab/trees/rigs");
        let config = "(world: \"../worlds/x.ron\", seed: 1, device: \"world\", n: (world: \"in\"))";
        assert_eq!(
            resolve(config, &fields, base),
            "(world: \"/lab/trees/rigs/../worlds/x.ron\", seed: 1, device: \"world\", n: (world: \"in\"))"
        );
        // Absolute paths, other types and malformed text pass through as written.
        for same in [
            "(world: \"/abs/x.ron\", seed: 1)",
            "(world: 3, seed: 1)",
            "(world: \"unterminated",
            "(seed: 1, device: \"world: \\\"a\\\"\")",
            "(world: \"a\\\\b\")",
        ] {
            assert_eq!(resolve(same, &fields, base), same);
        }
        // Comments, raw strings and chars neither hide a field nor are rewritten.
        let tricky = "(// see \"x\n seed: 1, /* world: \"no\" */ note: r#\"a \"b\", world: \"c\"#, q: '\"', world: \"w.ron\")";
        assert_eq!(
            resolve(tricky, &fields, base),
            tricky.replace("world: \"w.ron\"", "world: \"/lab/trees/rigs/w.ron\"")
        );
        // An optional path written with its Some.
        assert_eq!(
            resolve("(world: Some(\"x.ron\"), world: \"y\")", &fields, base),
            "(world: Some(\"/lab/trees/rigs/x.ron\"), world: \"/lab/trees/rigs/y\")"
        );
        // No base (a rig given as a bare file name): the working directory, as before.
        assert_eq!(resolve(config, &fields, Path::new("")), config);
    }

    #[test]
    fn no_config_text_makes_it_panic() {
        let fields = vec!["world".to_string()];
        let texts = [
            "(world: r##\"é\"##, q: 'ü', w: '\\'', /* ö */ world: Some( \"ä\" ), // ß\n n: (world: \"x\"))",
            "(world: Some(\"unterminated, r#\"x, 'é, /* x, world: \"\\u{e9}\")",
        ];
        for text in texts {
            for (i, _) in text.char_indices() {
                let _ = resolve(&text[..i], &fields, Path::new("/base"));
                let _ = resolve(&text[i..], &fields, Path::new("/base"));
            }
        }
    }
}
