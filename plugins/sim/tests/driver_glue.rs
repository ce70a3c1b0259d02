//! The simulated devices behind the plugin API's Driver trait, sharing one world.

use tendon_plugin_api::{
    ArmCommand, DeviceCommand, DeviceKind, DeviceState, Driver, HandCommand, JointTargets, Reading,
};
use tendon_sim::driver::{self, SimArm, SimDeviceConfig, SimHand, SimMotion, SimWrench};

fn world_path() -> String {
    format!(
        "{}/../../trees/worlds/household-003.ron",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn config(seed: u64, device: &str) -> SimDeviceConfig {
    SimDeviceConfig {
        world: world_path(),
        seed,
        device: device.into(),
    }
}

/// The one sample a simulated device delivers per read.
fn read_one<D: Driver>(device: &mut D) -> Reading {
    let mut readings = Vec::new();
    device.read(&mut readings).unwrap();
    assert_eq!(
        readings.len(),
        1,
        "a simulated device is sampled once per read"
    );
    readings.pop().unwrap()
}

#[test]
fn devices_share_one_world_and_only_step_moves_it() {
    let seed = 1001;
    let mut arm = SimArm::open(config(seed, "arm")).unwrap();
    let mut hand = SimHand::open(config(seed, "hand")).unwrap();
    let mut ft = SimWrench::open(config(seed, "ft")).unwrap();
    let mut mouse = SimMotion::open(config(seed, "mouse")).unwrap();
    let DeviceState::Arm(a0) = read_one(&mut arm).state else {
        panic!("arm state")
    };
    let goal: Vec<f64> = a0.joints.positions.iter().map(|q| q + 0.1).collect();
    arm.write(&DeviceCommand::Arm(ArmCommand::Joint {
        positions: goal.clone(),
        velocities: vec![],
        accelerations: vec![],
    }))
    .unwrap();
    // Reading does not advance time, and a command takes effect at the next step only.
    let DeviceState::Arm(a1) = read_one(&mut arm).state else {
        panic!()
    };
    assert_eq!(a1, a0);
    let mut t = driver::step(&world_path(), seed, 0.002).unwrap();
    let DeviceState::Arm(a1) = read_one(&mut arm).state else {
        panic!()
    };
    assert!(a1.moving);
    for _ in 1..1000 {
        t = driver::step(&world_path(), seed, 0.002).unwrap();
    }
    assert!((t - 2.0).abs() < 1e-9);
    let DeviceState::Arm(a2) = read_one(&mut arm).state else {
        panic!()
    };
    for (q, g) in a2.joints.positions.iter().zip(&goal) {
        assert!(
            (q - g).abs() <= tendon_sim::arms::SETTLED_POSITION,
            "{q} vs {g}"
        );
    }
    assert!(!a2.moving);
    // Each read is a sample numbered one past the last, dated by the world's clock.
    let sample = read_one(&mut arm);
    assert_eq!(sample.device_sequence, 5);
    assert_eq!(sample.device_time_ns, 2_000_000_000);
    // Hand: ReFlex SF has 3 actuators + the pre-shape.
    let n = hand.describe().joints.len();
    assert_eq!(n, 4);
    hand.write(&DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![1.0, 1.0, 1.0, 0.5],
        velocities: vec![],
        efforts: vec![],
    })))
    .unwrap();
    for _ in 0..500 {
        driver::step(&world_path(), seed, 0.002).unwrap();
    }
    let DeviceState::Hand(h) = read_one(&mut hand).state else {
        panic!()
    };
    assert_eq!(h.joints.positions.len(), 4);
    assert!(
        (h.joints.positions[0] - 1.0).abs() < 1e-9 && (h.joints.positions[3] - 0.5).abs() < 1e-9,
        "{:?} {:?}",
        h.joints,
        driver::truth(&world_path(), seed).unwrap().contacts
    );
    // The F/T reads the hand's weight (ReFlex 0.65 kg) in some direction.
    let DeviceState::Wrench(w) = read_one(&mut ft).state else {
        panic!()
    };
    let f = (w.force[0].powi(2) + w.force[1].powi(2) + w.force[2].powi(2)).sqrt();
    assert!((f - 0.65 * 9.81).abs() < 0.2, "{f}");
    assert!(matches!(read_one(&mut mouse).state, DeviceState::Motion(_)));
    let truth = driver::truth(&world_path(), seed).unwrap();
    assert!((truth.time - 3.0).abs() < 1e-9);
    driver::end_session(&world_path(), seed).unwrap();
}

