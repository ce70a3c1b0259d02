//! `tendon nodes`: the node kinds with their ports and docs.

use serde_json::json;
use std::process::ExitCode;
use tendon::file;
use tendon::tree::Registry;
use tendon::tree::registry::{Category, Children, NodeKind};

pub(crate) fn nodes(registry: &Registry, kind: Option<&str>, as_json: bool) -> ExitCode {
    let kinds: Vec<&NodeKind> = match kind {
        Some(k) => match registry.get(k) {
            Some(n) => vec![n],
            None => {
                let hint =
                    file::source::suggest(k, registry.kinds().map(|n| n.name)).unwrap_or_default();
                eprintln!("error: unknown node kind `{k}` {hint}");
                return ExitCode::FAILURE;
            }
        },
        None => registry.kinds().collect(),
    };
    if as_json {
        let list: Vec<_> = kinds.iter().map(|k| kind_json(k)).collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&list).unwrap_or_default()
        );
        return ExitCode::SUCCESS;
    }
    for cat in [
        Category::Control,
        Category::Decorator,
        Category::Action,
        Category::Condition,
    ] {
        let of_cat: Vec<_> = kinds.iter().filter(|k| k.category == cat).collect();
        if of_cat.is_empty() {
            continue;
        }
        println!("{cat:?}:");
        for k in of_cat {
            let also: Vec<&str> = registry.aliases_of(k.name).collect();
            match also.is_empty() {
                true => println!("  {} — {}", k.name, k.doc),
                false => println!("  {} (also {}) — {}", k.name, also.join(", "), k.doc),
            }
            if !matches!(k.children, Children::None) {
                println!("      children: {}", k.children.describe());
            }
            for p in &k.ports {
                let default = p
                    .default
                    .as_ref()
                    .map(|d| format!(" = {d}"))
                    .unwrap_or_default();
                println!(
                    "      {:<14} {:?} {}{default} — {}",
                    p.name, p.direction, p.ty, p.doc
                );
            }
        }
    }
    ExitCode::SUCCESS
}

pub(crate) fn kind_json(k: &NodeKind) -> serde_json::Value {
    json!({
        "name": k.name,
        "category": k.category,
        "children": k.children.describe(),
        "doc": k.doc,
        "ports": k.ports.iter().map(|p| json!({
            "name": p.name,
            "direction": p.direction,
            "type": p.ty.to_string(),
            "default": p.default.as_ref().map(|d| d.to_json()),
            "doc": p.doc,
            "commands_device": p.commands_device,
        })).collect::<Vec<_>>(),
    })
}
