//! The zenoh transport in one process: key schema and codec, typed clients (staleness,
//! liveliness, command acks), the host bridge over the example rig's real plugin, the
//! e-stop, tree liveliness, and zero sockets in the default mode.
//!
//! Every session here is in-process (no listener, multicast scouting off); the tests that
//! cross processes are in `engine/cli/tests/transport_split.rs`.

use std::{
    path::{Path, PathBuf},
    sync::{Arc, atomic::AtomicBool},
    time::{Duration, Instant},
};

use tendon::host::{DeviceStatus, DriverHost, PluginSearch, Rig};
use tendon::transport::{
    self, BridgeOptions, DeviceError, DeviceLink, HandClient, HostBridge, Mode, RigKeys,
    SessionOptions, TreeOptions, TreeTransport, WrenchClient,
    api::{
        ArmState, DeviceCommand, DeviceDescription, DeviceKind, DeviceState, HandCommand,
        HandState, JointTargets, Rates, TactileFrame, Wrench,
    },
    messages::{
        AckMsg, BlackboardMsg, CommandMsg, EstopMsg, FailureMsg, Health, InfoMsg, ResetAckMsg,
        ResetMsg, SimMsg, SimReplyMsg, SimResetMsg, SimStepMsg, SimTruthMsg, StateMsg,
        TreeStatusMsg, decode, describe, encode,
    },
};
use zenoh::{Session, Wait};

fn in_process() -> Session {
    transport::session::open(&SessionOptions {
        mode: Mode::InProcess,
        config_file: None,
        router: false,
        secure: false,
    })
    .expect("an in-process session opens")
}

fn info(device: &str, kind: DeviceKind, max_age: Duration) -> InfoMsg {
    InfoMsg {
        rig: "bench".into(),
        device: device.into(),
        host: "a test host".into(),
        kind,
        plugin: "fake".into(),
        driver: "fake".into(),
        rate_hz: 100.0,
        max_age_ns: max_age.as_nanos() as u64,
        queue_depth: 1024,
        device_lost: 0,
        mounted_on: None,
        command_timeout_s: 0.5,
        health: Health::Running,
        simulated: false,
        limits: String::new(),
        description: None,
    }
}

/// Answers the `info` query of `info`'s device with it, as a host would.
fn answer_info(session: &Session, info: InfoMsg) -> zenoh::query::Queryable<()> {
    session
        .declare_queryable(RigKeys::new(&info.rig).unwrap().info(&info.device))
        .callback(move |q| {
            q.reply(q.key_expr().clone(), encode(&info)).wait().unwrap();
        })
        .wait()
        .unwrap()
}

/// A device served by hand, without a driver host: token, info, state publisher, and a
/// command subscriber that rejects every command whose aperture is above 0.05.
struct FakeDevice {
    state: zenoh::pubsub::Publisher<'static>,
    token: Option<zenoh::liveliness::LivelinessToken>,
    _info: zenoh::query::Queryable<()>,
    _cmd: zenoh::pubsub::Subscriber<()>,
}

impl FakeDevice {
    fn new(session: &Session, device: &str, kind: DeviceKind, max_age: Duration) -> FakeDevice {
        let keys = RigKeys::new("bench").unwrap();
        let info_q = answer_info(session, info(device, kind, max_age));
        let ack = session.declare_publisher(keys.ack(device)).wait().unwrap();
        let cmd = session
            .declare_subscriber(keys.cmd(device))
            .callback(move |s| {
                let msg: CommandMsg = transport::messages::decode(&s.payload().to_bytes()).unwrap();
                let result = match &msg.command {
                    DeviceCommand::Hand(HandCommand::Move(t)) if t.positions[0] > 0.05 => {
                        Err("aperture 0.06 is above the joint's max 0.05".to_string())
                    }
                    _ => Ok(0),
                };
                let reply = AckMsg {
                    origin: msg.origin,
                    sequence: msg.sequence,
                    result,
                };
                ack.put(encode(&reply)).wait().unwrap();
            })
            .wait()
            .unwrap();
        FakeDevice {
            state: session
                .declare_publisher(keys.state(device))
                .wait()
                .unwrap(),
            token: Some(
                session
                    .liveliness()
                    .declare_token(keys.device(device))
                    .wait()
                    .unwrap(),
            ),
            _info: info_q,
            _cmd: cmd,
        }
    }

