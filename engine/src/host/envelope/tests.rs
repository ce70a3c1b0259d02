use super::*;
use crate::host::rig::{JointLimit, WorkspaceBox};
use tendon_plugin_api::{CartesianPose, JointTargets, TrajectoryPoint};

fn arm() -> SafetyEnvelope {
    SafetyEnvelope::new(Limits {
        joints: vec![
            JointLimit {
                name: "shoulder".into(),
                min: -1.0,
                max: 1.0,
                max_speed: 0.5,
                max_acceleration: Some(2.0),
            },
            JointLimit {
                name: "elbow".into(),
                min: -2.0,
                max: 2.0,
                max_speed: 0.5,
                max_acceleration: Some(2.0),
            },
        ],
        workspace: Some(WorkspaceBox {
            min: [-0.5, -0.5, 0.0],
            max: [0.5, 0.5, 0.8],
        }),
        max_grip_force_n: None,
        max_tool_speed_m_s: Some(0.25),
        max_tool_acceleration_m_s2: Some(1.0),
        // These tests are about the box and the speeds alone.
        without_kinematics: true,
        max_payload_kg: None,
        tool_centre_point: None,
    })
}

fn hand() -> SafetyEnvelope {
    SafetyEnvelope::new(Limits {
        joints: vec![JointLimit {
            name: "aperture".into(),
            min: 0.0,
            max: 0.08,
            max_speed: 0.1,
            max_acceleration: Some(2.0),
        }],
        workspace: None,
        max_grip_force_n: Some(40.0),
        max_tool_speed_m_s: None,
        max_tool_acceleration_m_s2: None,
        without_kinematics: false,
        max_payload_kg: None,
        tool_centre_point: None,
    })
}

fn joint(positions: &[f64], velocities: &[f64]) -> DeviceCommand {
    DeviceCommand::Arm(ArmCommand::Joint {
        positions: positions.to_vec(),
        velocities: velocities.to_vec(),
        accelerations: vec![1.0; positions.len()],
    })
}

fn cartesian(position: [f64; 3], speed_m_s: f64) -> DeviceCommand {
    DeviceCommand::Arm(ArmCommand::Cartesian {
        pose: CartesianPose {
            position,
            orientation: [0.0, 0.0, 0.0, 1.0],
        },
        speed_m_s,
        acceleration_m_s2: 0.5,
    })
}

fn grip(position: f64, speed: f64, force: f64) -> DeviceCommand {
    DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![position],
        velocities: vec![speed],
        efforts: vec![force],
    }))
}

fn reason(result: Result<(), Violation>) -> String {
    result.unwrap_err().0
}

#[test]
fn accepts_commands_within_every_limit() {
    assert_eq!(arm().check(&joint(&[0.5, -1.5], &[0.5, 0.1])), Ok(()));
    assert_eq!(arm().check(&cartesian([0.1, 0.2, 0.3], 0.2)), Ok(()));
    assert_eq!(hand().check(&grip(0.02, 0.05, 40.0)), Ok(()));
    assert_eq!(
        hand().check(&DeviceCommand::Hand(HandCommand::Stop)),
        Ok(())
    );
}

#[test]
fn rejects_joint_positions_outside_their_range() {
    assert_eq!(
        reason(arm().check(&joint(&[1.2, 0.0], &[0.1, 0.1]))),
        "joint `shoulder` position 1.2 is outside its range [-1, 1]"
    );
    assert!(reason(arm().check(&joint(&[f64::NAN, 0.0], &[0.1, 0.1]))).contains("outside"));
}

#[test]
fn rejects_joint_speeds_above_their_limit_and_negative_speeds() {
    assert_eq!(
        reason(arm().check(&joint(&[0.0, 0.0], &[0.1, 0.7]))),
        "joint `elbow` speed 0.7 exceeds its limit 0.5"
    );
    assert!(reason(arm().check(&joint(&[0.0, 0.0], &[-0.1, 0.1]))).contains("≥ 0"));
}

#[test]
fn rejects_commands_for_the_wrong_number_of_joints() {
    assert_eq!(
        reason(arm().check(&joint(&[0.0], &[0.1]))),
        "the command has 1 joint positions, the device has 2 joints"
    );
}

#[test]
fn rejects_tool_targets_outside_the_workspace_box() {
    assert!(
        reason(arm().check(&cartesian([0.9, 0.0, 0.3], 0.1)))
            .starts_with("tool target [0.9, 0.0, 0.3] is outside the workspace box")
    );
    assert_eq!(
        reason(arm().check(&cartesian([0.0, 0.0, 0.3], 0.3))),
        "tool speed 0.3 m/s exceeds the limit 0.25 m/s"
    );
}

#[test]
fn rejects_cartesian_commands_when_the_rig_gives_no_box() {
    let mut limits = arm().limits().clone();
    limits.workspace = None;
    let err = reason(SafetyEnvelope::new(limits).check(&cartesian([0.0; 3], 0.1)));
    assert!(err.contains("need a workspace box"), "{err}");
}

#[test]
fn rejects_grip_forces_above_the_limit() {
    assert_eq!(
        reason(hand().check(&grip(0.0, 0.05, 55.0))),
        "joint `aperture` grip force 55 N exceeds the limit 40 N"
    );
}

