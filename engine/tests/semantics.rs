//! One test per row of the node semantics table (`engine/docs/semantics.md`), plus the
//! rules that hold for every node. Each tree runs on scripted leaves that record calls.

mod common;

use common::{harness, harness_with, s, sh, v};
use tendon::tree::{Halt, Status, Value};

use Status::{Failure as F, Running as R, Success as S};

// ------------------------------------------------------------------ rules for every node

#[test]
fn a_parent_waits_for_the_children_it_halts() {
    let mut h = harness_with(
        &format!(
            "ReactiveSequence([Condition(if: \"{{ok}}\"), {}])",
            sh("act", "R", 3)
        ),
        "\"ok\": true",
        "",
    );
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["act:R"]));
    h.set("ok", Value::Bool(false));
    // The condition failed: act needs three halt steps, the sequence reports Running meanwhile.
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["act:halt…"]));
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), F);
    assert_eq!(h.calls(), v(&["act:halt…", "act:halt"]));
}

#[test]
fn a_halt_once_begun_completes_before_the_node_restarts() {
    let mut h = harness_with(
        &format!(
            "ReactiveSequence([Condition(if: \"{{ok}}\"), {}])",
            sh("act", "R", 3)
        ),
        "\"ok\": true",
        "",
    );
    h.tick();
    h.set("ok", Value::Bool(false));
    h.tick();
    // The condition holds again, but the halt that began goes on, and the result stands.
    h.set("ok", Value::Bool(true));
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), F);
    h.calls();
    assert_eq!(h.tick(), R);
    assert_eq!(
        h.calls(),
        v(&["act:R"]),
        "restarts afresh after reaching rest"
    );
}

#[test]
fn ticking_a_halting_node_continues_its_halt() {
    let mut h = harness(&sh("a", "R", 3));
    h.tick();
    assert_eq!(h.halt(), Halt::Pending);
    assert_eq!(h.tree.status(), Status::Halting);
    assert_eq!(h.tick(), R, "a tick of a halting node reports Running");
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["a:R", "a:halt…", "a:halt…", "a:halt"]));
    assert_eq!(h.tree.status(), Status::Idle);
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["a:R"]));
}

#[test]
fn a_tree_halt_is_done_only_when_every_halting_node_has_finished() {
    let mut h = harness(&format!(
        "Parallel([{}, {}])",
        sh("a", "R", 2),
        sh("b", "R", 4)
    ));
    h.tick();
    h.calls();
    let steps: Vec<Halt> = (0..4).map(|_| h.halt()).collect();
    assert_eq!(
        steps,
        vec![Halt::Pending, Halt::Pending, Halt::Pending, Halt::Done]
    );
    assert_eq!(
        h.calls(),
        v(&[
            "a:halt…",
            "b:halt…",
            "a:halt",
            "b:halt…",
            "b:halt…",
            "b:halt"
        ])
    );
}

// ------------------------------------------------------------------ control nodes

#[test]
fn sequence_ticks_in_order_and_restarts_after_a_failure() {
    let mut h = harness(&format!(
        "Sequence([{}, {}, {}])",
        s("a", "S"),
        s("b", "RF"),
        s("c", "S")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["a:S", "b:R"]));
    assert_eq!(h.tick(), F);
    assert_eq!(
        h.ticks(),
        v(&["b:F"]),
        "resumes the running child; c never runs"
    );
    assert_eq!(h.tick(), R);
    assert_eq!(
        h.ticks(),
        v(&["a:S", "b:R"]),
        "the next run starts at the first child"
    );
}

#[test]
fn sequence_succeeds_after_the_last_child_and_resets_children() {
    let mut h = harness(&format!("Sequence([{}, {}])", s("a", "S"), s("b", "S")));
    assert_eq!(h.tick(), S);
    assert_eq!(h.calls(), v(&["a:S", "b:S", "a:reset", "b:reset"]));
}

#[test]
fn sequence_with_memory_resumes_at_the_failed_child_also_after_a_halt() {
    let mut h = harness(&format!(
        "SequenceWithMemory([{}, {}])",
        s("a", "S"),
        s("b", "RF")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(
        h.ticks(),
        v(&["a:S"]),
        "a started and succeeded: the tick is given back"
    );
    h.tick();
    assert_eq!(h.tick(), F);
    h.calls();
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["b:R"]), "a already succeeded and is skipped");
    assert_eq!(h.halt(), Halt::Done);
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["b:R"]), "memory survives a halt");
}