    fn publish(&self, sequence: u64, age: Duration, state: DeviceState) {
        let msg = StateMsg::one(Health::Running, sequence, age.as_nanos() as u64, state);
        self.state.put(encode(&msg)).wait().unwrap();
    }
}

#[test]
fn a_device_two_hosts_answer_for_is_refused_naming_both() {
    let session = in_process();
    let keys = RigKeys::new("bench").unwrap();
    // Two hosts answer for one device (a second host that did not see the first's claim).
    let answering = |host: &'static str| {
        let i = InfoMsg {
            host: host.into(),
            ..info("gripper", DeviceKind::Hand, Duration::from_millis(50))
        };
        answer_info(&session, i)
    };
    let first = answering("tendon (pid 1, zenoh a)");
    let _second = answering("tendon (pid 2, zenoh b)");
    let link = DeviceLink::connect(&session, &keys, "gripper", 1, Duration::from_secs(3), None);
    let err = link.map(|_| ()).unwrap_err().to_string();
    assert!(
        err.contains(
            "served by more than one host (tendon (pid 1, zenoh a); tendon (pid 2, zenoh b))"
        ),
        "{err}"
    );
    // With one host left, the link is made.
    drop(first);
    assert!(
        DeviceLink::connect(&session, &keys, "gripper", 1, Duration::from_secs(3), None).is_ok()
    );
}

fn hand_state(aperture: f64) -> DeviceState {
    DeviceState::Hand(HandState {
        joints: tendon::transport::api::JointStates {
            positions: vec![aperture],
            velocities: vec![0.0],
            efforts: vec![0.0],
        },
        sensors: vec![],
        moving: false,
        ..HandState::default()
    })
}

fn link(session: &Session, device: &str) -> Arc<DeviceLink> {
    Arc::new(
        DeviceLink::connect(
            session,
            &RigKeys::new("bench").unwrap(),
            device,
            7,
            Duration::from_secs(2),
            None,
        )
        .unwrap_or_else(|e| panic!("{e}")),
    )
}

#[test]
fn a_fresh_reading_is_returned_with_its_timestamp_and_sequence() {
    let session = in_process();
    let dev = FakeDevice::new(
        &session,
        "gripper",
        DeviceKind::Hand,
        Duration::from_millis(50),
    );
    let hand = HandClient::new(link(&session, "gripper")).unwrap();
    assert!(matches!(hand.state(), Err(DeviceError::NoData { .. })));
    let before = Instant::now();
    dev.publish(1, Duration::from_millis(2), hand_state(0.03));
    let s = hand.state().unwrap();
    assert_eq!(s.sequence, 1);
    assert_eq!(s.value.joints.positions, vec![0.03]);
    // Dated by its age at publication, on this process's clock.
    assert!(s.read_at <= before, "read_at is arrival minus the 2 ms age");
    assert!(s.age >= Duration::from_millis(2));
    drop((hand, dev));
    transport::session::close(&session);
}

