//! The plugin loader and the driver host, end to end: real cdylibs built by this workspace,
//! really `dlopen`ed. The first test to need them builds them (once per test process) with
//! the same cargo, profile and target directory as this test binary — see
//! `tendon::host::WorkspaceBuild` — so a clean checkout needs nothing but `cargo test`.
//!
//! No timing assertions beyond the functional bounds the host promises: the watchdog stops a
//! device within its configured time (asserted against the configured value plus generous
//! scheduling slack).

use std::{
    path::{Path, PathBuf},
    sync::OnceLock,
    time::{Duration, Instant},
};

use tendon::host::{
    DeviceStatus, DriverHost, HostError, PluginSearch, Rejected, Rig, SearchOrigin, StateSample,
    WorkspaceBuild, load_plugin,
};
use tendon_plugin_api::{
    ArmCommand, ArmState, CartesianPose, DeviceCommand, DeviceKind, DeviceState, HandCommand,
    HandState, JointTargets,
};

/// Where the workspace's plugin artifacts are, after building them once.
struct Artifacts {
    /// `target/<profile>`: the example and faulty-test plugins.
    plugins: PathBuf,
    /// `target/<profile>/examples`: the broken fixture libraries.
    broken: PathBuf,
}

fn artifacts() -> &'static Artifacts {
    static ARTIFACTS: OnceLock<Artifacts> = OnceLock::new();
    ARTIFACTS.get_or_init(|| {
        let build = WorkspaceBuild::detect()
            .expect("these tests run under cargo, from the workspace, in a cargo target dir");
        build
            .build(
                &["tendon-plugin-example", "tendon-plugin-faulty-test"],
                false,
            )
            .unwrap_or_else(|e| panic!("{e}"));
        build
            .build(&["tendon-plugin-faulty-test"], true)
            .unwrap_or_else(|e| panic!("{e}"));
        let plugins = build.output_dir();
        Artifacts {
            broken: plugins.join("examples"),
            plugins,
        }
    })
}

/// A fresh scratch directory for one test, removed when the test ends. (Libraries loaded
/// from it stay mapped: removing their files does not unload them.)
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(test: &str) -> Scratch {
    let dir =
        std::env::temp_dir().join(format!("tendon-plugin-host-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

/// Writes a rig with `devices` (RON device entries) to `dir/rig.ron` and loads it.
fn rig(dir: &Path, devices: &str) -> Rig {
    let path = dir.join("rig.ron");
    std::fs::write(
        &path,
        format!("(\n    name: \"test\",\n    devices: [\n{devices}\n    ],\n)\n"),
    )
    .unwrap();
    Rig::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn search_in(dir: &Path) -> PluginSearch {
    PluginSearch::new().with_dir(dir, SearchOrigin::CommandLine)
}

fn start(rig: &Rig, search: &PluginSearch) -> DriverHost {
    DriverHost::start(rig, search).unwrap_or_else(|e| panic!("{e}"))
}

fn start_err(rig: &Rig, search: &PluginSearch) -> HostError {
    match DriverHost::start(rig, search) {
        Ok(_) => panic!("the host started a rig it should refuse"),
        Err(e) => e,
    }
}

/// Polls `condition` until it holds or `limit` passes; returns whether it held.
fn eventually(limit: Duration, mut condition: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if condition() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    condition()
}

/// Generous bound for things that should happen within a few device cycles.
const PATIENCE: Duration = Duration::from_secs(10);

/// A sim-gripper device entry.
fn gripper(name: &str, extra: &str) -> String {
    format!(
        r#"        (
            name: "{name}",
            kind: hand,
            plugin: "tendon-plugin-example",
            driver: "sim-gripper",
            rate_hz: 200.0,
            config: (max_aperture_m: 0.08, max_speed_m_s: 0.2, max_force_n: 60.0, object_width_m: 0.03),
            limits: (
                joints: [(name: "aperture", min: 0.0, max: 0.08, max_speed: 0.2)],
                max_grip_force_n: 40.0,
            ),
            {extra}
        ),"#
    )
}

/// A sim-gripper device entry with `config` added to its config.
fn gripper_with(name: &str, config: &str) -> String {
    gripper(name, "").replace(
        "object_width_m: 0.03)",
        &format!("object_width_m: 0.03, {config})"),
    )
}

/// A faulty-test device entry; `config` is the RON config.
fn faulty(name: &str, driver: &str, config: &str, extra: &str) -> String {
    format!(
        r#"        (
            name: "{name}",
            kind: hand,
            plugin: "tendon-plugin-faulty-test",
            driver: "{driver}",
            rate_hz: 200.0,
            config: {config},
            limits: (joints: [(name: "finger", min: 0.0, max: 1.0, max_speed: 1.0)], max_grip_force_n: 1.0),
            {extra}
        ),"#
    )
}

fn hand_state(host: &DriverHost, device: &str) -> HandState {
    match host.latest_state(device).map(|sample| sample.state) {
        Some(DeviceState::Hand(hand)) => hand,
        other => panic!("no hand state for `{device}`: {other:?}"),
    }
}

fn grip(position: f64, speed: f64, force: f64) -> DeviceCommand {
    DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![position],
        velocities: vec![speed],
        efforts: vec![force],
    }))
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn the_example_rig_loads_with_the_standard_search_and_its_gripper_closes_on_the_object() {
    artifacts();
    let rig = Rig::load(repo_root().join("trees/rigs/example_gripper.ron"))
        .unwrap_or_else(|e| panic!("{e}"));
    // The search `tendon` itself uses: under cargo it builds the workspace plugins first.
    let search = PluginSearch::for_rig(&rig, &[]);
    assert!(search.workspace_build().is_some());
    let mut host = start(&rig, &search);
    assert_eq!(host.status("gripper"), Some(DeviceStatus::Running));
    let description = host.description("gripper").unwrap();
    assert_eq!(description.kind, DeviceKind::Hand);
    assert_eq!(description.joints[0].name, "aperture");

    host.send("gripper", grip(0.0, 0.1, 30.0)).unwrap();
    assert!(
        eventually(PATIENCE, || {
            let state = hand_state(&host, "gripper");
            !state.moving && state.joints.efforts[0] == 30.0
        }),
        "the gripper should close on the object: {:?}",
        hand_state(&host, "gripper")
    );
    let state = hand_state(&host, "gripper");
    let width = 0.04; // object_width_m in the example rig
    assert!(
        (state.joints.positions[0] - width).abs() < 1e-6,
        "{state:?}"
    );
    host.stop_all();
    assert_eq!(host.status("gripper"), Some(DeviceStatus::Stopped));
    assert!(matches!(
        host.send("gripper", grip(0.08, 0.1, 0.0)),
        Err(Rejected::Stopped { .. })
    ));
}

/// The arm's latest reading.
fn arm_state(host: &DriverHost) -> ArmState {
    match host.latest_state("arm").map(|s| s.state) {
        Some(DeviceState::Arm(arm)) => arm,
        other => panic!("no arm state: {other:?}"),
    }
}

/// The example plugin's two-joint arm, at 250 Hz, in a box, without kinematics.
fn two_joint_arm(dir: &Path) -> Rig {
    rig(
        dir,
        r#"        (
            name: "arm",
            kind: arm,
            plugin: "tendon-plugin-example",
            driver: "sim-arm",
            rate_hz: 250.0,
            config: (joints: 2, tool_start_m: (0.3, 0.0, 0.4)),
            limits: (
                joints: [
                    (name: "joint_1", min: -1.0, max: 1.0, max_speed: 2.0, max_acceleration: 4.0),
                    (name: "joint_2", min: -1.0, max: 1.0, max_speed: 2.0, max_acceleration: 4.0),
                ],
                workspace: (min: (0.0, -0.5, 0.1), max: (0.6, 0.5, 0.8)),
                max_tool_speed_m_s: 1.0,
                max_tool_acceleration_m_s2: 4.0,
                without_kinematics: true,
            ),
        ),"#,
    )
}