#[test]
fn fallback_stops_at_the_first_success() {
    let mut h = harness(&format!(
        "Fallback([{}, {}, {}])",
        s("a", "F"),
        s("b", "RS"),
        s("c", "S")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["a:F", "b:R"]));
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["b:S"]));
    let mut h = harness(&format!("Fallback([{}, {}])", s("a", "F"), s("b", "F")));
    assert_eq!(h.tick(), F);
}

#[test]
fn reactive_sequence_rechecks_from_the_first_child_and_halts_the_others() {
    let mut h = harness(&format!(
        "ReactiveSequence([{}, {}])",
        s("a", "S"),
        s("b", "R")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["a:S", "b:R", "a:reset"]));
    assert_eq!(h.tick(), R);
    assert_eq!(
        h.calls(),
        v(&["a:S", "b:R", "a:reset"]),
        "a is re-ticked every tick"
    );
}

#[test]
fn reactive_sequence_preempts_a_later_running_child_and_waits_for_its_halt() {
    // b runs, then the earlier child `wait` starts running itself: b is halted, and `wait`
    // is not ticked again until b is at rest, so the two never act together.
    let mut h = harness_with(
        &format!(
            "ReactiveSequence([Fallback([Condition(if: \"{{ok}}\"), {}]), {}])",
            s("wait", "R"),
            sh("b", "R", 3)
        ),
        "\"ok\": true",
        "",
    );
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["b:R"]));
    h.set("ok", Value::Bool(false));
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["wait:R", "b:halt…"]));
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["b:halt…"]), "only the halt goes on");
    assert_eq!(h.tick(), R);
    assert_eq!(
        h.calls(),
        v(&["b:halt", "wait:R"]),
        "the preempting child runs on once b is at rest"
    );
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["wait:R"]));
}

#[test]
fn reactive_fallback_preemption_waits_for_the_halt_too() {
    let mut h = harness_with(
        &format!(
            "ReactiveFallback([Sequence([Condition(if: \"{{urgent}}\"), {}]), {}])",
            s("react", "R"),
            sh("work", "R", 2)
        ),
        "\"urgent\": false",
        "",
    );
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["work:R"]));
    h.set("urgent", Value::Bool(true));
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["react:R", "work:halt…"]));
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["work:halt", "react:R"]));
}

#[test]
fn reactive_fallback_halts_the_running_child_when_an_earlier_one_succeeds() {
    let mut h = harness_with(
        &format!(
            "ReactiveFallback([Condition(if: \"{{done}}\"), {}])",
            sh("act", "R", 2)
        ),
        "\"done\": false",
        "",
    );
    assert_eq!(h.tick(), R);
    h.set("done", Value::Bool(true));
    assert_eq!(h.tick(), R, "waits for act's halt");
    assert_eq!(h.tick(), S);
    assert_eq!(h.calls(), v(&["act:R", "act:halt…", "act:halt"]));
    let mut h = harness(&format!(
        "ReactiveFallback([{}, {}])",
        s("a", "F"),
        s("b", "F")
    ));
    assert_eq!(h.tick(), F);
}

#[test]
fn parallel_succeeds_at_its_threshold_and_halts_the_rest() {
    let mut h = harness(&format!(
        "Parallel(success_count: 2, [{}, {}, {}])",
        s("a", "RS"),
        s("b", "RRS"),
        s("c", "R")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), R);
    h.calls();
    assert_eq!(h.tick(), S);
    assert_eq!(
        h.calls(),
        v(&["b:S", "a:reset", "b:reset", "c:halt"]),
        "a is not re-ticked; c is not ticked after the threshold"
    );
}

#[test]
fn parallel_fails_at_its_failure_threshold_or_when_success_is_impossible() {
    let mut h = harness(&format!("Parallel([{}, {}])", s("a", "RF"), s("b", "R")));
    h.tick();
    assert_eq!(h.tick(), F, "default: all must succeed, one failure fails");
    let mut h = harness(&format!(
        "Parallel(success_count: 2, failure_count: 3, [{}, {}, {}])",
        s("a", "F"),
        s("b", "F"),
        s("c", "R")
    ));
    assert_eq!(
        h.tick(),
        F,
        "two of three failed: two successes are impossible"
    );
    assert_eq!(
        h.calls(),
        v(&["a:F", "b:F", "a:reset", "b:reset"]),
        "c is never ticked"
    );
}

