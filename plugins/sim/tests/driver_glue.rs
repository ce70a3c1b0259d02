//! The simulated devices behind the plugin API's Driver trait, sharing one world.

use tendon_plugin_api::{
    ArmCommand, DeviceCommand, DeviceKind, DeviceState, Driver, HandCommand, JointTargets,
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

#[test]
fn devices_share_one_world_and_only_step_moves_it() {
    let seed = 1001;
    let mut arm = SimArm::open(config(seed, "arm")).unwrap();
    let mut hand = SimHand::open(config(seed, "hand")).unwrap();
    let mut ft = SimWrench::open(config(seed, "ft")).unwrap();
    let mut mouse = SimMotion::open(config(seed, "mouse")).unwrap();
    let DeviceState::Arm(a0) = arm.read().unwrap() else {
        panic!("arm state")
    };
    let goal: Vec<f64> = a0.joints.positions.iter().map(|q| q + 0.1).collect();
    arm.write(&DeviceCommand::Arm(ArmCommand::Joint {
        positions: goal.clone(),
        velocities: vec![],
    }))
    .unwrap();
    // Reading does not advance time.
    let DeviceState::Arm(a1) = arm.read().unwrap() else {
        panic!()
    };
    assert_eq!(a1.joints.positions, a0.joints.positions);
    assert!(a1.moving);
    let mut t = 0.0;
    for _ in 0..1000 {
        t = driver::step(&world_path(), seed, 0.002).unwrap();
    }
    assert!((t - 2.0).abs() < 1e-9);
    let DeviceState::Arm(a2) = arm.read().unwrap() else {
        panic!()
    };
    for (q, g) in a2.joints.positions.iter().zip(&goal) {
        assert!((q - g).abs() < 1e-9, "{q} vs {g}");
    }
    assert!(!a2.moving);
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
    let DeviceState::Hand(h) = hand.read().unwrap() else {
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
    let DeviceState::Wrench(w) = ft.read().unwrap() else {
        panic!()
    };
    let f = (w.force[0].powi(2) + w.force[1].powi(2) + w.force[2].powi(2)).sqrt();
    assert!((f - 0.65 * 9.81).abs() < 0.2, "{f}");
    assert!(matches!(mouse.read().unwrap(), DeviceState::Motion(_)));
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
        }))
        .unwrap_err();
    assert!(e.message.contains("outside its range"), "{e}");
    assert_eq!(SimArm::KIND, DeviceKind::Arm);
    assert!(driver::step(&world_path(), seed, -1.0).is_err());
    driver::end_session(&world_path(), seed).unwrap();
}
