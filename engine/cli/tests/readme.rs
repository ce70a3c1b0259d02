//! README.md cannot go stale: every command it shows is checked against the real binary.
//!
//! - A ```` ```console ```` block (`$ tendon ...` and the output below it) is run by trycmd,
//!   from the repository root, and must print what the block shows (`[..]` elides the
//!   wall-clock figures, `...` whole lines).
//! - Every other command line, in a code block or inline code (`tendon run ...`, `cargo run
//!   -- ...`, `target/debug/tendon ...`), must name a real subcommand and only flags that its
//!   `--help` lists, and every `trees/...` file it names must exist; a `cargo bench --bench`
//!   must name a benchmark that exists.
//! - The command synopsis (the `## The `tendon` command` block) lists every subcommand.
//! - The two set-up commands are the ones `.ci/run` runs.
//!
//! The misspelt-tree error example is checked in `tests/malformed_trees.rs`, the tree-format
//! example is `trees/pick_example.ron` (same test), and the Rust example is a doctest of
//! `tendon-behaviors`.

mod common;

use std::collections::BTreeMap;

use common::{repo, tendon};

fn readme() -> String {
    std::fs::read_to_string(repo().join("README.md")).expect("README.md")
}

#[test]
fn readme_console_blocks_print_what_readme_shows() {
    // trycmd runs its commands in the current directory; this test's process is its own
    // (nextest runs each test in one), so moving it to the root touches no other test.
    std::env::set_current_dir(repo()).unwrap();
    let shown = readme().matches("```console").count();
    assert!(
        shown >= 5,
        "README.md shows {shown} console blocks, expected at least 5"
    );
    trycmd::TestCases::new()
        .register_bin("tendon", std::path::Path::new(env!("CARGO_BIN_EXE_tendon")))
        .env("TENDON_LOG", "warn")
        .case("README.md")
        .run();
}

/// A fenced block: its info string and its lines.
struct Block {
    lang: String,
    lines: Vec<String>,
}

fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for line in text.lines() {
        let trimmed = line.trim_start();
        if let Some(info) = trimmed.strip_prefix("```") {
            match open.take() {
                Some(block) => out.push(block),
                None => {
                    open = Some(Block {
                        lang: info.trim().to_string(),
                        lines: Vec::new(),
                    })
                }
            }
        } else if let Some(block) = &mut open {
            block.lines.push(line.to_string());
        }
    }
    out
}

/// The first fenced block after `heading`.
fn first_block_under(text: &str, heading: &str) -> Block {
    text.split(heading)
        .nth(1)
        .and_then(|s| blocks(s).into_iter().next())
        .unwrap_or_else(|| panic!("README.md has no block under {heading}"))
}

/// The `tendon` arguments of a command line as README writes it, if it is one.
fn tendon_args(line: &str) -> Option<Vec<String>> {
    let line = line.split(" #").next().unwrap().trim();
    let line = line.strip_prefix("$ ").unwrap_or(line);
    let rest = ["tendon ", "target/debug/tendon ", "target/release/tendon "]
        .iter()
        .find_map(|p| line.strip_prefix(p))
        .or_else(|| {
            let r = line.strip_prefix("cargo run ")?;
            Some(
                r.strip_prefix("--release ")
                    .unwrap_or(r)
                    .strip_prefix("-- ")?,
            )
        })?;
    // Split as a shell would (trycmd does the same); prose around a command may hold an
    // unbalanced quote, and is then split on spaces.
    Some(shlex::split(rest).unwrap_or_else(|| rest.split_whitespace().map(String::from).collect()))
}

/// Every command line README shows: block lines (a synopsis line's indented continuation
/// joined to it) and inline code spans.
fn command_lines(text: &str) -> Vec<String> {
    let mut lines = Vec::new();
    for block in blocks(text) {
        if !matches!(block.lang.as_str(), "sh" | "text" | "console") {
            continue;
        }
        for line in &block.lines {
            let continuation = line.starts_with("   ") && line.trim_start().starts_with('[');
            match lines.last_mut() {
                Some(last) if continuation => {
                    let last: &mut String = last;
                    last.push(' ');
                    last.push_str(line.trim());
                }
                _ => lines.push(line.clone()),
            }
        }
    }
    // Inline code, outside blocks; a span may run over a line break.
    let mut prose = String::new();
    let mut in_block = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
        } else if !in_block {
            prose.push_str(line);
            prose.push('\n');
        }
    }
    lines.extend(
        prose
            .split('`')
            .skip(1)
            .step_by(2)
            .map(|span| span.split_whitespace().collect::<Vec<_>>().join(" ")),
    );
    lines
}

/// `tendon <path> --help`, memoised.
fn help<'a>(cache: &'a mut BTreeMap<Vec<String>, String>, path: &[String]) -> &'a str {
    cache.entry(path.to_vec()).or_insert_with(|| {
        let out = tendon().args(path).arg("--help").output().unwrap();
        assert!(
            out.status.success(),
            "`tendon {} --help` failed",
            path.join(" ")
        );
        String::from_utf8(out.stdout).unwrap()
    })
}