#[test]
fn if_then_else_evaluates_its_condition_once_per_run() {
    let mut h = harness(&format!(
        "IfThenElse([{}, {}, {}])",
        s("c", "RS"),
        s("t", "S"),
        s("e", "S")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["c:R", "c:S", "t:S"]));
    let mut h = harness(&format!(
        "IfThenElse([{}, {}, {}])",
        s("c", "F"),
        s("t", "S"),
        s("e", "F")
    ));
    assert_eq!(h.tick(), F);
    assert_eq!(h.ticks(), v(&["c:F", "e:F"]));
    let mut h = harness(&format!("IfThenElse([{}, {}])", s("c", "F"), s("t", "S")));
    assert_eq!(h.tick(), F, "no else-branch");
    let mut h = harness_with(
        &format!("IfThenElse([Condition(if: \"{{ok}}\"), {}])", s("t", "RRS")),
        "\"ok\": true",
        "",
    );
    h.tick();
    h.set("ok", Value::Bool(false));
    assert_eq!(h.tick(), R, "the condition is not re-checked");
    assert_eq!(h.tick(), S);
}

#[test]
fn while_do_else_switches_branches_only_after_the_halt_completes() {
    let mut h = harness_with(
        &format!(
            "WhileDoElse([Condition(if: \"{{ok}}\"), {}, {}])",
            sh("do", "R", 2),
            s("else", "S")
        ),
        "\"ok\": true",
        "",
    );
    assert_eq!(h.tick(), R);
    h.set("ok", Value::Bool(false));
    assert_eq!(h.tick(), R);
    assert_eq!(
        h.calls(),
        v(&["do:R", "do:halt…"]),
        "else does not start while do is halting"
    );
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["else:S"]));
    let mut h = harness_with(
        &format!("WhileDoElse([Condition(if: \"{{ok}}\"), {}])", s("do", "R")),
        "\"ok\": false",
        "",
    );
    assert_eq!(h.tick(), F, "no else-branch");
}

#[test]
fn switch_runs_the_matching_case_and_halts_the_previous_one_first() {
    let mut h = harness_with(
        &format!(
            "Switch(variable: \"{{mode}}\", cases: [\"a\", \"b\"], [{}, {}, {}])",
            sh("A", "R", 2),
            s("B", "R"),
            s("D", "S")
        ),
        "\"mode\": \"a\"",
        "",
    );
    assert_eq!(h.tick(), R);
    h.set("mode", Value::Str("b".into()));
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["A:R", "A:halt…"]));
    assert_eq!(h.tick(), R);
    assert_eq!(h.calls(), v(&["A:halt", "B:R"]));
    h.set("mode", Value::Str("other".into()));
    assert_eq!(h.tick(), S, "no case matches: the default child");
    assert_eq!(h.ticks(), v(&["D:S"]));
}

#[test]
fn try_catch_runs_the_cleanup_after_a_failure_and_then_fails() {
    let mut h = harness(&format!(
        "TryCatch([{}, {}, {}])",
        s("a", "S"),
        s("b", "RF"),
        s("clean", "RS")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), F);
    assert_eq!(h.ticks(), v(&["a:S", "b:R", "b:F", "clean:R", "clean:S"]));
    let mut h = harness(&format!("TryCatch([{}, {}])", s("a", "S"), s("clean", "S")));
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["a:S"]), "no cleanup on success");
}

#[test]
fn try_catch_runs_the_cleanup_when_halted_and_the_halt_waits_for_it() {
    let mut h = harness(&format!(
        "TryCatch(catch_on_halt: true, [{}, {}])",
        s("a", "R"),
        s("clean", "RS")
    ));
    h.tick();
    h.calls();
    assert_eq!(h.halt(), Halt::Pending);
    assert_eq!(h.halt(), Halt::Pending);
    assert_eq!(h.halt(), Halt::Done);
    assert_eq!(
        h.calls(),
        v(&["a:halt", "clean:R", "clean:S", "clean:reset"])
    );
    let mut h = harness(&format!("TryCatch([{}, {}])", s("a", "R"), s("clean", "S")));
    h.tick();
    h.calls();
    assert_eq!(
        h.halt(),
        Halt::Done,
        "catch_on_halt is off by default, as in BT.CPP"
    );
    assert_eq!(h.calls(), v(&["a:halt"]));
}