fn described(joints: &[(&str, f64, f64, f64, f64)]) -> DeviceDescription {
    let rates = tendon_plugin_api::Rates {
        default_hz: 100.0,
        max_hz: 1000.0,
        sample_hz: None,
    };
    let mut d = DeviceDescription::new(tendon_plugin_api::DeviceKind::Hand, "test", rates);
    d.joints = joints
        .iter()
        .map(
            |&(name, min, max, speed, effort)| tendon_plugin_api::JointDescription {
                name: name.into(),
                min_position: min,
                max_position: max,
                max_velocity: speed,
                max_acceleration: 0.0,
                max_effort: effort,
                effort_unit: EffortUnit::Newton,
                role: tendon_plugin_api::JointRole::Flexion,
            },
        )
        .collect();
    d
}

fn grip_at(position: f64, speed: f64, force: f64) -> DeviceCommand {
    DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![position],
        velocities: vec![speed],
        efforts: vec![force],
    }))
}

#[test]
fn within_the_driver_the_rig_narrows_its_limits_and_never_widens_them() {
    let rig = hand().limits().clone();
    // The driver allows less travel at one end, more speed, and 30 N of effort.
    let env =
        SafetyEnvelope::within(&rig, &described(&[("aperture", 0.01, 0.2, 1.0, 30.0)])).unwrap();
    let j = &env.limits().joints[0];
    assert_eq!((j.min, j.max, j.max_speed), (0.01, 0.08, 0.1));
    assert!(env.check(&grip_at(0.05, 0.1, 30.0)).is_ok());
    assert!(
        reason(env.check(&grip_at(0.005, 0.1, 1.0))).contains("outside its range [0.01, 0.08]")
    );
    assert!(reason(env.check(&grip_at(0.05, 0.1, 35.0))).contains("the 30 N its driver allows"));
    // Under the rig's 40 N and the driver's limit both, a driver giving no effort (0)
    // leaves the rig's.
    let loose =
        SafetyEnvelope::within(&rig, &described(&[("aperture", 0.0, 0.2, 0.0, 0.0)])).unwrap();
    assert!(loose.check(&grip_at(0.05, 0.1, 40.0)).is_ok());
    assert_eq!(loose.limits().joints[0].max_speed, 0.1);
}

#[test]
fn a_rig_naming_other_joints_or_disjoint_ranges_is_refused() {
    let rig = arm().limits().clone();
    let d = |a: &str, b: &str| described(&[(a, -1.0, 1.0, 1.0, 0.0), (b, -1.0, 1.0, 1.0, 0.0)]);
    assert!(SafetyEnvelope::within(&rig, &d("shoulder", "elbow")).is_ok());
    let swapped = SafetyEnvelope::within(&rig, &d("elbow", "shoulder")).unwrap_err();
    assert!(
        swapped.contains("matched by name, in the driver's order"),
        "{swapped}"
    );
    let renamed = SafetyEnvelope::within(&rig, &d("shoulder", "wrist")).unwrap_err();
    assert!(renamed.contains("\"wrist\""), "{renamed}");
    let apart = described(&[
        ("shoulder", 2.0, 3.0, 1.0, 0.0),
        ("elbow", -1.0, 1.0, 1.0, 0.0),
    ]);
    let disjoint = SafetyEnvelope::within(&rig, &apart).unwrap_err();
    assert!(disjoint.contains("do not overlap"), "{disjoint}");
}

/// A BH8-like finger: a revolute drive, torque in N·m, links of 0.07 m and 0.05 m, and a
/// spread joint that moves no finger.
fn torque_hand() -> DeviceDescription {
    let mut d = described(&[("f1", 0.0, 2.4, 1.0, 5.0), ("spread", 0.0, 3.1, 1.0, 5.0)]);
    for joint in &mut d.joints {
        joint.effort_unit = EffortUnit::NewtonMetre;
    }
    d.fingers = vec![tendon_plugin_api::FingerGeometry {
        name: "finger_1".into(),
        joints: vec![0],
        link_lengths_m: vec![0.07, 0.05],
    }];
    d
}

fn torque_grip(f1: f64, spread: f64) -> DeviceCommand {
    DeviceCommand::Hand(HandCommand::Move(JointTargets {
        positions: vec![1.0, 0.5],
        velocities: vec![0.5, 0.5],
        efforts: vec![f1, spread],
    }))
}

#[test]
fn a_finger_torque_is_limited_by_the_force_it_presses_at_the_fingertip() {
    let mut rig = Limits {
        joints: ["f1", "spread"]
            .map(|name| JointLimit {
                name: name.into(),
                min: 0.0,
                max: 3.0,
                max_speed: 1.0,
                max_acceleration: Some(2.0),
            })
            .to_vec(),
        workspace: None,
        max_grip_force_n: Some(15.0),
        max_tool_speed_m_s: None,
        max_tool_acceleration_m_s2: None,
        without_kinematics: false,
        max_payload_kg: None,
        tool_centre_point: None,
    };
    let env = SafetyEnvelope::within(&rig, &torque_hand()).unwrap();
    // 1.2 N·m over 0.12 m of finger is 10 N at the tip: within 15 N, though 1.2 > 15 is
    // not the comparison, and 1.9 N·m (15.8 N) is over it.
    assert_eq!(env.check(&torque_grip(1.2, 0.0)), Ok(()));
    assert_eq!(
        reason(env.check(&torque_grip(1.9, 0.0))),
        "joint `f1` effort 1.9 N·m presses 15.8 N at the fingertip (0.120 m of finger beyond \
         it), more than the limit 15 N"
    );
    // The spread's torque grips nothing: only its driver's 5 N·m holds it.
    assert_eq!(env.check(&torque_grip(1.0, 4.0)), Ok(()));
    assert!(reason(env.check(&torque_grip(1.0, 6.0))).contains("the 5 N·m its driver allows"));
    // A torque on a finger joint with no links beyond it cannot be checked: refused.
    let mut stub = torque_hand();
    stub.fingers[0].link_lengths_m.clear();
    let err = reason(
        SafetyEnvelope::within(&rig, &stub)
            .unwrap()
            .check(&torque_grip(1.0, 0.0)),
    );
    assert!(err.contains("cannot be referred to a fingertip"), "{err}");
    // A zero grip needs no lever.
    rig.max_grip_force_n = Some(1.0);
    let env = SafetyEnvelope::within(&rig, &stub).unwrap();
    assert_eq!(env.check(&torque_grip(0.0, 0.0)), Ok(()));
}