#[test]
fn a_reading_older_than_the_max_age_is_refused_naming_device_and_age() {
    let session = in_process();
    let max_age = Duration::from_millis(30);
    let dev = FakeDevice::new(&session, "gripper", DeviceKind::Hand, max_age);
    let hand = HandClient::new(link(&session, "gripper")).unwrap();
    // Old on arrival.
    dev.publish(1, Duration::from_millis(200), hand_state(0.03));
    let err = hand.state().unwrap_err();
    match &err {
        DeviceError::Stale {
            device,
            age,
            max_age: m,
        } => {
            assert_eq!(device, "gripper");
            assert!(*age >= Duration::from_millis(200));
            assert_eq!(*m, max_age);
        }
        other => panic!("expected Stale, got {other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("`gripper`") && text.contains("ms old"),
        "{text}"
    );
    // Fresh, then left to age: the same reading becomes unusable.
    dev.publish(2, Duration::ZERO, hand_state(0.03));
    assert!(hand.state().is_ok());
    std::thread::sleep(max_age + Duration::from_millis(10));
    assert!(matches!(hand.state(), Err(DeviceError::Stale { .. })));
    drop((hand, dev));
    transport::session::close(&session);
}

#[test]
fn losing_the_device_liveliness_fails_reads_and_commands_at_once() {
    let session = in_process();
    let mut dev = FakeDevice::new(
        &session,
        "gripper",
        DeviceKind::Hand,
        Duration::from_secs(1),
    );
    let hand = HandClient::new(link(&session, "gripper")).unwrap();
    dev.publish(1, Duration::ZERO, hand_state(0.03));
    assert!(hand.state().is_ok());
    dev.token.take(); // the host goes
    let err = hand.state().unwrap_err();
    assert!(matches!(err, DeviceError::Lost { .. }), "{err:?}");
    assert!(err.to_string().contains("lost its liveliness"), "{err}");
    assert!(matches!(hand.stop(), Err(DeviceError::Lost { .. })));
    drop((hand, dev));
    transport::session::close(&session);
}

#[test]
fn a_rejected_command_comes_back_with_the_hosts_reason() {
    let session = in_process();
    let dev = FakeDevice::new(
        &session,
        "gripper",
        DeviceKind::Hand,
        Duration::from_secs(1),
    );
    let hand = HandClient::new(link(&session, "gripper")).unwrap();
    let t = |p: f64| JointTargets {
        positions: vec![p],
        velocities: vec![0.1],
        efforts: vec![10.0],
    };
    let ok = hand.move_to(t(0.02)).unwrap();
    // In one process the ack arrives inside the put.
    assert!(matches!(hand.link().ack(ok), Some(Ok(_))));
    let bad = hand.move_to(t(0.06)).unwrap();
    let err = hand.link().ack(bad).unwrap().unwrap_err();
    assert!(
        err.to_string()
            .contains("rejected the command: aperture 0.06"),
        "{err}"
    );
    assert!(hand.link().rejection_since(ok).is_some());
    drop((hand, dev));
    transport::session::close(&session);
}

#[test]
fn a_client_of_the_wrong_kind_or_an_absent_device_is_refused_clearly() {
    let session = in_process();
    let dev = FakeDevice::new(&session, "ft", DeviceKind::Wrench, Duration::from_secs(1));
    let err = HandClient::new(link(&session, "ft")).err().unwrap();
    assert!(
        err.to_string()
            .contains("is a wrench device, not a hand device"),
        "{err}"
    );
    let err = DeviceLink::connect(
        &session,
        &RigKeys::new("bench").unwrap(),
        "nothing",
        1,
        Duration::from_millis(100),
        None,
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("is not reachable"), "{err}");
    drop(dev);
    transport::session::close(&session);
}

/// Every message type, encoded and decoded by key as `tendon echo` does.
#[test]
fn echo_decodes_every_message_type_by_its_key() {
    let k = RigKeys::new("lab").unwrap();
    let cases: Vec<(String, Vec<u8>, &str)> = vec![
        (
            k.state("ft"),
            encode(&StateMsg::one(
                Health::Running,
                3,
                10,
                DeviceState::Wrench(Wrench {
                    force: [0.0, 0.0, -9.8],
                    torque: [0.0; 3],
                }),
            )),
            "-9.8",
        ),
        (
            k.state("arm"),
            encode(&StateMsg::one(
                Health::SafeStopped("watchdog".into()),
                1,
                0,
                DeviceState::Arm(ArmState::default()),
            )),
            "watchdog",
        ),
        (
            k.state("skin"),
            encode(&StateMsg::one(
                Health::Running,
                1,
                0,
                DeviceState::Tactile(TactileFrame {
                    sensor: 2,
                    cells: vec![0.5],
                }),
            )),
            "Tactile",
        ),
        (
            k.cmd("gripper"),
            encode(&CommandMsg {
                origin: 1,
                sequence: 2,
                command: DeviceCommand::Hand(HandCommand::Stop),
            }),
            "Stop",
        ),
        (
            k.ack("gripper"),
            encode(&AckMsg {
                origin: 1,
                sequence: 2,
                result: Err("outside the envelope".into()),
            }),
            "outside the envelope",
        ),
        (
            k.info("gripper"),
            encode(&InfoMsg {
                description: Some(DeviceDescription {
                    kind: DeviceKind::Hand,
                    model: "sim-gripper".into(),
                    joints: vec![],
                    fingers: vec![],
                    sensors: vec![],
                    rates: Rates {
                        default_hz: 100.0,
                        max_hz: 500.0,
                        sample_hz: None,
                    },
                    kinematics: None,
                    open_envelope: Vec::new(),
                    linkage: Vec::new(),
                    grasp_modes: Vec::new(),
                    needs_activation: false,
                }),
                ..info("gripper", DeviceKind::Hand, Duration::from_millis(50))
            }),
            "sim-gripper",
        ),
        (
            k.tree_status("Pick"),
            encode(&TreeStatusMsg {
                tree: "Pick".into(),
                clock_s: 0.5,
                node: 3,
                path: "Pick/Sequence/Close".into(),
                from: "Idle".into(),
                to: "Running".into(),
            }),
            "Pick/Sequence/Close",
        ),
        (
            k.blackboard("Pick", "grip_force"),
            encode(&BlackboardMsg {
                tree: "Pick".into(),
                key: "grip_force".into(),
                version: 4,
                value_json: "12.5".into(),
            }),
            "12.5",
        ),
        (
            k.tree_failure("Pick"),
            encode(&FailureMsg {
                tree: "Pick".into(),
                node: "Close".into(),
                reason: "device `gripper` lost its liveliness".into(),
            }),
            "lost its liveliness",
        ),
        (
            k.estop(),
            encode(&EstopMsg {
                reason: "operator".into(),
                origin: "tendon stop".into(),
            }),
            "operator",
        ),
        (
            k.sim_reset(),
            encode(&SimMsg::Reset(SimResetMsg {
                world: Some("(objects: [])".into()),
                seed: 42,
            })),
            "42",
        ),
        (
            k.sim_step(),
            encode(&SimMsg::Step(SimStepMsg {
                step: 7,
                dt_ns: 10_000_000,
            })),
            "10000000",
        ),
        (
            k.sim_step(),
            encode(&SimMsg::Reply(SimReplyMsg {
                result: Ok(7),
                readings: vec![("arm".into(), 3)],
            })),
            "Reply",
        ),
        (
            k.sim_truth(),
            encode(&SimTruthMsg {
                step: 7,
                json: "{\"lifted\":true}".into(),
            }),
            "lifted",
        ),
    ];
    for (key, bytes, needle) in cases {
        let text = describe(&key, &bytes).unwrap_or_else(|e| panic!("{key}: {e}"));
        assert!(text.contains(needle), "{key}: {text}");
    }
    // Refusals say what went wrong.
    let e = describe(&k.state("ft"), &[99, 1, 2]).unwrap_err();
    assert!(
        e.contains("cannot decode a device state") && e.contains("version 99"),
        "{e}"
    );
    let e = describe(&k.state("ft"), &[]).unwrap_err();
    assert!(e.contains("empty"), "{e}");
    assert!(
        describe("not/tendon", &[1])
            .unwrap_err()
            .contains("not a tendon key")
    );
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The example rig's real plugin served on `session` by a host bridge, and a tree side of
/// it whose e-stop flag is `stop`.
fn serve_example_rig(session: &Session, stop: Arc<AtomicBool>) -> (Rig, HostBridge, TreeTransport) {
    let rig = Rig::load(repo_root().join("trees/rigs/example_gripper.ron"))
        .unwrap_or_else(|e| panic!("{e}"));
    let host = DriverHost::start(&rig, &PluginSearch::for_rig(&rig, &[]))
        .unwrap_or_else(|e| panic!("{e}"));
    let bridge = HostBridge::start(session, Arc::new(host), &rig, BridgeOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let tree =
        TreeTransport::new(session, &rig.name, "Test", stop, TreeOptions::default()).unwrap();
    (rig, bridge, tree)
}

/// Polls `f` every 2 ms until it holds; fails naming `what` after 5 s.
fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(5);
    while !f() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The example rig's real plugin, served in process: the path `tendon run` takes by default.
#[test]
fn the_host_bridge_serves_the_example_rig_in_process_and_the_estop_halts_it() {
    let session = in_process();
    let stop = Arc::new(AtomicBool::new(false));
    let (rig, bridge, tree) = serve_example_rig(&session, stop.clone());
    let hand = tree.hand("gripper").unwrap();
    assert_eq!(hand.link().info().driver, "sim-gripper");
    assert_eq!(
        hand.link().max_age(),
        transport::default_max_age(100.0),
        "the host's default max age for a 100 Hz device"
    );
    let arm = tree.arm("arm").unwrap();
    assert_eq!(
        arm.link().max_age(),
        Duration::from_millis(80),
        "the rig's max_age_s for the arm"
    );
    wait_until("a gripper reading", || hand.state().is_ok());
    // Close on the 4 cm object.
    let id = hand
        .move_to(JointTargets {
            positions: vec![0.0],
            velocities: vec![0.1],
            efforts: vec![20.0],
        })
        .unwrap();
    assert!(matches!(hand.link().ack(id), Some(Ok(_))));
    wait_until("the gripper to close on the object", || {
        hand.state()
            .map(|s| !s.value.moving && (s.value.joints.positions[0] - 0.04).abs() < 1e-6)
            .unwrap_or(false)
    });
    // A client that picks its own origin, instead of asking the host for one, is refused.
    let forged = DeviceLink::connect(
        &session,
        &RigKeys::new(&rig.name).unwrap(),
        "gripper",
        0x3039,
        Duration::from_secs(3),
        None,
    )
    .unwrap();
    let id = forged.send(DeviceCommand::Hand(HandCommand::Stop)).unwrap();
    let err = forged.ack(id).unwrap().unwrap_err().to_string();
    assert!(
        err.contains("this host did not issue origin 0x3039"),
        "{err}"
    );
    drop(forged);
    // A command outside the envelope is rejected with the host's reason.
    let id = hand
        .move_to(JointTargets {
            positions: vec![0.08],
            velocities: vec![0.1],
            efforts: vec![80.0],
        })
        .unwrap();
    let err = hand.link().ack(id).unwrap().unwrap_err();
    assert!(err.to_string().contains("safety envelope"), "{err}");
    // A slow arm move, then the e-stop: every commanding device is halted, the tree is told.
    arm.move_joints(vec![1.0; 6], vec![0.05; 6], vec![0.5; 6])
        .unwrap();
    wait_until("the arm to move", || {
        arm.state().map(|s| s.value.moving).unwrap_or(false)
    });
    let estop = session
        .declare_publisher(RigKeys::new(&rig.name).unwrap().estop())
        .wait()
        .unwrap();
    estop
        .put(encode(&EstopMsg {
            reason: "test".into(),
            origin: "the test".into(),
        }))
        .wait()
        .unwrap();
    assert!(
        stop.load(std::sync::atomic::Ordering::Acquire),
        "the runner's stop flag is set"
    );
    assert!(tree.estop().unwrap().contains("test"));
    let h = bridge.host().clone();
    wait_until("the arm to be halted", || {
        matches!(h.status("arm"), Some(DeviceStatus::SafeStopped(_)))
    });
    wait_until("the arm to rest", || {
        arm.state().map(|s| !s.value.moving).unwrap_or(false)
    });
    assert!(matches!(arm.link().health(), Health::SafeStopped(r) if r.contains("e-stop")));
    // The e-stop latches: every command is refused, also from a run that starts after it.
    let later = TreeTransport::new(
        &session,
        &rig.name,
        "Later",
        Arc::new(AtomicBool::new(false)),
        TreeOptions::default(),
    )
    .unwrap();
    let later_hand = later.hand("gripper").unwrap();
    let open = || JointTargets {
        positions: vec![0.06],
        velocities: vec![0.1],
        efforts: vec![20.0],
    };
    let id = later_hand.move_to(open()).unwrap();
    let refused = later_hand.link().ack(id).unwrap().unwrap_err().to_string();
    assert!(
        refused.contains("e-stop from the test: test")
            && refused.contains("e-stopped until `tendon reset example_gripper`"),
        "{refused}"
    );
    // `tendon reset`'s query releases it, and says what it released.
    let replies = session
        .get(RigKeys::new(&rig.name).unwrap().reset())
        .payload(encode(&ResetMsg {
            origin: "the test".into(),
        }))
        .wait()
        .unwrap();
    let ack: ResetAckMsg = decode(
        &replies
            .recv()
            .unwrap()
            .result()
            .unwrap()
            .payload()
            .to_bytes(),
    )
    .unwrap();
    assert!(
        ack.released.is_some_and(|r| r.contains("test")),
        "{:?}",
        ack.host
    );
    let id = later_hand.move_to(open()).unwrap();
    assert!(
        matches!(later_hand.link().ack(id), Some(Ok(_))),
        "accepted after the reset"
    );
    // The run that was moving the rig when it was e-stopped stays refused: only new runs
    // move it again.
    let id = hand.move_to(open()).unwrap();
    let refused = hand.link().ack(id).unwrap().unwrap_err().to_string();
    assert!(refused.contains("this run was e-stopped"), "{refused}");
    drop((later_hand, later));
    drop((hand, arm, h));
    // The tree's liveliness ends: the host halts its devices (already halted here), and
    // closing the bridge drops the device tokens.
    tree.finish();
    drop(tree);
    drop(estop);
    let host = bridge.close();
    assert_eq!(
        Arc::strong_count(&host),
        1,
        "closing the bridge releases the host, so dropping it stops every device"
    );
    drop(host);
    transport::session::close(&session);
}

fn socket_count() -> usize {
    std::fs::read_dir("/proc/self/fd")
        .map(|dir| {
            dir.filter_map(|e| e.ok())
                .filter(|e| {
                    std::fs::read_link(e.path())
                        .map(|t| t.to_string_lossy().starts_with("socket:"))
                        .unwrap_or(false)
                })
                .count()
        })
        .unwrap_or(0)
}

/// The default mode opens no socket: every test in this file is in-process, so the count
/// of the process's socket descriptors does not move while a session is open and used.
#[cfg(target_os = "linux")]
#[test]
fn the_default_session_opens_no_sockets() {
    let before = socket_count();
    let session = in_process();
    let dev = FakeDevice::new(
        &session,
        "gripper",
        DeviceKind::Hand,
        Duration::from_secs(1),
    );
    let hand = HandClient::new(link(&session, "gripper")).unwrap();
    dev.publish(1, Duration::ZERO, hand_state(0.03));
    assert!(hand.state().is_ok());
    assert_eq!(
        socket_count(),
        before,
        "an in-process session opened a socket"
    );
    drop((hand, dev));
    transport::session::close(&session);
}

/// A world that counts its steps: enough to see lock-step stepping over the transport.
#[derive(Default)]
struct CountingWorld {
    state: std::sync::Mutex<(u64, u64, Duration)>, // seed, steps, simulated time
}

impl transport::SimControl for CountingWorld {
    fn reset(&self, world: Option<&str>, seed: u64) -> Result<u64, String> {
        if world == Some("bad") {
            return Err("world file: no objects".into());
        }
        *self.state.lock().unwrap() = (seed, 0, Duration::ZERO);
        Ok(0)
    }
    fn step(&self, dt: Duration) -> Result<u64, String> {
        let mut s = self.state.lock().unwrap();
        s.1 += 1;
        s.2 += dt;
        Ok(s.1)
    }
    fn truth(&self) -> Option<String> {
        let s = self.state.lock().unwrap();
        Some(format!("{{\"seed\":{},\"steps\":{}}}", s.0, s.1))
    }
}

#[test]
fn a_command_nobody_takes_is_known_to_be_lost() {
    let session = in_process();
    let keys = RigKeys::new("bench").unwrap();
    let patience = Duration::from_millis(100);
    let connect = || {
        DeviceLink::connect(&session, &keys, "gripper", 7, Duration::from_secs(3), None)
            .unwrap()
            .with_ack_patience(patience)
    };
    let grip = || {
        DeviceCommand::Hand(HandCommand::Move(JointTargets {
            positions: vec![0.03],
            velocities: vec![0.1],
            efforts: vec![10.0],
        }))
    };
    // A device that answers `info` and acks every command: never lost, however long ago.
    let acking = FakeDevice::new(
        &session,
        "gripper",
        DeviceKind::Hand,
        Duration::from_millis(50),
    );
    let link = connect();
    let id = link.send(grip()).unwrap();
    std::thread::sleep(patience * 2);
    assert!(matches!(link.ack(id), Some(Ok(_))));
    assert!(link.rejection_since(id).is_none());
    drop((link, acking));
    // One that answers `info` but takes no command (its command subscriber is gone).
    let i = info("gripper", DeviceKind::Hand, Duration::from_millis(50));
    let _info = answer_info(&session, i);
    let link = connect();
    let id = link.send(grip()).unwrap();
    assert!(link.ack(id).is_none(), "waiting, within the patience");
    assert!(link.rejection_since(id).is_none());
    std::thread::sleep(patience * 2);
    let err = link.ack(id).unwrap().unwrap_err().to_string();
    assert!(
        err.contains("did not acknowledge command 1 within 100ms") && err.contains("lost"),
        "{err}"
    );
    assert!(matches!(
        link.rejection_since(id),
        Some(DeviceError::Unacknowledged { sequence: 1, .. })
    ));
    drop(link);
    transport::session::close(&session);
}

#[test]
fn a_host_saying_it_is_simulated_does_not_turn_off_the_staleness_check() {
    let session = in_process();
    let keys = RigKeys::new("bench").unwrap();
    let max_age = Duration::from_millis(30);
    let i = InfoMsg {
        simulated: true,
        ..info("gripper", DeviceKind::Hand, max_age)
    };
    let _info = answer_info(&session, i);
    let state = session
        .declare_publisher(keys.state("gripper"))
        .wait()
        .unwrap();
    let stepping = Arc::new(AtomicBool::new(false));
    let link = DeviceLink::connect(&session, &keys, "gripper", 1, Duration::from_secs(3), None)
        .unwrap()
        .stepped_by(stepping.clone());
    let hand = HandClient::new(Arc::new(link)).unwrap();
    let old = StateMsg::one(
        Health::Running,
        1,
        Duration::from_millis(200).as_nanos() as u64,
        hand_state(0.03),
    );
    state.put(encode(&old)).wait().unwrap();
    // Nobody steps its world: a 200 ms old reading is stale, whatever the host says.
    assert!(matches!(hand.state(), Err(DeviceError::Stale { .. })));
    // While this run steps it in lock-step, readings are fresh by step.
    stepping.store(true, std::sync::atomic::Ordering::Release);
    assert!(hand.state().is_ok());
    drop(hand);
    transport::session::close(&session);
}

#[test]
fn the_tree_side_resets_and_steps_a_simulated_world_in_lock_step() {
    use tendon::runtime::TickHook;
    let session = in_process();
    let rig = Rig::load(repo_root().join("trees/rigs/example_gripper.ron"))
        .unwrap_or_else(|e| panic!("{e}"));
    let host = DriverHost::start(&rig, &PluginSearch::for_rig(&rig, &[]))
        .unwrap_or_else(|e| panic!("{e}"));
    let world = Arc::new(CountingWorld::default());
    let bridge = HostBridge::start(
        &session,
        Arc::new(host),
        &rig,
        BridgeOptions {
            max_age: None,
            sim: Some(world.clone()),
        },
    )
    .unwrap();
    let tree = TreeTransport::new(
        &session,
        &rig.name,
        "Sim",
        Arc::new(AtomicBool::new(false)),
        TreeOptions::default(),
    )
    .unwrap();
    let truth = session
        .declare_subscriber(RigKeys::new(&rig.name).unwrap().sim_truth())
        .with(zenoh::handlers::RingChannel::new(4))
        .wait()
        .unwrap();
    let mut sim = transport::SimLink::new(&tree, Duration::from_secs(2)).unwrap();
    assert_eq!(sim.reset(Some("(objects: [])".into()), 42), Ok(0));
    for _ in 0..3 {
        sim.before_tick(Duration::ZERO, Duration::from_millis(10));
    }
    assert_eq!(sim.error, None);
    assert_eq!(
        *world.state.lock().unwrap(),
        (42, 3, Duration::from_millis(30)),
        "each tick stepped the world by its period before returning"
    );
    let sample = truth
        .try_recv()
        .unwrap()
        .expect("truth is published after a step");
    let text = describe(sample.key_expr().as_str(), &sample.payload().to_bytes()).unwrap();
    assert!(text.contains("seed") && text.contains("42"), "{text}");
    assert_eq!(
        sim.truth().as_deref(),
        Some("{\"seed\":42,\"steps\":3}"),
        "the truth as of the last step, on request"
    );
    let err = sim.reset(Some("bad".into()), 1).unwrap_err();
    assert!(err.contains("no objects"), "{err}");
    drop(truth);
    tree.finish();
    drop(tree);
    drop(bridge.close());
    transport::session::close(&session);
}

/// A wrench whose force x is `n` (to tell samples apart).
fn numbered_wrench(n: u64) -> DeviceState {
    DeviceState::Wrench(Wrench {
        force: [n as f64, 0.0, 0.0],
        torque: [0.0; 3],
    })
}

#[test]
fn a_stream_counts_the_samples_that_never_arrived_and_a_restarted_host_once() {
    let session = in_process();
    let dev = FakeDevice::new(&session, "ft", DeviceKind::Wrench, Duration::from_secs(1));
    let ft = WrenchClient::new(link(&session, "ft")).unwrap();
    // Made before any sample came: it begins with the first one that comes.
    let mut stream = ft.stream();
    let fresh = Duration::ZERO;
    for n in [4, 5, 6] {
        dev.publish(n, fresh, numbered_wrench(n));
    }
    let wait_for = |n: u64| {
        let deadline = Instant::now() + Duration::from_secs(2);
        while ft.link().sequence() < n && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
    };
    wait_for(6);
    let batch = stream.next_batch().unwrap();
    let forces: Vec<f64> = batch.samples.iter().map(|s| s.value.force[0]).collect();
    assert_eq!((forces, batch.missed), (vec![4.0, 5.0, 6.0], 0));
    // 7 and 8 never arrive.
    dev.publish(9, fresh, numbered_wrench(9));
    wait_for(9);
    let batch = stream.next_batch().unwrap();
    assert_eq!((batch.samples.len(), batch.missed), (1, 2));
    // A host that numbers from 1 again restarted: one read says so, then the stream goes on.
    dev.publish(1, fresh, numbered_wrench(1));
    let deadline = Instant::now() + Duration::from_secs(2);
    while ft.link().sequence() != 1 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(matches!(
        stream.next_batch(),
        Err(DeviceError::Restarted { .. })
    ));
    dev.publish(2, fresh, numbered_wrench(2));
    wait_for(2);
    let batch = stream.next_batch().unwrap();
    let forces: Vec<f64> = batch.samples.iter().map(|s| s.value.force[0]).collect();
    assert_eq!((forces, batch.missed), (vec![1.0, 2.0], 0));
}

/// The device model's newer commands, sent by the typed clients over zenoh to the example
/// rig's real host: each comes back with the envelope's or the driver's answer.
#[test]
fn the_clients_newer_commands_reach_the_host_and_come_back_with_its_answer() {
    let session = in_process();
    let (_rig, bridge, tree) = serve_example_rig(&session, Arc::new(AtomicBool::new(false)));
    let (hand, arm) = (tree.hand("gripper").unwrap(), tree.arm("arm").unwrap());
    wait_until("readings", || hand.state().is_ok() && arm.state().is_ok());
    // The host's answer to a command, once it has one: the ack, then any later refusal.
    let answer = |link: &DeviceLink, id| {
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            match link.ack(id) {
                Some(Err(e)) => return Err(e.to_string()),
                Some(Ok(_)) => {
                    if let Some(e) = link.rejection_since(id) {
                        return Err(e.to_string());
                    }
                    if Instant::now() > deadline {
                        return Ok(());
                    }
                }
                None => assert!(Instant::now() < deadline, "no ack"),
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    // The example rig gives the arm no payload limit: refused by the envelope.
    let id = arm.set_payload(1.0, [0.0, 0.0, 0.05]).unwrap();
    let err = answer(arm.link(), id).unwrap_err();
    assert!(err.contains("no max_payload_kg"), "{err}");
    // The example arm cannot run speed commands or trajectories: refused by its driver.
    let id = arm
        .speed(vec![0.1, 0.0, 0.0, 0.0, 0.0, 0.0], vec![1.0; 6], 0.2)
        .unwrap();
    let err = answer(arm.link(), id).unwrap_err();
    assert!(
        err.contains("joint, Cartesian and servo moves only"),
        "{err}"
    );
    // The example gripper needs no activation and has one mode.
    let err = answer(hand.link(), hand.activate().unwrap()).unwrap_err();
    assert!(err.contains("needs no activation"), "{err}");
    let mode = hand.set_mode(transport::api::GraspMode::Wide).unwrap();
    let err = answer(hand.link(), mode).unwrap_err();
    assert!(err.contains("Wide is not one the hand describes"), "{err}");
    assert_eq!(hand.state().unwrap().value.contact.len(), 2);
    drop((hand, arm, tree));
    drop(bridge.close());
    transport::session::close(&session);
}