#[test]
fn a_halt_ends_even_when_the_cleanup_never_does() {
    // The cleanup runs for cleanup_s of the tree's clock (0.1 s per step here), then is
    // halted itself: a halt always completes.
    let mut h = harness(&format!(
        "TryCatch(catch_on_halt: true, cleanup_s: 0.25, [{}, {}])",
        s("a", "R"),
        sh("clean", "R", 2)
    ));
    h.tick();
    h.calls();
    let steps: Vec<Halt> = (0..6).map(|_| h.halt()).collect();
    use Halt::{Done as D, Pending as P};
    assert_eq!(steps[..5], [P, P, P, P, P]);
    assert_eq!(steps[5], D);
    assert_eq!(
        h.calls(),
        v(&[
            "a:halt",
            "clean:R",
            "clean:R",
            "clean:R",
            "clean:halt…",
            "clean:halt"
        ])
    );
    assert_eq!(h.tree.status(), Status::Idle);
}

// ------------------------------------------------------------------ decorators

#[test]
fn inverter_force_success_and_force_failure_map_results() {
    for (node, script, expect) in [
        ("Inverter", "S", F),
        ("Inverter", "F", S),
        ("Inverter", "R", R),
        ("ForceSuccess", "F", S),
        ("ForceSuccess", "S", S),
        ("ForceSuccess", "R", R),
        ("ForceFailure", "S", F),
        ("ForceFailure", "F", F),
        ("ForceFailure", "R", R),
    ] {
        let mut h = harness(&format!("{node}({})", s("a", script)));
        assert_eq!(h.tick(), expect, "{node} over {script}");
    }
}

#[test]
fn retry_reruns_a_failed_child_until_attempts_run_out() {
    // A run that started and failed in one tick is retried on the next tick.
    let mut h = harness(&format!("Retry(attempts: 3, {})", s("a", "F")));
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, F]);
    assert_eq!(h.ticks(), v(&["a:F", "a:F", "a:F"]));
    // A run that began in an earlier tick is retried at once, in the tick it failed.
    let mut h = harness(&format!("Retry(attempts: 3, {})", s("a", "RF")));
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["a:R"]));
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["a:F", "a:R"]));
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), F);
    assert_eq!(h.ticks(), v(&["a:F", "a:R", "a:F"]));
    let mut h = harness(&format!("Retry(attempts: 0, {})", s("a", "S")));
    assert_eq!(h.tick(), F, "no attempts: fails without ticking");
    assert!(h.ticks().is_empty());
    let mut h = harness_with(
        "Retry(attempts: 5, Condition(if: \"{ok}\"))",
        "\"ok\": false",
        "",
    );
    assert_eq!(h.tick(), R);
    h.set("ok", Value::Bool(true));
    assert_eq!(h.tick(), S);
}

#[test]
fn repeat_reruns_a_succeeding_child_and_fails_on_failure() {
    let mut h = harness(&format!("Repeat(cycles: 3, {})", s("a", "S")));
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, S]);
    assert_eq!(h.ticks(), v(&["a:S", "a:S", "a:S"]));
    let mut h = harness(&format!("Repeat(cycles: 3, {})", s("a", "F")));
    assert_eq!(h.tick(), F);
    let mut h = harness(&format!("Repeat(cycles: 2, {})", s("a", "RS")));
    assert_eq!([h.tick(), h.tick()], [R, R]);
    assert_eq!(
        h.ticks(),
        v(&["a:R", "a:S", "a:R"]),
        "the next run starts in the tick the last one began earlier and ended"
    );
    assert_eq!(h.tick(), S);
    let mut h = harness(&format!("Repeat(cycles: 0, {})", s("a", "F")));
    assert_eq!(h.tick(), S, "no cycles: succeeds without ticking");
}

#[test]
fn keep_running_until_failure_runs_until_the_child_fails() {
    let mut h = harness_with(
        "KeepRunningUntilFailure(Condition(if: \"{ok}\"))",
        "\"ok\": true",
        "",
    );
    assert_eq!([h.tick(), h.tick()], [R, R]);
    h.set("ok", Value::Bool(false));
    assert_eq!(h.tick(), F);
}

