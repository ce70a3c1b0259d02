//! The safety envelope's check of one command, on the host's command path (every command a
//! leaf sends passes it before the device's mailbox): a hand grip, and a UR5's joint and
//! Cartesian moves, whose paths the check follows with the arm's kinematics (forward
//! kinematics every 0.02 rad of a joint move, a damped-least-squares solve every centimetre of
//! a Cartesian line), and one setpoint of a 500 Hz servo stream (the stream's implied speed
//! and acceleration, and the step's tool path), a speed command and a timed trajectory
//! (their motion in time, exactly per cubic, and the tool sampled along it). Run with
//! `cargo bench -p tendon-engine --bench envelope`.

use std::f64::consts::FRAC_PI_2;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use tendon::host::{
    SafetyEnvelope,
    rig::{JointLimit, Limits, WorkspaceBox},
};
use tendon_plugin_api::{
    ArmCommand, ArmKinematics, CartesianPose, DeviceCommand, DeviceDescription, DeviceKind, DhLink,
    EffortUnit, HandCommand, JointDescription, JointStates, JointTargets, Rates, TrajectoryPoint,
};

const NAMES: [&str; 6] = ["pan", "lift", "elbow", "wrist_1", "wrist_2", "wrist_3"];
const READY: [f64; 6] = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];

fn joint(name: &str) -> JointDescription {
    JointDescription {
        name: name.into(),
        min_position: -6.3,
        max_position: 6.3,
        max_velocity: 3.0,
        max_acceleration: 0.0,
        max_effort: 0.0,
        effort_unit: EffortUnit::NewtonMetre,
        role: tendon_plugin_api::JointRole::Arm,
    }
}

fn ur5() -> SafetyEnvelope {
    let link = |a_m, alpha_rad, d_m| DhLink {
        a_m,
        alpha_rad,
        d_m,
        theta_offset_rad: 0.0,
    };
    let identity = CartesianPose {
        position: [0.0; 3],
        orientation: [0.0, 0.0, 0.0, 1.0],
    };
    let description = DeviceDescription {
        kind: DeviceKind::Arm,
        model: "UR5".into(),
        joints: NAMES.map(joint).to_vec(),
        fingers: Vec::new(),
        sensors: Vec::new(),
        rates: Rates {
            default_hz: 125.0,
            max_hz: 500.0,
            sample_hz: None,
        },
        kinematics: Some(ArmKinematics {
            links: vec![
                link(0.0, FRAC_PI_2, 0.089159),
                link(-0.425, 0.0, 0.0),
                link(-0.39225, 0.0, 0.0),
                link(0.0, FRAC_PI_2, 0.10915),
                link(0.0, -FRAC_PI_2, 0.09465),
                link(0.0, 0.0, 0.0823),
            ],
            base: identity,
            tool: identity,
        }),
        open_envelope: Vec::new(),
        linkage: Vec::new(),
        grasp_modes: Vec::new(),
        needs_activation: false,
    };
    let limits = Limits {
        joints: NAMES
            .map(|name| JointLimit {
                name: name.into(),
                min: -6.2,
                max: 6.2,
                max_speed: 3.0,
                max_acceleration: Some(6.0),
            })
            .to_vec(),
        workspace: Some(WorkspaceBox {
            min: [-1.0, -1.0, -0.5],
            max: [1.0, 1.0, 1.0],
        }),
        max_grip_force_n: None,
        max_tool_speed_m_s: Some(1.0),
        max_tool_acceleration_m_s2: Some(2.0),
        without_kinematics: false,
        max_payload_kg: None,
        tool_centre_point: None,
    };
    SafetyEnvelope::within(&limits, &description).expect("the UR5 envelope")
}