/// The subcommands a `--help` lists.
fn subcommands(help: &str) -> Vec<String> {
    help.split("Commands:")
        .nth(1)
        .map(|rest| {
            rest.lines()
                .skip(1)
                .take_while(|l| l.starts_with("  "))
                .filter_map(|l| l.split_whitespace().next())
                .filter(|name| *name != "help")
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn readme_commands_name_real_subcommands_flags_and_files() {
    let text = readme();
    let mut cache = BTreeMap::new();
    let mut problems = Vec::new();
    let mut checked = 0;
    for line in command_lines(&text) {
        let Some(args) = tendon_args(&line) else {
            continue;
        };
        // The subcommand path: `experiment pretouch-grasping` is two deep.
        let mut path = Vec::new();
        for arg in &args {
            if subcommands(help(&mut cache, &path)).contains(arg) {
                path.push(arg.clone());
            } else {
                break;
            }
        }
        if path.is_empty() {
            problems.push(format!(
                "`{line}`: `{}` is not a tendon subcommand",
                args[0]
            ));
            continue;
        }
        let shown_help = help(&mut cache, &path).to_string();
        for arg in &args[path.len()..] {
            let flag = arg.trim_start_matches('[').trim_end_matches([']', '.']);
            let flag = flag.split('=').next().unwrap();
            if flag.starts_with("--") && !flag.ends_with("...") && flag.len() > 2 {
                let listed = shown_help
                    .split(|c: char| c.is_whitespace() || c == ',')
                    .any(|word| word == flag);
                if !listed {
                    problems.push(format!(
                        "`{line}`: `tendon {}` has no {flag}",
                        path.join(" ")
                    ));
                }
            } else if flag.starts_with("trees/")
                && !flag.contains('*')
                && !repo().join(flag).exists()
            {
                problems.push(format!("`{line}`: {flag} does not exist"));
            }
        }
        checked += 1;
    }
    // Benchmarks named by `cargo bench -p PACKAGE --bench NAME`.
    let packages = [
        ("tendon-engine", "engine"),
        ("tendon-sim", "plugins/sim"),
        ("tendon-behaviors", "behaviors"),
    ];
    for line in command_lines(&text) {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some(at) = words.iter().position(|w| *w == "--bench") else {
            continue;
        };
        let Some(p) = words.iter().position(|w| *w == "-p") else {
            continue;
        };
        let dir = packages
            .iter()
            .find(|(name, _)| *name == words[p + 1])
            .map(|(_, dir)| *dir);
        match dir {
            Some(dir)
                if repo()
                    .join(dir)
                    .join("benches")
                    .join(format!("{}.rs", words[at + 1]))
                    .exists() =>
            {
                checked += 1
            }
            _ => problems.push(format!(
                "`{line}`: no benchmark {} in {}",
                words[at + 1],
                words[p + 1]
            )),
        }
    }
    assert!(problems.is_empty(), "README.md:\n{}", problems.join("\n"));
    assert!(checked >= 20, "only {checked} README command lines found");
}

#[test]
fn readme_synopsis_lists_every_subcommand() {
    let text = readme();
    let synopsis = first_block_under(&text, "## The `tendon` command");
    let listed: Vec<String> = synopsis
        .lines
        .iter()
        .filter_map(|l| tendon_args(l))
        .filter_map(|args| args.first().cloned())
        .collect();
    let mut cache = BTreeMap::new();
    let all = subcommands(help(&mut cache, &[]));
    assert!(all.len() >= 8, "tendon --help lists {all:?}");
    let missing: Vec<&String> = all.iter().filter(|c| !listed.contains(c)).collect();
    assert!(missing.is_empty(), "README's synopsis lacks {missing:?}");
}

#[test]
fn readme_setup_commands_are_what_ci_runs() {
    let text = readme();
    let setup = first_block_under(&text, "## Set up and run");
    let ci = std::fs::read_to_string(repo().join(".ci/run")).expect(".ci/run");
    let commands: Vec<&str> = setup
        .lines
        .iter()
        .map(|l| l.split(" #").next().unwrap().trim())
        .collect();
    assert_eq!(commands.len(), 2, "README's set-up block: {commands:?}");
    for command in commands {
        assert!(
            ci.lines().any(|l| l.trim().starts_with(command)),
            "README's set-up command `{command}` is not run by .ci/run"
        );
    }
}

#[test]
fn readme_counts_the_malformed_cases_shipped() {
    let text = readme().split_whitespace().collect::<Vec<_>>().join(" ");
    let said: usize = text
        .split("`tests/malformed/` holds ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .expect("README says how many malformed files tests/malformed/ holds");
    let shipped = std::fs::read_dir(repo().join("tests/malformed"))
        .unwrap()
        .filter(|e| {
            let path = e.as_ref().unwrap().path();
            matches!(
                path.extension().and_then(|x| x.to_str()),
                Some("ron" | "xml")
            )
        })
        .count();
    assert_eq!(
        said, shipped,
        "README.md says {said} malformed files, tests/malformed/ has {shipped}"
    );
}