#[test]
fn timeout_halts_its_child_and_fails_once_the_time_is_up() {
    let mut h = harness(&format!("Timeout(seconds: 0.25, {})", sh("a", "R", 2)));
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, R]); // 0.0, 0.1, 0.2 s since start
    h.calls();
    assert_eq!(h.tick(), R, "0.3 s: time is up, the child is halting");
    assert_eq!(h.calls(), v(&["a:halt…"]));
    assert_eq!(h.tick(), F);
    let mut h = harness(&format!("Timeout(seconds: 1.0, {})", s("a", "RS")));
    assert_eq!([h.tick(), h.tick()], [R, S]);
}

#[test]
fn delay_waits_before_starting_its_child() {
    let mut h = harness(&format!("Delay(seconds: 0.25, {})", s("a", "S")));
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, R]);
    assert!(h.ticks().is_empty());
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["a:S"]));
}

#[test]
fn run_once_runs_its_child_once_and_remembers_across_halts() {
    let mut h = harness(&format!("RunOnce({})", s("a", "RF")));
    assert_eq!([h.tick(), h.tick()], [R, F]);
    assert_eq!(h.halt(), Halt::Done);
    assert_eq!(
        h.tick(),
        Status::Skipped,
        "then_skip: later runs are skipped, without ticking"
    );
    assert_eq!(h.ticks(), v(&["a:R", "a:F"]));
    let mut h = harness(&format!("RunOnce(then_skip: false, {})", s("a", "F")));
    assert_eq!([h.tick(), h.tick()], [F, F]);
    assert_eq!(h.ticks(), v(&["a:F"]));
}

#[test]
fn precondition_checks_before_the_child_starts_then_lets_it_run() {
    let mut h = harness_with(
        &format!("Precondition(if: \"{{ok}}\", {})", s("a", "RRS")),
        "\"ok\": true",
        "",
    );
    assert_eq!(h.tick(), R);
    h.set("ok", Value::Bool(false));
    assert_eq!(
        [h.tick(), h.tick()],
        [R, S],
        "a started: it runs to its end"
    );
    assert_eq!(h.ticks(), v(&["a:R", "a:R", "a:S"]));
    assert_eq!(h.tick(), F, "the next run is checked again");
    assert!(h.ticks().is_empty());
}

#[test]
fn precondition_with_recheck_halts_the_child_when_it_turns_false() {
    let mut h = harness_with(
        &format!(
            "Precondition(if: \"{{ok}}\", recheck: true, {})",
            sh("a", "R", 2)
        ),
        "\"ok\": true",
        "",
    );
    assert_eq!(h.tick(), R);
    h.set("ok", Value::Bool(false));
    assert_eq!(h.tick(), R);
    assert_eq!(h.tick(), F);
    assert_eq!(h.calls(), v(&["a:R", "a:halt…", "a:halt"]));
    let mut h = harness_with(
        &format!(
            "Precondition(if: \"{{ok}}\", else: Success, {})",
            s("a", "F")
        ),
        "\"ok\": false",
        "",
    );
    assert_eq!(h.tick(), S);
    assert!(h.ticks().is_empty());
    let mut h = harness_with(
        &format!(
            "Precondition(if: \"{{ok}}\", else: Running, {})",
            s("a", "S")
        ),
        "\"ok\": false",
        "",
    );
    assert_eq!(h.tick(), R, "else: Running waits");
}

#[test]
fn subtrees_remap_ports_and_keep_their_other_keys_private() {
    let mut h = harness_with(
        "Sequence([Copy(from: \"{a}\", to: \"{b}\"), Copy(from: \"{b}\", to: \"{c}\")])",
        "\"a\": 7",
        "\"Copy\": Sequence([SetBlackboard(key: \"{scratch}\", value: 1), SetBlackboard(key: \"{to}\", value: \"{from}\"), SetBlackboard(key: \"{@seen}\", value: true)])",
    );
    assert_eq!(h.tick(), S);
    assert_eq!(h.get("b"), Some(Value::Int(7)));
    assert_eq!(h.get("c"), Some(Value::Int(7)));
    assert_eq!(
        h.get("seen"),
        Some(Value::Bool(true)),
        "`@` reaches the root blackboard"
    );
    assert_eq!(h.get("scratch"), None, "not in the parent's scope");
    assert_eq!(h.get("Sequence/Copy/scratch"), Some(Value::Int(1)));
    assert_eq!(
        h.get("Sequence/Copy#2/scratch"),
        Some(Value::Int(1)),
        "each instance has its own scope"
    );
    let paths: Vec<&str> = h
        .tree
        .nodes
        .iter()
        .filter(|n| n.kind == "Copy")
        .map(|n| n.path.as_str())
        .collect();
    assert_eq!(paths, ["Sequence/Copy", "Sequence/Copy#2"]);
}