#[test]
fn drives_the_example_arm_in_joint_and_cartesian_space() {
    let dir = scratch("arm");
    let rig = two_joint_arm(&dir);
    let host = start(&rig, &search_in(&artifacts().plugins));
    let arm = arm_state;
    host.send(
        "arm",
        DeviceCommand::Arm(ArmCommand::Joint {
            positions: vec![0.5, -0.25],
            velocities: vec![2.0, 2.0],
            accelerations: vec![4.0, 4.0],
        }),
    )
    .unwrap();
    assert!(eventually(PATIENCE, || arm(&host).joints.positions == vec![0.5, -0.25]));
    let target = [0.4, 0.1, 0.4];
    host.send(
        "arm",
        DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: CartesianPose {
                position: target,
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            speed_m_s: 1.0,
            acceleration_m_s2: 4.0,
        }),
    )
    .unwrap();
    assert!(eventually(PATIENCE, || {
        let tool = arm(&host).tool.unwrap().position;
        (0..3).all(|i| (tool[i] - target[i]).abs() < 1e-6)
    }));
}

#[test]
fn a_servo_stream_through_the_host_is_held_to_its_implied_speed_and_acceleration() {
    let dir = scratch("servo");
    let rig = two_joint_arm(&dir);
    let host = start(&rig, &search_in(&artifacts().plugins));
    assert!(eventually(PATIENCE, || host.latest_state("arm").is_some()));
    let joints = |host: &DriverHost| arm_state(host).joints.positions;
    // 0.15 rad/s at a 50 ms period: 3 rad/s² even from rest, so every setpoint passes whether
    // the host sees it continue the stream or start one (this test's timing is the machine's).
    const PERIOD: f64 = 0.05;
    let setpoint = |q: f64| {
        DeviceCommand::Arm(ArmCommand::Servo {
            positions: vec![q, 0.0],
            period_s: PERIOD,
            lookahead_s: 0.1,
            gain: 300.0,
        })
    };
    let mut q = 0.0;
    for _ in 0..20 {
        q += 0.15 * PERIOD;
        host.send("arm", setpoint(q)).unwrap();
        std::thread::sleep(Duration::from_secs_f64(PERIOD));
    }
    assert!(
        eventually(PATIENCE, || (joints(&host)[0] - q).abs() < 1e-9),
        "the arm follows the stream to {q}: {:?}",
        joints(&host)
    );
    // A setpoint 0.5 rad on is 10 rad/s at this period: refused, and the arm stays.
    let err = host.send("arm", setpoint(q + 0.5)).unwrap_err().to_string();
    assert!(
        err.contains("the servo setpoint moves joint `joint_1`")
            && err.contains("over its 2 rad/s limit"),
        "{err}"
    );
    // 0.09 rad on is 1.8 rad/s, within the speed limit, but reaching it within one period
    // from 0.15 rad/s (or from rest) is over 30 rad/s²: refused by the acceleration limit.
    let err = host
        .send("arm", setpoint(q + 0.09))
        .unwrap_err()
        .to_string();
    assert!(err.contains("rad/s², over its 4 rad/s² limit"), "{err}");
    std::thread::sleep(Duration::from_millis(200));
    assert!((joints(&host)[0] - q).abs() < 1e-9, "{:?}", joints(&host));
    // After a halt the stream starts again from the arm, at rest: a step of 0.3 rad/s is
    // 6 rad/s² from rest, over 4, though only 3 rad/s² from a stream cruising at 0.15.
    for _ in 0..3 {
        q += 0.15 * PERIOD;
        host.send("arm", setpoint(q)).unwrap();
        std::thread::sleep(Duration::from_secs_f64(PERIOD));
    }
    host.halt_all("a test");
    assert!(eventually(PATIENCE, || matches!(
        host.status("arm"),
        Some(DeviceStatus::SafeStopped(_))
    )));
    let err = host
        .send("arm", setpoint(q + 0.3 * PERIOD))
        .unwrap_err()
        .to_string();
    // From rest, and from where the halt left the arm (a little short of the last setpoint).
    assert!(
        err.contains("from 0.000 to 0.3") && err.contains("over its 4 rad/s² limit"),
        "{err}"
    );
}

// ---- Refusals ---------------------------------------------------------------------------

/// A rig with one device using `plugin`'s `driver`.
fn one_device_rig(dir: &Path, plugin: &str, driver: &str) -> Rig {
    rig(
        dir,
        &format!(
            r#"        (
            name: "gripper",
            kind: hand,
            plugin: "{plugin}",
            driver: "{driver}",
            rate_hz: 100.0,
            config: (),
            limits: (joints: [(name: "aperture", min: 0.0, max: 0.08, max_speed: 0.2)], max_grip_force_n: 40.0),
        ),"#
        ),
    )
}

#[test]
fn a_rig_cannot_point_the_loader_outside_its_trusted_roots() {
    let dir = scratch("untrusted");
    let outside = dir.join("outside");
    std::fs::create_dir(&outside).unwrap();
    std::fs::copy(
        artifacts()
            .plugins
            .join(tendon::host::search::library_file_name(
                "tendon-plugin-example",
            )),
        outside.join(tendon::host::search::library_file_name("acme-gripper")),
    )
    .unwrap();
    let rig_file = dir.join("rig.ron");
    let one = one_device_rig(&dir, "acme-gripper", "sim-gripper");
    let text = std::fs::read_to_string(one.path.clone()).unwrap().replacen(
        "devices: [",
        "plugin_dirs: [\"outside\"],\n    devices: [",
        1,
    );
    std::fs::write(&rig_file, text).unwrap();
    let rig = Rig::load(&rig_file).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rig.plugin_dirs, [dir.join("outside")]);
    // The standard search, as `tendon run` makes it: the workspace is trusted, /tmp is not.
    let message = start_err(&rig, &PluginSearch::for_rig(&rig, &[])).to_string();
    assert!(
        message.contains("plugin `acme-gripper` not found")
            && message.contains("rig file plugin_dirs, refused: not under the workspace"),
        "{message}"
    );
    // Trusted on the command line, it is searched.
    let search = PluginSearch::for_rig(&rig, &[dir.to_path_buf()]);
    assert!(search.dirs().iter().any(|(d, _)| d == &dir.join("outside")));
}

#[test]
fn refuses_a_file_that_is_not_a_shared_library() {
    let dir = scratch("not-a-library");
    let file = dir.join(tendon::host::search::library_file_name("notes"));
    std::fs::write(&file, "these are notes, not code\n").unwrap();
    let rig = one_device_rig(&dir, "notes", "sim-gripper");
    let message = start_err(&rig, &search_in(&dir)).to_string();
    assert!(
        message.contains("is not a shared library (no ELF, Mach-O or PE header)"),
        "{message}"
    );
    assert!(
        message.contains("rig.ron:5:19: device `gripper`"),
        "{message}"
    );
}

#[test]
fn refuses_a_shared_library_without_the_entry_point() {
    let path = artifacts()
        .broken
        .join(tendon::host::search::library_file_name("no_entry_point"));
    let message = load_plugin(&path).unwrap_err().to_string();
    assert!(
        message.contains(
            "is a shared library but not a tendon plugin: it has no entry point \
             `tendon_plugin_declaration_v3`"
        ),
        "{message}"
    );
}

#[test]
fn refuses_a_plugin_of_another_abi_version() {
    let dir = scratch("abi");
    let rig = one_device_rig(&dir, "wrong_abi_version", "sim-gripper");
    let message = start_err(&rig, &search_in(&artifacts().broken)).to_string();
    assert!(
        message.contains("uses plugin ABI version 99")
            && message.contains("this tendon speaks ABI version 3"),
        "{message}"
    );
}

/// Loads the broken fixture `name` and returns the loader's refusal.
fn refusal_of(name: &str) -> String {
    let path = artifacts()
        .broken
        .join(tendon::host::search::library_file_name(name));
    load_plugin(&path).unwrap_err().to_string()
}

#[test]
fn refuses_a_plugin_of_an_older_abi_saying_which() {
    let message = refusal_of("old_abi");
    assert!(
        message.contains("uses plugin ABI version 1")
            && message.contains("rebuild the plugin against tendon-plugin-api"),
        "{message}"
    );
}

#[test]
fn refuses_a_plugin_built_from_another_source_of_the_same_api_version() {
    let message = refusal_of("wrong_fingerprint");
    assert!(
        message.contains("was built from another source of tendon-plugin-api")
            && message.contains(&format!(
                "{:016x}): the types crossing",
                tendon_plugin_api::abi::API_FINGERPRINT
            )),
        "{message}"
    );
}