/// A UR5 (its nominal DH table) in its own base frame, with a box in front of it.
fn ur5_envelope() -> SafetyEnvelope {
    let names = [
        "shoulder_pan",
        "shoulder_lift",
        "elbow",
        "wrist_1",
        "wrist_2",
        "wrist_3",
    ];
    let limits = Limits {
        joints: names
            .map(|name| JointLimit {
                name: name.into(),
                min: -6.2,
                max: 6.2,
                max_speed: 1.0,
                max_acceleration: Some(2.0),
            })
            .to_vec(),
        workspace: Some(WorkspaceBox {
            min: [-0.8, -0.8, 0.0],
            max: [0.8, 0.8, 0.6],
        }),
        max_grip_force_n: None,
        max_tool_speed_m_s: Some(1.0),
        max_tool_acceleration_m_s2: Some(2.0),
        without_kinematics: false,
        max_payload_kg: None,
        tool_centre_point: None,
    };
    let mut d = described(&names.map(|n| (n, -6.3, 6.3, 3.0, 0.0)));
    d.kind = tendon_plugin_api::DeviceKind::Arm;
    d.kinematics = Some(crate::host::kinematics::ur5_kinematics());
    let mut env = SafetyEnvelope::within(&limits, &d).unwrap();
    // The box: wide around READY's tool, and 5 cm above it at most.
    let here = env
        .chain
        .as_ref()
        .unwrap()
        .tool_pose(&READY)
        .translation
        .vector;
    env.limits.workspace = Some(WorkspaceBox {
        min: [-0.9, -0.9, here.z - 0.3],
        max: [0.9, 0.9, here.z + 0.05],
    });
    env
}

/// A UR5 posture with the tool out in front, palm down.
const READY: [f64; 6] = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];

fn joints6(q: [f64; 6]) -> DeviceCommand {
    joint(&q, &[0.5; 6])
}

fn tool_pose_at(env: &SafetyEnvelope, q: &[f64]) -> CartesianPose {
    env.tool_pose(q).unwrap()
}

#[test]
fn a_joint_move_whose_tool_path_leaves_the_box_is_refused() {
    let env = ur5_envelope();
    let top = env.limits.workspace.unwrap().max[2];
    // A small move stays inside.
    let mut near = READY;
    near[0] = 0.3;
    assert_eq!(env.check_from(&joints6(near), Some(&READY)), Ok(()));
    // Lifting the shoulder raises the tool through the top of the box.
    let mut up = READY;
    up[1] = -2.2;
    let err = reason(env.check_from(&joints6(up), Some(&READY)));
    assert!(
        err.starts_with("the tool would leave the workspace box"),
        "{err}"
    );
    // The way back in is allowed: from `up`, which is outside, to READY.
    let up_tool = env
        .chain
        .as_ref()
        .unwrap()
        .tool_pose(&up)
        .translation
        .vector;
    assert!(up_tool.z > top, "{up_tool}");
    assert_eq!(env.check_from(&joints6(READY), Some(&up)), Ok(()));
}

#[test]
fn a_cartesian_move_is_refused_when_its_joint_path_breaks_a_limit_and_says_what_would_fit() {
    let env = ur5_envelope();
    let mut q = READY;
    q[0] = 0.6;
    let goal = tool_pose_at(&env, &q);
    let line = |speed_m_s| {
        DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: goal,
            speed_m_s,
            acceleration_m_s2: 0.1,
        })
    };
    // Slowly, the line from READY to there is fine.
    assert_eq!(env.check_from(&line(0.05), Some(&READY)), Ok(()));
    // Fast, some joint turns faster than its 1 rad/s; the refusal names the fastest tool
    // speed that fits, and that speed is accepted.
    let err = reason(env.check_from(&line(1.0), Some(&READY)));
    assert!(err.contains("over its 1 rad/s limit: at most"), "{err}");
    let fits: f64 = err
        .rsplit("at most ")
        .next()
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!(fits < 1.0, "{err}");
    assert_eq!(env.check_from(&line(fits * 0.99), Some(&READY)), Ok(()));
    // Without the arm's joints there is no path to check: refused.
    let err = reason(env.check_from(&line(0.05), None));
    assert!(err.contains("no reading of the arm's joints yet"), "{err}");
    // A target out of reach, though inside the box, has no joint path.
    let low = env.limits.workspace.unwrap().min[2];
    let far = DeviceCommand::Arm(ArmCommand::Cartesian {
        pose: CartesianPose {
            position: [0.89, 0.89, low + 0.01],
            orientation: goal.orientation,
        },
        speed_m_s: 0.05,
        acceleration_m_s2: 0.1,
    });
    let err = reason(env.check_from(&far, Some(&READY)));
    assert!(err.contains("out of the arm's reach"), "{err}");
}