// ------------------------------------------------------------------ leaves

#[test]
fn always_success_and_always_failure() {
    assert_eq!(harness("AlwaysSuccess").tick(), S);
    assert_eq!(harness("AlwaysFailure").tick(), F);
}

#[test]
fn wait_runs_for_its_duration_on_the_trees_clock() {
    let mut h = harness("Wait(seconds: 0.25)");
    assert_eq!([h.tick(), h.tick(), h.tick(), h.tick()], [R, R, R, S]);
}

#[test]
fn set_blackboard_writes_its_value_and_fails_on_an_unset_source() {
    let mut h = harness(
        "Sequence([SetBlackboard(key: \"{x}\", value: 2.5), SetBlackboard(key: \"{y}\", value: \"{x}\")])",
    );
    assert_eq!(h.tick(), S);
    assert_eq!(h.get("y"), Some(Value::Float(2.5)));
    let mut h = harness(
        "Sequence([SetBlackboard(key: \"{b}\", value: \"{a}\"), SetBlackboard(key: \"{a}\", value: 1)])",
    );
    assert_eq!(h.tick(), F, "a is written only later");
}

#[test]
fn condition_succeeds_when_its_expression_holds() {
    let mut h = harness_with(
        "Condition(if: \"{x} > 2 && {name} == 'cup'\")",
        "\"x\": 3.0, \"name\": \"cup\"",
        "",
    );
    assert_eq!(h.tick(), S);
    h.set("x", Value::Float(1.0));
    assert_eq!(h.tick(), F);
    let mut h = harness(
        "Sequence([ForceSuccess(Condition(if: \"{x} > 2\")), SetBlackboard(key: \"{x}\", value: 3)])",
    );
    assert_eq!(
        h.tick(),
        S,
        "an unset key makes the condition fail, not panic"
    );
}

#[test]
fn scripted_leaf_plays_its_script_and_takes_its_halt_ticks() {
    let mut h = harness(&sh("a", "RRS", 2));
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, S]);
    let mut h = harness(&sh("a", "R", 2));
    h.tick();
    assert_eq!([h.halt(), h.halt()], [Halt::Pending, Halt::Done]);
}

// ------------------------------------------------------------------ BehaviorTree.CPP's names

#[test]
fn behaviortree_cpp_names_of_kinds_and_ports_build_the_same_nodes() {
    let mut h = harness(&format!(
        "RetryUntilSuccessful(num_attempts: 2, {})",
        s("a", "F")
    ));
    assert_eq!([h.tick(), h.tick()], [R, F]);
    let mut h = harness(&format!("Repeat(num_cycles: 2, {})", s("a", "S")));
    assert_eq!([h.tick(), h.tick()], [R, S]);
    // 0.1 s per tick: Sleep(msec: 250) is Wait(seconds: 0.25).
    let mut h = harness("Sleep(msec: 250)");
    assert_eq!([h.tick(), h.tick(), h.tick(), h.tick()], [R, R, R, S]);
    let mut h = harness(&format!("Timeout(msec: 150, {})", s("a", "R")));
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, F]);
    let mut h = harness(&format!("Delay(delay_msec: 150, {})", s("a", "S")));
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, S]);
}

#[test]
fn switch_n_takes_its_cases_as_ports() {
    let mut h = harness_with(
        &format!(
            "Switch3(variable: \"{{mode}}\", case_1: \"open\", case_2: \"close\", case_3: \"hold\", [{}, {}, {}, {}])",
            s("O", "S"),
            s("C", "S"),
            s("H", "S"),
            s("D", "S")
        ),
        "\"mode\": \"close\"",
        "",
    );
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["C:S"]));
    h.set("mode", Value::Str("other".into()));
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["D:S"]));
}

