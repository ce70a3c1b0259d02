//! The simulated world as a plugin, end to end: the `tendon-sim-plugin` cdylib built by this
//! workspace (see `tendon::host::WorkspaceBuild`), really `dlopen`ed by the driver host with
//! each shipped sim rig, and stepped in lock-step through its simulation interface.
//!
//! The plugin's simulated worlds are process-wide (one per world file and seed, shared by the
//! devices that name it), so these tests take turns: each holds [`serial`]'s lock. The shipped
//! rigs name their world files relative to the repository root, so each test runs from there.
//! No timing assertions: lock-step runs are compared step for step.

use std::{
    path::{Path, PathBuf},
    sync::{Mutex, MutexGuard, OnceLock},
    time::Duration,
};

use serde_json::Value;
use tendon::host::{
    DeviceStatus, DriverHost, PluginSearch, PluginSimulation, Rig, SimulationError, SimulationMix,
    WorkspaceBuild, load_plugin,
};
use tendon_plugin_api::{
    ArmCommand, DeviceCommand, DeviceState, HandCommand, JointTargets, TrajectoryPoint,
};

const DT: Duration = Duration::from_millis(2);

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// One test at a time, from the repository root.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    let guard = LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    std::env::set_current_dir(repo_root()).unwrap();
    guard
}

/// Where the workspace's plugins are, after building the sim plugin and its test fixture once.
fn plugin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let build = WorkspaceBuild::detect()
            .expect("these tests run under cargo, from the workspace, in a cargo target dir");
        build
            .build(&["tendon-sim-plugin", "tendon-plugin-example"], false)
            .unwrap_or_else(|e| panic!("{e}"));
        build
            .build(&["tendon-sim-plugin"], true)
            .unwrap_or_else(|e| panic!("{e}"));
        build.output_dir()
    })
}