#[test]
fn bad_configs_and_commands_are_errors_not_panics() {
    let seed = 1002;
    let e = SimArm::open(config(seed, "no_such_arm")).err().unwrap();
    assert!(e.message.contains("no_such_arm"), "{e}");
    let e = SimHand::open(SimDeviceConfig {
        world: "nowhere.ron".into(),
        seed,
        device: "hand".into(),
    })
    .err()
    .unwrap();
    assert!(e.message.contains("nowhere.ron"), "{e}");
    let mut ft = SimWrench::open(config(seed, "ft")).unwrap();
    assert!(ft.write(&DeviceCommand::Arm(ArmCommand::Stop)).is_err());
    let mut hand = SimHand::open(config(seed, "hand")).unwrap();
    let short = JointTargets {
        positions: vec![1.0],
        velocities: vec![],
        efforts: vec![],
    };
    assert!(
        hand.write(&DeviceCommand::Hand(HandCommand::Move(short)))
            .is_err()
    );
    let mut arm = SimArm::open(config(seed, "arm")).unwrap();
    let out_of_range = vec![0.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0];
    let e = arm
        .write(&DeviceCommand::Arm(ArmCommand::Joint {
            positions: out_of_range,
            velocities: vec![],
            accelerations: vec![],
        }))
        .unwrap_err();
    assert!(e.message.contains("outside its range"), "{e}");
    assert_eq!(SimArm::KIND, DeviceKind::Arm);
    assert!(driver::step(&world_path(), seed, -1.0).is_err());
    driver::end_session(&world_path(), seed).unwrap();
}

/// Runs a short scripted trial with the devices' writes and reads in the given order between
/// steps; returns the final ground truth.
fn scripted_run(seed: u64, arm_first: bool) -> tendon_sim::truth::Truth {
    let mut arm = SimArm::open(config(seed, "arm")).unwrap();
    let mut hand = SimHand::open(config(seed, "hand")).unwrap();
    let DeviceState::Arm(a0) = read_one(&mut arm).state else {
        panic!("arm state")
    };
    let goal: Vec<f64> = a0.joints.positions.iter().map(|q| q + 0.05).collect();
    let arm_cmd = DeviceCommand::Arm(ArmCommand::Joint {
        positions: goal,
        velocities: vec![],
        accelerations: vec![],
    });
    let hand_cmd = DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![0.8, 0.8, 0.8, 0.3],
        velocities: vec![],
        efforts: vec![],
    }));
    for i in 0..300 {
        if i == 10 {
            if arm_first {
                arm.write(&arm_cmd).unwrap();
                let _ = read_one(&mut hand).state;
                hand.write(&hand_cmd).unwrap();
            } else {
                hand.write(&hand_cmd).unwrap();
                let _ = read_one(&mut arm).state;
                arm.write(&arm_cmd).unwrap();
            }
        }
        let _ = (read_one(&mut arm).state, read_one(&mut hand).state);
        driver::step(&world_path(), seed, 0.002).unwrap();
    }
    let truth = driver::truth(&world_path(), seed).unwrap();
    driver::end_session(&world_path(), seed).unwrap();
    truth
}

#[test]
fn the_order_of_device_reads_and_writes_between_steps_does_not_change_a_run() {
    let a = scripted_run(1003, true);
    let b = scripted_run(1004, false);
    let c = scripted_run(1003, false);
    // Same seed, other interleaving: bit-identical truth.
    assert_eq!(format!("{a:?}"), format!("{c:?}"));
    assert!(a.steps == 300 && b.steps == 300);
}