#[test]
fn async_sequence_gives_the_tick_back_between_children() {
    let mut h = harness(&format!(
        "AsyncSequence([{}, {}, {}])",
        s("a", "S"),
        s("b", "RS"),
        s("c", "S")
    ));
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["a:S"]));
    assert_eq!(h.tick(), R);
    assert_eq!(h.ticks(), v(&["b:R"]));
    assert_eq!(h.tick(), S, "b began earlier: c follows in the same tick");
    assert_eq!(h.ticks(), v(&["b:S", "c:S"]));
    let mut h = harness(&format!(
        "AsyncFallback([{}, {}])",
        s("a", "F"),
        s("b", "S")
    ));
    assert_eq!([h.tick(), h.tick()], [R, S]);
}

#[test]
fn parallel_all_runs_every_child_to_its_end_then_counts_failures() {
    let mut h = harness(&format!(
        "ParallelAll(max_failures: 2, [{}, {}, {}])",
        s("a", "F"),
        s("b", "RRS"),
        s("c", "RF")
    ));
    assert_eq!([h.tick(), h.tick()], [R, R]);
    assert_eq!(
        h.tick(),
        F,
        "two failures of three: Failure, once all have ended"
    );
    assert_eq!(h.ticks(), v(&["a:F", "b:R", "c:R", "b:R", "c:F", "b:S"]));
    let mut h = harness(&format!(
        "ParallelAll(max_failures: 2, [{}, {}])",
        s("a", "F"),
        s("b", "S")
    ));
    assert_eq!(h.tick(), S, "one failure is below the limit");
}

#[test]
fn unset_blackboard_clears_a_key() {
    let mut h = harness_with(
        "Sequence([UnsetBlackboard(key: \"{n}\"), Condition(if: \"{n} > 0\")])",
        "\"n\": 3",
        "",
    );
    assert_eq!(h.tick(), F, "the condition reads an unset key");
    assert_eq!(h.get("n"), None);
}

#[test]
fn counts_and_durations_may_come_from_the_blackboard() {
    // Read on every check, as BT.CPP does: lowering the count ends the retries.
    let mut h = harness_with(
        &format!("Retry(attempts: \"{{n}}\", {})", s("a", "F")),
        "\"n\": 5",
        "",
    );
    assert_eq!([h.tick(), h.tick()], [R, R]);
    h.set("n", Value::Int(2));
    assert_eq!(h.tick(), F, "two runs done, and the count is now 2");
    // A duration is read when the timer starts (0.1 s per tick).
    let mut h = harness_with(
        &format!("Timeout(seconds: \"{{t}}\", {})", s("a", "R")),
        "\"t\": 0.15",
        "",
    );
    assert_eq!([h.tick(), h.tick(), h.tick()], [R, R, F]);
    let mut h = harness_with("Wait(seconds: \"{t}\")", "\"t\": 0.25", "");
    assert_eq!([h.tick(), h.tick(), h.tick(), h.tick()], [R, R, R, S]);
    // A key that cannot give a count fails the node, with a reason in the log.
    let mut h = harness_with(
        &format!("Retry(attempts: \"{{n}}\", {})", s("a", "F")),
        "\"n\": -3",
        "",
    );
    assert_eq!(h.tick(), F);
    assert!(h.ticks().is_empty(), "the child is not run");
}

// ---------------------------------------------------------------- Skipped, attributes, scripts

#[test]
fn while_turning_false_waits_for_a_multi_tick_halt_then_skips() {
    let mut h = harness_with(
        &format!(
            "Sequence([{}, {}])",
            sh("a", "R", 2).replacen(
                "Scripted(",
                "Scripted(_while: \"{ok}\", _onHalted: \"{halts} += 1\", ",
                1
            ),
            s("b", "S")
        ),
        "\"ok\": true, \"halts\": 0",
        "",
    );
    assert_eq!(h.tick(), R);
    h.set("ok", Value::Bool(false));
    // The halt takes two steps: Running meanwhile, and `_onHalted` once it is done.
    assert_eq!(h.tick(), R);
    assert_eq!(h.get("halts"), Some(Value::Int(0)));
    assert_eq!(h.tick(), R);
    assert_eq!(h.get("halts"), Some(Value::Int(1)));
    // At rest now: skipped, so the sequence goes on to `b`.
    assert_eq!(h.tick(), S);
    assert_eq!(h.ticks(), v(&["a:R", "b:S"]));
}

