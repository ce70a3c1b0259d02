//! Control nodes: nodes with several children that decide which to tick.

pub mod conditional;
pub mod parallel;
pub mod reactive;
pub mod sequence;
pub mod switch;
pub mod try_catch;

use super::node::Node;
use super::ports::PortSpec;
use super::registry::{Category, Children, NodeKind, Registry, boxed};
use super::value::{Type, Value};
use conditional::{IfThenElse, WhileDoElse};
use parallel::Parallel;
use reactive::Reactive;
use sequence::Ordered;
use switch::Switch;
use try_catch::TryCatch;

/// The control nodes.
pub(crate) fn register(r: &mut Registry) {
    use Category::Control;
    use Children as C;
    let children_list = |name, doc, f: fn(Vec<Node>) -> Ordered| {
        NodeKind::new(name, Control, C::AtLeast(1), doc, move |a| {
            boxed(f(a.children))
        })
    };
    r.register(children_list(
        "Sequence",
        "Ticks children in order while they succeed; fails on the first failure and restarts from the first child next run; resumes the running child on the next tick.",
        Ordered::sequence,
    ));
    r.register(children_list(
        "SequenceWithMemory",
        "Like Sequence, but after a failure (or a halt) resumes at the failed child instead of restarting: children that succeeded are not run again until the whole sequence succeeds.",
        Ordered::sequence_with_memory,
    ));
    r.register(children_list(
        "AsyncSequence",
        "BehaviorTree.CPP's AsyncSequence: a Sequence that gives the tick back (Running) after each child that started and succeeded in it.",
        Ordered::async_sequence,
    ));
    r.register(children_list(
        "AsyncFallback",
        "BehaviorTree.CPP's AsyncFallback: a Fallback that gives the tick back (Running) after each child that started and failed in it.",
        Ordered::async_fallback,
    ));
    r.register(children_list(
        "Fallback",
        "Ticks children in order until one succeeds; fails if all fail; resumes the running child on the next tick.",
        Ordered::fallback,
    ));
    r.register(NodeKind::new(
        "ReactiveSequence",
        Control,
        C::AtLeast(1),
        "Ticks every child from the first, each tick, while they succeed; a running child halts all others; a failure halts everything and fails.",
        |a| boxed(Reactive::sequence(a.children)),
    ));
    r.register(NodeKind::new(
        "ReactiveFallback",
        Control,
        C::AtLeast(1),
        "Ticks every child from the first, each tick, until one succeeds; a running child halts all others.",
        |a| boxed(Reactive::fallback(a.children)),
    ));
    r.register(
        NodeKind::new(
            "Parallel",
            Control,
            C::AtLeast(1),
            "Ticks all unfinished children each tick; succeeds when `success_count` succeeded, fails when `failure_count` failed or success is impossible; then halts the rest.",
            |a| {
                let (s, f) = (a.literal("success_count")?, a.literal("failure_count")?);
                boxed(Parallel::new(a.children, s, f))
            },
        )
        .port(PortSpec::literal("success_count", Type::Int, "successes needed; negative counts from the number of children (-1 = all)").with_default(-1i64))
        .port(PortSpec::literal("failure_count", Type::Int, "failures that end it; negative counts from the number of children").with_default(1i64))
        .with_concurrent_children()
        .with_check(parallel_thresholds),
    );
    r.register(
        NodeKind::new(
            "ParallelAll",
            Control,
            C::AtLeast(1),
            "BehaviorTree.CPP's ParallelAll: ticks every unfinished child each tick until all have finished; then fails if `max_failures` of them failed, else succeeds.",
            |a| {
                let max_failures = a.literal("max_failures")?;
                boxed(Parallel::all(a.children, max_failures))
            },
        )
        .port(PortSpec::literal("max_failures", Type::Int, "failures that make it fail; negative counts from the number of children").with_default(1i64))
        .with_concurrent_children()
        .with_check(parallel_thresholds),
    );
    r.register(NodeKind::new(
        "IfThenElse",
        Control,
        C::Between(2, 3),
        "Runs the first child (the condition) once; on success runs the second child, on failure the third (or fails). Returns that branch's result.",
        |a| boxed(IfThenElse::new(a.children)),
    ));
    r.register(NodeKind::new(
        "WhileDoElse",
        Control,
        C::Between(2, 3),
        "Re-runs the first child (the condition) every tick; while it succeeds runs the second child, else the third (or fails); switching halts the other branch first.",
        |a| boxed(WhileDoElse::new(a.children)),
    ));
    r.register(
        NodeKind::new(
            "Switch",
            Control,
            C::CasesPlusDefault,
            "Runs the child whose case equals `variable` (read every tick), or the last child when none matches; switching halts the running child first.",
            |a| {
                let cases = match a.literal::<Value>("cases")? {
                    Value::Array(items) => items.to_vec(),
                    _ => return Err("`cases` must be a list".into()),
                };
                boxed(Switch::new(a.input("variable")?, cases, a.children))
            },
        )
        .port(PortSpec::input("variable", Type::Any, "the value to match"))
        .port(PortSpec::literal("cases", Type::Array(Box::new(Type::Any)), "the values matched by the children, in order")),
    );
    // BehaviorTree.CPP's SwitchN: cases as ports `case_1` … `case_N`.
    for (n, name) in ["Switch2", "Switch3", "Switch4", "Switch5", "Switch6"]
        .into_iter()
        .enumerate()
    {
        let n = n + 2;
        let mut kind = NodeKind::new(
            name,
            Control,
            C::Between(n + 1, n + 1),
            "BehaviorTree.CPP's SwitchN: `Switch` with the cases as ports `case_1` … `case_N`, then the default child.",
            move |a| {
                let cases = CASE_PORTS[..n]
                    .iter()
                    .map(|p| a.literal::<Value>(p))
                    .collect::<Result<Vec<_>, _>>()?;
                boxed(Switch::new(a.input("variable")?, cases, a.children))
            },
        )
        .port(PortSpec::input("variable", Type::Any, "the value to match"));
        for p in &CASE_PORTS[..n] {
            kind = kind.port(PortSpec::literal(
                p,
                Type::Any,
                "a value matched by the child of the same number",
            ));
        }
        r.register(kind);
    }
    r.register(
        NodeKind::new(
            "TryCatch",
            Control,
            C::AtLeast(2),
            "Runs all but the last child as a sequence; if one fails, runs the last (cleanup) child to its end and fails. With `catch_on_halt`, a halt during the try block also runs the cleanup before the halt completes, for at most `cleanup_s` of the tree's clock.",
            |a| {
                let catch_on_halt = a.literal("catch_on_halt")?;
                let limit = a.seconds("cleanup_s")?;
                boxed(TryCatch::new(a.children, catch_on_halt, limit))
            },
        )
        .port(PortSpec::literal("catch_on_halt", Type::Bool, "also run the cleanup branch when halted (BT.CPP's default: false)").with_default(false))
        .port(PortSpec::literal("cleanup_s", Type::Float, "how long a halt lets the cleanup run before halting it, so a halt always ends").with_default(10.0).with_range(0.0, 1e6)),
    );

    r.alias("SequenceStar", "SequenceWithMemory");
}

const CASE_PORTS: [&str; 6] = ["case_1", "case_2", "case_3", "case_4", "case_5", "case_6"];

/// Parallel's thresholds must be reachable: between 1 and the number of children, counted
/// from the end when negative (-1 = all).
fn parallel_thresholds(
    ports: &[(&'static str, Value)],
    children: usize,
) -> Result<(), (&'static str, String)> {
    for (port, v) in ports {
        if let Value::Int(k) = v
            && (*k == 0 || k.unsigned_abs() > children as u64)
        {
            let reach = match children {
                1 => "1 or -1".to_string(),
                n => format!("1 to {n}, or -1 to -{n} counted from the end"),
            };
            return Err((
                port,
                format!("`{port}` is {k}, but there are {children} children: use {reach}"),
            ));
        }
    }
    Ok(())
}
