//! Running a tree as a library call (`tendon::session`): the same pipeline as `tendon run`,
//! in-process, several sessions side by side.

use std::path::PathBuf;

use tendon::session::{Error, Options, Report, Session, Trial};
use tendon::tree::Status;

mod common;
use common::{repo, temp};

/// Runs from the repository root, as users do (rig files name driver configs relative to
/// the working directory); every test sets the same one.
fn at_root() {
    std::env::set_current_dir(repo()).unwrap();
}

fn open(tree: &str) -> Session {
    at_root();
    Session::open(
        tendon_behaviors::registry(),
        Options::new(repo().join(tree)),
    )
    .unwrap_or_else(|e| panic!("{tree}: {e}"))
}

#[test]
fn a_tree_runs_as_a_library_call_with_typed_trials_and_totals() {
    let mut s = open("trees/demo.ron");
    let a = s.run(1, None).unwrap();
    let b = s.run(2, None).unwrap();
    s.close();
    for (t, seed) in [(&a, 1), (&b, 2)] {
        assert_eq!(t.status, Status::Success, "{t:?}");
        assert_eq!(t.seed, seed);
        assert_eq!(t.main, "DemoPick");
        assert!(t.ticks > 10 && t.sim_time_s > 0.0);
        assert_eq!(t.blackboard["lifted"], true);
        assert!(t.failures.is_empty() && t.simulation_error.is_none());
    }
    let r = Report::new(vec![a, b]);
    assert_eq!((r.totals.trials, r.totals.successes), (2, 2));
}

#[test]
fn a_malformed_tree_and_a_missing_rig_are_refused_before_anything_starts() {
    let bad = temp("session-bad.ron");
    std::fs::write(
        &bad,
        "Tendon(trees: {\"Main\": Sequence([Wiat(seconds: 1.0)])})",
    )
    .unwrap();
    match Session::open(tendon_behaviors::registry(), Options::new(&bad)) {
        Err(Error::Tree(e)) => {
            let text = e.render();
            assert!(
                text.contains("unknown node kind `Wiat`") && text.contains(":1:"),
                "{text}"
            );
        }
        other => panic!("expected a tree error, got {:?}", other.err()),
    }
    let mut o = Options::new(repo().join("trees/demo.ron"));
    o.rig = Some(PathBuf::from("no/such/rig.ron"));
    match Session::open(tendon_behaviors::registry(), o) {
        Err(Error::Setup(m)) => assert!(m.contains("no/such/rig.ron"), "{m}"),
        other => panic!("expected a setup error, got {:?}", other.err()),
    }
}

/// What a trial's outcome is, without its timings.
fn outcome(t: &Trial) -> (Status, u64, serde_json::Value, serde_json::Value) {
    (
        t.status,
        t.ticks,
        t.blackboard.clone(),
        t.truth["objects"].clone(),
    )
}

#[test]
fn sessions_side_by_side_run_as_they_run_alone_and_a_plugin_serves_one_session() {
    let wam = repo().join("trees/pretouch_open_loop.ron");
    let demo = repo().join("trees/demo.ron");
    let run = |tree: &std::path::Path, seed| {
        at_root();
        let mut s = Session::open(tendon_behaviors::registry(), Options::new(tree)).unwrap();
        let t = s.run(seed, None).unwrap();
        s.close();
        t
    };
    let alone = [run(&wam, 3), run(&demo, 3)];
    let together: [Trial; 2] = std::thread::scope(|scope| {
        let a = scope.spawn(|| run(&wam, 3));
        let b = scope.spawn(|| run(&demo, 3));
        [a.join().unwrap(), b.join().unwrap()]
    });
    assert!(
        alone[0].truth["objects"].is_array(),
        "a simulated world reports its truth"
    );
    for (a, b) in alone.iter().zip(&together) {
        assert_eq!(
            outcome(a),
            outcome(b),
            "{}: the same run alone and side by side",
            a.main
        );
    }
    // A second simulated rig while the first is open is refused: the sim plugin would
    // share its world and lock-step control between them.
    let ur5 = temp("session-ur5.ron");
    std::fs::write(
        &ur5,
        format!(
            "Tendon(rig: \"{}\", trees: {{\"Main\": MoveArmJoints(arm: \"arm\", positions: [0.2, -1.2, 1.2, -1.5, -1.57, 0.0], speed: 0.5)}})",
            repo().join("trees/rigs/sim_ur5_robotiq.ron").display()
        ),
    )
    .unwrap();
    at_root();
    let first = Session::open(tendon_behaviors::registry(), Options::new(&wam)).unwrap();
    for other in [&wam, &ur5] {
        match Session::open(tendon_behaviors::registry(), Options::new(other)) {
            Err(Error::Setup(m)) => assert!(
                m.contains("plugin `tendon-sim-plugin` is in use") && m.contains("sim_barrett_wam"),
                "{m}"
            ),
            other => panic!(
                "expected the second session to be refused, got {:?}",
                other.err()
            ),
        }
    }
    first.close();
    let t = run(&ur5, 1);
    assert_eq!(t.status, Status::Success, "free again once closed: {t:?}");
}