#[test]
fn a_cartesian_path_that_takes_a_joint_out_of_its_range_is_refused() {
    let mut env = ur5_envelope();
    // Narrow the base joint to ±0.3 rad: the line to a tool pose 0.6 rad round needs more.
    env.limits.joints[0].min = -0.3;
    env.limits.joints[0].max = 0.3;
    let mut q = READY;
    q[0] = 0.6;
    let goal = tool_pose_at(&env, &q);
    let err = reason(env.check_from(
        &DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: goal,
            speed_m_s: 0.05,
            acceleration_m_s2: 0.1,
        }),
        Some(&READY),
    ));
    assert!(err.contains("joint `shoulder_pan` would reach"), "{err}");
}

#[test]
fn an_arm_with_a_box_but_no_kinematics_takes_no_unchecked_path_unless_the_rig_says_so() {
    let mut limits = arm().limits().clone();
    limits.without_kinematics = false;
    let env = SafetyEnvelope::new(limits.clone());
    let err = reason(env.check(&joint(&[0.1, 0.1], &[0.1, 0.1])));
    assert!(err.contains("describes no kinematics"), "{err}");
    let err = reason(env.check(&cartesian([0.1, 0.2, 0.3], 0.1)));
    assert!(err.contains("without_kinematics: true"), "{err}");
    limits.without_kinematics = true;
    let env = SafetyEnvelope::new(limits);
    assert_eq!(env.check(&joint(&[0.1, 0.1], &[0.1, 0.1])), Ok(()));
    assert_eq!(env.check(&cartesian([0.1, 0.2, 0.3], 0.1)), Ok(()));
}

#[test]
fn joint_accelerations_are_held_to_each_joints_limit() {
    let accelerating = |a: f64| {
        DeviceCommand::Arm(ArmCommand::Joint {
            positions: vec![0.5, -1.5],
            velocities: vec![0.5, 0.1],
            accelerations: vec![1.0, a],
        })
    };
    assert_eq!(arm().check(&accelerating(2.0)), Ok(()));
    assert_eq!(
        reason(arm().check(&accelerating(2.5))),
        "joint `elbow` acceleration 2.5 exceeds its limit 2"
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = reason(arm().check(&accelerating(bad)));
        assert!(err.contains("must be finite and > 0"), "{bad}: {err}");
    }
    // A rig joint without an acceleration limit (one built by hand; the rig loader requires
    // one for an arm) cannot hold a command to it: refused.
    let mut limits = arm().limits().clone();
    limits.joints[1].max_acceleration = None;
    let err = reason(SafetyEnvelope::new(limits).check(&accelerating(1.0)));
    assert!(err.contains("`elbow` has no max_acceleration"), "{err}");
}

#[test]
fn a_driver_with_a_lower_acceleration_limit_narrows_the_rigs() {
    let rig = arm().limits().clone();
    let mut d = described(&[
        ("shoulder", -1.0, 1.0, 1.0, 0.0),
        ("elbow", -2.0, 2.0, 1.0, 0.0),
    ]);
    d.joints[0].max_acceleration = 1.5;
    d.joints[1].max_acceleration = 9.0;
    let env = SafetyEnvelope::within(&rig, &d).unwrap();
    let limits: Vec<_> = env
        .limits()
        .joints
        .iter()
        .map(|j| j.max_acceleration)
        .collect();
    assert_eq!(limits, [Some(1.5), Some(2.0)]);
}

#[test]
fn tool_accelerations_are_held_to_the_rigs_limit_and_need_one() {
    let ramp = |a: f64| {
        DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: CartesianPose {
                position: [0.1, 0.2, 0.3],
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            speed_m_s: 0.1,
            acceleration_m_s2: a,
        })
    };
    assert_eq!(arm().check(&ramp(1.0)), Ok(()));
    assert_eq!(
        reason(arm().check(&ramp(1.5))),
        "tool acceleration 1.5 m/s² exceeds the limit 1 m/s²"
    );
    assert!(reason(arm().check(&ramp(0.0))).contains("must be finite and > 0"));
    let mut limits = arm().limits().clone();
    limits.max_tool_acceleration_m_s2 = None;
    let err = reason(SafetyEnvelope::new(limits).check(&ramp(0.5)));
    assert!(err.contains("max_tool_acceleration_m_s2"), "{err}");
}

/// The fastest tool figure a refusal says would fit: the number after "at most ".
fn what_fits(err: &str) -> f64 {
    err.rsplit("at most ")
        .next()
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{err}"))
}

#[test]
fn a_cartesian_ramp_that_whips_a_joint_is_refused_and_the_refusal_says_what_fits() {
    let env = ur5_envelope();
    let mut q = READY;
    q[0] = 0.6;
    let goal = tool_pose_at(&env, &q);
    let line = |acceleration_m_s2| {
        DeviceCommand::Arm(ArmCommand::Cartesian {
            pose: goal,
            speed_m_s: 0.1,
            acceleration_m_s2,
        })
    };
    assert_eq!(env.check_from(&line(0.2), Some(&READY)), Ok(()));
    // Ramping at the tool limit of 2 m/s², the base joint (≈ 2 rad per metre of this arc)
    // would accelerate at about 4 rad/s², over its 2.
    let err = reason(env.check_from(&line(2.0), Some(&READY)));
    assert!(
        err.contains("accelerates joint `shoulder_pan`") && err.contains("over its 2 rad/s² limit"),
        "{err}"
    );
    let fits = what_fits(&err);
    assert!(fits > 0.2 && fits < 2.0, "{err}");
    assert_eq!(env.check_from(&line(fits * 0.99), Some(&READY)), Ok(()));
    assert!(env.check_from(&line(fits * 1.05), Some(&READY)).is_err());
}