#[test]
fn refuses_a_plugin_built_with_panic_abort() {
    let message = refusal_of("panic_abort");
    assert!(
        message.contains("it was built with `panic = \"abort\"`"),
        "{message}"
    );
}

#[test]
fn refuses_a_plugin_built_against_an_incompatible_api_version() {
    let path = artifacts()
        .broken
        .join(tendon::host::search::library_file_name("wrong_api_version"));
    let message = load_plugin(&path).unwrap_err().to_string();
    let expected = format!(
        "was built against tendon-plugin-api 99.0.0, which is incompatible with this tendon's {}",
        tendon_plugin_api::abi::API_VERSION
    );
    assert!(message.contains(&expected), "{message}");
}

#[test]
fn refuses_a_driver_name_the_plugin_does_not_provide() {
    let dir = scratch("unknown-driver");
    let rig = one_device_rig(&dir, "tendon-plugin-example", "sim-grabber");
    let message = start_err(&rig, &search_in(&artifacts().plugins)).to_string();
    assert!(
        message.ends_with(
            "rig.ron:5:19: device `gripper`: plugin `tendon-plugin-example` has no driver \
             `sim-grabber`; it provides: sim-gripper, sim-arm, streaming-ft"
        ),
        "{message}"
    );
}

#[test]
fn refuses_a_config_that_fails_its_schema_at_its_place_in_the_rig_file() {
    let dir = scratch("bad-config");
    let devices = gripper("gripper", "").replace("max_speed_m_s: 0.2", "max_speed_m_s: \"fast\"");
    let rig = rig(&dir, &devices);
    let text = std::fs::read_to_string(&rig.path).unwrap();
    let line = 1 + text[..text.find("\"fast\"").unwrap()].matches('\n').count();
    let err = start_err(&rig, &search_in(&artifacts().plugins));
    let HostError::Config { at, message, .. } = &err else {
        panic!("not a config error: {err}");
    };
    assert_eq!(at.path, rig.path);
    assert_eq!(at.line, line, "{err}");
    // The column points at the bad value.
    let value_col = text
        .lines()
        .nth(line - 1)
        .unwrap()
        .find("\"fast\"")
        .unwrap()
        + 1;
    assert_eq!(at.col, value_col, "{err}");
    assert!(message.contains("Expected"), "{err}");
    let shown = err.to_string();
    assert!(
        shown.contains("config does not fit driver `sim-gripper`")
            && shown.contains("the driver expects (max_aperture_m: f64"),
        "{shown}"
    );
}

#[test]
fn refuses_a_config_with_a_field_the_schema_does_not_have() {
    let dir = scratch("unknown-field");
    let devices =
        gripper("gripper", "").replace("max_force_n: 60.0", "max_force_n: 60.0, colour: 3");
    let rig = rig(&dir, &devices);
    let message = start_err(&rig, &search_in(&artifacts().plugins)).to_string();
    assert!(message.contains("colour"), "{message}");
}

#[cfg(unix)]
#[test]
fn refuses_a_plugin_file_writable_by_other_users() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("writable");
    let name = tendon::host::search::library_file_name("tendon-plugin-example");
    let copy = dir.join(&name);
    std::fs::copy(artifacts().plugins.join(&name), &copy).unwrap();
    std::fs::set_permissions(&copy, std::fs::Permissions::from_mode(0o757)).unwrap();
    let rig = one_device_rig(&dir, "tendon-plugin-example", "sim-gripper");
    let message = start_err(&rig, &search_in(&dir)).to_string();
    assert!(
        message.contains("it is writable by other users (mode 757)")
            && message.contains("chmod go-w"),
        "{message}"
    );
    // Group-writable is as bad (ssh's rule), unless the group is the user's private one.
    std::fs::set_permissions(&copy, std::fs::Permissions::from_mode(0o775)).unwrap();
    match std::os::unix::fs::chown(&copy, None, Some(12345)) {
        Ok(()) => {
            let message = start_err(&rig, &search_in(&dir)).to_string();
            assert!(message.contains("(mode 775)"), "{message}");
        }
        Err(e) => eprintln!("cannot give the copy to gid 12345 ({e}): group rule not checked"),
    }
}

#[cfg(unix)]
#[test]
fn refuses_a_plugin_owned_by_another_user() {
    let dir = scratch("owned");
    let name = tendon::host::search::library_file_name("tendon-plugin-example");
    let copy = dir.join(&name);
    std::fs::copy(artifacts().plugins.join(&name), &copy).unwrap();
    // Only root can give a file away; as anyone else there is nothing to set up.
    if let Err(e) = std::os::unix::fs::chown(&copy, Some(12345), None) {
        eprintln!("cannot give the copy to uid 12345 ({e}): not checked as this user");
        return;
    }
    let message = load_plugin(&copy).unwrap_err().to_string();
    assert!(
        message.contains("is owned by uid 12345, neither root nor you"),
        "{message}"
    );
}

#[test]
fn a_plugin_changed_on_disk_after_loading_is_refused_not_served_from_the_cache() {
    let dir = scratch("changed");
    let name = tendon::host::search::library_file_name("tendon-plugin-example");
    let copy = dir.join(&name);
    std::fs::copy(artifacts().plugins.join(&name), &copy).unwrap();
    let first = load_plugin(&copy).unwrap_or_else(|e| panic!("{e}"));
    // Loading it again, unchanged, gives the same plugin.
    assert!(std::ptr::eq(first, load_plugin(&copy).unwrap()));
    // A rebuild writes the file anew: here, a new modification time is enough.
    let later = std::time::SystemTime::now() + Duration::from_secs(60);
    std::fs::File::options()
        .write(true)
        .open(&copy)
        .unwrap()
        .set_modified(later)
        .unwrap();
    let message = load_plugin(&copy).unwrap_err().to_string();
    assert!(
        message.contains("has changed on disk since this process loaded it")
            && message.contains("restart tendon"),
        "{message}"
    );
}

#[cfg(unix)]
#[test]
fn refuses_a_plugin_in_a_directory_writable_by_other_users() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("writable-dir");
    let shared = dir.join("shared");
    std::fs::create_dir(&shared).unwrap();
    let name = tendon::host::search::library_file_name("tendon-plugin-example");
    std::fs::copy(artifacts().plugins.join(&name), shared.join(&name)).unwrap();
    std::fs::set_permissions(&shared, std::fs::Permissions::from_mode(0o777)).unwrap();
    let rig = one_device_rig(&dir, "tendon-plugin-example", "sim-gripper");
    let message = start_err(&rig, &search_in(&shared)).to_string();
    assert!(
        message.contains("its directory")
            && message.contains("is writable by other users (mode 777)"),
        "{message}"
    );
}

#[test]
fn refuses_a_plugin_it_cannot_find_and_says_where_it_looked() {
    let dir = scratch("missing");
    let rig = one_device_rig(&dir, "acme-gripper", "parallel");
    let message = start_err(&rig, &search_in(&dir)).to_string();
    assert!(
        message.contains("plugin `acme-gripper` not found")
            && message.contains("(--plugin-dir)")
            && message.contains("TENDON_PLUGIN_PATH"),
        "{message}"
    );
}

#[test]
fn refuses_a_device_whose_kind_differs_from_its_driver() {
    let dir = scratch("kind");
    // An arm's joints need accelerations, so the rig itself is valid for an arm.
    let devices = gripper("gripper", "")
        .replace("kind: hand", "kind: arm")
        .replace("max_speed: 0.2)", "max_speed: 0.2, max_acceleration: 1.0)");
    let rig = rig(&dir, &devices);
    let message = start_err(&rig, &search_in(&artifacts().plugins)).to_string();
    assert!(
        message.contains(
            "device `gripper` is declared with kind arm, but driver `sim-gripper` drives kind hand"
        ),
        "{message}"
    );
}

// ---- Faulty drivers ---------------------------------------------------------------------

