//! A tree that validates never panics: random trees over every built-in, with random leaf
//! scripts, random conditions and blackboard writes (overflowing arithmetic, division by
//! zero, copies between keys of different types), are loaded; every one that validates is
//! ticked, halted mid-run and halted to rest, and must come to rest with every node Idle.
//!
//! The fuzz target (`engine/fuzz`) does the same on arbitrary text.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use tendon::tree::{Halt, Registry, Status};

/// Integers that make arithmetic misbehave, and ordinary ones.
fn int() -> impl Strategy<Value = i64> {
    prop_oneof![
        Just(0i64),
        Just(1),
        Just(-1),
        Just(2),
        Just(i64::MAX),
        Just(i64::MIN),
        -5i64..5,
    ]
}

/// A condition over the keys `n` (int), `x` (float) and `ok` (bool).
fn condition() -> impl Strategy<Value = String> {
    (0..9usize, int()).prop_map(|(form, k)| match form {
        0 => format!("{{n}} + {k} > 0"),
        1 => format!("{{n}} * {k} < 5"),
        2 => format!("{{n}} / {k} == 1"),
        3 => format!("{k} / {{n}} >= 0"),
        4 => "-{n} > 0".to_string(),
        5 => format!("{{x}} / {k} > 0.5"),
        6 => format!("{{ok}} && {{n}} >= {k}"),
        7 => format!("!{{ok}} || {{x}} - {k} < {{n}}"),
        _ => format!("{{n}} - {k} != {{n}}"),
    })
}

fn status() -> impl Strategy<Value = &'static str> {
    prop_oneof![Just("Running"), Just("Success"), Just("Failure")]
}

fn leaf() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (proptest::collection::vec(status(), 1..4), 0u32..4).prop_map(|(r, h)| {
            format!("Scripted(results: [{}], halt_ticks: {h})", r.join(", "))
        }),
        1 => Just("AlwaysSuccess".to_string()),
        1 => Just("AlwaysFailure".to_string()),
        1 => (0.0f64..0.3).prop_map(|s| format!("Wait(seconds: {s})")),
        2 => condition().prop_map(|c| format!("Condition(if: \"{c}\")")),
        2 => (0..6usize, int(), any::<bool>()).prop_map(|(form, k, b)| match form {
            0 => format!("SetBlackboard(key: \"{{n}}\", value: {k})"),
            1 => format!("SetBlackboard(key: \"{{x}}\", value: {k})"),
            2 => format!("SetBlackboard(key: \"{{x}}\", value: {k}.5)"),
            3 if b => "UnsetBlackboard(key: \"{n}\")".to_string(),
            3 => format!("SetBlackboard(key: \"{{ok}}\", value: {b})"),
            // Copies: int into float is fine; float into int and bool into int are
            // type errors validation must find.
            4 => "SetBlackboard(key: \"{x}\", value: \"{n}\")".to_string(),
            _ => ["SetBlackboard(key: \"{n}\", value: \"{x}\")", "SetBlackboard(key: \"{n}\", value: \"{ok}\")"]
                [b as usize]
                .to_string(),
        }),
        1 => Just("Sub(k: \"{n}\")".to_string()),
    ]
}

/// A Parallel threshold: usually reachable, sometimes beyond the child count (refused).
fn threshold() -> impl Strategy<Value = i64> {
    prop_oneof![Just(-1i64), 1i64..4, Just(-2)]
}

fn list(children: &[String]) -> String {
    format!("[{}]", children.join(", "))
}