/// Admits `command` and, if it passes, has the device loop take it at once (at `now_s`), as
/// a device that takes every setpoint does.
fn take(
    env: &mut SafetyEnvelope,
    command: &DeviceCommand,
    joints: Option<&JointStates>,
    now_s: f64,
) -> Result<(), Violation> {
    let admitted = env.admit(command, joints, now_s)?;
    env.taken(admitted, now_s)
}

fn servo(positions: &[f64], period_s: f64) -> DeviceCommand {
    DeviceCommand::Arm(ArmCommand::Servo {
        positions: positions.to_vec(),
        period_s,
        lookahead_s: 0.1,
        gain: 300.0,
    })
}

fn at_rest(q: &[f64]) -> JointStates {
    JointStates {
        positions: q.to_vec(),
        velocities: vec![0.0; q.len()],
        efforts: Vec::new(),
    }
}

/// Streams setpoints that turn `joint` from READY, each `speed(k)` rad/s for one `period` of
/// the device's clock, starting at `t0`; returns the first refusal, if any, and the last
/// setpoint let through.
fn stream(
    env: &mut SafetyEnvelope,
    joint: usize,
    period: f64,
    t0: f64,
    from: [f64; 6],
    speeds: impl IntoIterator<Item = f64>,
) -> (Option<String>, [f64; 6], f64) {
    let mut q = from;
    let mut t = t0;
    for speed in speeds {
        let mut next = q;
        next[joint] += speed * period;
        t += period;
        if let Err(v) = take(env, &servo(&next, period), Some(&at_rest(&from)), t) {
            return (Some(v.0), q, t);
        }
        q = next;
    }
    (None, q, t)
}

/// Speeds that ramp at `a` (> 0) to `cruise` (either way) and hold it, for `n` periods of
/// `period`.
fn ramp(a: f64, cruise: f64, period: f64, n: usize) -> impl Iterator<Item = f64> {
    (1..=n).map(move |k| (a * k as f64 * period).min(cruise.abs()) * cruise.signum())
}

#[test]
fn a_smooth_servo_stream_passes_and_one_that_whips_a_joint_is_refused() {
    const T: f64 = 0.008;
    let mut env = ur5_envelope();
    // Ramping the base at 1.8 rad/s² to 0.9 rad/s, the stream passes (limits 2 and 1).
    let (refused, cruising, t) = stream(&mut env, 0, T, 0.0, READY, ramp(1.8, 0.9, T, 100));
    assert_eq!(refused, None);
    // Each setpoint is in range, but jumping 0.02 rad in one period is 2.5 rad/s.
    let mut jump = cruising;
    jump[0] += 0.02;
    let err = reason(take(&mut env, &servo(&jump, T), None, t + T));
    assert!(err.contains("2.500 rad/s, over its 1 rad/s limit"), "{err}");
    // Reversing from 0.9 rad/s to −0.9 within one period is 225 rad/s².
    let mut back = cruising;
    back[0] -= 0.9 * T;
    let err = reason(take(&mut env, &servo(&back, T), None, t + T));
    assert!(err.contains("from 0.900 to -0.900 rad/s"), "{err}");
    assert!(err.contains("over its 2 rad/s² limit"), "{err}");
    // Holding the cruise continues the stream.
    let mut on = cruising;
    on[0] += 0.9 * T;
    assert_eq!(take(&mut env, &servo(&on, T), None, t + T), Ok(()));
}

#[test]
fn a_servo_stream_that_pauses_or_is_halted_starts_again_from_the_arm() {
    const T: f64 = 0.008;
    let cruise_step = |q: [f64; 6]| {
        let mut next = q;
        next[0] += 0.9 * T;
        next
    };
    let mut env = ur5_envelope();
    let (_, cruising, t) = stream(&mut env, 0, T, 0.0, READY, ramp(1.8, 0.9, T, 100));
    // After more than two periods of silence the arm has stopped at the last setpoint: a
    // setpoint at cruise speed from there is a jump from rest.
    let err = reason(take(
        &mut env,
        &servo(&cruise_step(cruising), T),
        Some(&at_rest(&cruising)),
        t + 3.0 * T,
    ));
    assert!(err.contains("from 0.000 to 0.900 rad/s"), "{err}");
    // Within two periods, the same step continues the stream.
    let mut env = ur5_envelope();
    let (_, cruising, t) = stream(&mut env, 0, T, 0.0, READY, ramp(1.8, 0.9, T, 100));
    let next = cruise_step(cruising);
    assert_eq!(
        take(
            &mut env,
            &servo(&next, T),
            Some(&at_rest(&cruising)),
            t + 1.9 * T
        ),
        Ok(())
    );
    // A halt ends the stream (the device loop calls this when it takes a halt), and so does
    // any other command: the next setpoint, one period on, starts from the arm at rest.
    env.end_stream();
    let err = reason(take(
        &mut env,
        &servo(&cruise_step(next), T),
        Some(&at_rest(&next)),
        t + 2.9 * T,
    ));
    assert!(err.contains("from 0.000 to 0.900 rad/s"), "{err}");
    let mut env = ur5_envelope();
    let (_, cruising, t) = stream(&mut env, 0, T, 0.0, READY, ramp(1.8, 0.9, T, 100));
    let stop = DeviceCommand::Arm(ArmCommand::Stop);
    assert_eq!(take(&mut env, &stop, Some(&at_rest(&cruising)), t), Ok(()));
    let err = reason(take(
        &mut env,
        &servo(&cruise_step(cruising), T),
        Some(&at_rest(&cruising)),
        t + T,
    ));
    assert!(err.contains("from 0.000 to 0.900 rad/s"), "{err}");
}