/// A lock-step trial is a function of its tree, world and seed alone: the trials its session
/// ran before it leave nothing behind that changes it (device loops, envelope, clocks, the
/// tree's links), and the machine's scheduling does not reach it, since each step cycles the
/// devices on the stepping thread. The reactive pre-touch tree is the test: its belief
/// filter takes in every reading of the close, so one reading more or less shows in the trace.
#[test]
fn a_trial_runs_the_same_after_other_trials_of_its_session_as_alone() {
    let tree = "trees/pretouch_grasp.ron";
    let alone_trace = temp("session-alone.jsonl");
    let after_trace = temp("session-after.jsonl");
    let mut s = open(tree);
    let alone = s.run_traced(4, None, Some(&alone_trace)).unwrap();
    s.close();
    let mut s = open(tree);
    let first = s.run(3, None).unwrap();
    let after = s.run_traced(4, None, Some(&after_trace)).unwrap();
    s.close();
    assert!(
        first.sim_time_s > 1.0 && alone.ticks > 100,
        "both trials ran: {first:?} {alone:?}"
    );
    assert_eq!(outcome(&alone), outcome(&after));
    let (alone_trace, after_trace) = (
        std::fs::read_to_string(&alone_trace).unwrap(),
        std::fs::read_to_string(&after_trace).unwrap(),
    );
    assert!(
        alone_trace.contains("\"surfaces\""),
        "the filter's estimates are traced"
    );
    let first_difference = alone_trace
        .lines()
        .zip(after_trace.lines())
        .position(|(a, b)| a != b);
    assert_eq!(
        (first_difference, alone_trace.lines().count()),
        (None, after_trace.lines().count()),
        "the same trace alone and after another trial"
    );
}

/// A fault one trial's world raised does not hold a device in the next: the UR5 lifts a
/// soup can made 3.2 kg (with the Robotiq's 2.3 kg, more than its rated 5 kg), protective-
/// stops, and the trial fails; the next trial of the session, on the (light) mustard bottle,
/// succeeds, since a world reset resets the fault.
#[test]
fn a_protective_stop_in_one_trial_does_not_hold_the_arm_in_the_next() {
    let text = std::fs::read_to_string(repo().join("trees/worlds/ycb-varied-004.ron"))
        .unwrap()
        .replace(
            "pose: (xyz: (0.2, 0.02, 0.0)), mass: 0.349,",
            "pose: (xyz: (0.2, 0.02, 0.0)), mass: 3.2, friction: 1.0,",
        );
    assert!(
        text.contains("mass: 3.2"),
        "the tomato soup can of ycb-varied-004"
    );
    let world = temp("session-heavy-can.ron");
    std::fs::write(&world, text).unwrap();
    at_root();
    let mut options = Options::new(repo().join("trees/pick_ur5_robotiq.ron"));
    options.world = Some(world);
    let mut s = Session::open(tendon_behaviors::registry(), options).unwrap();
    let heavy = s.run(0, None).unwrap();
    assert_eq!(heavy.status, Status::Failure, "{heavy:?}");
    assert!(
        heavy
            .failures
            .iter()
            .any(|f| f.reason.contains("protective stop")),
        "the arm's fault is the reason: {:?}",
        heavy.failures
    );
    // The mustard bottle (0.058 × 0.095 × 0.19 m at (0.2, 0.15)), its top 3.4 cm below the palm.
    let mustard = "Pose(frame: \"world\", xyz: (0.2, 0.15, 0.974), rpy: (3.14159265, 0.0, 0.0))";
    s.set_overrides(vec![("target".into(), mustard.into())]);
    let light = s.run(0, None).unwrap();
    s.close();
    assert_eq!(light.status, Status::Success, "{:?}", light.failures);
}