fn tree() -> impl Strategy<Value = String> {
    leaf().prop_recursive(4, 48, 4, |inner| {
        let kids = |lo, hi| proptest::collection::vec(inner.clone(), lo..hi);
        prop_oneof![
            (0..7usize, kids(1, 4)).prop_map(|(k, c)| {
                let kind = [
                    "Sequence",
                    "SequenceWithMemory",
                    "Fallback",
                    "ReactiveSequence",
                    "ReactiveFallback",
                    "AsyncSequence",
                    "AsyncFallback",
                ][k];
                format!("{kind}({})", list(&c))
            }),
            (kids(1, 4), threshold(), threshold(), any::<bool>()).prop_map(|(c, s, f, all)| {
                match all {
                    false => format!(
                        "Parallel(success_count: {s}, failure_count: {f}, {})",
                        list(&c)
                    ),
                    true => format!("ParallelAll(max_failures: {f}, {})", list(&c)),
                }
            }),
            (any::<bool>(), kids(2, 4)).prop_map(|(w, c)| format!(
                "{}({})",
                if w { "WhileDoElse" } else { "IfThenElse" },
                list(&c)
            )),
            kids(3, 4)
                .prop_map(|c| format!("Switch(variable: \"{{n}}\", cases: [1, 2], {})", list(&c))),
            (any::<bool>(), kids(2, 4))
                .prop_map(|(h, c)| format!("TryCatch(catch_on_halt: {h}, {})", list(&c))),
            (
                0..10usize,
                inner.clone(),
                -1i64..4,
                0.0f64..0.4,
                any::<bool>(),
                condition()
            )
                .prop_map(|(k, c, n, secs, b, cond)| match k {
                    0 => format!("Inverter({c})"),
                    1 => format!("ForceSuccess({c})"),
                    2 => format!("ForceFailure({c})"),
                    3 => format!("KeepRunningUntilFailure({c})"),
                    4 => format!("RunOnce(then_skip: {b}, {c})"),
                    5 if b => format!("Retry(attempts: \"{{n}}\", {c})"),
                    5 => format!("Retry(attempts: {n}, {c})"),
                    6 => format!("Repeat(cycles: {n}, {c})"),
                    7 => format!("Timeout(seconds: {secs}, {c})"),
                    8 => format!("Delay(seconds: {secs}, {c})"),
                    _ => format!(
                        "Precondition(if: \"{cond}\", else: {}, recheck: {b}, {c})",
                        ["Failure", "Success", "Running"][n.unsigned_abs() as usize % 3]
                    ),
                }),
        ]
    })
}

/// Loads `root`; if it validates, ticks it, halts it mid-run, ticks again and halts it to
/// rest. Returns whether it validated.
fn exercise(root: &str, halt_after: usize) -> Result<bool, TestCaseError> {
    let text = format!(
        "Tendon(main: \"Main\", blackboard: {{\"n\": 1, \"x\": 0.5, \"ok\": true}}, \
         trees: {{\"Main\": Sequence([SetBlackboard(key: \"{{n}}\", value: \"{{n}}\"), \
         SetBlackboard(key: \"{{x}}\", value: \"{{x}}\"), SetBlackboard(key: \"{{ok}}\", \
         value: \"{{ok}}\"), {root}]), \
         \"Sub\": Sequence([Condition(if: \"{{k}} * 3 > {{k}}\"), SetBlackboard(key: \"{{k}}\", value: 7)])}})"
    );
    let registry = Registry::with_builtins();
    let Ok(mut task) = tendon::file::load_str(Path::new("prop.ron"), &text, &registry, None) else {
        return Ok(false);
    };
    let tree = &mut task.tree;
    let dt = Duration::from_millis(50);
    let mut now = Duration::ZERO;
    let step = |now: &mut Duration| {
        *now += dt;
        *now
    };
    for i in 0..40 {
        let s = tree.tick(step(&mut now), None);
        prop_assert!(
            matches!(s, Status::Running | Status::Success | Status::Failure),
            "tick {i} returned {s:?}"
        );
        if i == halt_after {
            tree.halt(step(&mut now), None);
        }
    }
    // Each TryCatch lets a cleanup run for up to 10 s (200 steps) of a halt, and they nest.
    let mut rested = false;
    for _ in 0..2000 {
        if tree.halt(step(&mut now), None) == Halt::Done {
            rested = true;
            break;
        }
    }
    prop_assert!(rested, "the halt did not finish in 2000 steps (100 s)");
    let busy: Vec<_> = tree
        .statuses()
        .into_iter()
        .enumerate()
        .filter(|(_, s)| *s != Status::Idle)
        .collect();
    prop_assert!(
        busy.is_empty(),
        "nodes not at rest after the halt: {busy:?}"
    );
    Ok(true)
}

#[test]
fn validated_trees_tick_and_halt_without_panicking() {
    let cases = 5000;
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let valid = AtomicUsize::new(0);
    runner
        .run(&(tree(), 0usize..40), |(root, halt_after)| {
            if exercise(&root, halt_after)? {
                valid.fetch_add(1, Ordering::Relaxed);
            }
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
    let valid = valid.into_inner();
    println!("{valid} of {cases} random trees validated and were ticked and halted");
    // Most generated trees are valid; the rest are refused type errors (copies of a float
    // or a bool into the int key). Too few valid trees would make this test vacuous.
    assert!(
        valid * 2 > cases as usize,
        "only {valid} of {cases} trees validated"
    );
}