#[test]
fn a_servo_stream_stays_in_the_box_and_its_settings_are_checked() {
    const T: f64 = 0.008;
    let mut env = ur5_envelope();
    // Lifting the shoulder at 0.9 rad/s raises the tool through the top of the box (5 cm
    // above READY's tool): the stream is refused there, however smooth.
    let (refused, ..) = stream(&mut env, 1, T, 0.0, READY, ramp(1.8, -0.9, T, 500));
    let err = refused.expect("the stream leaves the box");
    assert!(
        err.starts_with("the tool would leave the workspace box"),
        "{err}"
    );
    let env = ur5_envelope();
    for (period, lookahead, gain, what) in [
        (0.0, 0.1, 300.0, "period_s 0"),
        (f64::NAN, 0.1, 300.0, "period_s NaN"),
        (5.0, 0.1, 300.0, "period_s 5"),
        (T, 0.0, 300.0, "lookahead_s 0"),
        (T, 0.1, 0.0, "gain 0"),
        (T, 0.1, f64::INFINITY, "gain inf"),
    ] {
        let command = DeviceCommand::Arm(ArmCommand::Servo {
            positions: READY.to_vec(),
            period_s: period,
            lookahead_s: lookahead,
            gain,
        });
        let err = reason(env.check_from(&command, Some(&READY)));
        assert!(err.contains(what), "{what}: {err}");
    }
    // Without a reading there is nothing for a stream to start from.
    let err = reason(env.check_from(&servo(&READY, T), None));
    assert!(err.contains("servo stream starts from them"), "{err}");
}

#[test]
fn a_setpoint_replaced_before_the_driver_took_it_is_not_where_the_next_step_starts() {
    const T: f64 = 0.008;
    let mut env = ur5_envelope();
    let (_, cruising, t) = stream(&mut env, 0, T, 0.0, READY, ramp(1.8, 0.9, T, 100));
    let ahead = |steps: f64| {
        let mut q = cruising;
        q[0] += steps * 0.9 * T;
        q
    };
    // The next setpoint passes, but the device has not taken it yet...
    let reading = at_rest(&cruising);
    assert!(
        env.admit(&servo(&ahead(1.0), T), Some(&reading), t + T)
            .is_ok()
    );
    // ...so the one after it, which replaces it in the mailbox, is a step of two cruise steps
    // from the last setpoint the driver got: 1.8 rad/s, over the 1 rad/s limit.
    let err = reason(
        env.admit(&servo(&ahead(2.0), T), Some(&reading), t + T)
            .map(|_| ()),
    );
    assert!(err.contains("1.800 rad/s, over its 1 rad/s limit"), "{err}");
    // Once the device takes the first, the second is one cruise step on: it passes.
    let first = env
        .admit(&servo(&ahead(1.0), T), Some(&reading), t + T)
        .unwrap();
    env.taken(first, t + T).unwrap();
    assert_eq!(
        take(
            &mut env,
            &servo(&ahead(2.0), T),
            Some(&reading),
            t + 2.0 * T
        ),
        Ok(())
    );
}

#[test]
fn a_servo_period_shorter_than_the_devices_is_refused() {
    let mut env = ur5_envelope();
    env.set_device_period(0.008);
    assert_eq!(env.check_from(&servo(&READY, 0.008), Some(&READY)), Ok(()));
    let err = reason(env.check_from(&servo(&READY, 0.002), Some(&READY)));
    assert!(
        err.contains("shorter than the device's period (0.008 s"),
        "{err}"
    );
}

#[test]
fn a_setpoint_checked_before_its_stream_ended_is_not_taken() {
    const T: f64 = 0.008;
    let mut env = ur5_envelope();
    let (_, cruising, t) = stream(&mut env, 0, T, 0.0, READY, ramp(1.8, 0.9, T, 100));
    let mut next = cruising;
    next[0] += 0.9 * T;
    // Checked against the running stream, then the stream ends (the driver refused the last
    // setpoint, say) before the device takes this one: its step starts where the arm is not.
    let admitted = env
        .admit(&servo(&next, T), Some(&at_rest(&cruising)), t + T)
        .unwrap();
    env.end_stream();
    let err = reason(env.taken(admitted, t + T));
    assert!(err.contains("the servo stream ended"), "{err}");
    // Other commands are not stale: they never start from the stream.
    let stop = DeviceCommand::Arm(ArmCommand::Stop);
    let admitted = env.admit(&stop, Some(&at_rest(&cruising)), t + T).unwrap();
    env.end_stream();
    assert_eq!(env.taken(admitted, t + T), Ok(()));
}

fn speed(velocities: [f64; 6], duration_s: f64) -> DeviceCommand {
    DeviceCommand::Arm(ArmCommand::Speed {
        velocities: velocities.to_vec(),
        accelerations: vec![2.0; 6],
        duration_s,
    })
}

fn admit_from(env: &SafetyEnvelope, command: &DeviceCommand, joints: &JointStates) -> String {
    match env.admit(command, Some(joints), 0.0) {
        Ok(_) => String::new(),
        Err(v) => v.0,
    }
}

