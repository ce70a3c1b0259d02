//! The runner and the clock: lock-step runs, time limits that halt to a safe state,
//! missed deadlines on the wall clock, and user data types on the blackboard.

mod common;

use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::Duration;

use common::sh;
use tendon::runtime::{Runner, SimClock, TickHook, WallClock};
use tendon::tree::leaf::scripted::CallLog;
use tendon::tree::node::{Behavior, Ctx, Halt};
use tendon::tree::ports::{Input, PortSpec};
use tendon::tree::registry::{Category, Children, NodeKind};
use tendon::tree::{Registry, Status, Type, Value};

fn load(registry: &Registry, root: &str) -> tendon::tree::Tree {
    let text = format!("Tendon(trees: {{\"Main\": {root}}})");
    tendon::file::load_str(Path::new("t.ron"), &text, registry, None)
        .unwrap_or_else(|e| panic!("{e}"))
        .tree
}

#[test]
fn a_simulated_run_is_lock_step_and_exact() {
    let clock = SimClock::new();
    let runner = Runner::new(&clock, 50.0);
    let mut tree = load(&Registry::with_builtins(), "Wait(seconds: 1.0)");
    let s = runner.run(&mut tree, None, None);
    assert_eq!(s.status, Status::Success);
    // Ticks at 0, 20, ..., 1000 ms: the wait has lasted 1 s on the 51st tick.
    assert_eq!(s.ticks, 51);
    assert!((s.clock_time_s - 1.0).abs() < 1e-9, "{}", s.clock_time_s);
    assert_eq!(s.deadline_misses, 0);
}

struct CountSteps(Vec<Duration>);

impl TickHook for CountSteps {
    fn before_tick(&mut self, now: Duration, dt: Duration) {
        assert_eq!(dt, Duration::from_millis(10));
        self.0.push(now);
    }
}

#[test]
fn the_hook_runs_before_every_tick_with_its_time() {
    let clock = SimClock::new();
    let runner = Runner::new(&clock, 100.0);
    let mut tree = load(&Registry::with_builtins(), "Wait(seconds: 0.05)");
    let mut hook = CountSteps(Vec::new());
    let s = runner.run(&mut tree, Some(&mut hook), None);
    assert_eq!(hook.0.len() as u64, s.ticks);
    assert_eq!(hook.0[0], Duration::ZERO);
    assert_eq!(hook.0[5], Duration::from_millis(50));
}

#[test]
fn a_time_limit_halts_the_tree_to_rest_through_multi_tick_halts() {
    let log = CallLog::default();
    let mut registry = Registry::with_builtins();
    registry.resources.insert(log.clone());
    let clock = SimClock::new();
    let mut runner = Runner::new(&clock, 10.0);
    runner.time_limit = Some(Duration::from_millis(500));
    let mut tree = load(&registry, &sh("grasp", "R", 3));
    let s = runner.run(&mut tree, None, None);
    assert_eq!(s.status, Status::Idle, "stopped and at rest");
    assert!(s.stopped.as_deref().unwrap().contains("time limit"));
    assert_eq!(tree.status(), Status::Idle);
    let halts = log
        .snapshot()
        .iter()
        .filter(|c| matches!(c, tendon::tree::leaf::scripted::Call::Halt(..)))
        .count();
    assert_eq!(
        halts, 3,
        "the runner kept halting until the leaf reached rest"
    );
    assert_eq!(s.ticks, 5 + 3);
}

#[test]
fn a_stop_request_halts_the_tree() {
    let clock = SimClock::new();
    let runner = Runner::new(&clock, 10.0);
    runner.stop.store(true, Ordering::Release);
    let mut tree = load(&Registry::with_builtins(), "Wait(seconds: 10.0)");
    let s = runner.run(&mut tree, None, None);
    assert_eq!(s.stopped.as_deref(), Some("stopped by request"));
    assert_eq!(s.status, Status::Idle);
}

/// A leaf that takes longer than a tick period of wall time.
struct Slow;

impl Behavior for Slow {
    fn tick(&mut self, _: &mut Ctx) -> Status {
        std::thread::sleep(Duration::from_millis(30));
        Status::Running
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

#[test]
fn ticks_that_overrun_their_period_count_as_missed_deadlines() {
    let mut registry = Registry::with_builtins();
    registry.register(NodeKind::new(
        "Slow",
        Category::Action,
        Children::None,
        "sleeps 30 ms",
        |_| Ok(Box::new(Slow)),
    ));
    let clock = WallClock::new();
    let mut runner = Runner::new(&clock, 100.0);
    runner.time_limit = Some(Duration::from_millis(200));
    let mut tree = load(&registry, "Slow");
    let s = runner.run(&mut tree, None, None);
    // Every 30 ms tick overruns a 10 ms period.
    assert!(s.deadline_misses >= 1);
    assert_eq!(
        s.deadline_misses + 1,
        s.ticks,
        "all ticks but the halt step missed: {s:?}"
    );
}

#[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct GraspPlan {
    width_m: f64,
    fingers: Vec<String>,
}

/// Reads a GraspPlan port and writes its width to `width`.
struct UsePlan(Input<Value>, tendon::tree::ports::Output<f64>);

impl Behavior for UsePlan {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Ok(Value::Data(_, d)) = self.0.get(ctx.bb) else {
            return Status::Failure;
        };
        let Some(plan) = d.as_any().downcast_ref::<GraspPlan>() else {
            return Status::Failure;
        };
        let w = plan.width_m;
        match self.1.set(ctx.bb, w) {
            Ok(()) => Status::Success,
            Err(_) => Status::Failure,
        }
    }
    fn halt(&mut self, _: &mut Ctx) -> Halt {
        Halt::Done
    }
}

#[test]
fn serde_types_are_typed_ports_written_as_ron_literals() {
    let mut registry = Registry::with_builtins();
    registry.register_data::<GraspPlan>("GraspPlan");
    registry.register(
        NodeKind::new(
            "UsePlan",
            Category::Action,
            Children::None,
            "reads a plan",
            |a| Ok(Box::new(UsePlan(a.input("plan")?, a.output("width")?))),
        )
        .port(PortSpec::input("plan", Type::Data("GraspPlan"), "the plan"))
        .port(PortSpec::output("width", Type::Float, "its width")),
    );
    let mut tree = load(
        &registry,
        "UsePlan(plan: (width_m: 0.08, fingers: [\"f1\", \"f2\"]), width: \"{w}\")",
    );
    assert_eq!(tree.tick(Duration::ZERO, None), Status::Success);
    let slot = tree.blackboard.find("w").unwrap();
    assert_eq!(tree.blackboard.get(slot), Some(&Value::Float(0.08)));
    let err = tendon::file::load_str(
        Path::new("t.ron"),
        "Tendon(trees: {\"Main\": UsePlan(plan: (width: 0.08), width: \"{w}\")})",
        &registry,
        None,
    )
    .err()
    .expect("a malformed plan is refused");
    assert!(
        err.short()[0].contains("t.ron:1:38: port `plan` of UsePlan: not a valid GraspPlan"),
        "{:?}",
        err.short()
    );
}
