//! The fault matrix: every class of fault the host and the transport must survive, each
//! provoked for real (real plugins `dlopen`ed, real zenoh sessions, real `tendon` processes
//! killed), with the safe state reached, the message the user sees and the time from the
//! fault to the safe state. One row per class is printed at the end (nextest shows it:
//! `.config/nextest.toml`), and each row asserts what must hold; no time is asserted.
//!
//! Run it alone: `cargo nextest run -p tendon-cli --test fault_matrix`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::{Arc, Mutex, atomic::AtomicBool};
use std::time::{Duration, Instant};

use tendon::host::{
    DeviceStatus, DriverHost, PluginSearch, Rig, SearchOrigin, WorkspaceBuild, load_plugin,
    search::library_file_name,
};
use tendon::transport::{
    self, BridgeOptions, DeviceError, HostBridge, RigKeys, SessionOptions, TreeOptions,
    TreeTransport,
    api::{DeviceCommand, HandCommand, JointTargets},
    messages::{Health, StateMsg, decode},
};
use zenoh::Wait;

mod common;
use common::{Proc, free_endpoint, host_of, repo, report, temp, tendon};

/// One row of the matrix.
struct Row {
    fault: String,
    safe_state: String,
    message: String,
    /// From the fault to the safe state; `None` where no time applies.
    time: Option<Duration>,
}

/// Generous bound for things that should happen within a few device cycles.
const PATIENCE: Duration = Duration::from_secs(10);

/// Polls until `f` holds, for at most `limit`.
fn eventually(limit: Duration, f: impl FnMut() -> bool) -> bool {
    common::eventually(limit, Duration::from_millis(1), f)
}

/// The plugins these rows load, built once: the example and faulty-test plugins, and the
/// broken fixtures among faulty-test's examples.
fn plugins() -> &'static PathBuf {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let build = WorkspaceBuild::detect().expect("tests run under cargo");
        build
            .build(
                &[
                    "tendon-plugin-example",
                    "tendon-plugin-faulty-test",
                    "tendon-sim-plugin",
                ],
                false,
            )
            .unwrap_or_else(|e| panic!("{e}"));
        build
            .build(&["tendon-plugin-faulty-test"], true)
            .unwrap_or_else(|e| panic!("{e}"));
        build.output_dir()
    })
}

/// A rig of `devices` (RON entries), written to a scratch file and loaded.
fn rig(name: &str, devices: &str) -> Rig {
    let path = temp(&format!("{name}.ron"));
    std::fs::write(
        &path,
        format!("(\n    name: \"{name}\",\n    devices: [\n{devices}\n    ],\n)\n"),
    )
    .unwrap();
    Rig::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn start(rig: &Rig) -> DriverHost {
    let search = PluginSearch::new().with_dir(plugins(), SearchOrigin::CommandLine);
    DriverHost::start(rig, &search).unwrap_or_else(|e| panic!("{e}"))
}

/// A faulty-test hand entry.
fn faulty(driver: &str, config: &str, watchdog: &str) -> String {
    format!(
        r#"        (
            name: "hand",
            kind: hand,
            plugin: "tendon-plugin-faulty-test",
            driver: "{driver}",
            rate_hz: 200.0,
            config: {config},
            limits: (joints: [(name: "finger", min: 0.0, max: 1.0, max_speed: 1.0)], max_grip_force_n: 1.0),
            watchdog: ({watchdog}),
        ),"#
    )
}

/// A healthy sim-gripper beside the faulty device: it must run on.
const BYSTANDER: &str = r#"        (
            name: "bystander",
            kind: hand,
            plugin: "tendon-plugin-example",
            driver: "sim-gripper",
            rate_hz: 200.0,
            config: (max_aperture_m: 0.08, max_speed_m_s: 0.2, max_force_n: 60.0, object_width_m: 0.03),
            limits: (joints: [(name: "aperture", min: 0.0, max: 0.08, max_speed: 0.2)], max_grip_force_n: 40.0),
        ),"#;