#[test]
fn a_speed_command_is_held_to_where_the_joints_get_before_they_stop() {
    let env = ur5_envelope();
    let rest = at_rest(&READY);
    // Turning the base for half a second stays in the box and the ranges, and the motion
    // lasts until the ramp down ends: 0.5 s + 0.2 / 2 s.
    let base = speed([0.2, 0.0, 0.0, 0.0, 0.0, 0.0], 0.5);
    let runs_for = env.admit(&base, Some(&rest), 0.0).unwrap().runs_for();
    assert!((runs_for.as_secs_f64() - 0.6).abs() < 1e-9, "{runs_for:?}");
    // Too fast either way.
    let err = admit_from(&env, &speed([0.0, 0.0, -1.5, 0.0, 0.0, 0.0], 0.5), &rest);
    assert!(err.contains("velocity -1.5 exceeds its limit ±1"), "{err}");
    // Near the end of its range, the base would run past it: 6.0 + 0.5 · 1 s + the ramp down.
    let mut near_end = READY;
    near_end[0] = 6.0;
    let err = admit_from(
        &env,
        &speed([0.5, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0),
        &at_rest(&near_end),
    );
    assert!(
        err.contains("joint `shoulder_pan` would reach 6.5"),
        "{err}"
    );
    // A short burst stops in time.
    assert_eq!(
        admit_from(
            &env,
            &speed([0.5, 0.0, 0.0, 0.0, 0.0, 0.0], 0.2),
            &at_rest(&near_end)
        ),
        ""
    );
    // Lifting the shoulder raises the tool out through the top of the box.
    let err = admit_from(&env, &speed([0.0, -0.8, 0.0, 0.0, 0.0, 0.0], 1.0), &rest);
    assert!(
        err.starts_with("the tool would leave the workspace box"),
        "{err}"
    );
    // The joints' own velocities count: a base already turning fast towards its end
    // overruns it even if told to slow down.
    let mut turning = at_rest(&near_end);
    turning.velocities[0] = 1.0;
    let err = admit_from(&env, &speed([0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 0.1), &turning);
    assert!(err.contains("would reach"), "{err}");
    // Without the joints' velocities a speed command has no start.
    let blind = JointStates {
        velocities: Vec::new(),
        ..at_rest(&READY)
    };
    let err = admit_from(&env, &speed([0.1, 0.0, 0.0, 0.0, 0.0, 0.0], 0.5), &blind);
    assert!(err.contains("reports none"), "{err}");
    let err = admit_from(&env, &speed([0.1; 6], f64::INFINITY), &rest);
    assert!(err.contains("must be > 0 and at most 600 s"), "{err}");
}

fn point(positions: [f64; 6], velocities: [f64; 6], time_s: f64) -> TrajectoryPoint {
    TrajectoryPoint {
        positions: positions.to_vec(),
        velocities: velocities.to_vec(),
        time_s,
    }
}

fn trajectory(points: Vec<TrajectoryPoint>) -> DeviceCommand {
    DeviceCommand::Arm(ArmCommand::Trajectory { points })
}

#[test]
fn a_timed_trajectory_is_checked_along_its_cubics() {
    let env = ur5_envelope();
    let rest = at_rest(&READY);
    let mut mid = READY;
    mid[0] = 0.3;
    let mut end = READY;
    end[0] = 0.6;
    let through = [0.4, 0.0, 0.0, 0.0, 0.0, 0.0];
    // 0.6 rad in 2 s through a mid point at 0.4 rad/s: well within 1 rad/s and 2 rad/s².
    let good = trajectory(vec![point(mid, through, 1.0), point(end, [0.0; 6], 2.0)]);
    assert_eq!(admit_from(&env, &good, &rest), "");
    let runs_for = env.admit(&good, Some(&rest), 0.0).unwrap().runs_for();
    assert_eq!(runs_for, std::time::Duration::from_secs(2));
    // The same path in a fifth of the time: rest to rest over 0.3 rad in 0.2 s peaks at
    // 1.5 × 1.5 rad/s.
    let fast = trajectory(vec![point(mid, [0.0; 6], 0.2), point(end, [0.0; 6], 0.4)]);
    let err = admit_from(&env, &fast, &rest);
    assert!(
        err.contains("turns joint `shoulder_pan` at 2.250 rad/s"),
        "{err}"
    );
    // Slow enough for speed, but the start whips it: 0.3 rad in 0.6 s from rest needs
    // 6 · 0.3 / 0.36 = 5 rad/s² at the start.
    let whip = trajectory(vec![point(mid, [0.0; 6], 0.6), point(end, [0.0; 6], 1.2)]);
    let err = admit_from(&env, &whip, &rest);
    assert!(
        err.contains("accelerates joint `shoulder_pan` at 5.000 rad/s²"),
        "{err}"
    );
    // Passing a point fast towards the end of the range overshoots it between points.
    let mut high = READY;
    high[0] = 6.0;
    let mut top = READY;
    top[0] = 6.1;
    let overshoot = trajectory(vec![
        point(high, [0.0; 6], 10.0),
        point(top, [0.9, 0.0, 0.0, 0.0, 0.0, 0.0], 12.0),
        point(top, [0.0; 6], 14.0),
    ]);
    let err = admit_from(&env, &overshoot, &rest);
    assert!(err.contains("outside its range [-6.2, 6.2]"), "{err}");
    // Times must rise, the end must be at rest, the arm must start at rest.
    let backwards = trajectory(vec![point(mid, [0.0; 6], 2.0), point(end, [0.0; 6], 1.0)]);
    assert!(admit_from(&env, &backwards, &rest).contains("s after 2 s"));
    let running = trajectory(vec![point(end, through, 2.0)]);
    assert!(admit_from(&env, &running, &rest).contains("ends at rest"));
    let mut moving = rest.clone();
    moving.velocities[3] = 0.2;
    assert!(admit_from(&env, &good, &moving).contains("the arm is moving"));
    // Up through the top of the box, even if every point is in range.
    let mut up = READY;
    up[1] = -2.2;
    let err = admit_from(&env, &trajectory(vec![point(up, [0.0; 6], 3.0)]), &rest);
    assert!(
        err.starts_with("the tool would leave the workspace box"),
        "{err}"
    );
}

#[test]
fn a_payload_is_held_to_the_rigs_limit() {
    let payload = |mass_kg, centre_of_mass_m| {
        DeviceCommand::Arm(ArmCommand::SetPayload {
            mass_kg,
            centre_of_mass_m,
        })
    };
    let mut env = ur5_envelope();
    let err = reason(env.check(&payload(1.0, [0.0, 0.0, 0.05])));
    assert!(err.contains("no max_payload_kg"), "{err}");
    env.limits.max_payload_kg = Some(5.0);
    assert_eq!(env.check(&payload(1.0, [0.0, 0.0, 0.05])), Ok(()));
    let err = reason(env.check(&payload(5.5, [0.0, 0.0, 0.05])));
    assert!(err.contains("outside [0, 5] kg"), "{err}");
    assert!(reason(env.check(&payload(f64::NAN, [0.0; 3]))).contains("outside"));
    // A centre of mass in millimetres is not one in metres.
    let err = reason(env.check(&payload(1.0, [0.0, 0.0, 50.0])));
    assert!(err.contains("unit mistake"), "{err}");
}

#[test]
fn a_grasp_mode_must_be_one_the_hand_describes() {
    let mut d = described(&[("a", 0.0, 2.6, 2.0, 40.0)]);
    let limits = hand().limits.clone();
    let mut limits = limits;
    limits.joints[0].name = "a".into();
    d.grasp_modes = vec![GraspMode::Basic, GraspMode::Pinch];
    let env = SafetyEnvelope::within(&limits, &d).unwrap();
    let mode = |m| DeviceCommand::Hand(HandCommand::SetMode(m));
    assert_eq!(env.check(&mode(GraspMode::Pinch)), Ok(()));
    let err = reason(env.check(&mode(GraspMode::Scissor)));
    assert!(
        err.contains("Scissor is not one the hand describes"),
        "{err}"
    );
    assert_eq!(
        env.check(&DeviceCommand::Hand(HandCommand::Activate)),
        Ok(())
    );
}

#[test]
fn the_drivers_tool_must_be_the_tool_centre_point_the_rig_names() {
    let mut limits = ur5_envelope().limits.clone();
    let mut d = described(
        &limits
            .joints
            .iter()
            .map(|j| (j.name.as_str(), -6.3, 6.3, 3.0, 0.0))
            .collect::<Vec<_>>(),
    );
    d.kind = tendon_plugin_api::DeviceKind::Arm;
    let mut kinematics = crate::host::kinematics::ur5_kinematics();
    kinematics.tool.position = [0.0, 0.0, 0.15];
    d.kinematics = Some(kinematics);
    let fitted = |z: f64| CartesianPose {
        position: [0.0, 0.0, z],
        orientation: [0.0, 0.0, 0.0, 1.0],
    };
    limits.tool_centre_point = Some(fitted(0.1505));
    assert!(SafetyEnvelope::within(&limits, &d).is_ok());
    limits.tool_centre_point = Some(fitted(0.20));
    let err = SafetyEnvelope::within(&limits, &d).unwrap_err();
    assert!(
        err.contains("is 50.0 mm and 0.000 rad from the rig's tool_centre_point"),
        "{err}"
    );
    d.kinematics = None;
    let err = SafetyEnvelope::within(&limits, &d).unwrap_err();
    assert!(err.contains("describes no kinematics"), "{err}");
}

#[test]
fn a_trajectory_of_extreme_numbers_or_spans_is_refused_not_waved_through() {
    let env = ur5_envelope();
    let rest = at_rest(&READY);
    let mut huge = [0.0; 6];
    huge[0] = 1e308;
    // A jump through a point at 1e308 rad/s: its cubics overflow.
    let overflow = trajectory(vec![
        point(READY, [0.0; 6], 1.0),
        point(READY, huge, 1.0 + 1e-10),
        point(READY, [0.0; 6], 1.0 + 2e-10),
        point(READY, [0.0; 6], 2.0),
    ]);
    let err = admit_from(&env, &overflow, &rest);
    assert!(
        err.starts_with("trajectory point 1: joint `shoulder_pan` velocity 1000"),
        "{err}"
    );
    assert!(err.ends_with("exceeds its limit ±1"), "{err}");
    // Points closer in time than a millisecond.
    let close = trajectory(vec![
        point(READY, [0.0; 6], 1.0),
        point(READY, [0.0; 6], 1.0005),
    ]);
    assert!(admit_from(&env, &close, &rest).contains("at least 0.001 s after 1 s"));
    // A trajectory longer than the watchdog may wait out.
    let long = trajectory(vec![point(READY, [0.0; 6], 601.0)]);
    assert!(admit_from(&env, &long, &rest).contains("more than 600 s"));
    // An arm that does not say it is at rest.
    let blind = JointStates {
        velocities: Vec::new(),
        ..rest.clone()
    };
    let err = admit_from(&env, &trajectory(vec![point(READY, [0.0; 6], 2.0)]), &blind);
    assert!(err.contains("reports no velocities"), "{err}");
    // A speed command whose ramp down would outlast what the watchdog may wait out.
    let crawl = DeviceCommand::Arm(ArmCommand::Speed {
        velocities: vec![1e-6, 0.0, 0.0, 0.0, 0.0, 0.0],
        accelerations: vec![1e-9; 6],
        duration_s: 600.0,
    });
    let err = admit_from(&env, &crawl, &rest);
    assert!(err.contains("more than 600 s"), "{err}");
}
