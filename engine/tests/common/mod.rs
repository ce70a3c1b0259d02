//! Shared harness: build a tree from RON text with scripted leaves that record their calls.
#![allow(dead_code)]

use std::path::Path;
use std::time::Duration;

use tendon::tree::leaf::scripted::{Call, CallLog};
use tendon::tree::{Halt, Registry, Status, Tree, Value};

pub struct Harness {
    pub tree: Tree,
    pub log: CallLog,
    pub now: Duration,
    pub dt: Duration,
}

/// Builds `Tendon(blackboard: {bb}, trees: {"Main": root, extra...})`.
pub fn harness_with(root: &str, blackboard: &str, extra_trees: &str) -> Harness {
    let text = format!(
        "Tendon(main: \"Main\", blackboard: {{{blackboard}}}, trees: {{\"Main\": {root}, {extra_trees}}})"
    );
    let log = CallLog::default();
    let mut registry = Registry::with_builtins();
    registry.resources.insert(log.clone());
    let task = tendon::file::load_str(Path::new("test.ron"), &text, &registry, None)
        .unwrap_or_else(|e| panic!("test tree does not build:\n{e}"));
    Harness {
        tree: task.tree,
        log,
        now: Duration::ZERO,
        dt: Duration::from_millis(100),
    }
}

pub fn harness(root: &str) -> Harness {
    harness_with(root, "", "")
}

/// A scripted leaf: `s("a", "RS")` plays Running then Success; `halt` ticks to halt.
pub fn s(name: &str, script: &str) -> String {
    sh(name, script, 1)
}

pub fn sh(name: &str, script: &str, halt_ticks: u32) -> String {
    let results: Vec<&str> = script
        .chars()
        .map(|c| match c {
            'R' => "Running",
            'S' => "Success",
            'F' => "Failure",
            _ => panic!("script letters are R, S, F"),
        })
        .collect();
    format!(
        "Scripted(name: \"{name}\", results: [{}], halt_ticks: {halt_ticks})",
        results.join(", ")
    )
}

impl Harness {
    pub fn tick(&mut self) -> Status {
        self.now += self.dt;
        self.tree.tick(self.now, None)
    }

    pub fn halt(&mut self) -> Halt {
        self.now += self.dt;
        self.tree.halt(self.now, None)
    }

    /// The calls since the last look, compactly: `a:S` ticked → Success, `a:R`, `a:F`,
    /// `a:halt` (halt finished), `a:halt…` (halt pending), `a:reset` (finished node reset).
    pub fn calls(&mut self) -> Vec<String> {
        self.log
            .take()
            .into_iter()
            .map(|c| match c {
                Call::Tick(n, s) => format!("{n}:{}", &s.as_str()[..1]),
                Call::Halt(n, Halt::Done) => format!("{n}:halt"),
                Call::Halt(n, Halt::Pending) => format!("{n}:halt…"),
                Call::Reset(n) => format!("{n}:reset"),
            })
            .collect()
    }

    /// Only the ticks, in order (`a:S`, ...).
    pub fn ticks(&mut self) -> Vec<String> {
        self.calls()
            .into_iter()
            .filter(|c| !c.contains("halt") && !c.contains("reset"))
            .collect()
    }

    pub fn set(&mut self, key: &str, v: Value) {
        let slot = self
            .tree
            .blackboard
            .find(key)
            .unwrap_or_else(|| panic!("no key {key}"));
        self.tree
            .blackboard
            .set(slot, v)
            .unwrap_or_else(|e| panic!("{e}"));
    }

    pub fn get(&self, key: &str) -> Option<Value> {
        let slot = self.tree.blackboard.find(key)?;
        self.tree.blackboard.get(slot).cloned()
    }
}

pub fn v(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}