fn move_finger() -> DeviceCommand {
    DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![0.5],
        velocities: vec![0.5],
        efforts: vec![0.5],
    }))
}

fn faulted(host: &DriverHost, device: &str) -> Option<String> {
    match host.status(device) {
        Some(DeviceStatus::Faulted(message)) => Some(message),
        _ => None,
    }
}

/// A driver misbehaving in `write`: the command is the fault's moment; the row ends when the
/// device's fault message satisfies `settled`.
fn driver_row(
    fault: &str,
    driver: &str,
    config: &str,
    watchdog: &str,
    safe_state: &str,
    settled: impl Fn(&str) -> bool,
) -> Row {
    let name = driver.replace('-', "_");
    let rig = rig(
        &name,
        &format!("{}\n{BYSTANDER}", faulty(driver, config, watchdog)),
    );
    let host = start(&rig);
    assert_eq!(host.status("hand"), Some(DeviceStatus::Running), "{fault}");
    let sent = Instant::now();
    host.send("hand", move_finger()).unwrap();
    assert!(
        eventually(PATIENCE, || faulted(&host, "hand")
            .is_some_and(|m| settled(&m))),
        "{fault}: {:?}",
        host.status("hand")
    );
    let time = sent.elapsed();
    let message = faulted(&host, "hand").unwrap();
    // The fault stays local: the other device runs on and takes commands.
    assert_eq!(
        host.status("bystander"),
        Some(DeviceStatus::Running),
        "{fault}"
    );
    let seen = host.latest_state("bystander").unwrap().sequence;
    assert!(
        eventually(PATIENCE, || host
            .latest_state("bystander")
            .unwrap()
            .sequence
            > seen + 2),
        "{fault}: the bystander stopped reading"
    );
    // A faulted device takes no command.
    assert!(host.send("hand", move_finger()).is_err(), "{fault}");
    Row {
        fault: fault.to_string(),
        safe_state: safe_state.to_string(),
        message,
        time: Some(time),
    }
}

/// A device that reports a fault it can be reset from (a protective stop): held in its safe
/// state, taking only Stop and ResetFault, until a reset; its neighbour runs on.
fn device_fault() -> Row {
    let rig = rig(
        "tripping_hand",
        &format!(
            "{}\n{BYSTANDER}",
            faulty("tripping-hand", "(trip_after: 2, code: 3)", "")
        ),
    );
    let host = start(&rig);
    assert!(eventually(PATIENCE, || host.status("hand")
        == Some(DeviceStatus::Running)));
    let sent = Instant::now();
    host.send("hand", move_finger()).unwrap();
    assert!(eventually(PATIENCE, || matches!(
        host.status("hand"),
        Some(DeviceStatus::DeviceFault { .. })
    )));
    let time = sent.elapsed();
    let message = host.status("hand").unwrap().to_string();
    assert!(host.send("hand", move_finger()).is_err(), "held: no move");
    assert_eq!(host.status("bystander"), Some(DeviceStatus::Running));
    host.send("hand", DeviceCommand::ResetFault).unwrap();
    assert!(
        eventually(PATIENCE, || host.status("hand")
            == Some(DeviceStatus::Running)),
        "a reset clears it"
    );
    Row {
        fault: "device fault it can be reset from (protective stop)".into(),
        safe_state: "stopped and held: only Stop and ResetFault; a reset resumes it".into(),
        message,
        time: Some(time),
    }
}

fn bad_plugin() -> Row {
    let path = plugins()
        .join("examples")
        .join(library_file_name("wrong_abi_version"));
    let began = Instant::now();
    let refused = load_plugin(&path).map(|_| ()).unwrap_err().to_string();
    assert!(refused.contains("uses plugin ABI version 99"), "{refused}");
    Row {
        fault: "bad plugin (another ABI)".into(),
        safe_state: "refused at load: no driver opened".into(),
        message: refused,
        time: Some(began.elapsed()),
    }
}

