//! Conformance with BehaviorTree.CPP v4, checked against BT.CPP itself.
//!
//! Every case is one tree, written once as a [`Spec`] and rendered both as a tendon RON tree
//! and as BT.CPP v4 XML. Both engines run it with the same scripted leaf results and the
//! same blackboard changes between ticks; after every tick and every halt the test compares
//! the root's result, which scripted leaves were ticked or halted (in order), and the
//! status of every node. BT.CPP runs in `conformance/btcpp_runner.py` over the PyPI package
//! `behaviortreepy` (BT.CPP 4.8.2), installed into `target/btcpp-venv` by `.ci/run` (or by
//! this test on first use).
//!
//! Where tendon deliberately differs, a case says so ([`Case::differs`]) and the test
//! checks that it *does* differ there, so a stale exception cannot hide a regression.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value as Json, json};
use tendon::tree::leaf::scripted::{Call, CallLog};
use tendon::tree::{Halt, Registry, Status, Value};

/// A tree both engines can run. Leaves are scripted (`Scripted` in both) or conditions on
/// a boolean key (`Condition` / `ScriptCondition`).
#[derive(Clone, Debug)]
enum Spec {
    /// A control node whose kind has the same name in both engines.
    Control(&'static str, Vec<Spec>),
    Parallel(i64, i64, Vec<Spec>),
    /// BT.CPP's ParallelAll with `max_failures`.
    ParallelAll(i64, Vec<Spec>),
    /// Switch on the int key `v`, with cases 1 … N for N + 1 children (the last is the
    /// default): BT.CPP's SwitchN, N from 2 to 6.
    Switch(Vec<Spec>),
    /// A decorator whose kind has the same name in both engines and no ports.
    Decorator(&'static str, Box<Spec>),
    Retry(i64, Box<Spec>),
    /// Retry whose attempts come from the int key `n` (2 at the start).
    RetryFromKey(Box<Spec>),
    Repeat(i64, Box<Spec>),
    /// Runs its child while the bool key holds, else returns Failure.
    Precondition(&'static str, Box<Spec>),
    RunOnce(Box<Spec>),
    Leaf(String, Vec<Status>),
    Condition(&'static str),
    /// A pre- or post-condition attribute on a node: its name, its text in tendon (RON)
    /// and in BT.CPP (XML), and the node.
    Attr(&'static str, &'static str, &'static str, Box<Spec>),
    /// A Script leaf: its code in tendon and in BT.CPP.
    Script(&'static str, &'static str),
    /// LoopInt, LoopDouble, LoopBool or LoopString over a literal queue (BT.CPP's `1;2`),
    /// writing each element to a key of the kind's type (see [`loop_value_key`]).
    Loop(&'static str, &'static str, Box<Spec>),
    WasEntryUpdated(&'static str),
    /// SkipUnlessUpdated or WaitValueUpdate on a key.
    Updated(&'static str, &'static str, Box<Spec>),
    /// Timeout or Delay, in ms, over a child. BT.CPP's timers run on the wall clock, so a
    /// case lets them act with a `Sleep` step far longer than the time (and never lets a
    /// Timeout expire over a Python leaf: see the runner's docstring).
    Timed(&'static str, u64, Box<Spec>),
    /// Wait (BT.CPP's Sleep), in ms.
    Wait(u64),
    /// UnsetBlackboard of a bool key.
    Unset(&'static str),
    /// SetBlackboard of a bool key to a literal.
    SetBool(&'static str, bool),
    AlwaysSuccess,
    AlwaysFailure,
}

const KEYS: [&str; 2] = ["ok", "go"];

impl Spec {
    fn ron(&self, out: &mut String) {
        let children = |out: &mut String, c: &[Spec]| {
            out.push('[');
            for (i, s) in c.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                s.ron(out);
            }
            out.push(']');
        };
        match self {
            Spec::Control(kind, c) => {
                write!(out, "{kind}(").unwrap();
                children(out, c);
                out.push(')');
            }
            Spec::Parallel(s, f, c) => {
                write!(out, "Parallel(success_count: {s}, failure_count: {f}, ").unwrap();
                children(out, c);
                out.push(')');
            }
            Spec::Switch(c) => {
                let cases: Vec<String> = (1..c.len()).map(|i| i.to_string()).collect();
                write!(
                    out,
                    "Switch(variable: \"{{v}}\", cases: [{}], ",
                    cases.join(", ")
                )
                .unwrap();
                children(out, c);
                out.push(')');
            }
            Spec::ParallelAll(k, c) => {
                write!(out, "ParallelAll(max_failures: {k}, ").unwrap();
                children(out, c);
                out.push(')');
            }
            Spec::Decorator(kind, c) => {
                write!(out, "{kind}(").unwrap();
                c.ron(out);
                out.push(')');
            }
            Spec::Retry(n, c) => {
                write!(out, "Retry(attempts: {n}, child: ").unwrap();
                c.ron(out);
                out.push(')');
            }
            Spec::RetryFromKey(c) => {
                out.push_str("Retry(attempts: \"{n}\", child: ");
                c.ron(out);
                out.push(')');
            }
            Spec::Repeat(n, c) => {
                write!(out, "Repeat(cycles: {n}, child: ").unwrap();
                c.ron(out);
                out.push(')');
            }
            Spec::Precondition(key, c) => {
                write!(out, "Precondition(if: \"{{{key}}}\", child: ").unwrap();
                c.ron(out);
                out.push(')');
            }
            Spec::RunOnce(c) => {
                out.push_str("RunOnce(then_skip: false, child: ");
                c.ron(out);
                out.push(')');
            }
            Spec::Leaf(name, script) => {
                let results: Vec<&str> = script.iter().map(|s| s.as_str()).collect();
                write!(
                    out,
                    "Scripted(name: \"{name}\", results: [{}])",
                    results.join(", ")
                )
                .unwrap();
            }
            Spec::Condition(key) => write!(out, "Condition(if: \"{{{key}}}\")").unwrap(),
            Spec::AlwaysSuccess => out.push_str("AlwaysSuccess"),
            Spec::AlwaysFailure => out.push_str("AlwaysFailure"),
            Spec::Timed(kind, ms, c) => {
                write!(out, "{kind}(seconds: {}, child: ", *ms as f64 / 1000.0).unwrap();
                c.ron(out);
                out.push(')');
            }
            Spec::Wait(ms) => write!(out, "Wait(seconds: {})", *ms as f64 / 1000.0).unwrap(),
            Spec::Unset(key) => write!(out, "UnsetBlackboard(key: \"{{{key}}}\")").unwrap(),
            Spec::SetBool(key, b) => {
                write!(out, "SetBlackboard(key: \"{{{key}}}\", value: {b})").unwrap()
            }
            Spec::Attr(name, ron, _, c) => {
                let mut node = String::new();
                c.ron(&mut node);
                let field = format!("{name}: \"{ron}\"");
                match node.find('(') {
                    Some(i) if node[..i].chars().all(char::is_alphanumeric) => {
                        let sep = if node[i + 1..].starts_with(')') {
                            ""
                        } else {
                            ", "
                        };
                        node.insert_str(i + 1, &format!("{field}{sep}"));
                    }
                    _ => node.push_str(&format!("({field})")),
                }
                out.push_str(&node);
            }
            Spec::Script(ron, _) => write!(out, "Script(code: \"{ron}\")").unwrap(),
            Spec::Loop(kind, items, c) => {
                let quote = |x: &str| match *kind {
                    "LoopString" => format!("\"{x}\""),
                    _ => x.to_string(),
                };
                let list: Vec<String> = items
                    .split(';')
                    .filter(|x| !x.is_empty())
                    .map(quote)
                    .collect();
                let key = loop_value_key(kind);
                write!(
                    out,
                    "{kind}(queue: [{}], value: \"{{{key}}}\", child: ",
                    list.join(", ")
                )
                .unwrap();
                c.ron(out);
                out.push(')');
            }
            Spec::WasEntryUpdated(key) => {
                write!(out, "WasEntryUpdated(entry: \"{{{key}}}\")").unwrap()
            }
            Spec::Updated(kind, key, c) => {
                write!(out, "{kind}(entry: \"{{{key}}}\", child: ").unwrap();
                c.ron(out);
                out.push(')');
            }
        }
    }

    fn xml(&self, out: &mut String) {
        let tag = |out: &mut String, open: &str, c: &[Spec], close: &str| {
            write!(out, "<{open}>").unwrap();
            for s in c {
                s.xml(out);
            }
            write!(out, "</{close}>").unwrap();
        };
        match self {
            Spec::Control(kind, c) => tag(out, kind, c, kind),
            Spec::Parallel(s, f, c) => tag(
                out,
                &format!("Parallel success_count=\"{s}\" failure_count=\"{f}\""),
                c,
                "Parallel",
            ),
            Spec::ParallelAll(k, c) => tag(
                out,
                &format!("ParallelAll max_failures=\"{k}\""),
                c,
                "ParallelAll",
            ),
            Spec::Switch(c) => {
                let n = c.len() - 1;
                let cases: String = (1..=n).map(|i| format!(" case_{i}=\"{i}\"")).collect();
                tag(
                    out,
                    &format!("Switch{n} variable=\"{{v}}\"{cases}"),
                    c,
                    &format!("Switch{n}"),
                )
            }
            Spec::Decorator(kind, c) => tag(out, kind, std::slice::from_ref(c), kind),
            Spec::Retry(n, c) => tag(
                out,
                &format!("RetryUntilSuccessful num_attempts=\"{n}\""),
                std::slice::from_ref(c),
                "RetryUntilSuccessful",
            ),
            Spec::RetryFromKey(c) => tag(
                out,
                "RetryUntilSuccessful num_attempts=\"{n}\"",
                std::slice::from_ref(c),
                "RetryUntilSuccessful",
            ),
            Spec::Repeat(n, c) => tag(
                out,
                &format!("Repeat num_cycles=\"{n}\""),
                std::slice::from_ref(c),
                "Repeat",
            ),
            Spec::Precondition(key, c) => tag(
                out,
                &format!("Precondition if=\"{key}\" else=\"FAILURE\""),
                std::slice::from_ref(c),
                "Precondition",
            ),
            Spec::RunOnce(c) => tag(
                out,
                "RunOnce then_skip=\"false\"",
                std::slice::from_ref(c),
                "RunOnce",
            ),
            Spec::Leaf(name, script) => {
                let results: Vec<&str> = script.iter().map(|s| btcpp_status(*s)).collect();
                write!(
                    out,
                    "<Scripted name=\"{name}\" results=\"{}\"/>",
                    results.join(";")
                )
                .unwrap();
            }
            Spec::Condition(key) => write!(out, "<ScriptCondition code=\"{key}\"/>").unwrap(),
            Spec::AlwaysSuccess => out.push_str("<AlwaysSuccess/>"),
            Spec::AlwaysFailure => out.push_str("<AlwaysFailure/>"),
            Spec::Timed(kind, ms, c) => {
                let port = if *kind == "Delay" {
                    "delay_msec"
                } else {
                    "msec"
                };
                tag(
                    out,
                    &format!("{kind} {port}=\"{ms}\""),
                    std::slice::from_ref(c),
                    kind,
                )
            }
            Spec::Wait(ms) => write!(out, "<Sleep msec=\"{ms}\"/>").unwrap(),
            Spec::Unset(key) => write!(out, "<UnsetBlackboard key=\"{key}\"/>").unwrap(),
            Spec::SetBool(key, b) => write!(
                out,
                "<SetBlackboard output_key=\"{{{key}}}\" value=\"{b}\"/>"
            )
            .unwrap(),
            Spec::Attr(name, _, xml, c) => {
                let mut node = String::new();
                c.xml(&mut node);
                let end = node[1..]
                    .find([' ', '/', '>'])
                    .map(|i| i + 1)
                    .unwrap_or(node.len());
                let escaped = xml
                    .replace('&', "&amp;")
                    .replace('<', "&lt;")
                    .replace('>', "&gt;");
                node.insert_str(end, &format!(" {name}=\"{escaped}\""));
                out.push_str(&node);
            }
            Spec::Script(_, xml) => write!(out, "<Script code=\"{xml}\"/>").unwrap(),
            Spec::Loop(kind, items, c) => tag(
                out,
                &format!(
                    "{kind} queue=\"{items}\" value=\"{{{}}}\"",
                    loop_value_key(kind)
                ),
                std::slice::from_ref(c),
                kind,
            ),
            Spec::WasEntryUpdated(key) => {
                write!(out, "<WasEntryUpdated entry=\"{{{key}}}\"/>").unwrap()
            }
            Spec::Updated(kind, key, c) => tag(
                out,
                &format!("{kind} entry=\"{{{key}}}\""),
                std::slice::from_ref(c),
                kind,
            ),
        }
    }

    /// The blackboard keys the tree reads.
    fn keys(&self) -> std::collections::BTreeSet<&'static str> {
        let mut out = std::collections::BTreeSet::new();
        self.visit(&mut |s| match s {
            Spec::Condition(k)
            | Spec::Precondition(k, _)
            | Spec::WasEntryUpdated(k)
            | Spec::Unset(k)
            | Spec::SetBool(k, _)
            | Spec::Updated(_, k, _) => {
                out.insert(*k);
            }
            Spec::Attr(_, ron, ..) | Spec::Script(ron, _) => {
                for k in KEYS.iter().chain(&["n"]) {
                    if ron.contains(&format!("{{{k}}}")) {
                        out.insert(k);
                    }
                }
            }
            Spec::Switch(_) => {
                out.insert("v");
            }
            Spec::RetryFromKey(_) => {
                out.insert("n");
            }
            _ => {}
        });
        out
    }

    fn visit(&self, f: &mut dyn FnMut(&Spec)) {
        f(self);
        match self {
            Spec::Control(_, c)
            | Spec::Parallel(_, _, c)
            | Spec::ParallelAll(_, c)
            | Spec::Switch(c) => c.iter().for_each(|c| c.visit(f)),
            Spec::Decorator(_, c)
            | Spec::Retry(_, c)
            | Spec::RetryFromKey(c)
            | Spec::Repeat(_, c)
            | Spec::Precondition(_, c)
            | Spec::Attr(.., c)
            | Spec::Loop(_, _, c)
            | Spec::Updated(_, _, c)
            | Spec::Timed(_, _, c)
            | Spec::RunOnce(c) => c.visit(f),
            _ => {}
        }
    }

    /// Each node's kind and its place under its parent, in pre-order (node ids).
    fn layout(&self) -> Vec<Place> {
        fn go(s: &Spec, parent: Option<usize>, index: usize, out: &mut Vec<Place>) {
            // An attribute is part of its node, not a node.
            if let Spec::Attr(.., c) = s {
                return go(c, parent, index, out);
            }
            let mut kinds = Vec::new();
            s.kinds(&mut kinds);
            let me = out.len();
            out.push(Place {
                parent: parent.map(|p| (out[p].kind, index)),
                kind: kinds[0],
            });
            let children: Vec<&Spec> = match s {
                Spec::Control(_, c)
                | Spec::Parallel(_, _, c)
                | Spec::ParallelAll(_, c)
                | Spec::Switch(c) => c.iter().collect(),
                Spec::Decorator(_, c)
                | Spec::Retry(_, c)
                | Spec::RetryFromKey(c)
                | Spec::Repeat(_, c)
                | Spec::Precondition(_, c)
                | Spec::Loop(_, _, c)
                | Spec::Updated(_, _, c)
                | Spec::Timed(_, _, c)
                | Spec::RunOnce(c) => vec![&**c],
                _ => vec![],
            };
            for (i, c) in children.into_iter().enumerate() {
                go(c, Some(me), i, out);
            }
        }
        let mut out = Vec::new();
        go(self, None, 0, &mut out);
        out
    }

    fn kinds_used(&self) -> Vec<&'static str> {
        let mut k = Vec::new();
        self.kinds(&mut k);
        k
    }

    /// The node kinds used, for the coverage check.
    fn kinds(&self, out: &mut Vec<&'static str>) {
        let (kind, children): (&'static str, Vec<&Spec>) = match self {
            Spec::Control(k, c) => (k, c.iter().collect()),
            Spec::Parallel(_, _, c) => ("Parallel", c.iter().collect()),
            Spec::ParallelAll(_, c) => ("ParallelAll", c.iter().collect()),
            Spec::Switch(c) => {
                let n = (c.len() - 1).clamp(2, 6);
                (
                    ["Switch2", "Switch3", "Switch4", "Switch5", "Switch6"][n - 2],
                    c.iter().collect(),
                )
            }
            Spec::Decorator(k, c) => (k, vec![&**c]),
            Spec::Retry(_, c) | Spec::RetryFromKey(c) => ("Retry", vec![&**c]),
            Spec::Repeat(_, c) => ("Repeat", vec![&**c]),
            Spec::Precondition(_, c) => ("Precondition", vec![&**c]),
            Spec::RunOnce(c) => ("RunOnce", vec![&**c]),
            Spec::Leaf(..) => ("Scripted", vec![]),
            Spec::Condition(_) => ("Condition", vec![]),
            Spec::AlwaysSuccess => ("AlwaysSuccess", vec![]),
            Spec::AlwaysFailure => ("AlwaysFailure", vec![]),
            Spec::Attr(name, _, _, c) => {
                out.push(name);
                return c.kinds(out);
            }
            Spec::Script(..) => ("Script", vec![]),
            Spec::Loop(kind, _, c) => (kind, vec![&**c]),
            Spec::WasEntryUpdated(_) => ("WasEntryUpdated", vec![]),
            Spec::Updated(kind, _, c) => (kind, vec![&**c]),
            Spec::Timed(kind, _, c) => (kind, vec![&**c]),
            Spec::Wait(_) => ("Wait", vec![]),
            Spec::Unset(_) => ("UnsetBlackboard", vec![]),
            Spec::SetBool(..) => ("SetBlackboard", vec![]),
        };
        out.push(kind);
        for c in children {
            c.kinds(out);
        }
    }
}

fn btcpp_status(s: Status) -> &'static str {
    match s {
        Status::Idle => "IDLE",
        Status::Running => "RUNNING",
        Status::Success => "SUCCESS",
        Status::Failure => "FAILURE",
        Status::Halting => "HALTING",
        Status::Skipped => "SKIPPED",
    }
}

/// A node's kind and, but for the root, its parent's kind and its index among the siblings.
struct Place {
    kind: &'static str,
    parent: Option<(&'static str, usize)>,
}

impl Place {
    /// Where BT.CPP leaves a finished child at its result when the parent finishes or is
    /// reset, and tendon resets it (tendon starts every run from Idle): the children of a
    /// SequenceWithMemory that succeeded before one failed, and the failed condition of
    /// an IfThenElse without an else branch. The difference is in the status only: neither
    /// engine ticks such a child again before resetting it.
    fn left_unreset_by_btcpp(&self) -> bool {
        matches!(
            self.parent,
            Some(("SequenceWithMemory", _)) | Some(("IfThenElse", 0))
        )
    }
}

#[derive(Clone, Debug)]
enum Step {
    Tick,
    Set(&'static str, bool),
    SetV(i64),
    Halt,
    /// Let `ms` pass: the tree's clock in tendon, the wall clock in BT.CPP.
    Sleep(u64),
}

struct Case {
    name: String,
    tree: Spec,
    steps: Vec<Step>,
    /// Why tendon deliberately differs from BT.CPP on this tree (the test then checks that
    /// the two do differ).
    differs: Option<&'static str>,
}

impl Case {
    fn new(name: String, tree: Spec, steps: Vec<Step>) -> Case {
        // tendon refuses initial values nobody reads (most likely typos): keep the keys,
        // and the changes of keys, that the tree uses.
        let used = tree.keys();
        let steps = steps
            .into_iter()
            .filter(|s| match s {
                Step::Set(k, _) => used.contains(k),
                Step::SetV(_) => used.contains("v"),
                _ => true,
            })
            .collect();
        Case {
            name,
            tree,
            steps,
            differs: None,
        }
    }

    fn ron(&self) -> String {
        let mut root = String::new();
        self.tree.ron(&mut root);
        let initial: Vec<String> = self
            .tree
            .keys()
            .into_iter()
            .map(|k| match k {
                "v" => "\"v\": 0".to_string(),
                "n" => "\"n\": 2".to_string(),
                "ok" => "\"ok\": true".to_string(),
                k => format!("\"{k}\": false"),
            })
            .collect();
        format!(
            "Tendon(main: \"Main\", blackboard: {{{}}}, trees: {{\"Main\": {root}}})",
            initial.join(", ")
        )
    }

    fn xml(&self) -> String {
        let mut root = String::new();
        self.tree.xml(&mut root);
        format!(
            "<root BTCPP_format=\"4\" main_tree_to_execute=\"Main\">\
             <BehaviorTree ID=\"Main\">{root}</BehaviorTree></root>"
        )
    }

    /// The XML with tendon's initial blackboard (BT.CPP gets it through the runner).
    fn xml_with_blackboard(&self) -> String {
        let entries: String = self
            .tree
            .keys()
            .into_iter()
            .map(|k| {
                let v = match k {
                    "v" => "0",
                    "n" => "2",
                    "ok" => "true",
                    _ => "false",
                };
                format!("<Blackboard key=\"{k}\" value=\"{v}\"/>")
            })
            .collect();
        self.xml().replacen(
            "<BehaviorTree",
            &format!("<TendonTask>{entries}</TendonTask><BehaviorTree"),
            1,
        )
    }

    fn btcpp_input(&self) -> Json {
        let steps: Vec<Json> = self
            .steps
            .iter()
            .map(|s| match s {
                Step::Tick => json!({"tick": true}),
                Step::Halt => json!({"halt": true}),
                Step::Set(k, b) => json!({"set": {*k: {"type": "bool", "value": b}}}),
                // BT.CPP's Switch reads its variable as a string.
                Step::SetV(v) => json!({"set": {"v": {"type": "string", "value": v.to_string()}}}),
                Step::Sleep(ms) => json!({"sleep_ms": ms}),
            })
            .collect();
        json!({
            "name": self.name,
            "xml": self.xml(),
            "blackboard": {
                "ok": {"type": "bool", "value": true},
                "go": {"type": "bool", "value": false},
                "v": {"type": "string", "value": "0"},
                "n": {"type": "int", "value": 2},
            },
            "steps": steps,
        })
    }
}

/// What one engine did in one step.
#[derive(Debug, PartialEq)]
struct Observed {
    root: String,
    calls: Vec<String>,
    statuses: Vec<String>,
}

/// Runs a case in tendon, from its RON tree or from the XML BT.CPP runs.
fn run_tendon(case: &Case, from_xml: bool) -> Result<Vec<Observed>, String> {
    let log = CallLog::default();
    let mut registry = Registry::with_builtins();
    registry.resources.insert(log.clone());
    let (path, text) = match from_xml {
        true => ("case.xml", case.xml_with_blackboard()),
        false => ("case.ron", case.ron()),
    };
    let mut task = tendon::file::load_str(Path::new(path), &text, &registry, None)
        .map_err(|e| e.to_string())?;
    let tree = &mut task.tree;
    let mut now = Duration::ZERO;
    let mut out = Vec::new();
    for step in &case.steps {
        now += Duration::from_millis(10);
        let root = match step {
            Step::Tick => btcpp_status(tree.tick(now, None)),
            Step::Halt => match tree.halt(now, None) {
                Halt::Done => "IDLE",
                Halt::Pending => "HALTING",
            },
            Step::Set(k, b) => {
                let slot = tree.blackboard.find(k).expect("the case's keys exist");
                tree.blackboard
                    .set(slot, Value::Bool(*b))
                    .map_err(|e| e.to_string())?;
                continue;
            }
            Step::SetV(v) => {
                let slot = tree.blackboard.find("v").expect("the case's keys exist");
                tree.blackboard
                    .set(slot, Value::Int(*v))
                    .map_err(|e| e.to_string())?;
                continue;
            }
            Step::Sleep(ms) => {
                now += Duration::from_millis(*ms);
                continue;
            }
        };
        let calls = log
            .take()
            .into_iter()
            .filter_map(|c| match c {
                Call::Tick(n, s) => Some(format!("{n}:{}", &s.as_str()[..1])),
                Call::Halt(n, Halt::Done) => Some(format!("{n}:halt")),
                Call::Halt(n, Halt::Pending) => Some(format!("{n}:halt…")),
                // BT.CPP calls nothing when it resets a leaf that has finished.
                Call::Reset(_) => None,
            })
            .collect();
        let statuses = tree
            .statuses()
            .into_iter()
            .map(|s| btcpp_status(s).to_string())
            .collect();
        out.push(Observed {
            root: root.to_string(),
            calls,
            statuses,
        });
    }
    Ok(out)
}

/// The BT.CPP runs of every case, in order.
fn run_btcpp(cases: &[Case]) -> Vec<Result<Vec<Observed>, String>> {
    let input = json!({"cases": cases.iter().map(Case::btcpp_input).collect::<Vec<_>>()});
    let result = btcpp_runner(&input);
    eprintln!(
        "BehaviorTree.CPP {} (behaviortreepy {})",
        result["btcpp_version"], result["behaviortreepy_version"]
    );
    let results = result["cases"].as_array().expect("cases");
    assert_eq!(results.len(), cases.len());
    results
        .iter()
        .map(|r| {
            if let Some(e) = r["error"].as_str() {
                return Err(e.to_string());
            }
            Ok(r["steps"]
                .as_array()
                .expect("steps")
                .iter()
                .filter(|s| s["kind"] == "tick" || s["kind"] == "halt")
                .map(|s| {
                    let strings = |v: &Json| -> Vec<String> {
                        v.as_array()
                            .map(|a| {
                                a.iter()
                                    .map(|x| x.as_str().unwrap_or("?").to_string())
                                    .collect()
                            })
                            .unwrap_or_default()
                    };
                    Observed {
                        root: s["root"].as_str().unwrap_or("?").to_string(),
                        calls: strings(&s["calls"]),
                        statuses: strings(&s["statuses"]),
                    }
                })
                .collect())
        })
        .collect()
}

/// Runs `conformance/btcpp_runner.py` on `input` (its JSON protocol); what it printed.
fn btcpp_runner(input: &Json) -> Json {
    let python = btcpp_python();
    let runner = Path::new(env!("CARGO_MANIFEST_DIR")).join("conformance/btcpp_runner.py");
    let mut child = Command::new(&python)
        .arg(&runner)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));
    child
        .stdin
        .take()
        .expect("piped")
        .write_all(input.to_string().as_bytes())
        .expect("write the cases");
    let output = child.wait_with_output().expect("the runner ends");
    assert!(
        output.status.success(),
        "the BT.CPP runner failed: {}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("the runner writes JSON")
}

/// The Python with `behaviortreepy`: `TENDON_BTCPP_PYTHON`, else `target/btcpp-venv`,
/// created here if it does not exist yet.
fn btcpp_python() -> PathBuf {
    if let Some(p) = std::env::var_os("TENDON_BTCPP_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/btcpp-venv");
    let python = venv.join("bin/python");
    // Not only "does the venv exist": an install cut off half-way leaves a venv without the
    // package, and every later run would fail on it.
    let installed = Command::new(&python)
        .args(["-c", "import behaviortreepy"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !installed {
        let run = |cmd: &mut Command| {
            let st = cmd.status().expect("python3 runs");
            assert!(st.success(), "{cmd:?} failed: {st}");
        };
        run(Command::new("python3").arg("-m").arg("venv").arg(&venv));
        run(Command::new(&python).args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "behaviortreepy==0.1.4",
        ]));
    }
    python
}

// ------------------------------------------------------------------ the cases

fn leaf(name: &str, script: &str) -> Spec {
    Spec::Leaf(
        name.to_string(),
        script
            .chars()
            .map(|c| match c {
                'R' => Status::Running,
                'S' => Status::Success,
                _ => Status::Failure,
            })
            .collect(),
    )
}

/// The key a Loop kind writes its elements to: one per element type.
fn loop_value_key(kind: &str) -> &'static str {
    match kind {
        "LoopDouble" => "d",
        "LoopBool" => "t",
        "LoopString" => "s",
        _ => "i",
    }
}

fn ticks(n: usize) -> Vec<Step> {
    let mut s = vec![Step::Tick; n];
    s.push(Step::Halt);
    s
}

/// Trees written by hand, one or more per built-in, on the paths that tell the nodes apart.
fn written_cases() -> Vec<Case> {
    use Spec::*;
    use Step::{Set, Tick};
    let case = |name: &str, tree: Spec, steps: Vec<Step>| Case::new(name.to_string(), tree, steps);
    let b = |s: Spec| Box::new(s);
    vec![
        case(
            "sequence",
            Control(
                "Sequence",
                vec![leaf("a", "RS"), leaf("b", "RRS"), leaf("c", "F")],
            ),
            ticks(6),
        ),
        case(
            "sequence_with_memory",
            Control(
                "SequenceWithMemory",
                vec![leaf("a", "S"), leaf("b", "RF"), leaf("c", "S")],
            ),
            ticks(6),
        ),
        case(
            "async_sequence",
            Control(
                "AsyncSequence",
                vec![leaf("a", "S"), leaf("b", "RS"), leaf("c", "S")],
            ),
            ticks(5),
        ),
        case(
            "async_fallback",
            Control(
                "AsyncFallback",
                vec![leaf("a", "F"), leaf("b", "RF"), leaf("c", "S")],
            ),
            ticks(5),
        ),
        case(
            "parallel_all",
            ParallelAll(1, vec![leaf("a", "RF"), leaf("b", "RRS"), leaf("c", "S")]),
            ticks(5),
        ),
        case(
            "parallel_all_tolerates_failures_below_the_limit",
            ParallelAll(2, vec![leaf("a", "F"), leaf("b", "RS")]),
            ticks(3),
        ),
        case(
            "fallback",
            Control(
                "Fallback",
                vec![leaf("a", "RF"), leaf("b", "F"), leaf("c", "RS")],
            ),
            ticks(5),
        ),
        case(
            "reactive_sequence_condition_turns_false",
            Control("ReactiveSequence", vec![Condition("ok"), leaf("a", "R")]),
            vec![
                Tick,
                Tick,
                Set("ok", false),
                Tick,
                Set("ok", true),
                Tick,
                Step::Halt,
            ],
        ),
        case(
            "reactive_sequence_preempted_by_an_earlier_child",
            Control(
                "ReactiveSequence",
                vec![
                    Control("Fallback", vec![Condition("ok"), leaf("wait", "R")]),
                    leaf("b", "R"),
                ],
            ),
            vec![Tick, Set("ok", false), Tick, Tick, Step::Halt],
        ),
        case(
            "reactive_fallback",
            Control("ReactiveFallback", vec![Condition("go"), leaf("a", "RRS")]),
            vec![Tick, Tick, Set("go", true), Tick, Tick, Step::Halt],
        ),
        case(
            "parallel_threshold",
            Parallel(
                2,
                2,
                vec![leaf("a", "RS"), leaf("b", "RRS"), leaf("c", "R")],
            ),
            ticks(4),
        ),
        case(
            "parallel_failure",
            Parallel(-1, 1, vec![leaf("a", "RRF"), leaf("b", "R")]),
            ticks(4),
        ),
        case(
            "if_then_else",
            Control(
                "IfThenElse",
                vec![leaf("c", "RF"), leaf("then", "S"), leaf("else", "RS")],
            ),
            ticks(5),
        ),
        case(
            "while_do_else_switches_branch",
            Control(
                "WhileDoElse",
                vec![Condition("ok"), leaf("do", "R"), leaf("else", "R")],
            ),
            vec![
                Tick,
                Tick,
                Set("ok", false),
                Tick,
                Tick,
                Set("ok", true),
                Tick,
                Step::Halt,
            ],
        ),
        case(
            "switch_changes_case",
            Switch(vec![
                leaf("one", "R"),
                leaf("two", "R"),
                leaf("default", "R"),
            ]),
            vec![
                Tick,
                Step::SetV(1),
                Tick,
                Tick,
                Step::SetV(2),
                Tick,
                Step::SetV(7),
                Tick,
                Step::Halt,
            ],
        ),
        case(
            "inverter_force",
            Control(
                "Sequence",
                vec![
                    Decorator("Inverter", b(leaf("a", "RF"))),
                    Decorator("ForceSuccess", b(leaf("b", "F"))),
                    Decorator("ForceFailure", b(leaf("c", "RS"))),
                ],
            ),
            ticks(4),
        ),
        case(
            "retry_of_a_failing_leaf",
            Retry(3, b(leaf("a", "F"))),
            ticks(5),
        ),
        case(
            "retry_with_its_attempts_from_a_key",
            Spec::RetryFromKey(b(leaf("a", "F"))),
            ticks(4),
        ),
        case(
            "retry_of_a_running_leaf_that_fails",
            Retry(3, b(leaf("a", "RF"))),
            ticks(6),
        ),
        case(
            "repeat_of_a_running_leaf",
            Repeat(3, b(leaf("a", "RS"))),
            ticks(6),
        ),
        case(
            "repeat_of_a_succeeding_leaf",
            Repeat(2, b(leaf("a", "S"))),
            ticks(4),
        ),
        case(
            "keep_running_until_failure",
            Decorator("KeepRunningUntilFailure", b(leaf("a", "RS"))),
            ticks(4),
        ),
        case(
            "run_once",
            Repeat(3, b(RunOnce(b(leaf("a", "RS"))))),
            ticks(5),
        ),
        case(
            "precondition",
            Precondition("ok", b(leaf("a", "RRS"))),
            vec![
                Tick,
                Set("ok", false),
                Tick,
                Set("ok", true),
                Tick,
                Tick,
                Tick,
                Step::Halt,
            ],
        ),
        case(
            "halt_mid_run",
            Control("Sequence", vec![leaf("a", "S"), leaf("b", "R")]),
            vec![Tick, Step::Halt, Tick, Step::Halt],
        ),
        Case {
            differs: Some(
                "BT.CPP does not reset WhileDoElse's condition while a branch runs, so a \
                 stateful (Running-capable) condition keeps its first result; tendon \
                 re-checks it every tick",
            ),
            ..case(
                "while_do_else_with_a_stateful_condition",
                Control(
                    "WhileDoElse",
                    vec![leaf("c", "S"), leaf("do", "R"), leaf("else", "R")],
                ),
                ticks(3),
            )
        },
        Case {
            differs: Some(
                "BT.CPP's IfThenElse without an else branch leaves a failed condition at \
                 Failure, so a stateful condition returns that result on the next run \
                 without being ticked; tendon resets it and ticks it again",
            ),
            ..case(
                "if_then_else_with_a_stateful_condition",
                Control(
                    "Fallback",
                    vec![
                        Control("IfThenElse", vec![leaf("c", "FS"), leaf("then", "S")]),
                        leaf("other", "F"),
                    ],
                ),
                ticks(3),
            )
        },
        Case {
            differs: Some(
                "BT.CPP's Precondition does not forget on halt that its child started, so \
                 the next run skips the check; tendon checks before every start",
            ),
            ..case(
                "precondition_after_a_halt",
                Precondition("ok", b(leaf("a", "R"))),
                vec![Tick, Step::Halt, Set("ok", false), Tick, Step::Halt],
            )
        },
        case(
            "always",
            Control("Fallback", vec![AlwaysFailure, AlwaysSuccess]),
            ticks(2),
        ),
        case(
            "switch_of_five_cases",
            Switch(vec![
                leaf("a", "S"),
                leaf("b", "RS"),
                leaf("c", "F"),
                leaf("d", "S"),
                leaf("e", "RR"),
                leaf("f", "S"),
            ]),
            vec![
                Tick,
                Step::SetV(2),
                Tick,
                Tick,
                Step::SetV(5),
                Tick,
                Step::SetV(4),
                Tick,
                Step::SetV(6),
                Tick,
                Step::Halt,
            ],
        ),
        // Scripts, the Skipped status and the pre/post-condition attributes.
        case(
            "script_then_condition",
            Control(
                "Sequence",
                vec![
                    Script("{go} := !{go}", "go := !go"),
                    Condition("go"),
                    Attr("_skipIf", "{go}", "go", b(leaf("a", "S"))),
                    leaf("b", "S"),
                ],
            ),
            vec![Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "every_child_skipped_skips_the_sequence",
            Control(
                "Fallback",
                vec![
                    Control(
                        "Sequence",
                        vec![
                            Attr("_skipIf", "{ok}", "ok", b(leaf("a", "S"))),
                            Attr("_skipIf", "{ok}", "ok", b(leaf("b", "F"))),
                        ],
                    ),
                    leaf("c", "F"),
                ],
            ),
            vec![Tick, Set("ok", false), Tick, Step::Halt],
        ),
        case(
            "while_turning_false_halts_and_skips",
            Control(
                "Sequence",
                vec![
                    Attr("_while", "{ok}", "ok", b(leaf("a", "RRRS"))),
                    leaf("b", "RS"),
                ],
            ),
            vec![Tick, Tick, Set("ok", false), Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "success_and_failure_if_do_not_tick_the_node",
            Control(
                "ReactiveSequence",
                vec![
                    Attr("_successIf", "{go}", "go", b(leaf("a", "F"))),
                    Attr("_failureIf", "{go}", "go", b(leaf("b", "R"))),
                ],
            ),
            vec![
                Tick,
                Set("go", true),
                Tick,
                Set("go", false),
                Tick,
                Step::Halt,
            ],
        ),
        case(
            "post_conditions_run_on_the_result",
            Control(
                "Sequence",
                vec![
                    Attr(
                        "_onSuccess",
                        "{go} := !{go}",
                        "go := !go",
                        b(leaf("a", "RS")),
                    ),
                    Attr(
                        "_onFailure",
                        "{ok} := !{ok}",
                        "ok := !ok",
                        b(leaf("b", "F")),
                    ),
                    Condition("go"),
                ],
            ),
            vec![Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "parallel_with_every_child_skipped",
            Parallel(
                2,
                1,
                vec![
                    Attr("_skipIf", "{ok}", "ok", b(leaf("a", "S"))),
                    Attr("_skipIf", "{ok}", "ok", b(leaf("b", "S"))),
                ],
            ),
            vec![Tick, Set("ok", false), Tick, Step::Halt],
        ),
        case(
            "run_once_then_skips",
            Control(
                "Sequence",
                vec![Decorator("RunOnce", b(leaf("a", "S"))), leaf("b", "RS")],
            ),
            vec![Tick, Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "loop_over_a_literal_queue",
            Loop("LoopInt", "1;2;3", b(leaf("a", "RS"))),
            vec![Tick; 8],
        ),
        case(
            "loop_double_bool_and_string",
            Control(
                "Sequence",
                vec![
                    Loop("LoopDouble", "0.5;1.5", b(leaf("d", "RS"))),
                    Loop("LoopBool", "true;false;true", b(leaf("t", "S"))),
                    Loop("LoopString", "open;close", b(leaf("s", "SRS"))),
                ],
            ),
            vec![Tick; 12],
        ),
        case(
            "loop_stops_at_a_failure",
            Control(
                "Sequence",
                vec![Loop("LoopInt", "1;2", b(leaf("a", "SF"))), leaf("b", "S")],
            ),
            vec![Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "skip_unless_updated",
            Control(
                "Sequence",
                vec![
                    Updated("SkipUnlessUpdated", "go", b(leaf("a", "S"))),
                    leaf("b", "S"),
                ],
            ),
            vec![Tick, Tick, Set("go", true), Tick, Tick, Step::Halt],
        ),
        case(
            "wait_value_update",
            Updated("WaitValueUpdate", "go", b(leaf("a", "RS"))),
            vec![
                Tick,
                Tick,
                Tick,
                Set("go", false),
                Tick,
                Tick,
                Tick,
                Step::Halt,
            ],
        ),
        Case {
            differs: Some(
                "BT.CPP 4.8's SkipUnlessUpdated does not halt its running child when it is \
                 halted; tendon does",
            ),
            ..case(
                "a_halted_skip_unless_updated_halts_its_child",
                Control(
                    "ReactiveFallback",
                    vec![
                        Condition("go"),
                        Updated("SkipUnlessUpdated", "ok", b(leaf("a", "R"))),
                    ],
                ),
                vec![Tick, Set("go", true), Tick, Step::Halt],
            )
        },
        case(
            "on_halted_runs_when_a_running_node_is_halted",
            Control(
                "Fallback",
                vec![
                    Control(
                        "ReactiveSequence",
                        vec![
                            Condition("ok"),
                            Attr("_onHalted", "{go} := !{go}", "go := !go", b(leaf("a", "R"))),
                        ],
                    ),
                    Condition("go"),
                ],
            ),
            vec![Tick, Set("ok", false), Tick, Step::Halt],
        ),
        Case {
            differs: Some(
                "BT.CPP's haltTree runs `_onHalted` on every node, also on idle ones; tendon \
                 runs it when a halt of a running node completes",
            ),
            ..case(
                "halting_the_tree_runs_on_halted_of_idle_nodes_in_btcpp",
                Control(
                    "Fallback",
                    vec![
                        Attr("_onHalted", "{go} := !{go}", "go := !go", b(AlwaysFailure)),
                        Condition("go"),
                    ],
                ),
                vec![Tick, Step::Halt, Tick, Step::Halt],
            )
        },
        case(
            "was_entry_updated",
            Control(
                "ReactiveFallback",
                vec![Spec::WasEntryUpdated("ok"), leaf("a", "R")],
            ),
            vec![Tick, Tick, Set("ok", true), Tick, Tick, Step::Halt],
        ),
        // Clock-driven nodes. BT.CPP's timers run on the wall clock, tendon's on the tree's:
        // each `Sleep` step is far longer than the time it lets pass, and no tick comes
        // near one. A Timeout never expires over a Python leaf (the binding can deadlock).
        case(
            "timeout_passes_its_childs_results_through",
            Control(
                "Sequence",
                vec![
                    Timed("Timeout", 60_000, b(leaf("a", "RS"))),
                    Timed("Timeout", 60_000, b(leaf("b", "RRF"))),
                ],
            ),
            vec![Tick, Tick, Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "timeout_halted_halts_its_child",
            Timed("Timeout", 60_000, b(leaf("a", "R"))),
            vec![Tick, Tick, Step::Halt, Tick, Step::Halt],
        ),
        case(
            "timeout_expires_and_halts_a_wait",
            Control(
                "Fallback",
                vec![Timed("Timeout", 200, b(Wait(60_000))), leaf("after", "S")],
            ),
            vec![Tick, Tick, Step::Sleep(900), Tick, Tick, Step::Halt],
        ),
        case(
            "delay_then_its_child",
            Timed("Delay", 200, b(leaf("a", "RS"))),
            vec![Tick, Tick, Step::Sleep(900), Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "delay_halted_while_it_waits",
            Control(
                "Sequence",
                vec![Timed("Delay", 200, b(leaf("a", "S"))), leaf("b", "S")],
            ),
            vec![Tick, Step::Halt, Tick, Step::Sleep(900), Tick, Step::Halt],
        ),
        case(
            "wait_then_the_next",
            Control(
                "Sequence",
                vec![Wait(200), leaf("a", "S"), Wait(0), leaf("b", "RS")],
            ),
            vec![Tick, Tick, Step::Sleep(900), Tick, Tick, Tick, Step::Halt],
        ),
        case(
            "wait_halted",
            Control("ReactiveFallback", vec![Condition("go"), Wait(200)]),
            vec![
                Tick,
                Set("go", true),
                Tick,
                Set("go", false),
                Tick,
                Step::Sleep(900),
                Tick,
                Step::Halt,
            ],
        ),
        case(
            "set_blackboard_then_a_condition_on_it",
            Control(
                "Sequence",
                vec![
                    SetBool("go", true),
                    Condition("go"),
                    SetBool("go", false),
                    Condition("go"),
                ],
            ),
            ticks(2),
        ),
        case(
            "unset_blackboard_succeeds",
            Control("Sequence", vec![Unset("go"), leaf("a", "S"), Unset("go")]),
            ticks(2),
        ),
    ]
}

/// Random trees over the same kinds, with random scripts and blackboard changes.
fn generated_cases(n: usize, seed: u64) -> Vec<Case> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let mut names = 0;
            let tree = random_tree(&mut rng, 0, &mut names);
            let mut steps = Vec::new();
            for _ in 0..rng.random_range(4..12) {
                match rng.random_range(0..10) {
                    0 | 1 => steps.push(Step::Set(
                        KEYS[rng.random_range(0..KEYS.len())],
                        rng.random_bool(0.5),
                    )),
                    2 => steps.push(Step::SetV(rng.random_range(0..7))),
                    3 => steps.push(Step::Halt),
                    _ => {}
                }
                steps.push(Step::Tick);
            }
            steps.push(Step::Halt);
            // BT.CPP's Precondition skips its check after a halt (see the written case
            // `precondition_after_a_halt`): halt such trees only at the end.
            let has_precondition = tree.kinds_used().contains(&"Precondition");
            let last = steps.len() - 1;
            let steps = steps
                .into_iter()
                .enumerate()
                .filter(|(i, s)| !(has_precondition && matches!(s, Step::Halt) && *i != last))
                .map(|(_, s)| s)
                .collect();
            Case::new(format!("generated_{seed}_{i}"), tree, steps)
        })
        .collect()
}

/// Pre- and post-condition attributes the generator puts on nodes: name, RON, XML. Not
/// `_onHalted`: BT.CPP runs it on every node when the tree is halted, also on idle ones
/// (the written case `halting_the_tree_runs_on_halted_of_idle_nodes_in_btcpp`).
const ATTRS: [(&str, &str, &str); 7] = [
    ("_skipIf", "{go}", "go"),
    ("_successIf", "{go}", "go"),
    ("_failureIf", "{go}", "go"),
    ("_while", "{ok}", "ok"),
    ("_onSuccess", "{go} := !{go}", "go := !go"),
    ("_onFailure", "{ok} := !{ok}", "ok := !ok"),
    ("_post", "{go} := !{go}", "go := !go"),
];

fn random_tree(rng: &mut ChaCha8Rng, depth: usize, names: &mut usize) -> Spec {
    let node = random_node(rng, depth, names);
    if rng.random_bool(0.15) {
        let (name, ron, xml) = ATTRS[rng.random_range(0..ATTRS.len())];
        return Spec::Attr(name, ron, xml, Box::new(node));
    }
    node
}

fn random_node(rng: &mut ChaCha8Rng, depth: usize, names: &mut usize) -> Spec {
    let leafy = depth >= 3 || rng.random_bool(0.25 + 0.2 * depth as f64);
    if leafy {
        return match rng.random_range(0..12) {
            0 | 1 => Spec::Condition(KEYS[rng.random_range(0..KEYS.len())]),
            2 => Spec::AlwaysSuccess,
            3 => Spec::AlwaysFailure,
            10 => Spec::Script("{go} := !{go}", "go := !go"),
            11 => Spec::WasEntryUpdated(KEYS[rng.random_range(0..KEYS.len())]),
            _ => {
                *names += 1;
                let len = rng.random_range(1..4);
                let script: String = (0..len)
                    .map(|_| ['R', 'R', 'S', 'F'][rng.random_range(0..4)])
                    .collect();
                leaf(&format!("l{names}"), &script)
            }
        };
    }
    let n = rng.random_range(1..4);
    let kids = |rng: &mut ChaCha8Rng, n: usize, names: &mut usize| -> Vec<Spec> {
        (0..n).map(|_| random_tree(rng, depth + 1, names)).collect()
    };
    let one =
        |rng: &mut ChaCha8Rng, names: &mut usize| Box::new(random_tree(rng, depth + 1, names));
    match rng.random_range(0..21) {
        18 => Spec::Loop(
            "LoopInt",
            ["1;2", "1;2;3", ""][rng.random_range(0..3)],
            one(rng, names),
        ),
        19 | 20 => {
            // BT.CPP 4.8 does not halt the child of a halted SkipUnlessUpdated (see the
            // written case `a_halted_skip_unless_updated_halts_its_child`): a child that
            // never runs.
            let kind = ["SkipUnlessUpdated", "WaitValueUpdate"][rng.random_range(0..2)];
            let child = match rng.random_range(0..4) {
                0 => Spec::Condition(KEYS[rng.random_range(0..KEYS.len())]),
                1 => Spec::Script("{ok} := !{ok}", "ok := !ok"),
                2 => Spec::AlwaysFailure,
                _ => leaf(&format!("u{depth}"), "S"),
            };
            Spec::Updated(kind, KEYS[rng.random_range(0..KEYS.len())], Box::new(child))
        }
        15 => Spec::Control("AsyncSequence", kids(rng, n, names)),
        16 => Spec::Control("AsyncFallback", kids(rng, n, names)),
        17 => {
            let k = rng.random_range(1..=n as i64);
            Spec::ParallelAll(k, kids(rng, n, names))
        }
        0 => Spec::Control("Sequence", kids(rng, n, names)),
        1 => Spec::Control("SequenceWithMemory", kids(rng, n, names)),
        2 => Spec::Control("Fallback", kids(rng, n, names)),
        3 => Spec::Control("ReactiveSequence", kids(rng, n, names)),
        4 => Spec::Control("ReactiveFallback", kids(rng, n, names)),
        5 => {
            let s = rng.random_range(1..=n as i64);
            let f = rng.random_range(1..=n as i64);
            Spec::Parallel(s, f, kids(rng, n, names))
        }
        6 | 7 => {
            // BT.CPP does not reset these nodes' condition child, so a scripted (stateful)
            // condition keeps its first result (see the written cases
            // `..._with_a_stateful_condition`): the condition is a condition leaf.
            let key = KEYS[rng.random_range(0..KEYS.len())];
            let mut c = vec![Spec::Condition(key)];
            let (kind, branches) = match rng.random_bool(0.5) {
                true => ("IfThenElse", rng.random_range(1..3)),
                false => ("WhileDoElse", 2),
            };
            c.extend(kids(rng, branches, names));
            Spec::Control(kind, c)
        }
        8 => {
            let cases = rng.random_range(2..=6);
            Spec::Switch(kids(rng, cases + 1, names))
        }
        9 => {
            let kind = ["Inverter", "ForceSuccess", "ForceFailure"][rng.random_range(0..3)];
            Spec::Decorator(kind, one(rng, names))
        }
        10 => Spec::Retry(n as i64, one(rng, names)),
        11 => Spec::Repeat(n as i64, one(rng, names)),
        12 => Spec::Decorator("KeepRunningUntilFailure", one(rng, names)),
        13 => {
            let key = KEYS[rng.random_range(0..KEYS.len())];
            Spec::Precondition(key, one(rng, names))
        }
        _ => Spec::RunOnce(one(rng, names)),
    }
}

// ------------------------------------------------------------------ the test

#[test]
fn tendon_runs_every_case_as_behaviortree_cpp_does() {
    let mut cases = written_cases();
    let written = cases.len();
    cases.extend(generated_cases(121, 1));
    let btcpp = run_btcpp(&cases);
    let mut compared_steps = 0;
    let mut unreset = 0;
    let mut xml_mismatches = Vec::new();
    let mut mismatches = Vec::new();
    let mut kinds = Vec::new();
    for (case, theirs) in cases.iter().zip(btcpp) {
        case.tree.kinds(&mut kinds);
        let theirs_ran = theirs.is_ok();
        let ours = run_tendon(case, false);
        // The XML BT.CPP ran, read by tendon, runs exactly as the RON tree.
        let from_xml = run_tendon(case, true);
        if from_xml.as_ref().map_err(|e| e.clone()) != ours.as_ref().map_err(|e| e.clone()) {
            xml_mismatches.push(format!(
                "--- {} read from XML:\n{}\n{:?}\nfrom RON:\n{:?}",
                case.name,
                case.xml(),
                from_xml,
                ours
            ));
        }
        let verdict = match (&ours, &theirs) {
            (Ok(o), Ok(t)) => first_difference(o, t, &case.tree.layout(), &mut unreset),
            (Err(e), _) => Some(format!("tendon refused the tree: {e}")),
            (_, Err(e)) => Some(format!("BT.CPP refused the tree: {e}")),
        };
        compared_steps += ours.as_ref().map(Vec::len).unwrap_or(0);
        let ran_in_both = ours.is_ok() && theirs_ran;
        match (verdict, case.differs) {
            (None, None) => {}
            // A deliberate difference is a difference in what ran, not a refused tree.
            (Some(_), Some(_)) if ran_in_both => {}
            (Some(d), Some(why)) => mismatches.push(format!(
                "--- {}: should differ ({why}), but did not run in both: {d}",
                case.name
            )),
            (Some(d), None) => mismatches.push(format!(
                "--- {}\n{}\n{}\n{d}",
                case.name,
                case.ron(),
                case.xml()
            )),
            (None, Some(why)) => mismatches.push(format!(
                "--- {}: expected to differ ({why}), but tendon now agrees with BT.CPP",
                case.name
            )),
        }
    }
    kinds.sort();
    kinds.dedup();
    println!(
        "compared {} trees ({written} written, {} generated), {compared_steps} ticks and halts, \
         over {} node kinds: {}",
        cases.len(),
        cases.len() - written,
        kinds.len(),
        kinds.join(", ")
    );
    // What the README promises the suite covers.
    assert!(cases.len() >= 176, "{} trees", cases.len());
    assert!(kinds.len() >= 49, "{} kinds: {kinds:?}", kinds.len());
    println!("{unreset} node statuses differ only because BT.CPP leaves a finished child un-reset");
    assert!(
        xml_mismatches.is_empty(),
        "{} of {} trees run differently from their XML:\n{}",
        xml_mismatches.len(),
        cases.len(),
        xml_mismatches.join("\n")
    );
    assert!(
        mismatches.is_empty(),
        "{} of {} trees differ from BT.CPP:\n{}",
        mismatches.len(),
        cases.len(),
        mismatches.join("\n")
    );
}

/// The first step at which the two runs differ, described.
fn first_difference(
    ours: &[Observed],
    theirs: &[Observed],
    layout: &[Place],
    unreset: &mut usize,
) -> Option<String> {
    if ours.len() != theirs.len() {
        return Some(format!(
            "tendon ran {} steps, BT.CPP {}",
            ours.len(),
            theirs.len()
        ));
    }
    for (i, (o, t)) in ours.iter().zip(theirs).enumerate() {
        // A finished root goes back to Idle in BT.CPP; tendon keeps its result.
        let root_done = matches!(o.root.as_str(), "SUCCESS" | "FAILURE");
        let statuses_agree = o.statuses.len() == t.statuses.len()
            && o.statuses.len() == layout.len()
            && o.statuses
                .iter()
                .zip(&t.statuses)
                .enumerate()
                .all(|(n, (a, b))| {
                    let stale = a == "IDLE"
                        && matches!(b.as_str(), "SUCCESS" | "FAILURE")
                        && layout[n].left_unreset_by_btcpp();
                    *unreset += stale as usize;
                    a == b || stale || (n == 0 && root_done && b == "IDLE" && *a == o.root)
                });
        if o.root != t.root || o.calls != t.calls || !statuses_agree {
            return Some(format!(
                "step {i}:\n  tendon: {} {:?} {:?}\n  BT.CPP: {} {:?} {:?}",
                o.root, o.calls, o.statuses, t.root, t.calls, t.statuses
            ));
        }
    }
    None
}

// ------------------------------------------------------------------ BT.CPP's own trees

/// A tree from BehaviorTree.CPP's own examples and tests that uses only built-ins
/// (`conformance/btcpp_examples/`, copied from BT.CPP 4.8.2, MIT-licensed; each file names
/// its source), with the blackboard its test sets from C++, the steps, and the keys whose
/// final values both engines must agree on.
struct Example {
    file: &'static str,
    blackboard: &'static [(&'static str, bool)],
    steps: &'static [ExampleStep],
    read: &'static [(&'static str, &'static str)],
}

/// A step of an [`Example`].
#[derive(Clone, Copy)]
enum ExampleStep {
    Tick,
    Set(&'static str, bool),
}

const EXAMPLES: &[Example] = {
    use ExampleStep::{Set, Tick};
    const ONE: &[ExampleStep] = &[Tick];
    &[
        Example {
            file: "01_observer_subtrees.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "04_subtree_script_remap.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "05_bb_issue605_remap_whitespace.xml",
            blackboard: &[],
            steps: ONE,
            read: &[("my_value", "bool")],
        },
        Example {
            file: "11_factory_reload_success.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "12_factory_reload_failure.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "13_setblackboard_single.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "15_postconditions_basic.xml",
            blackboard: &[],
            steps: ONE,
            read: &[("A", "int"), ("B", "int"), ("C", "int"), ("D", "int")],
        },
        Example {
            file: "16_postconditions_issue539_retry.xml",
            blackboard: &[],
            steps: &[Tick, Tick, Tick, Tick, Tick],
            read: &[("x", "int"), ("y", "int")],
        },
        Example {
            file: "17_preconditions_issue615_no_skip_when_running.xml",
            blackboard: &[("check", false)],
            steps: &[Tick, Set("check", true), Tick],
            read: &[],
        },
        Example {
            file: "18_preconditions_skipped_sequence.xml",
            blackboard: &[("skip", true)],
            steps: &[
                Tick,
                Set("skip", false),
                Tick,
                Set("skip", true),
                Tick,
                Set("skip", false),
                Tick,
            ],
            read: &[],
        },
        Example {
            file: "20_skipping_reactive_single_child.xml",
            blackboard: &[("flag", true)],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "21_script_newline_entity.xml",
            blackboard: &[],
            steps: ONE,
            read: &[("A", "int"), ("B", "int")],
        },
        Example {
            file: "22_include_parent_no_include.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "23_include_child_include_sibling.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "24_include_parent_include_child.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "25_include_parent_include_child_include_sibling.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "26_include_parent_include_child_include_child.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "27_include_parent_include_child_include_parent.xml",
            blackboard: &[],
            steps: ONE,
            read: &[],
        },
        Example {
            file: "28_subtree_models.xml",
            blackboard: &[],
            steps: ONE,
            read: &[("output", "int"), ("my_state", "string")],
        },
        Example {
            file: "29_t14_subtree_model.xml",
            blackboard: &[],
            steps: ONE,
            read: &[("out_result", "int"), ("out_state", "string")],
        },
        Example {
            file: "30_subtree_autoremap_nav2_issue563.xml",
            blackboard: &[],
            steps: ONE,
            read: &[("reply", "string")],
        },
    ]
};

/// What one engine did with an example: the root after each tick, every node's status
/// after each tick, and the values read at the end.
#[derive(Debug, PartialEq)]
struct ExampleRun {
    roots: Vec<String>,
    statuses: Vec<Vec<String>>,
    values: Vec<Json>,
}

fn example_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("conformance/btcpp_examples")
}

/// Runs an example in tendon from its XML, or from the RON `tendon convert` makes of it.
fn run_example_in_tendon(e: &Example, from_ron: bool) -> Result<ExampleRun, String> {
    let registry = Registry::with_builtins();
    let xml = std::fs::read_to_string(example_dir().join(e.file)).map_err(|e| e.to_string())?;
    // The blackboard BT.CPP's test sets from C++, as tendon's initial values.
    let entries: String = e
        .blackboard
        .iter()
        .map(|(k, v)| format!("<Blackboard key=\"{k}\" value=\"{v}\"/>"))
        .collect();
    let xml = match entries.is_empty() {
        true => xml,
        false => xml.replacen(
            "<BehaviorTree",
            &format!("<TendonTask>{entries}</TendonTask><BehaviorTree"),
            1,
        ),
    };
    let (path, text) = match from_ron {
        false => ("example.xml".to_string(), xml),
        true => {
            let (doc, errors) = tendon::file::xml::read(Path::new("example.xml"), &xml, &registry);
            if !errors.is_empty() {
                return Err(format!("{} errors reading the XML", errors.len()));
            }
            (
                "example.ron".to_string(),
                tendon::file::document::write_ron(&doc, Path::new(".")),
            )
        }
    };
    let mut task = tendon::file::load_str(Path::new(&path), &text, &registry, None)
        .map_err(|e| e.to_string())?;
    let tree = &mut task.tree;
    let mut run = ExampleRun {
        roots: Vec::new(),
        statuses: Vec::new(),
        values: Vec::new(),
    };
    let mut now = Duration::ZERO;
    for step in e.steps {
        now += Duration::from_millis(10);
        match step {
            ExampleStep::Tick => {
                run.roots
                    .push(btcpp_status(tree.tick(now, None)).to_string());
                run.statuses.push(
                    tree.statuses()
                        .into_iter()
                        .map(|s| btcpp_status(s).to_string())
                        .collect(),
                );
            }
            ExampleStep::Set(k, v) => {
                let slot = tree.blackboard.find(k).ok_or(format!("no key {k}"))?;
                tree.blackboard
                    .set(slot, Value::Bool(*v))
                    .map_err(|e| e.to_string())?;
            }
        }
    }
    for (k, _) in e.read {
        let v = tree
            .blackboard
            .find(k)
            .and_then(|s| tree.blackboard.get(s).cloned());
        run.values
            .push(v.map(|v| v.to_json()).unwrap_or(Json::Null));
    }
    Ok(run)
}

/// Runs every example in BT.CPP, in order.
fn run_examples_in_btcpp() -> Vec<Result<ExampleRun, String>> {
    let cases: Vec<Json> = EXAMPLES
        .iter()
        .map(|e| {
            let xml = std::fs::read_to_string(example_dir().join(e.file)).unwrap();
            let mut steps: Vec<Json> = e
                .steps
                .iter()
                .map(|s| match s {
                    ExampleStep::Tick => json!({"tick": true}),
                    ExampleStep::Set(k, v) => json!({"set": {*k: {"type": "bool", "value": v}}}),
                })
                .collect();
            let read: serde_json::Map<String, Json> = e
                .read
                .iter()
                .map(|(k, t)| (k.to_string(), json!(t)))
                .collect();
            steps.push(json!({"get": read}));
            let blackboard: serde_json::Map<String, Json> = e
                .blackboard
                .iter()
                .map(|(k, v)| (k.to_string(), json!({"type": "bool", "value": v})))
                .collect();
            json!({"name": e.file, "xml": xml, "blackboard": blackboard, "steps": steps})
        })
        .collect();
    let result = btcpp_runner(&json!({"cases": cases}));
    result["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .map(|c| {
            if let Some(e) = c["error"].as_str() {
                return Err(e.to_string());
            }
            let mut run = ExampleRun {
                roots: Vec::new(),
                statuses: Vec::new(),
                values: Vec::new(),
            };
            for s in c["steps"].as_array().expect("steps") {
                match s["kind"].as_str() {
                    Some("tick") => {
                        run.roots
                            .push(s["root"].as_str().unwrap_or("?").to_string());
                        let st = s["statuses"].as_array().cloned().unwrap_or_default();
                        run.statuses.push(
                            st.iter()
                                .map(|x| x.as_str().unwrap_or("?").to_string())
                                .collect(),
                        );
                    }
                    Some("get") => {
                        for (k, _) in EXAMPLES
                            .iter()
                            .find(|e| e.file == c["name"])
                            .map(|e| e.read)
                            .unwrap_or(&[])
                        {
                            run.values.push(s["values"][*k].clone());
                        }
                    }
                    _ => {}
                }
            }
            Ok(run)
        })
        .collect()
}

#[test]
fn behaviortree_cpp_s_own_example_trees_run_the_same_in_tendon() {
    let theirs = run_examples_in_btcpp();
    let mut compared = (0, 0);
    let mut problems = Vec::new();
    for (e, theirs) in EXAMPLES.iter().zip(theirs) {
        let ours = run_example_in_tendon(e, false);
        let converted = run_example_in_tendon(e, true);
        if ours != converted {
            problems.push(format!(
                "{}: runs differently after `tendon convert` to RON:\n{ours:?}\n{converted:?}",
                e.file
            ));
        }
        match (ours, theirs) {
            (Ok(o), Ok(t)) => {
                // A finished root is reset by BT.CPP after its tick; tendon shows its result.
                let same_statuses = o.statuses.iter().zip(&t.statuses).all(|(a, b)| {
                    a.len() == b.len()
                        && a.iter().zip(b).enumerate().all(|(i, (x, y))| {
                            x == y
                                || (i == 0
                                    && y == "IDLE"
                                    && matches!(x.as_str(), "SUCCESS" | "FAILURE"))
                        })
                });
                // BT.CPP reads bools as 0/1 through get_bool.
                let values_agree = o.values.len() == t.values.len()
                    && o.values.iter().zip(&t.values).all(|(a, b)| a == b);
                if o.roots != t.roots || !same_statuses || !values_agree {
                    problems.push(format!("{}:\n  tendon: {o:?}\n  BT.CPP: {t:?}", e.file));
                }
                compared.0 += 1;
                compared.1 += o.roots.len();
            }
            (o, t) => problems.push(format!(
                "{}: tendon {:?}, BT.CPP {:?}",
                e.file,
                o.err(),
                t.err()
            )),
        }
    }
    println!(
        "compared {} of BT.CPP's own trees, {} ticks, with their final blackboard values",
        compared.0, compared.1
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert_eq!(compared.0, EXAMPLES.len());
}