#[test]
fn a_sequence_of_skipped_children_is_skipped_and_a_tree_can_end_skipped() {
    let mut h = harness_with(
        "Sequence([AlwaysFailure(_skipIf: \"{done}\"), AlwaysFailure(_skipIf: \"{done}\")])",
        "\"done\": true",
        "",
    );
    assert_eq!(h.tick(), Status::Skipped);
    assert_eq!(
        h.tree.status(),
        Status::Running,
        "a control node that skipped counts as running"
    );
    assert_eq!(h.halt(), Halt::Done);
    h.set("done", Value::Bool(false));
    assert_eq!(h.tick(), F);
}

#[test]
fn post_conditions_see_the_result_and_pre_conditions_do_not_tick_the_node() {
    let mut h = harness_with(
        &format!(
            "Sequence([{}, {}])",
            s("a", "RS").replacen(
                "Scripted(",
                "Scripted(_onSuccess: \"{log} := {log} .. 'a'\", _post: \"{n} += 1\", ",
                1
            ),
            s("b", "F").replacen(
                "Scripted(",
                "Scripted(_successIf: \"{n} == 1\", _onSuccess: \"{log} := {log} .. 'b'\", ",
                1
            ),
        ),
        "\"log\": \"\", \"n\": 0",
        "",
    );
    assert_eq!([h.tick(), h.tick()], [R, S]);
    assert_eq!(
        h.ticks(),
        v(&["a:R", "a:S"]),
        "b succeeded by `_successIf`, untouched"
    );
    assert_eq!(h.get("log"), Some(Value::Str("ab".into())));
    assert_eq!(h.get("n"), Some(Value::Int(1)));
}

#[test]
fn a_loop_over_a_key_consumes_it_one_element_per_tick() {
    let mut h = harness_with(
        "LoopDouble(queue: \"{q}\", value: \"{x}\", child: Script(code: \"{sum} += {x}\"))",
        "\"q\": [1.0, 2.0, 3.0], \"sum\": 0.0",
        "",
    );
    assert_eq!([h.tick(), h.tick()], [R, R]);
    assert_eq!(h.get("q"), Some(Value::Vector(vec![3.0].into())));
    assert_eq!(
        [h.tick(), h.tick()],
        [R, S],
        "three elements, then the empty queue: Success"
    );
    assert_eq!(h.get("sum"), Some(Value::Float(6.0)));
    assert_eq!(h.get("q"), Some(Value::Vector(Vec::new().into())));
    assert_eq!(h.tick(), S, "consumed: the next run finds it empty");
}

#[test]
fn skip_unless_updated_runs_its_child_once_per_write() {
    let mut h = harness_with(
        &format!(
            "Sequence([SkipUnlessUpdated(entry: \"{{x}}\", child: {}), {}])",
            s("a", "S"),
            s("b", "S")
        ),
        "\"x\": 1",
        "",
    );
    assert_eq!(h.tick(), S);
    assert_eq!(h.tick(), S);
    h.set("x", Value::Int(1));
    assert_eq!(h.tick(), S);
    assert_eq!(
        h.ticks(),
        v(&["a:S", "b:S", "b:S", "a:S", "b:S"]),
        "the same value written again counts"
    );
}

#[test]
fn a_script_that_cannot_run_fails_with_the_statements_before_it_done() {
    let mut h = harness_with(
        "Script(code: \"{n} := 5; {n} /= {zero}\")",
        "\"n\": 0, \"zero\": 0",
        "",
    );
    assert_eq!(h.tick(), F);
    assert_eq!(h.get("n"), Some(Value::Int(5)));
}

#[test]
fn attributes_on_a_subtree_call_run_in_the_caller_s_scope() {
    let mut h = harness_with(
        "Sequence([Sub(_skipIf: \"{skip}\", _onSuccess: \"{calls} += 1\", n: \"{calls}\"), Condition(if: \"{calls} == 11\")])",
        "\"skip\": false, \"calls\": 0",
        "\"Sub\": Script(code: \"{n} += 10\")",
    );
    assert_eq!(h.tick(), S);
    assert_eq!(
        h.get("calls"),
        Some(Value::Int(11)),
        "the subtree's += 10, then the call's += 1"
    );
    h.set("skip", Value::Bool(true));
    assert_eq!(
        h.tick(),
        S,
        "skipped: the sequence goes on to the condition"
    );
    assert_eq!(h.get("calls"), Some(Value::Int(11)));
}