/// Starts a faulty device beside a healthy gripper, `provoke`s it, waits for the fault, and
/// checks that the host and the healthy device carry on. Returns the fault message.
fn fault_leaves_the_host_running(
    test: &str,
    driver: &str,
    config: &str,
    extra: &str,
    provoke: impl Fn(&DriverHost),
) -> String {
    let dir = scratch(test);
    let devices = format!(
        "{}\n{}",
        faulty("faulty", driver, config, extra),
        gripper("gripper", "")
    );
    let rig = rig(&dir, &devices);
    let mut host = start(&rig, &search_in(&artifacts().plugins));
    provoke(&host);
    assert!(
        eventually(PATIENCE, || matches!(
            host.status("faulty"),
            Some(DeviceStatus::Faulted(_))
        )),
        "the device should fault: {:?}",
        host.status("faulty")
    );
    let Some(DeviceStatus::Faulted(message)) = host.status("faulty") else {
        unreachable!()
    };
    // The faulted device takes no more commands, and says why.
    match host.send("faulty", DeviceCommand::Hand(HandCommand::Stop)) {
        Err(Rejected::Faulted {
            message: reason, ..
        }) => assert_eq!(reason, message),
        other => panic!("a faulted device accepted a command: {other:?}"),
    }
    // The healthy device keeps reading and takes commands.
    assert_eq!(host.status("gripper"), Some(DeviceStatus::Running));
    let seen = host.latest_state("gripper").unwrap().sequence;
    assert!(eventually(PATIENCE, || {
        host.latest_state("gripper").unwrap().sequence > seen + 3
    }));
    host.send("gripper", grip(0.0, 0.2, 10.0)).unwrap();
    assert!(eventually(PATIENCE, || {
        hand_state(&host, "gripper").joints.positions[0] < 0.08
    }));
    host.stop_all();
    assert_eq!(host.status("gripper"), Some(DeviceStatus::Stopped));
    message
}

const AFTER_THREE_READS: &str = "(healthy_reads: 3)";

fn nothing(_: &DriverHost) {}

#[test]
fn a_panicking_driver_faults_its_device_and_the_host_keeps_running() {
    let message =
        fault_leaves_the_host_running("panics", "panicking-hand", AFTER_THREE_READS, "", nothing);
    assert_eq!(
        message,
        "driver `panicking-hand` panicked in read: simulated bug: finger index out of range"
    );
}

#[test]
fn a_driver_reporting_a_fault_faults_its_device_with_its_message() {
    let message =
        fault_leaves_the_host_running("faults", "faulting-hand", AFTER_THREE_READS, "", nothing);
    assert_eq!(
        message,
        "driver `faulting-hand` reported a fault in read: encoder fault on finger 2 (simulated)"
    );
}

#[test]
fn a_driver_that_blocks_forever_faults_its_device_and_the_host_keeps_running() {
    let message = fault_leaves_the_host_running(
        "hangs",
        "hanging-hand",
        AFTER_THREE_READS,
        "watchdog: (call_timeout_s: 0.5),",
        nothing,
    );
    assert!(
        message.starts_with(
            "driver `hanging-hand` did not return from read within 0.5 s (call_timeout_s); its \
             I/O thread is abandoned"
        ),
        "{message}"
    );
}

// ---- Hung drivers: the emergency stop ----------------------------------------------------

/// Hangs `hanging-hand` in read with emergency stop `emergency` and returns its fault message
/// once the host has added what became of the emergency stop.
fn hung_with_emergency(test: &str, emergency: &str, watchdog: &str) -> String {
    let dir = scratch(test);
    let config = format!("(healthy_reads: 3, emergency: {emergency})");
    let rig = rig(&dir, &faulty("faulty", "hanging-hand", &config, watchdog));
    let host = start(&rig, &search_in(&artifacts().plugins));
    let outcome = || match host.status("faulty") {
        Some(DeviceStatus::Faulted(message)) if message.contains("abandoned; ") => Some(message),
        _ => None,
    };
    assert!(
        eventually(PATIENCE, || outcome().is_some()),
        "no emergency-stop outcome: {:?}",
        host.status("faulty")
    );
    outcome().unwrap()
}

#[test]
fn a_hung_driver_is_halted_through_its_emergency_stop_and_its_rest_confirmed() {
    let message = hung_with_emergency("estop-stops", "stops", "watchdog: (call_timeout_s: 0.3),");
    let (_, after) = message
        .split_once("emergency stop: halted, and at rest ")
        .unwrap_or_else(|| panic!("{message}"));
    // The driver reports rest 50 ms after its halt: the host waited for that, not less.
    let seconds: f64 = after.split(' ').next().unwrap().parse().unwrap();
    assert!(seconds >= 0.05, "at rest after {seconds} s: {message}");
}

#[test]
fn a_hung_driver_whose_device_keeps_moving_is_reported_after_the_rest_timeout() {
    let message = hung_with_emergency(
        "estop-moving",
        "keeps_moving",
        "watchdog: (call_timeout_s: 0.3, rest_timeout_s: 0.2),",
    );
    assert!(
        message.contains("emergency stop: halted, but the device was still moving")
            && message.contains("(rest_timeout_s 0.2); use the hardware e-stop"),
        "{message}"
    );
}

#[test]
fn a_hung_driver_without_an_emergency_stop_or_whose_stop_hangs_too_says_so() {
    let none = hung_with_emergency("estop-none", "none", "watchdog: (call_timeout_s: 0.3),");
    assert!(
        none.ends_with(
            "the driver has no emergency stop: motion may continue until the device's own \
             protections stop it; use the hardware e-stop"
        ),
        "{none}"
    );
    let hangs = hung_with_emergency("estop-hangs", "hangs", "watchdog: (call_timeout_s: 0.3),");
    assert!(
        hangs.contains("its emergency stop did not return within 0.3 s (call_timeout_s) either"),
        "{hangs}"
    );
    let blind = hung_with_emergency(
        "estop-blind",
        "cannot_tell",
        "watchdog: (call_timeout_s: 0.3),",
    );
    assert!(
        blind.contains("the driver cannot tell whether the device came to rest"),
        "{blind}"
    );
}

// ---- Transient refusals -------------------------------------------------------------------