#[test]
fn reads_between_steps_see_the_world_as_of_the_last_step() {
    let seed = 1005;
    let mut arm = SimArm::open(config(seed, "arm")).unwrap();
    let mut hand = SimHand::open(config(seed, "hand")).unwrap();
    driver::step(&world_path(), seed, 0.002).unwrap();
    let before = (read_one(&mut arm).state, read_one(&mut hand).state);
    arm.write(&DeviceCommand::Arm(ArmCommand::Stop)).unwrap();
    hand.write(&DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![1.0, 1.0, 1.0, 0.5],
        velocities: vec![],
        efforts: vec![],
    })))
    .unwrap();
    assert_eq!(
        (read_one(&mut arm).state, read_one(&mut hand).state),
        before
    );
    driver::step(&world_path(), seed, 0.002).unwrap();
    let DeviceState::Hand(h) = read_one(&mut hand).state else {
        panic!()
    };
    assert!(h.moving, "the hand's move started at the step");
    driver::end_session(&world_path(), seed).unwrap();
}

/// How far the open hand `device` of `world` reaches out of its palm (palm z), by its
/// described open envelope.
fn described_reach(world: &str, seed: u64, device: &str) -> f64 {
    let path = format!("{}/../../trees/worlds/{world}", env!("CARGO_MANIFEST_DIR"));
    let hand = SimHand::open(SimDeviceConfig {
        world: path.clone(),
        seed,
        device: device.into(),
    })
    .unwrap();
    let envelope = hand.describe().open_envelope;
    drop(hand);
    driver::end_session(&path, seed).ok();
    assert!(
        !envelope.is_empty(),
        "{world}: the hand describes its open shape"
    );
    envelope
        .iter()
        .map(|s| s.centre[2] + s.radius_m)
        .fold(f64::MIN, f64::max)
}

#[test]
fn every_hand_describes_its_open_shape_and_long_fingers_reach_further() {
    let robotiq = described_reach("ycb-varied-004.ron", 1003, "hand");
    let bh8 = described_reach("household-000.ron", 1004, "hand");
    let reflex = described_reach("household-003.ron", 1005, "hand");
    // A Robotiq 3F's open fingers reach well past the 10 cm standoff a BH8 tree uses over a
    // table; the open BH8's fingertips reach less far out of its palm.
    assert!(robotiq > 0.11, "Robotiq 3F reach {robotiq}");
    assert!(bh8 < robotiq, "BH8 reach {bh8} vs Robotiq {robotiq}");
    assert!(reflex > 0.05, "ReFlex SF reach {reflex}");
    eprintln!(
        "open reach out of the palm: Robotiq 3F {robotiq:.3} m, BH8 {bh8:.3} m, ReFlex SF {reflex:.3} m"
    );
}

#[test]
fn the_simulated_ft_tares_at_its_last_reading_and_clears_the_tare() {
    use tendon_plugin_api::SensorCommand;
    let seed = 1006;
    let mut ft = SimWrench::open(config(seed, "ft")).unwrap();
    let weight = |r: Reading| match r.state {
        DeviceState::Wrench(w) => w.force,
        other => panic!("{other:?}"),
    };
    // Nothing is measured before the first step.
    driver::step(&world_path(), seed, 0.002).unwrap();
    let raw = weight(read_one(&mut ft));
    assert!(
        raw.iter().map(|f| f * f).sum::<f64>().sqrt() > 5.0,
        "the hand's weight: {raw:?}"
    );
    ft.write(&DeviceCommand::Sensor(SensorCommand::Tare))
        .unwrap();
    let tared = weight(read_one(&mut ft));
    assert!(
        tared.iter().all(|f| f.abs() < 1e-9),
        "zero at the tare: {tared:?}"
    );
    ft.write(&DeviceCommand::Sensor(SensorCommand::ClearTare))
        .unwrap();
    assert_eq!(weight(read_one(&mut ft)), raw);
    let refused = ft
        .write(&DeviceCommand::Sensor(SensorCommand::SelectCalibration(2)))
        .unwrap_err();
    assert_eq!(refused.kind, tendon_plugin_api::ErrorKind::Rejected);
    drop(ft);
    driver::end_session(&world_path(), seed).ok();
}