fn load_rig(path: &Path) -> Rig {
    Rig::load(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Starts a rig with the standard search (which builds the workspace plugins it names).
fn start(rig: &Rig) -> DriverHost {
    plugin_dir();
    DriverHost::start(rig, &PluginSearch::for_rig(rig, &[])).unwrap_or_else(|e| panic!("{e}"))
}

fn simulation(host: &DriverHost) -> std::sync::Arc<PluginSimulation> {
    host.simulation()
        .unwrap_or_else(|e| panic!("{e}"))
        .expect("a rig of sim devices has a simulation")
}

fn truth(sim: &PluginSimulation) -> Value {
    let text = sim.truth().unwrap_or_else(|e| panic!("{e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("truth is not JSON ({e}): {text}"))
}

fn shipped_rig(name: &str) -> PathBuf {
    repo_root().join("trees/rigs").join(name)
}

const SIM_RIGS: [&str; 3] = [
    "sim_barrett_wam.ron",
    "sim_ur5_robotiq.ron",
    "sim_baxter_reflex.ron",
];

#[test]
fn every_sim_rig_starts_through_the_plugin_and_its_world_rests_until_stepped() {
    let _serial = serial();
    for file in SIM_RIGS {
        let rig = load_rig(&shipped_rig(file));
        let host = start(&rig);
        for (device, _) in host.devices() {
            assert_eq!(
                host.status(device),
                Some(DeviceStatus::Running),
                "{file}: device `{device}`"
            );
        }
        let sim = simulation(&host);
        assert_eq!(sim.plugin().name, "tendon-sim-plugin");
        assert_eq!(sim.reset(None, 7).unwrap(), 0);
        for expected in 1..=100 {
            assert_eq!(sim.step(DT).unwrap(), expected);
        }
        let t = truth(&sim);
        assert_eq!(t["steps"], 100, "{file}");
        assert!((t["time"].as_f64().unwrap() - 0.2).abs() < 1e-12, "{file}");
        let objects = t["objects"].as_array().unwrap();
        assert!(!objects.is_empty(), "{file}");
        for object in objects {
            // Nothing touched them: every object still rests where it was placed.
            assert_eq!(object["motion"], "Resting", "{file}: {object}");
            assert!(object["height_above_rest"].as_f64().unwrap().abs() < 1e-9);
            assert_eq!(object["lifted"], false);
        }
        assert_eq!(t["contacts"].as_array().unwrap().len(), 0, "{file}");
        sim.await_fresh_readings().unwrap();
        let Some(DeviceState::Arm(arm)) = host.latest_state("arm").map(|s| s.state) else {
            panic!("{file}: no arm state")
        };
        assert!(!arm.moving, "{file}");
    }
}

/// A lock-step run reads each device once per step, however long the caller takes between
/// steps and whether or not a command waits to be delivered: a consumer of every sample (the
/// pre-touch belief filter) then sees the same readings on a loaded machine as on a quiet one.
/// (The device threads used to reread the unchanged world every 20 ms between steps, and the
/// delivery of a command read it once more.)
#[test]
fn a_lock_step_device_is_read_once_per_step_however_slow_the_steps() {
    let _serial = serial();
    let rig = load_rig(&shipped_rig("sim_barrett_wam.ron"));
    let host = start(&rig);
    let sim = simulation(&host);
    sim.reset(None, 11).unwrap();
    sim.await_fresh_readings().unwrap();
    let before = host.latest_state("hand").unwrap();
    for step in 0..6 {
        if step % 2 == 0 {
            host.send("hand", close_bh8()).unwrap();
        }
        // Longer than the old 20 ms idle period, far shorter than a world nobody steps.
        std::thread::sleep(Duration::from_millis(60));
        sim.step(DT).unwrap();
        sim.await_fresh_readings().unwrap();
    }
    let taken = host.samples_since("hand", before.sequence).unwrap();
    assert_eq!(taken.missed, 0);
    let times: Vec<u64> = taken.samples.iter().map(|s| s.device_time_ns).collect();
    assert_eq!(
        times.len(),
        6,
        "one reading per step, none between: device times {times:?} after {}",
        before.device_time_ns
    );
    for (i, t) in times.iter().enumerate() {
        assert_eq!(
            *t - before.device_time_ns,
            (i as u64 + 1) * DT.as_nanos() as u64,
            "reading {i} shows step {}",
            i + 1
        );
    }
}

/// The BH8's close command: all three fingers to 2 rad at 2 rad/s, the spread at 0.
fn close_bh8() -> DeviceCommand {
    DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![2.0, 2.0, 2.0, 0.0],
        velocities: vec![2.0, 2.0, 2.0, 1.0],
        efforts: vec![10.0, 10.0, 10.0, 0.0],
    }))
}

/// The shipped WAM rig (its watchdog stops a device left moving for 0.5 s without a
/// command — 0.5 s of simulated time on a simulated rig, so a loaded machine cannot trip it).
fn wam_rig() -> Rig {
    load_rig(&shipped_rig("sim_barrett_wam.ron"))
}

/// One lock-step trial on the WAM rig: reset with `seed`, close the hand in free air (the
/// command re-sent every 5 steps, as a tree ticking at 100 Hz would), 300 steps of 2 ms.
/// Returns the truth JSON text at the end.
fn bh8_trial(host: &DriverHost, sim: &PluginSimulation, seed: u64) -> String {
    sim.reset(None, seed).unwrap();
    for step in 0..300 {
        if step % 5 == 0 {
            host.send("hand", close_bh8()).unwrap();
        }
        sim.step(DT).unwrap();
    }
    sim.truth().unwrap()
}

#[test]
fn a_hand_command_sent_between_steps_moves_the_fingers_in_the_simulated_world() {
    let _serial = serial();
    let rig = wam_rig();
    let host = start(&rig);
    let sim = simulation(&host);
    let t: Value = serde_json::from_str(&bh8_trial(&host, &sim, 3)).unwrap();
    assert_eq!(t["steps"], 300);
    let (hand, fingers) = (&t["finger_joints"][0][0], &t["finger_joints"][0][1]);
    assert_eq!(hand, "hand");
    let fingers = fingers.as_array().unwrap();
    assert_eq!(fingers.len(), 3);
    for finger in fingers {
        // Closed in free air: each finger's proximal joint turned well away from open.
        let proximal = finger[0].as_f64().unwrap();
        assert!(proximal > 0.5, "fingers {fingers:?}");
    }
    sim.await_fresh_readings().unwrap();
    let Some(DeviceState::Hand(state)) = host.latest_state("hand").map(|s| s.state) else {
        panic!("no hand state")
    };
    // The command took effect at the first step and the actuators closed at the commanded
    // 2 rad/s ever since: 300 steps × 2 ms × 2 rad/s = 1.2 rad, short of the 2 rad target.
    for actuator in &state.joints.positions[..3] {
        assert!(
            (actuator - 1.2).abs() < 1e-9,
            "{:?}",
            state.joints.positions
        );
    }
}

#[test]
fn runs_with_the_same_seed_are_bit_identical_and_another_seed_differs() {
    let _serial = serial();
    let rig = wam_rig();
    let host = start(&rig);
    let sim = simulation(&host);
    let first = bh8_trial(&host, &sim, 11);
    let again = bh8_trial(&host, &sim, 11);
    let other = bh8_trial(&host, &sim, 12);
    assert_eq!(first, again);
    // Another seed places the objects differently (placement noise).
    assert_ne!(first, other);
    let (a, b): (Value, Value) = (
        serde_json::from_str(&first).unwrap(),
        serde_json::from_str(&other).unwrap(),
    );
    assert_ne!(a["objects"][0]["pose"], b["objects"][0]["pose"]);
    assert_eq!(a["finger_joints"], b["finger_joints"]);
}

#[test]
fn a_bad_world_text_or_step_is_a_clear_error_and_the_world_carries_on() {
    let _serial = serial();
    let rig = load_rig(&shipped_rig("sim_barrett_wam.ron"));
    let host = start(&rig);
    let sim = simulation(&host);
    sim.reset(None, 5).unwrap();
    sim.step(DT).unwrap();

    let error = sim
        .reset(Some("World(name: \"broken\", table: ("), 5)
        .unwrap_err();
    let SimulationError::Refused { plugin, message } = &error else {
        panic!("{error}")
    };
    assert_eq!(plugin, "tendon-sim-plugin");
    assert!(
        message.contains("the world text given to sim/reset"),
        "{message}"
    );

    // A valid world without the rig's devices is refused, naming them.
    let other = std::fs::read_to_string("trees/worlds/household-000.ron")
        .unwrap()
        .replace(
            "(name: \"hand\", model: Bh8)",
            "(name: \"gripper\", model: Bh8)",
        );
    let error = sim.reset(Some(&other), 5).unwrap_err().to_string();
    assert!(error.contains("`hand`"), "{error}");

    let error = sim.step(Duration::ZERO).unwrap_err().to_string();
    assert!(error.contains("step size must be positive"), "{error}");

    // None of it touched the world: it steps on from where it was.
    assert_eq!(sim.step(DT).unwrap(), 2);
    // And a good world text starts a new trial.
    let text = std::fs::read_to_string("trees/worlds/household-000.ron").unwrap();
    assert_eq!(sim.reset(Some(&text), 5).unwrap(), 0);
    assert_eq!(sim.step(DT).unwrap(), 1);
}

#[test]
fn a_panic_inside_the_simulation_is_caught_in_the_plugin_and_reported() {
    let _serial = serial();
    let path = plugin_dir()
        .join("examples")
        .join(libloading::library_filename("panicking_simulation"));
    let plugin = load_plugin(&path).unwrap_or_else(|e| panic!("{e}"));
    let sim = plugin
        .simulation()
        .expect("the fixture exports a simulation");
    assert_eq!(sim.reset(None, 1).unwrap(), 0);
    let error = sim.step(DT).unwrap_err();
    let SimulationError::Panicked { plugin, message } = &error else {
        panic!("{error}")
    };
    assert_eq!(plugin, "panicking-simulation");
    assert!(message.contains("the world fell over"), "{message}");
    let error = sim.truth().unwrap_err().to_string();
    assert!(error.contains("no truth today"), "{error}");
    // The process carries on, and so does the plugin.
    assert_eq!(sim.reset(None, 2).unwrap(), 0);
}

#[test]
fn the_simulation_needs_open_devices_and_a_plugin_of_real_hardware_has_none() {
    let _serial = serial();
    let sim_plugin =
        load_plugin(&plugin_dir().join(libloading::library_filename("tendon_sim_plugin"))).unwrap();
    // Earlier hosts have stopped: their devices closed, so their worlds are gone.
    let error = sim_plugin
        .simulation()
        .unwrap()
        .reset(None, 1)
        .unwrap_err()
        .to_string();
    assert!(error.contains("no simulated device is open"), "{error}");
    let example =
        load_plugin(&plugin_dir().join(libloading::library_filename("tendon_plugin_example")))
            .unwrap();
    assert!(example.simulation().is_none());
}

#[test]
fn a_rig_mixing_simulated_and_real_devices_says_which_are_which() {
    let _serial = serial();
    let dir = std::env::temp_dir().join(format!("tendon-sim-plugin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mixed.ron");
    let world = repo_root().join("trees/worlds/household-000.ron");
    std::fs::write(
        &path,
        format!(
            r#"(
    name: "mixed",
    devices: [
        (name: "ft", kind: wrench, plugin: "tendon-sim-plugin", driver: "sim-ft", rate_hz: 100.0,
         config: (world: "{}", seed: 1, device: "ft")),
        (name: "gripper", kind: hand, plugin: "tendon-plugin-example", driver: "sim-gripper",
         rate_hz: 100.0,
         config: (max_aperture_m: 0.085, max_speed_m_s: 0.15, max_force_n: 60.0),
         limits: (joints: [(name: "aperture", min: 0.0, max: 0.085, max_speed: 0.1)],
                  max_grip_force_n: 40.0)),
    ],
)
"#,
            world.display()
        ),
    )
    .unwrap();
    let rig = load_rig(&path);
    let host = start(&rig);
    let mix = host.simulation().unwrap_err();
    assert!(
        matches!(&mix, SimulationMix::SimulatedAndReal { simulated, real, .. }
            if simulated == &["ft".to_string()]
                && real == &[("gripper".to_string(), "tendon-plugin-example".to_string())]),
        "{mix:?}"
    );
    let message = mix.to_string();
    assert!(
        message.contains("mixes simulated and real devices") && message.contains("`gripper`"),
        "{message}"
    );
    drop(host);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_simulated_devices_watchdog_counts_simulated_time_not_wall_time() {
    let _serial = serial();
    let rig = wam_rig();
    let host = start(&rig);
    let sim = simulation(&host);
    sim.reset(None, 1).unwrap();
    host.send("hand", close_bh8()).unwrap();
    sim.step(DT).unwrap();
    // A second of wall time with no step: the world did not move, nothing to stop.
    std::thread::sleep(Duration::from_secs(1));
    sim.step(DT).unwrap();
    sim.await_fresh_readings().unwrap();
    assert_eq!(host.status("hand"), Some(DeviceStatus::Running));
    // 0.4 s of simulated time without a command while moving: still within 0.5 s.
    for _ in 0..198 {
        sim.step(DT).unwrap();
    }
    sim.await_fresh_readings().unwrap();
    assert_eq!(host.status("hand"), Some(DeviceStatus::Running));
    // Past 0.5 s of simulated time: the watchdog brings the hand to its safe state.
    for _ in 0..60 {
        sim.step(DT).unwrap();
    }
    sim.await_fresh_readings().unwrap();
    match host.status("hand") {
        Some(DeviceStatus::SafeStopped(reason)) => {
            assert!(reason.contains("watchdog"), "{reason}")
        }
        other => panic!("expected the watchdog to stop the hand, got {other:?}"),
    }
}

fn ur5_rig() -> Rig {
    load_rig(&shipped_rig("sim_ur5_robotiq.ron"))
}

fn arm_joints(host: &DriverHost) -> (Vec<f64>, bool) {
    let Some(DeviceState::Arm(arm)) = host.latest_state("arm").map(|s| s.state) else {
        panic!("no arm state")
    };
    (arm.joints.positions, arm.moving)
}

/// Steps the world `steps` × 2 ms and waits for the readings of the last step.
fn run(sim: &PluginSimulation, steps: usize) {
    for _ in 0..steps {
        sim.step(DT).unwrap();
    }
    sim.await_fresh_readings().unwrap();
}

#[test]
fn a_speed_command_and_a_timed_trajectory_move_the_simulated_ur5_as_timed() {
    let _serial = serial();
    let rig = ur5_rig();
    let host = start(&rig);
    let sim = simulation(&host);
    sim.reset(None, 7).unwrap();
    run(&sim, 5);
    let (start, _) = arm_joints(&host);
    // The wrist turns at 0.5 rad/s for 0.4 s (6 rad/s² ramps): 0.2 rad in all, the ramp
    // down making up what the ramp up lost. It runs past the rig's 0.5 s watchdog, which
    // waits out what the command says it lasts.
    let speed = DeviceCommand::Arm(ArmCommand::Speed {
        velocities: vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
        accelerations: vec![6.0; 6],
        duration_s: 0.4,
    });
    host.send("arm", speed).unwrap_or_else(|e| panic!("{e}"));
    run(&sim, 400);
    let (after, moving) = arm_joints(&host);
    assert!(!moving);
    assert!(
        (after[5] - start[5] - 0.2).abs() < 1e-6,
        "{start:?} → {after:?}"
    );
    assert!(
        after[..5]
            .iter()
            .zip(&start)
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
    // Back through a mid point, in 1.2 s: longer than the watchdog's timeout, one command.
    let mut mid = after.clone();
    mid[5] = start[5] + 0.1;
    let mut through = vec![0.0; 6];
    through[5] = -0.1;
    let back = DeviceCommand::Arm(ArmCommand::Trajectory {
        points: vec![
            TrajectoryPoint {
                positions: mid,
                velocities: through,
                time_s: 0.6,
            },
            TrajectoryPoint {
                positions: start.clone(),
                velocities: vec![0.0; 6],
                time_s: 1.2,
            },
        ],
    });
    host.send("arm", back).unwrap_or_else(|e| panic!("{e}"));
    run(&sim, 300);
    let (half_way, moving) = arm_joints(&host);
    assert!(moving, "the trajectory is under way at 0.6 s");
    assert!((half_way[5] - start[5] - 0.1).abs() < 0.01, "{half_way:?}");
    run(&sim, 400);
    let (end, moving) = arm_joints(&host);
    assert!(!moving);
    // Settled on the trajectory's end, within the sim servo's settling band (0.1 mrad,
    // `tendon_sim::arms::SETTLED_POSITION`).
    assert!((end[5] - start[5]).abs() <= 1e-4, "{start:?} → {end:?}");
    assert!(host.watchdog_stops("arm").is_empty());
    // A payload within the UR5's rating is taken; one over it never reaches the driver.
    let payload = |mass_kg| {
        DeviceCommand::Arm(ArmCommand::SetPayload {
            mass_kg,
            centre_of_mass_m: [0.0, 0.0, 0.08],
        })
    };
    host.send("arm", payload(3.1))
        .unwrap_or_else(|e| panic!("{e}"));
    let err = host.send("arm", payload(6.0)).unwrap_err().to_string();
    assert!(err.contains("outside [0, 5] kg"), "{err}");
}