#[test]
fn a_command_the_driver_refuses_fails_alone_and_the_device_stays_healthy() {
    let dir = scratch("rejects");
    let rig = rig(
        &dir,
        &faulty(
            "faulty",
            "rejecting-hand",
            "(healthy_reads: 0, misbehave_in: write)",
            "",
        ),
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    let (tx, rx) = std::sync::mpsc::channel();
    let send = |tx: std::sync::mpsc::Sender<String>| {
        host.send_then(
            "faulty",
            grip(0.5, 0.5, 0.5),
            Some(Box::new(move |reason| {
                let _ = tx.send(reason);
            })),
        )
    };
    send(tx.clone()).unwrap();
    let reason = rx.recv_timeout(PATIENCE).expect("the refusal is reported");
    assert_eq!(
        reason,
        "driver `rejecting-hand` refused the command: the hand is not activated (simulated): \
         send activation first"
    );
    // Not a fault: the device keeps reading and still takes commands.
    assert_eq!(host.status("faulty"), Some(DeviceStatus::Running));
    let seen = host.latest_state("faulty").unwrap().sequence;
    assert!(eventually(PATIENCE, || {
        host.latest_state("faulty").unwrap().sequence > seen + 3
    }));
    // The next command reaches the driver's write too (and is refused again).
    send(tx).unwrap();
    let again = rx
        .recv_timeout(PATIENCE)
        .expect("the second refusal is reported");
    assert_eq!(again, reason);
    assert_eq!(host.status("faulty"), Some(DeviceStatus::Running));
}

/// A rig served in this process over zenoh as a run sees it: the host and its bridge on an
/// in-process session, and a tree's side of the transport. Closed in order when dropped.
struct Served {
    session: zenoh::Session,
    bridge: Option<tendon::transport::HostBridge>,
    tree: tendon::transport::TreeTransport,
}

impl Served {
    fn new(rig: &Rig) -> Served {
        use std::sync::{Arc, atomic::AtomicBool};
        use tendon::transport::{self, BridgeOptions, HostBridge, TreeOptions, TreeTransport};
        let session = transport::session::open(&transport::session::SessionOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let host = Arc::new(start(rig, &search_in(&artifacts().plugins)));
        let bridge = HostBridge::start(&session, host, rig, BridgeOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let tree = TreeTransport::new(
            &session,
            &rig.name,
            "Test",
            Arc::new(AtomicBool::new(false)),
            TreeOptions::default(),
        )
        .unwrap();
        Served {
            session,
            bridge: Some(bridge),
            tree,
        }
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        self.tree.finish();
        if let Some(bridge) = self.bridge.take() {
            drop(bridge.close());
        }
        tendon::transport::session::close(&self.session);
    }
}

#[test]
fn a_refusal_by_the_driver_reaches_the_tree_as_a_rejection_of_that_command() {
    let dir = scratch("rejects-transport");
    let rig = rig(
        &dir,
        &faulty(
            "faulty",
            "rejecting-hand",
            "(healthy_reads: 0, misbehave_in: write)",
            "",
        ),
    );
    let served = Served::new(&rig);
    let tree = &served.tree;
    let hand = tree.hand("faulty").unwrap();
    let id = hand
        .move_to(JointTargets {
            positions: vec![0.5],
            velocities: vec![0.5],
            efforts: vec![0.5],
        })
        .unwrap();
    assert!(
        eventually(PATIENCE, || matches!(hand.link().ack(id), Some(Err(_)))),
        "the refusal supersedes the acceptance: {:?}",
        hand.link().ack(id)
    );
    let err = hand.link().ack(id).unwrap().unwrap_err().to_string();
    assert!(
        err.contains("refused the command: the hand is not activated"),
        "{err}"
    );
    assert!(hand.link().check().is_ok(), "the device is not faulted");
    drop(hand);
}

#[test]
fn a_driver_that_panics_while_opening_faults_its_device_and_the_rig_still_starts() {
    let message = fault_leaves_the_host_running(
        "panics-open",
        "panicking-hand",
        "(healthy_reads: 0, misbehave_in: open)",
        "",
        nothing,
    );
    assert_eq!(
        message,
        "driver `panicking-hand` panicked in open: simulated bug: finger index out of range"
    );
}

#[test]
fn a_driver_that_hangs_while_starting_faults_its_device_after_its_start_timeout() {
    // `start` has its own, longer timeout (homing): the read timeout does not apply to it.
    let message = fault_leaves_the_host_running(
        "hangs-start",
        "hanging-hand",
        "(healthy_reads: 0, misbehave_in: start)",
        "watchdog: (call_timeout_s: 0.2, start_timeout_s: 0.8),",
        nothing,
    );
    assert!(
        message.contains("did not return from start within 0.8 s (start_timeout_s)"),
        "{message}"
    );
}

#[test]
fn a_driver_that_faults_on_a_command_faults_its_device() {
    let message = fault_leaves_the_host_running(
        "faults-write",
        "faulting-hand",
        "(healthy_reads: 0, misbehave_in: write)",
        "",
        |host| {
            host.send(
                "faulty",
                DeviceCommand::Hand(HandCommand::Move(JointTargets {
                    positions: vec![0.5],
                    velocities: vec![0.5],
                    efforts: vec![0.5],
                })),
            )
            .unwrap()
        },
    );
    assert_eq!(
        message,
        "driver `faulting-hand` reported a fault in write: encoder fault on finger 2 (simulated)"
    );
}

// ---- Stopping ---------------------------------------------------------------------------

#[test]
fn a_stop_command_halts_the_motion_and_the_device_stays_running() {
    let dir = scratch("stop");
    // A watchdog slow enough not to interfere.
    let rig = rig(&dir, &gripper("gripper", QUIET_WATCHDOG));
    let host = start(&rig, &search_in(&artifacts().plugins));
    host.send("gripper", grip(0.0, 0.01, 10.0)).unwrap();
    assert!(eventually(PATIENCE, || hand_state(&host, "gripper").moving));
    host.send("gripper", DeviceCommand::Hand(HandCommand::Stop))
        .unwrap();
    assert!(eventually(PATIENCE, || !hand_state(&host, "gripper").moving));
    assert_eq!(host.status("gripper"), Some(DeviceStatus::Running));
}

/// A watchdog slow enough not to interfere with a test's own stops.
const QUIET_WATCHDOG: &str = "watchdog: (command_timeout_s: 5.0),";

#[test]
fn halt_all_brings_every_device_to_its_safe_state_until_its_next_command() {
    let dir = scratch("halt-all");
    let rig = rig(
        &dir,
        &format!(
            "{}\n{}",
            gripper("left", QUIET_WATCHDOG),
            gripper("right", QUIET_WATCHDOG)
        ),
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    for device in ["left", "right"] {
        host.send(device, grip(0.0, 0.01, 10.0)).unwrap();
    }
    assert!(eventually(PATIENCE, || {
        hand_state(&host, "left").moving && hand_state(&host, "right").moving
    }));
    host.halt_all("emergency stop");
    for device in ["left", "right"] {
        assert!(eventually(PATIENCE, || {
            host.status(device)
                == Some(DeviceStatus::SafeStopped(
                    "halted: emergency stop".to_string(),
                ))
        }));
        assert!(eventually(PATIENCE, || !hand_state(&host, device).moving));
    }
    host.send("left", grip(0.08, 0.2, 10.0)).unwrap();
    assert!(eventually(PATIENCE, || host.status("left")
        == Some(DeviceStatus::Running)));
    assert!(matches!(
        host.status("right"),
        Some(DeviceStatus::SafeStopped(_))
    ));
}

// ---- Safety envelope --------------------------------------------------------------------

#[test]
fn commands_outside_the_envelope_are_rejected_with_their_reason_and_never_reach_the_driver() {
    let dir = scratch("envelope");
    let rig = rig(&dir, &gripper("gripper", ""));
    let host = start(&rig, &search_in(&artifacts().plugins));
    let rejected = |command| match host.send("gripper", command) {
        Err(Rejected::Envelope { violation, .. }) => violation.to_string(),
        other => panic!("expected an envelope rejection, got {other:?}"),
    };
    assert_eq!(
        rejected(grip(0.0, 0.1, 45.0)),
        "joint `aperture` grip force 45 N exceeds the limit 40 N"
    );
    assert_eq!(
        rejected(grip(0.1, 0.1, 10.0)),
        "joint `aperture` position 0.1 is outside its range [0, 0.08]"
    );
    assert_eq!(
        rejected(grip(0.0, 0.5, 10.0)),
        "joint `aperture` speed 0.5 exceeds its limit 0.2"
    );
    let shown = host
        .send("gripper", grip(0.0, 0.1, 45.0))
        .unwrap_err()
        .to_string();
    assert_eq!(
        shown,
        "device `gripper`: command outside the safety envelope: joint `aperture` grip force 45 N \
         exceeds the limit 40 N"
    );
    let wrong_kind = DeviceCommand::Arm(ArmCommand::Stop);
    assert_eq!(
        host.send("gripper", wrong_kind).unwrap_err().to_string(),
        "device `gripper` is of kind hand and cannot take a command for kind arm"
    );
    assert!(matches!(
        host.send("nobody", DeviceCommand::Hand(HandCommand::Stop)),
        Err(Rejected::UnknownDevice { .. })
    ));
    // None of them moved the jaws.
    let seen = host.latest_state("gripper").unwrap().sequence;
    assert!(eventually(PATIENCE, || host
        .latest_state("gripper")
        .unwrap()
        .sequence
        > seen + 5));
    let state = hand_state(&host, "gripper");
    assert_eq!(state.joints.positions[0], 0.08);
    assert!(!state.moving);
}

#[test]
fn cartesian_commands_outside_the_workspace_box_are_rejected() {
    let dir = scratch("workspace");
    let rig = rig(
        &dir,
        r#"        (
            name: "arm",
            kind: arm,
            plugin: "tendon-plugin-example",
            driver: "sim-arm",
            rate_hz: 100.0,
            config: (joints: 1, tool_start_m: (0.3, 0.0, 0.4)),
            limits: (
                joints: [(name: "joint_1", min: -1.0, max: 1.0, max_speed: 1.0, max_acceleration: 2.0)],
                workspace: (min: (0.0, -0.5, 0.1), max: (0.6, 0.5, 0.8)),
                max_tool_speed_m_s: 0.25,
                max_tool_acceleration_m_s2: 1.0,
                without_kinematics: true,
            ),
        ),"#,
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    let to = |position, speed_m_s| {
        DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: CartesianPose {
                position,
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            speed_m_s,
            acceleration_m_s2: 0.5,
        })
    };
    let message = host
        .send("arm", to([0.3, 0.0, 0.05], 0.1))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("tool target [0.3, 0.0, 0.05] is outside the workspace box"),
        "{message}"
    );
    let message = host
        .send("arm", to([0.3, 0.0, 0.5], 0.5))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("tool speed 0.5 m/s exceeds the limit 0.25 m/s"),
        "{message}"
    );
    assert_eq!(host.send("arm", to([0.3, 0.0, 0.5], 0.2)), Ok(()));
}

#[test]
fn the_envelope_is_the_rigs_limits_within_the_drivers_own() {
    let dir = scratch("envelope-within");
    // The rig allows 0.2 m of aperture and 60 N; the gripper itself opens 0.08 m (its
    // config) and describes its own force limit.
    let wide = gripper("gripper", "").replace(
        "joints: [(name: \"aperture\", min: 0.0, max: 0.08, max_speed: 0.2)],\n                max_grip_force_n: 40.0,",
        "joints: [(name: \"aperture\", min: 0.0, max: 0.2, max_speed: 0.2)],\n                max_grip_force_n: 60.0,",
    );
    assert!(
        wide.contains("max: 0.2"),
        "the helper's limits changed: {wide}"
    );
    let host = start(&rig(&dir, &wide), &search_in(&artifacts().plugins));
    assert!(eventually(PATIENCE, || host.status("gripper")
        == Some(DeviceStatus::Running)));
    match host.send("gripper", grip(0.15, 0.1, 10.0)) {
        Err(Rejected::Envelope { violation, .. }) => {
            assert!(
                violation.0.contains("outside its range [0, 0.08]"),
                "{violation}"
            )
        }
        other => panic!("a target beyond the gripper's own travel was not refused: {other:?}"),
    }
    assert_eq!(host.send("gripper", grip(0.06, 0.1, 10.0)), Ok(()));
}

#[test]
fn a_rig_naming_joints_its_driver_does_not_have_faults_the_device() {
    let dir = scratch("envelope-names");
    let misnamed = gripper("gripper", "").replace("(name: \"aperture\"", "(name: \"width\"");
    let host = start(&rig(&dir, &misnamed), &search_in(&artifacts().plugins));
    assert!(eventually(PATIENCE, || matches!(
        host.status("gripper"),
        Some(DeviceStatus::Faulted(_))
    )));
    let Some(DeviceStatus::Faulted(message)) = host.status("gripper") else {
        unreachable!()
    };
    assert!(
        message.contains(
            r#"the rig's limits name the joints ["width"], the driver describes ["aperture"]"#
        ),
        "{message}"
    );
}

// ---- Watchdog ---------------------------------------------------------------------------

#[test]
fn the_watchdog_stops_a_moving_device_within_its_configured_time_when_commands_stop() {
    let dir = scratch("watchdog");
    let timeout_s = 0.3;
    let rig = rig(
        &dir,
        &gripper(
            "gripper",
            &format!("watchdog: (command_timeout_s: {timeout_s}),"),
        ),
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    // A slow close: 0.05 m at 0.01 m/s would take 5 s, far longer than the timeout.
    let sent = Instant::now();
    host.send("gripper", grip(0.0, 0.01, 10.0)).unwrap();
    assert!(eventually(PATIENCE, || matches!(
        host.status("gripper"),
        Some(DeviceStatus::SafeStopped(_))
    )));
    let stopped_after = sent.elapsed().as_secs_f64();
    // Within the configured time, plus one device period and generous scheduling slack.
    let period_s = 1.0 / rig.devices()[0].rate_hz;
    let slack_s = 1.0;
    assert!(
        stopped_after >= timeout_s && stopped_after <= timeout_s + period_s + slack_s,
        "stopped after {stopped_after} s; command_timeout_s is {timeout_s}"
    );
    let Some(DeviceStatus::SafeStopped(reason)) = host.status("gripper") else {
        unreachable!()
    };
    assert!(reason.starts_with("watchdog: no command for"), "{reason}");
    // Stopped where it was, partway, and no longer moving.
    assert!(eventually(PATIENCE, || !hand_state(&host, "gripper").moving));
    let held = hand_state(&host, "gripper").joints.positions[0];
    assert!(held > 0.03 && held < 0.08, "{held}");
    // A new command resumes the device.
    host.send("gripper", grip(0.08, 0.2, 10.0)).unwrap();
    assert!(eventually(PATIENCE, || host.status("gripper")
        == Some(DeviceStatus::Running)));
}

/// A rig of one `slipping-hand` (its `config`) with a 0.3 s command timeout, started; the
/// scratch directory lives as long as the host is used.
fn slipping_hand(test: &str, config: &str) -> (DriverHost, Scratch) {
    let dir = scratch(test);
    let hand = faulty(
        "hand",
        "slipping-hand",
        config,
        "watchdog: (command_timeout_s: 0.3),",
    );
    let host = start(&rig(&dir, &hand), &search_in(&artifacts().plugins));
    (host, dir)
}

#[test]
fn a_hand_at_rest_on_contact_holds_its_grasp_but_moving_after_a_stop_is_stopped() {
    // At 200 Hz after each command: moves 0.05 s, rests on contact 0.2 s, then its finger
    // moves on by itself for 1 s (the object slipped), past the 0.3 s timeout.
    let (host, _dir) = slipping_hand(
        "watchdog-hold",
        "(move_reads: 10, rest_reads: 40, slip_reads: 200)",
    );
    host.send("hand", grip(1.0, 1.0, 1.0)).unwrap();
    assert!(eventually(PATIENCE, || hand_state(&host, "hand").moving));
    assert!(eventually(PATIENCE, || !hand_state(&host, "hand").moving));
    assert!(
        eventually(PATIENCE, || hand_state(&host, "hand").moving),
        "the slip"
    );
    // The command came to rest, so the slip is the grasp holding: left alone.
    std::thread::sleep(Duration::from_millis(600));
    assert!(hand_state(&host, "hand").moving, "still slipping");
    assert_eq!(host.status("hand"), Some(DeviceStatus::Running));
    assert!(host.watchdog_stops("hand").is_empty());
    // After a stop nothing is held: the same motion is one nobody commanded.
    host.send("hand", DeviceCommand::Hand(HandCommand::Stop))
        .unwrap();
    assert!(eventually(PATIENCE, || matches!(
        host.status("hand"),
        Some(DeviceStatus::SafeStopped(_))
    )));
    let stops = host.watchdog_stops("hand");
    assert_eq!(stops.len(), 1, "{stops:?}");
    assert!(
        stops[0].starts_with("watchdog: no command for"),
        "{stops:?}"
    );
}

#[test]
fn a_hand_reporting_its_motion_late_is_still_watched_while_its_command_moves_it() {
    // The first three readings after the command still show rest; then the finger moves for
    // 1 s with nobody commanding it again.
    let (host, _dir) = slipping_hand(
        "watchdog-late",
        "(late_reads: 3, move_reads: 200, rest_reads: 0, slip_reads: 0)",
    );
    host.send("hand", grip(1.0, 1.0, 1.0)).unwrap();
    assert!(eventually(PATIENCE, || matches!(
        host.status("hand"),
        Some(DeviceStatus::SafeStopped(_))
    )));
    assert_eq!(host.watchdog_stops("hand").len(), 1);
}

#[test]
fn a_hand_that_moves_with_no_command_in_force_is_stopped() {
    let (host, _dir) = slipping_hand(
        "watchdog-uncommanded",
        "(move_reads: 200, rest_reads: 0, slip_reads: 0)",
    );
    // A stop starts the fixture's script (it ignores its stop): motion nobody commanded.
    host.send("hand", DeviceCommand::Hand(HandCommand::Stop))
        .unwrap();
    assert!(eventually(PATIENCE, || !host
        .watchdog_stops("hand")
        .is_empty()));
}

#[test]
fn the_watchdog_leaves_a_device_alone_while_commands_keep_coming() {
    let dir = scratch("watchdog-fed");
    let rig = rig(
        &dir,
        &gripper("gripper", "watchdog: (command_timeout_s: 0.5),"),
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    let until = Instant::now() + Duration::from_millis(1500);
    while Instant::now() < until {
        host.send("gripper", grip(0.0, 0.005, 10.0)).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(host.status("gripper"), Some(DeviceStatus::Running));
    assert!(hand_state(&host, "gripper").moving);
}

// ---- Samples, not latest values ---------------------------------------------------------

/// A streaming-ft device entry (the example plugin's simulated 7 kHz F/T).
fn streaming_ft(config: &str, extra: &str) -> String {
    format!(
        r#"        (
            name: "ft",
            kind: wrench,
            plugin: "tendon-plugin-example",
            driver: "streaming-ft",
            rate_hz: 1000.0,
            config: {config},
            {extra}
        ),"#
    )
}

/// Takes the device's samples as a consumer does, every `every`, until `enough` have come.
fn consume(
    host: &DriverHost,
    device: &str,
    every: Duration,
    enough: usize,
) -> (Vec<StateSample>, u64) {
    let (mut samples, mut missed) = (Vec::new(), 0);
    let deadline = Instant::now() + PATIENCE;
    while samples.len() < enough && Instant::now() < deadline {
        std::thread::sleep(every);
        let after = samples.last().map_or(0, |s: &StateSample| s.sequence);
        let taken = host.samples_since(device, after).unwrap();
        missed += taken.missed;
        samples.extend(taken.samples);
    }
    (samples, missed)
}

#[test]
fn every_sample_of_a_7_khz_sensor_read_at_1_khz_reaches_the_host_in_order() {
    let dir = scratch("stream-7khz");
    // A receive buffer of 10 s: this test is about the host, not about the simulated link.
    let rig = rig(
        &dir,
        &streaming_ft("(sample_hz: 7000.0, buffer: 70000)", ""),
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    assert_eq!(
        host.queue_depth("ft"),
        Some(7000),
        "one second of the device's samples"
    );
    let (samples, missed) = consume(&host, "ft", Duration::from_millis(20), 3500);
    assert_eq!(missed, 0);
    assert!(samples.len() >= 3500, "only {} samples", samples.len());
    let mut batches = 0;
    for (i, sample) in samples.iter().enumerate() {
        let n = i as u64 + 1;
        assert_eq!((sample.sequence, sample.device_sequence), (n, n));
        let DeviceState::Wrench(w) = &sample.state else {
            panic!("a wrench sample")
        };
        assert_eq!(
            w.force[0],
            n as f64 * 1e-3,
            "sample {n} is the device's sample {n}"
        );
        // Dated by the device's clock, one sample period apart (as the driver computes it).
        assert_eq!(
            sample.device_time_ns,
            (n as f64 * (1.0 / 7000.0) * 1e9) as u64
        );
        if i > 0 && samples[i - 1].received != sample.received {
            batches += 1;
        }
    }
    // Read at 1 kHz, sampled at 7 kHz: the samples came in batches, several per read.
    assert!(
        batches < samples.len() / 2,
        "{batches} reads for {} samples",
        samples.len()
    );
    assert_eq!(host.device_lost("ft"), Some(0));
}

#[test]
fn samples_lost_before_the_host_and_those_a_slow_consumer_misses_are_counted() {
    let dir = scratch("stream-lossy");
    let mut host = start(
        &rig(
            &dir,
            &streaming_ft(
                "(sample_hz: 7000.0, lose_every: 10, buffer: 70000)",
                "queue_depth: 50,",
            ),
        ),
        &search_in(&artifacts().plugins),
    );
    assert_eq!(host.queue_depth("ft"), Some(50), "the rig's depth");
    assert!(eventually(PATIENCE, || {
        host.latest_state("ft").is_some_and(|s| s.sequence > 500)
    }));
    host.stop_all();
    let newest = host.latest_state("ft").unwrap();
    // A consumer that comes back only now gets the 50 newest and is told of the rest.
    let taken = host.samples_since("ft", 0).unwrap();
    assert_eq!(taken.samples.len(), 50);
    assert_eq!(taken.missed, newest.sequence - 50);
    assert_eq!(taken.samples.last().unwrap().sequence, newest.sequence);
    // Every tenth sample never reached the driver: the host counted each jump.
    assert_eq!(host.device_lost("ft"), Some(newest.device_sequence / 10));
    assert_eq!(
        newest.sequence,
        newest.device_sequence - newest.device_sequence / 10,
        "the host numbers what it received, without gaps"
    );
}

#[test]
fn a_leafs_stream_sees_every_sample_of_a_7_khz_sensor_through_the_transport() {
    use tendon::transport::DeviceError;
    let dir = scratch("stream-transport");
    let rig = rig(
        &dir,
        &streaming_ft("(sample_hz: 7000.0, buffer: 70000)", ""),
    );
    let served = Served::new(&rig);
    let tree = &served.tree;
    let ft = tree.wrench("ft").unwrap();
    assert_eq!(
        ft.link().queue_depth(),
        7000,
        "the host's depth, stated in its info"
    );
    // Two readers of one device, each with its own stream: neither takes the other's samples.
    let (mut first, mut second) = (ft.stream(), ft.stream());
    let (mut got, mut other, mut missed, mut stale) = (Vec::new(), 0, 0, 0);
    let deadline = Instant::now() + PATIENCE;
    while got.len() < 3500 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
        match first.next_batch() {
            Ok(batch) => {
                missed += batch.missed;
                got.extend(batch.samples);
            }
            // A stalled machine: the newest sample is too old to use; nothing is lost.
            Err(DeviceError::Stale { .. } | DeviceError::NoData { .. }) => stale += 1,
            Err(e) => panic!("{e}"),
        }
        if let Ok(batch) = second.next_batch() {
            other += batch.samples.len() as u64 + batch.missed;
        }
    }
    assert_eq!(missed, 0, "{stale} reads were refused as stale");
    assert!(got.len() >= 3500, "only {} samples", got.len());
    let start = got[0].device_sequence;
    for (i, sample) in got.iter().enumerate() {
        assert_eq!(
            sample.device_sequence,
            start + i as u64,
            "every sample, in order"
        );
        assert_eq!(
            sample.sequence, sample.device_sequence,
            "none lost before the host"
        );
        assert_eq!(sample.value.force[0], sample.device_sequence as f64 * 1e-3);
    }
    assert!(
        other >= got.len() as u64 - 7 * 20,
        "the second reader saw them too: {other}"
    );
    drop(ft);
}

#[test]
fn a_tare_zeroes_the_sensor_from_the_reading_its_ack_names_and_a_calibration_it_lacks_is_refused() {
    use tendon::transport::DeviceError;
    let dir = scratch("tare");
    let rig = rig(
        &dir,
        &streaming_ft("(sample_hz: 2000.0, buffer: 20000)", ""),
    );
    let served = Served::new(&rig);
    let tree = &served.tree;
    let ft = tree.wrench("ft").unwrap();
    assert!(eventually(PATIENCE, || ft
        .reading()
        .is_ok_and(|s| s.device_sequence > 100)));
    let mut stream = ft.stream();
    let id = ft.tare().unwrap();
    assert!(eventually(PATIENCE, || ft.link().ack(id).is_some()));
    let from = ft.link().ack(id).unwrap().unwrap();
    let mut samples = Vec::new();
    assert!(eventually(PATIENCE, || {
        if let Ok(batch) = stream.next_batch() {
            samples.extend(batch.samples);
        }
        samples.last().is_some_and(|s| s.sequence > from + 50)
    }));
    // Before the ack's reading: absolute. From it on: relative to one zero, an earlier sample.
    let mut zero = None;
    for s in &samples {
        let mn = (s.value.force[0] * 1e3).round() as i64;
        if s.sequence < from {
            assert_eq!(
                mn, s.device_sequence as i64,
                "untared before the ack's reading"
            );
        } else {
            let bias = s.device_sequence as i64 - mn;
            assert_eq!(
                *zero.get_or_insert(bias),
                bias,
                "one zero for every later sample"
            );
            assert!(bias > 100 && bias < s.device_sequence as i64, "{bias}");
        }
    }
    assert!(
        zero.is_some(),
        "samples from the ack's reading on were seen"
    );
    // A calibration the device lacks: refused by the driver, and the device stays healthy.
    let id = ft.select_calibration(3).unwrap();
    assert!(eventually(PATIENCE, || matches!(
        ft.link().ack(id),
        Some(Err(_))
    )));
    let err = ft.link().ack(id).unwrap().unwrap_err().to_string();
    assert!(
        err.contains("streaming-ft has one calibration (0), not 3"),
        "{err}"
    );
    assert!(ft.link().check().is_ok());
    // A sensor takes no arm command: refused before it leaves the tree.
    assert!(matches!(
        ft.link().send(DeviceCommand::Arm(ArmCommand::Stop)),
        Err(DeviceError::WrongCommand { .. })
    ));
    drop(ft);
}

// ---- Faults a device can be reset from ---------------------------------------------------

#[test]
fn a_device_fault_holds_the_device_taking_only_stop_and_reset_until_a_reset_clears_it() {
    let dir = scratch("device-fault");
    let rig = rig(
        &dir,
        &faulty("hand", "tripping-hand", "(trip_after: 3, code: 7)", ""),
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    assert!(eventually(PATIENCE, || host.status("hand")
        == Some(DeviceStatus::Running)));
    // A healthy device has nothing to reset: refused before its driver sees it.
    let nothing = host.send("hand", DeviceCommand::ResetFault).unwrap_err();
    assert_eq!(
        nothing.to_string(),
        "device `hand` reports no fault to reset"
    );
    let close = || {
        DeviceCommand::Hand(HandCommand::Move(JointTargets {
            positions: vec![0.5],
            velocities: vec![0.5],
            efforts: vec![0.5],
        }))
    };
    host.send("hand", close()).unwrap();
    assert!(eventually(PATIENCE, || matches!(
        host.status("hand"),
        Some(DeviceStatus::DeviceFault { code: Some(7), .. })
    )));
    // Held: a move is refused with the device's code and what it takes...
    let refused = host.send("hand", close()).unwrap_err().to_string();
    assert!(
        refused.contains("reports a fault (code 7): protective stop")
            && refused.contains("takes only Stop and ResetFault"),
        "{refused}"
    );
    // ...a stop is taken, and the device is still read (it is not the driver that failed).
    host.send("hand", DeviceCommand::Hand(HandCommand::Stop))
        .unwrap();
    // A reset clears it, and the device takes moves again.
    host.send("hand", DeviceCommand::ResetFault).unwrap();
    assert!(eventually(PATIENCE, || host.status("hand")
        == Some(DeviceStatus::Running)));
    let seen = host.latest_state("hand").unwrap().sequence;
    assert!(eventually(PATIENCE, || host
        .latest_state("hand")
        .unwrap()
        .sequence
        > seen + 1));
    host.send("hand", close()).unwrap();
    // It trips again on the next command: the fault is the device's, each time.
    assert!(eventually(PATIENCE, || matches!(
        host.status("hand"),
        Some(DeviceStatus::DeviceFault { .. })
    )));
}

#[test]
fn a_gripper_that_needs_activation_moves_only_once_activated_and_reports_what_it_holds() {
    let dir = scratch("activation");
    let rig = rig(&dir, &gripper_with("gripper", "needs_activation: true"));
    let host = start(&rig, &search_in(&artifacts().plugins));
    assert!(host.description("gripper").unwrap().needs_activation);
    assert!(eventually(PATIENCE, || host
        .latest_state("gripper")
        .is_some()));
    assert!(!hand_state(&host, "gripper").activated);
    let (tx, rx) = std::sync::mpsc::channel();
    host.send_then(
        "gripper",
        grip(0.0, 0.1, 30.0),
        Some(Box::new(move |reason| {
            let _ = tx.send(reason);
        })),
    )
    .unwrap();
    let reason = rx.recv_timeout(PATIENCE).expect("the refusal is reported");
    assert!(reason.contains("not activated"), "{reason}");
    assert_eq!(host.status("gripper"), Some(DeviceStatus::Running));
    // A grasp mode the hand does not describe never reaches the driver.
    let err = host
        .send(
            "gripper",
            DeviceCommand::Hand(HandCommand::SetMode(tendon_plugin_api::GraspMode::Pinch)),
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("Pinch is not one the hand describes"), "{err}");
    host.send("gripper", DeviceCommand::Hand(HandCommand::Activate))
        .unwrap();
    assert!(
        eventually(PATIENCE, || hand_state(&host, "gripper").activated),
        "{:?}",
        hand_state(&host, "gripper")
    );
    host.send("gripper", grip(0.0, 0.1, 30.0)).unwrap();
    assert!(
        eventually(PATIENCE, || {
            hand_state(&host, "gripper").contact
                == [tendon_plugin_api::FingerContact::StoppedClosing; 2]
        }),
        "{:?}",
        hand_state(&host, "gripper")
    );
}

/// An arm and the gripper on its tool port, both on the connection `connection`.
fn arm_and_tool_port_gripper(dir: &Path, arm_link: &str, gripper_link: &str) -> Rig {
    let arm = format!(
        r#"        (
            name: "arm",
            kind: arm,
            plugin: "tendon-plugin-example",
            driver: "sim-arm",
            rate_hz: 250.0,
            config: (joints: 1, tool_start_m: (0.3, 0.0, 0.4), connection: {arm_link}),
            limits: (
                joints: [(name: "joint_1", min: -1.0, max: 1.0, max_speed: 2.0, max_acceleration: 4.0)],
                without_kinematics: true,
            ),
        ),"#
    );
    let gripper = gripper_with("gripper", &format!("connection: {gripper_link}"));
    rig(dir, &format!("{arm}\n{gripper}"))
}

fn faulted(host: &DriverHost, device: &str) -> Option<String> {
    match host.status(device) {
        Some(DeviceStatus::Faulted(message)) => Some(message),
        _ => None,
    }
}

#[test]
fn devices_on_one_connection_share_it_and_all_fault_when_it_is_lost() {
    let dir = scratch("shared-connection");
    let link = r#"(name: "ur-1", lost_after_transfers: Some(400))"#;
    let rig = arm_and_tool_port_gripper(&dir, link, link);
    let host = start(&rig, &search_in(&artifacts().plugins));
    // Both run over the one connection, and each takes its commands.
    assert!(eventually(PATIENCE, || {
        host.latest_state("arm").is_some() && host.latest_state("gripper").is_some()
    }));
    host.send("gripper", grip(0.0, 0.1, 20.0)).unwrap();
    // Together they use up its 400 transfers (about 0.9 s at 250 + 200 Hz), then both
    // lose it: the same connection, not one each.
    assert!(
        eventually(PATIENCE, || faulted(&host, "arm").is_some()
            && faulted(&host, "gripper").is_some()),
        "{:?} / {:?}",
        host.status("arm"),
        host.status("gripper")
    );
    for device in ["arm", "gripper"] {
        let message = faulted(&host, device).unwrap();
        assert!(
            message.contains("connection `ur-1` lost (after 400 transfers)"),
            "{device}: {message}"
        );
    }
    let cycles = |d: &str| host.latest_state(d).map_or(0, |s| s.sequence);
    // Had each device its own connection, each would have read 400 times before losing it.
    assert!(
        cycles("arm") + cycles("gripper") <= 400,
        "arm {} + gripper {} reads",
        cycles("arm"),
        cycles("gripper")
    );
}

#[test]
fn devices_that_describe_one_connection_differently_are_refused_by_name() {
    let dir = scratch("shared-connection-mismatch");
    let rig = arm_and_tool_port_gripper(
        &dir,
        r#"(name: "ur-1")"#,
        r#"(name: "ur-1", lost_after_transfers: Some(5))"#,
    );
    let host = start(&rig, &search_in(&artifacts().plugins));
    assert!(eventually(PATIENCE, || {
        faulted(&host, "arm").is_some() || faulted(&host, "gripper").is_some()
    }));
    // Whichever opened second is refused, and says why; the other runs.
    let (refused, other) = match faulted(&host, "arm") {
        Some(message) => (message, "gripper"),
        None => (faulted(&host, "gripper").unwrap(), "arm"),
    };
    assert!(
        refused.contains("connection `ur-1` is open with")
            && refused.contains("every device on one connection must describe it alike"),
        "{refused}"
    );
    assert_eq!(host.status(other), Some(DeviceStatus::Running));
}