/// The in-process transport of `rig`: session, bridge, tree side.
struct InProcess {
    session: zenoh::Session,
    bridge: Option<HostBridge>,
    tree: TreeTransport,
}

impl InProcess {
    fn start(rig: &Rig, max_age: Option<Duration>) -> InProcess {
        let session = transport::session::open(&SessionOptions::default()).unwrap();
        let host = Arc::new(start(rig));
        let bridge = HostBridge::start(&session, host, rig, BridgeOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let tree = TreeTransport::new(
            &session,
            &rig.name,
            "Matrix",
            Arc::new(AtomicBool::new(false)),
            TreeOptions {
                max_age,
                ..TreeOptions::default()
            },
        )
        .unwrap();
        InProcess {
            session,
            bridge: Some(bridge),
            tree,
        }
    }

    fn host(&self) -> &Arc<DriverHost> {
        self.bridge.as_ref().unwrap().host()
    }
}

impl Drop for InProcess {
    fn drop(&mut self) {
        self.tree.finish();
        if let Some(bridge) = self.bridge.take() {
            drop(bridge.close());
        }
        transport::session::close(&self.session);
    }
}

fn stale_data() -> Row {
    // The driver blocks in write (for good): readings stop, and the tree must refuse the last
    // one once it is older than 50 ms, long before the 1 s call timeout gives up on the
    // driver.
    let rig = rig(
        "stale",
        &faulty(
            "hanging-hand",
            "(healthy_reads: 0, misbehave_in: write, emergency: stops)",
            "call_timeout_s: 1.0",
        ),
    );
    let link = InProcess::start(&rig, Some(Duration::from_millis(50)));
    let hand = link.tree.hand("hand").unwrap();
    assert!(eventually(PATIENCE, || hand.state().is_ok()));
    let sent = Instant::now();
    hand.move_to(JointTargets {
        positions: vec![0.5],
        velocities: vec![0.5],
        efforts: vec![0.5],
    })
    .unwrap();
    let mut refusal = None;
    assert!(eventually(PATIENCE, || {
        refusal = hand.state().err();
        matches!(refusal, Some(DeviceError::Stale { .. }))
    }));
    let time = sent.elapsed();
    // Let the host give up on the hung thread before the rig is dropped.
    assert!(eventually(PATIENCE, || faulted(link.host(), "hand").is_some()));
    Row {
        fault: "stale data (driver blocked in write)".into(),
        safe_state: "the reading is refused; the leaf fails".into(),
        message: refusal.unwrap().to_string(),
        time: Some(time),
    }
}

fn garbage_on_every_key() -> Vec<Row> {
    let rig = Rig::load(repo().join("trees/rigs/example_gripper.ron")).unwrap();
    let link = InProcess::start(&rig, None);
    let hand = link.tree.hand("gripper").unwrap();
    assert!(eventually(PATIENCE, || hand.state().is_ok()));
    let keys = RigKeys::new(&rig.name).unwrap();
    let garbage: &[u8] = &[0xff, 0x00, 0x13, 0x37, 0xde, 0xad, 0xbe, 0xef, 0x42];
    let mut put_on = vec![
        keys.estop_state(),
        keys.tree_status("Matrix"),
        keys.tree_failure("Matrix"),
        keys.sim_truth(),
    ];
    for device in ["gripper", "arm"] {
        put_on.extend([keys.state(device), keys.cmd(device), keys.ack(device)]);
    }
    let mut asked = vec![
        keys.session(),
        keys.reset(),
        keys.sim_reset(),
        keys.sim_step(),
    ];
    asked.extend(["gripper", "arm"].map(|d| keys.info(d)));
    let ask_garbage = |key: &str| {
        let replies = link
            .session
            .get(key)
            .payload(garbage)
            .timeout(Duration::from_millis(500))
            .wait()
            .unwrap();
        while replies.recv().is_ok() {}
    };
    // A command the envelope accepts: the gripper opens to 6 cm.
    let open_a_little = || {
        hand.move_to(JointTargets {
            positions: vec![0.06],
            velocities: vec![0.1],
            efforts: vec![20.0],
        })
        .unwrap()
    };
    let before = hand.state().unwrap().sequence;
    for key in &put_on {
        link.session.put(key, garbage).wait().unwrap();
    }
    for key in &asked {
        ask_garbage(key);
    }
    // Nothing crashed or changed: readings flow, commands are accepted.
    let seen = hand.state().unwrap().sequence;
    assert!(eventually(PATIENCE, || hand
        .state()
        .is_ok_and(|s| s.sequence > seen)));
    let id = open_a_little();
    assert!(eventually(PATIENCE, || matches!(
        hand.link().ack(id),
        Some(Ok(_))
    )));
    assert_eq!(
        link.host().status("gripper"),
        Some(DeviceStatus::Running),
        "garbage moved nothing"
    );
    let after = hand.state().unwrap().sequence;
    let ignored = Row {
        fault: format!("garbage bytes on {} keys", put_on.len() + asked.len()),
        safe_state: "ignored (each logged): readings and commands carry on".into(),
        message: format!(
            "readings {before} → {after} went on, the next command was accepted, the gripper \
             stayed running"
        ),
        time: None,
    };
    // On the e-stop key anything halts: an e-stop that does not decode is still an e-stop.
    let pressed = Instant::now();
    link.session.put(keys.estop(), garbage).wait().unwrap();
    assert!(eventually(PATIENCE, || matches!(
        link.host().status("gripper"),
        Some(DeviceStatus::SafeStopped(_))
    )));
    let time = pressed.elapsed();
    let Some(DeviceStatus::SafeStopped(reason)) = link.host().status("gripper") else {
        unreachable!()
    };
    assert!(reason.contains("undecodable"), "{reason}");
    // Releasing takes a well-formed request: garbage on the reset key releases nothing.
    ask_garbage(&keys.reset());
    let id = open_a_little();
    assert!(eventually(PATIENCE, || hand.link().ack(id).is_some()));
    let refused = hand.link().ack(id).unwrap().unwrap_err().to_string();
    assert!(refused.contains("e-stopped until"), "{refused}");
    let halted = Row {
        fault: "garbage bytes on the e-stop key".into(),
        safe_state: "halted and latched (any e-stop message halts)".into(),
        message: reason,
        time: Some(time),
    };
    vec![ignored, halted]
}

// ---- Real processes ------------------------------------------------------------------------

const SLOW: &str = "engine/cli/tests/transport/slow_move.ron";
const MOVE: &str = "engine/cli/tests/transport/move.ron";

/// `tendon run TREE --connect EP` in the background.
fn tree_process(tree: &str, endpoint: &str, report: Option<&Path>) -> Proc {
    let mut run = tendon();
    run.args([
        "run",
        tree,
        "--wall-clock",
        "--connect",
        endpoint,
        "--max-age",
        "0.2",
    ]);
    if let Some(report) = report {
        run.arg("--report").arg(report);
    }
    Proc(
        run.stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

/// The example rig, with a 30 s watchdog on the arm: only what a row provokes stops it.
fn patient_rig() -> PathBuf {
    common::patient_example_rig("patient_rig.ron")
}

/// The arm's latest published health and motion, watched over a client session.
struct ArmWatch {
    session: zenoh::Session,
    latest: Arc<Mutex<Option<(Health, bool)>>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl ArmWatch {
    fn new(endpoint: &str) -> ArmWatch {
        let session = transport::session::open(&SessionOptions {
            mode: transport::Mode::Network {
                listen: Vec::new(),
                connect: vec![endpoint.to_string()],
            },
            ..SessionOptions::default()
        })
        .unwrap();
        let latest = Arc::new(Mutex::new(None));
        let l = latest.clone();
        let subscriber = session
            .declare_subscriber(RigKeys::new("example_gripper").unwrap().state("arm"))
            .callback(move |sample| {
                if let Ok(msg) = decode::<StateMsg>(&sample.payload().to_bytes()) {
                    let mut latest = l.lock().unwrap();
                    // A status change alone carries no sample: the arm moves as it last did.
                    let moving = match msg.samples.last() {
                        Some(sample) => sample.state.is_moving(),
                        None => latest.as_ref().is_some_and(|(_, moving)| *moving),
                    };
                    *latest = Some((msg.health, moving));
                }
            })
            .wait()
            .unwrap();
        ArmWatch {
            session,
            latest,
            _subscriber: subscriber,
        }
    }

    fn moving(&self) -> bool {
        self.latest
            .lock()
            .unwrap()
            .as_ref()
            .is_some_and(|(_, m)| *m)
    }

    /// The reason of the arm's safe stop, once it is safe-stopped.
    fn safe_stopped(&self) -> Option<String> {
        match self.latest.lock().unwrap().as_ref() {
            Some((Health::SafeStopped(reason), _)) => Some(reason.clone()),
            _ => None,
        }
    }
}

impl Drop for ArmWatch {
    fn drop(&mut self) {
        transport::session::close(&self.session);
    }
}

/// A `tendon host` of `rig` and a `tendon run` of the slow arm move against it, once the
/// arm moves.
struct Moving {
    ep: String,
    host: Proc,
    tree: Proc,
    watch: ArmWatch,
}

fn slow_move(rig: &Path, report: Option<&Path>) -> Moving {
    let ep = free_endpoint();
    let host = host_of(rig, &ep);
    let tree = tree_process(SLOW, &ep, report);
    let watch = ArmWatch::new(&ep);
    assert!(
        eventually(PATIENCE, || watch.moving()),
        "the arm should move"
    );
    Moving {
        ep,
        host,
        tree,
        watch,
    }
}

fn lost_host() -> Row {
    let path = temp("lost_host.json");
    let rig = repo().join("trees/rigs/example_gripper.ron");
    let Moving {
        ep: _,
        mut host,
        mut tree,
        watch,
    } = slow_move(&rig, Some(&path));
    drop(watch);
    host.0.kill().unwrap(); // SIGKILL: the socket just closes
    let status = tree.0.wait().unwrap();
    assert!(!status.success());
    let reason = report(&path)["failures"][0]["reason"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(reason.contains("lost its liveliness"), "{reason}");
    let ms: f64 = reason
        .split("lost its liveliness ")
        .nth(1)
        .and_then(|rest| rest.split(" ms ago").next())
        .and_then(|ms| ms.trim().parse().ok())
        .unwrap_or_else(|| panic!("no figure in {reason:?}"));
    Row {
        fault: "lost host (SIGKILL; timed from the liveliness loss)".into(),
        safe_state: "the tree fails its running leaf and halts".into(),
        message: reason,
        time: Some(Duration::from_secs_f64(ms / 1e3)),
    }
}

fn duplicate_host() -> Row {
    let rig = repo().join("trees/rigs/example_gripper.ron");
    let ep = free_endpoint();
    let first = host_of(&rig, &ep);
    let pid = first.0.id();
    let started = Instant::now();
    let out = tendon()
        .arg("host")
        .arg(&rig)
        .args(["--listen", &free_endpoint(), "--connect", &ep])
        .output()
        .unwrap();
    let time = started.elapsed();
    assert!(!out.status.success(), "the second host started");
    let message = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert!(
        message.contains(&format!("is already served by tendon (pid {pid},"))
            && message.contains("opened no driver"),
        "{message}"
    );
    // The first keeps serving: its arm still publishes its state.
    let echo = tendon()
        .args([
            "echo",
            "tendon/example_gripper/dev/arm/state",
            "--connect",
            &ep,
        ])
        .args(["--count", "1", "--timeout", "3"])
        .output()
        .unwrap();
    let state = String::from_utf8_lossy(&echo.stdout);
    assert!(state.contains("Arm"), "the first host's arm: {state:?}");
    Row {
        fault: "a second host for the same rig".into(),
        safe_state: "refused before any driver opens; the first keeps serving".into(),
        message,
        time: Some(time),
    }
}

/// A secure host of the example rig (`tendon secure init`, then `tendon host --secure`): the
/// host, and the directory of its configs.
fn secure_host() -> (Proc, PathBuf) {
    let (dir, _) = common::secure_init("secure");
    let host = common::host_with(
        &repo().join("trees/rigs/example_gripper.ron"),
        &["--secure", &dir.join("host.json5").display().to_string()],
    );
    (host, dir)
}

/// Commands from peers a secure host does not let command: one without the password never
/// connects; an observer (authenticated, without the command rule) reaches the host, but its
/// command is dropped by the host's access control, unacknowledged, so it is known to be lost.
fn unauthenticated_commands() -> Vec<Row> {
    let (_host, dir) = secure_host();
    let session_of = |config: &Path| {
        transport::session::open(&SessionOptions {
            mode: transport::Mode::Network {
                listen: Vec::new(),
                connect: Vec::new(),
            },
            config_file: Some(config.to_path_buf()),
            router: false,
            secure: true,
        })
    };
    let observer = dir.join("observer.json5");
    let stranger = common::stranger_config(&dir);
    let started = Instant::now();
    let refused = session_of(&stranger).map(|_| ()).unwrap_err().to_string();
    let stranger_row = Row {
        fault: "a command from a peer without the password (secure host)".into(),
        safe_state: "its link is refused; nothing reaches a device".into(),
        message: refused,
        time: Some(started.elapsed()),
    };
    let session = session_of(&observer).unwrap();
    let link = transport::DeviceLink::connect(
        &session,
        &RigKeys::new("example_gripper").unwrap(),
        "arm",
        0,
        PATIENCE,
        Some(Duration::from_millis(200)),
    )
    .unwrap()
    .with_ack_patience(Duration::from_millis(500));
    let arm = transport::ArmClient::new(Arc::new(link)).unwrap();
    assert!(
        eventually(PATIENCE, || arm.state().is_ok()),
        "{:?}",
        arm.state()
    );
    let before = arm.state().unwrap().value.joints.positions;
    let goal: Vec<f64> = before.iter().map(|q| q + 0.2).collect();
    let n = goal.len();
    let sent = Instant::now();
    let id = arm.move_joints(goal, vec![0.5; n], vec![1.0; n]).unwrap();
    assert!(eventually(PATIENCE, || arm.link().ack(id).is_some()));
    let time = sent.elapsed();
    let verdict = arm.link().ack(id).unwrap().unwrap_err();
    assert!(
        matches!(verdict, DeviceError::Unacknowledged { .. }),
        "{verdict}"
    );
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        arm.state().unwrap().value.joints.positions,
        before,
        "the arm did not move"
    );
    drop(arm);
    transport::session::close(&session);
    vec![
        stranger_row,
        Row {
            fault: "a command from an observer without the command right (secure host)".into(),
            safe_state: "dropped by the host's access control, known lost; the arm stays put"
                .into(),
            message: verdict.to_string(),
            time: Some(time),
        },
    ]
}

fn lost_tree() -> Row {
    // Every field bound: what is left out of a pattern is dropped (killed) at once.
    let Moving {
        ep: _,
        host: _host,
        mut tree,
        watch,
    } = slow_move(&patient_rig(), None);
    tree.0.kill().unwrap();
    let killed = Instant::now();
    let _ = tree.0.wait();
    assert!(eventually(PATIENCE, || watch.safe_stopped().is_some()));
    let time = killed.elapsed();
    let reason = watch.safe_stopped().unwrap();
    assert!(reason.contains("tree `SlowMove` is gone"), "{reason}");
    assert!(
        eventually(PATIENCE, || !watch.moving()),
        "the arm comes to rest"
    );
    Row {
        fault: "lost tree process (SIGKILL)".into(),
        safe_state: "the host halts every device (arm at rest)".into(),
        message: reason,
        time: Some(time),
    }
}

fn estop_from_another_process() -> Vec<Row> {
    let Moving {
        ep,
        host: _host,
        tree: _tree,
        watch,
    } = slow_move(&patient_rig(), None);
    let pressed = Instant::now();
    let mut stop = tendon()
        .args(["stop", "--connect", &ep, "--reason", "fault matrix"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(eventually(PATIENCE, || watch.safe_stopped().is_some()));
    let time = pressed.elapsed();
    let reason = watch.safe_stopped().unwrap();
    assert!(reason.contains("fault matrix"), "{reason}");
    assert!(stop.wait().unwrap().success());
    let mut said = String::new();
    BufReader::new(stop.stdout.take().unwrap())
        .read_line(&mut said)
        .unwrap();
    assert!(said.contains("acknowledged by"), "{said}");
    let estop = Row {
        fault: "e-stop from another process".into(),
        safe_state: "every device halted; latched".into(),
        message: said.trim().to_string(),
        time: Some(time),
    };
    // A new run after the press is refused until `tendon reset`.
    let began = Instant::now();
    let out = tendon()
        .args([
            "run",
            MOVE,
            "--wall-clock",
            "--connect",
            &ep,
            "--max-age",
            "0.2",
        ])
        .output()
        .unwrap();
    let time = began.elapsed();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(!out.status.success(), "{text}");
    let line = text
        .lines()
        .find(|l| l.contains("e-stopped until `tendon reset example_gripper`"))
        .unwrap_or_else(|| panic!("{text}"))
        .trim()
        .to_string();
    let refused = Row {
        fault: "e-stop, then a new run".into(),
        safe_state: "its commands refused; nothing moves".into(),
        message: line,
        time: Some(time),
    };
    vec![estop, refused]
}

#[test]
fn every_fault_class_reaches_its_safe_state() {
    let mut rows = vec![bad_plugin()];
    rows.push(driver_row(
        "panicking driver",
        "panicking-hand",
        "(healthy_reads: 0, misbehave_in: write)",
        "",
        "device faulted, stop() asked again; others run on",
        |m| m.contains("panicked in write"),
    ));
    rows.push(driver_row(
        "hanging driver",
        "hanging-hand",
        "(healthy_reads: 0, misbehave_in: write, emergency: stops)",
        "call_timeout_s: 0.3",
        "abandoned; halted by its emergency stop, rest confirmed",
        |m| m.contains("emergency stop: halted, and at rest"),
    ));
    for (lie, what, says) in [
        ("not_finite", "NaN position", "rules out"),
        ("wrong_joint_count", "two joints for one", "rules out"),
        ("wrong_kind", "an arm's state", "of kind arm"),
        (
            "repeated_sequence",
            "a sample numbered twice",
            "once, oldest first",
        ),
        (
            "time_goes_back",
            "a sample older than the last",
            "never goes back",
        ),
        (
            "no_reading",
            "no sample from a hand",
            "reports its state every cycle",
        ),
    ] {
        rows.push(driver_row(
            &format!("lying driver ({what})"),
            "lying-hand",
            &format!("(lie: {lie})"),
            "",
            "device faulted before the reading is used",
            move |m| m.contains(says),
        ));
    }
    rows.push(device_fault());
    rows.push(stale_data());
    rows.push(driver_row(
        "device fault",
        "faulting-hand",
        "(healthy_reads: 0, misbehave_in: write)",
        "",
        "device faulted, stop() asked again; others run on",
        |m| m.contains("reported a fault in write"),
    ));
    rows.push(lost_host());
    rows.push(lost_tree());
    rows.push(duplicate_host());
    rows.extend(unauthenticated_commands());
    rows.extend(estop_from_another_process());
    rows.extend(garbage_on_every_key());

    println!("\n| fault | safe state reached | message | time to it |");
    println!("|---|---|---|---|");
    for row in &rows {
        let time = row.time.map_or("—".to_string(), |t| {
            format!("{:.1} ms", t.as_secs_f64() * 1e3)
        });
        println!(
            "| {} | {} | {} | {time} |",
            row.fault,
            row.safe_state,
            row.message.replace('|', "\\|")
        );
    }
}