fn checks(c: &mut Criterion) {
    let env = ur5();
    let mut group = c.benchmark_group("envelope");
    for (name, change) in [("joint move 0.1 rad", 0.1), ("joint move 1 rad", 1.0)] {
        let mut goal = READY;
        goal[0] += change;
        let command = DeviceCommand::Arm(ArmCommand::Joint {
            positions: goal.to_vec(),
            velocities: vec![0.5; 6],
            accelerations: vec![1.0; 6],
        });
        assert!(env.check_from(&command, Some(&READY)).is_ok());
        group.bench_function(name, |b| {
            b.iter(|| black_box(env.check_from(black_box(&command), Some(&READY))))
        });
    }
    // Cartesian lines from READY's tool pose, 2 cm (a streamed setpoint) and 30 cm long.
    let start = READY;
    for (name, dx) in [
        ("cartesian line 2 cm", 0.02),
        ("cartesian line 30 cm", 0.30),
    ] {
        // READY's tool pose, moved along the base x axis, its orientation kept.
        let pose = tool_pose(&env, &start);
        let command = DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: CartesianPose {
                position: [pose.position[0] + dx, pose.position[1], pose.position[2]],
                orientation: pose.orientation,
            },
            speed_m_s: 0.1,
            acceleration_m_s2: 0.4,
        });
        assert!(
            env.check_from(&command, Some(&start)).is_ok(),
            "{:?}",
            env.check_from(&command, Some(&start))
        );
        group.bench_function(name, |b| {
            b.iter(|| black_box(env.check_from(black_box(&command), Some(&start))))
        });
    }
    // Timed motions from READY at rest: the base turning at 0.3 rad/s for 1 s (UR `speedj`),
    // and a 100-point trajectory swinging it out 0.3 rad and back in 5 s.
    let speed = DeviceCommand::Arm(ArmCommand::Speed {
        velocities: vec![0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
        accelerations: vec![1.0; 6],
        duration_s: 1.0,
    });
    assert!(env.check_from(&speed, Some(&READY)).is_ok());
    group.bench_function("speed command 1 s", |b| {
        b.iter(|| black_box(env.check_from(black_box(&speed), Some(&READY))))
    });
    let points = (1..=100)
        .map(|k| {
            let t = 0.05 * k as f64;
            let w = 2.0 * std::f64::consts::PI / 5.0;
            let mut q = READY;
            q[0] += 0.15 * (1.0 - (w * t).cos());
            let mut v = [0.0; 6];
            v[0] = if k == 100 {
                0.0
            } else {
                0.15 * w * (w * t).sin()
            };
            TrajectoryPoint {
                positions: q.to_vec(),
                velocities: v.to_vec(),
                time_s: t,
            }
        })
        .collect();
    let trajectory = DeviceCommand::Arm(ArmCommand::Trajectory { points });
    assert!(
        env.check_from(&trajectory, Some(&READY)).is_ok(),
        "{:?}",
        env.check_from(&trajectory, Some(&READY))
    );
    group.bench_function("trajectory 100 points 5 s", |b| {
        b.iter(|| black_box(env.check_from(black_box(&trajectory), Some(&READY))))
    });
    let hand = SafetyEnvelope::new(Limits {
        joints: vec![JointLimit {
            name: "aperture".into(),
            min: 0.0,
            max: 0.08,
            max_speed: 0.2,
            max_acceleration: None,
        }],
        workspace: None,
        max_grip_force_n: Some(40.0),
        max_tool_speed_m_s: None,
        max_tool_acceleration_m_s2: None,
        without_kinematics: false,
        max_payload_kg: None,
        tool_centre_point: None,
    });
    let grip = DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![0.02],
        velocities: vec![0.1],
        efforts: vec![20.0],
    }));
    // A servo stream at 500 Hz swinging the base out 0.2 rad and back from rest every 2 s
    // (at most 0.31 rad/s and 1 rad/s²): each setpoint continues the stream.
    let mut stream = env.clone();
    let period = 0.002;
    let cycle: Vec<DeviceCommand> = (0..1000)
        .map(|k| {
            let mut q = READY;
            q[0] += 0.1 * (1.0 - (std::f64::consts::PI * k as f64 * period).cos());
            DeviceCommand::Arm(ArmCommand::Servo {
                positions: q.to_vec(),
                period_s: period,
                lookahead_s: 0.1,
                gain: 300.0,
            })
        })
        .collect();
    let at_rest = JointStates {
        positions: READY.to_vec(),
        velocities: vec![0.0; 6],
        efforts: Vec::new(),
    };
    let mut k = 0usize;
    group.bench_function("servo setpoint", |b| {
        b.iter(|| {
            k += 1;
            let command = &cycle[k % cycle.len()];
            // Checked, then taken by the device loop (where the next step starts).
            let now = k as f64 * period;
            match stream.admit(black_box(command), Some(&at_rest), now) {
                Ok(admitted) => stream.taken(admitted, now).expect("the stream runs on"),
                Err(e) => panic!("{e}"),
            }
        })
    });
    group.bench_function("hand grip", |b| {
        b.iter(|| black_box(hand.check(black_box(&grip))))
    });
    group.finish();
}

/// The tool pose at `q`, as the envelope's kinematics see it.
fn tool_pose(env: &SafetyEnvelope, q: &[f64]) -> CartesianPose {
    env.tool_pose(q).expect("the envelope has kinematics")
}

criterion_group!(benches, checks);
criterion_main!(benches);
