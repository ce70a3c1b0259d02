//! File paths in driver configs, resolved against the rig file that names them.
//!
//! A rig file is written once and run from anywhere, so a relative path in it (a simulated
//! world, a calibration file) must mean the same whatever the working directory. Only the
//! driver knows which of its config fields are paths: it says so in its `CONFIG_SCHEMA`,
//! writing their type as `Path` (`(world: Path, seed: u64, device: String)`). The host
//! rewrites those fields' relative strings to paths joined to the rig file's directory before
//! the driver opens; the driver still receives a plain string and checks its config as before.
//!
//! The config is raw RON text checked by the plugin; printing a parsed `ron::Value` again
//! would lose struct syntax and the positions config errors are reported at. So the config
//! is read with the tree files' own RON parser ([`crate::file::syntax`], which keeps spans),
//! and only the string literals of the named fields are replaced in the text.

use std::path::Path;

use crate::file::source::FileId;
use crate::file::syntax::{self, Ast, AstKind, Field};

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

/// `config` with the string value of each of `fields` in its outermost struct (a string, or
/// `Some` of one) joined to `base` when it is a relative path. Anything else (absolute paths,
/// other fields, nested structs, strings with escapes, text that is not RON) is returned as
/// it was: the driver's own check reports it.
pub fn resolve(config: &str, fields: &[String], base: &Path) -> String {
    if fields.is_empty() || base.as_os_str().is_empty() {
        return config.to_string();
    }
    let Ok(Ast {
        kind: AstKind::Struct { fields: top, .. },
        ..
    }) = syntax::parse(FileId(0), config)
    else {
        return config.to_string();
    };
    let mut edits: Vec<(std::ops::Range<usize>, String)> = top
        .iter()
        .filter_map(|f| match f {
            Field::Named { name, value, .. } if fields.contains(name) => path_literal(value),
            _ => None,
        })
        // Plain strings only: a path written with escapes is left for the driver as written.
        .filter(|(at, text)| Path::new(text).is_relative() && !config[at.clone()].contains('\\'))
        .map(|(at, text)| (at, format!("{:?}", base.join(text).to_string_lossy())))
        .collect();
    edits.sort_by_key(|(at, _)| std::cmp::Reverse(at.start));
    let mut out = config.to_string();
    for (at, literal) in edits {
        out.replace_range(at, &literal);
    }
    out
}

/// Where a path's string literal is in the text, and its value: `"..."` or `Some("...")`.
fn path_literal(value: &Ast) -> Option<(std::ops::Range<usize>, &str)> {
    match &value.kind {
        AstKind::Str(text) => Some((value.span.start as usize..value.span.end as usize, text)),
        AstKind::Struct {
            name: Some((name, _)),
            fields,
        } if name == "Some" => match fields.as_slice() {
            [Field::Positional(inner)] => path_literal(inner),
            _ => None,
        },
        _ => None,
    }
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
