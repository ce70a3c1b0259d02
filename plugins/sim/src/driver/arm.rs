//! `sim-arm`: joint states and tool pose out, joint / Cartesian / servo / stop commands in.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use tendon_plugin_api::{
    ArmCommand, ArmKinematics, ArmState, CartesianPose, DeviceCommand, DeviceDescription,
    DeviceKind, DeviceState, DhLink, Driver, DriverError, EffortUnit, JointDescription, JointRole,
    JointStates, Rates, Reading,
};

use super::{Attachment, CONFIG_SCHEMA, Pending, Role, SimDeviceConfig, lock};

/// A simulated arm of the world. Its commands take effect at the next step (see the
/// lock-step rule in [`super`]).
pub struct SimArm {
    device: Attachment,
}

fn pose_to_api(p: &Isometry3<f64>) -> CartesianPose {
    let q = p.rotation.coords;
    CartesianPose {
        position: [p.translation.x, p.translation.y, p.translation.z],
        orientation: [q.x, q.y, q.z, q.w],
    }
}

fn pose_from_api(p: &CartesianPose) -> Result<Isometry3<f64>, DriverError> {
    let [x, y, z, w] = p.orientation;
    let q = Quaternion::new(w, x, y, z);
    let usable = q.norm().is_finite() && q.norm() > 1e-9;
    if !usable || p.position.iter().any(|v| !v.is_finite()) {
        return Err(DriverError::new(
            "Cartesian pose must be finite with a non-zero quaternion (x, y, z, w)",
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p.position[0], p.position[1], p.position[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

impl Driver for SimArm {
    const NAME: &'static std::ffi::CStr = c"sim-arm";
    const KIND: DeviceKind = DeviceKind::Arm;
    const CONFIG_SCHEMA: &'static std::ffi::CStr = CONFIG_SCHEMA;
    type Config = SimDeviceConfig;

    fn open(config: SimDeviceConfig) -> Result<Self, DriverError> {
        Ok(Self {
            device: Attachment::open(&config, Role::Arm)?,
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        let (state, time) = {
            let mut w = lock(&self.device.world)?;
            w.take_fault(Role::Arm, &self.device.name)?;
            // A protective stop holds the arm until a reset: its controller reports it, and
            // the host holds the device in its fault, still reading.
            if let Some(why) = w.protective_stop(&self.device.name) {
                return Err(DriverError::recoverable(None, why));
            }
            let arm = w
                .arm(&self.device.name)
                .map_err(|e| DriverError::new(e.to_string()))?;
            let state = DeviceState::Arm(ArmState {
                joints: JointStates {
                    positions: arm.joints().to_vec(),
                    velocities: arm.joint_velocities().to_vec(),
                    efforts: Vec::new(),
                },
                tool: Some(pose_to_api(&arm.tool_pose())),
                moving: arm.is_moving(),
            });
            (state, w.time())
        };
        readings.push(self.device.reading(state, time));
        Ok(())
    }

    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        let name = self.device.name.as_str();
        let mut w = lock(&self.device.world)?;
        w.take_fault(Role::Arm, name)?;
        match command {
            // Takes effect at the next step, if the load allows it as of the last.
            DeviceCommand::ResetFault => {
                return w
                    .defer_reset(name)
                    .map_err(|why| DriverError::recoverable(None, why));
            }
            DeviceCommand::Arm(ArmCommand::Stop) => {}
            _ => {
                if let Some(why) = w.protective_stop(name) {
                    return Err(DriverError::recoverable(None, why));
                }
            }
        }
        let err = |e: crate::world::WorldError| DriverError::new(e.to_string());
        // Checked now, on a copy of the arm as of the last step (so a bad command is this
        // write's error), applied to the world at the next step.
        let mut trial = w.arm(name).map_err(err)?.clone();
        let pending = match command {
            DeviceCommand::Arm(ArmCommand::Joint {
                positions,
                velocities,
                accelerations,
            }) => {
                // Each joint within its own commanded speed and acceleration (a value not
                // given is the joint's limit, as a controller's default is its maximum).
                let caps: Vec<(f64, f64)> = (0..positions.len())
                    .map(|i| {
                        let given = |values: &[f64]| values.get(i).map_or(0.0, |v| v.abs());
                        (given(velocities), given(accelerations))
                    })
                    .collect();
                trial
                    .command_joints_capped(positions, &caps)
                    .map_err(|e| err(e.into()))?;
                Pending::ArmJoints {
                    goal: positions.clone(),
                    caps,
                }
            }
            DeviceCommand::Arm(ArmCommand::Cartesian {
                pose,
                speed_m_s,
                acceleration_m_s2,
            }) => {
                let goal = pose_from_api(pose)?;
                trial
                    .command_pose_paced(goal, *speed_m_s, *acceleration_m_s2)
                    .map_err(|e| err(e.into()))?;
                Pending::ArmPose {
                    goal,
                    speed: *speed_m_s,
                    accel: *acceleration_m_s2,
                }
            }
            DeviceCommand::Arm(ArmCommand::Servo {
                positions,
                period_s,
                ..
            }) => {
                trial
                    .command_servo(positions, *period_s)
                    .map_err(|e| err(e.into()))?;
                Pending::ArmServo {
                    goal: positions.clone(),
                    period: *period_s,
                }
            }
            DeviceCommand::Arm(ArmCommand::Speed {
                velocities,
                accelerations,
                duration_s,
            }) => {
                // The controller refuses a timed motion it cannot make; the arm stays healthy.
                trial
                    .command_speed(velocities, accelerations, *duration_s)
                    .map_err(|e| DriverError::rejected(e.to_string()))?;
                Pending::ArmSpeed {
                    velocities: velocities.clone(),
                    accelerations: accelerations.clone(),
                    duration: *duration_s,
                }
            }
            DeviceCommand::Arm(ArmCommand::Trajectory { points }) => {
                let knots: Vec<_> = points
                    .iter()
                    .map(|p| (p.time_s, p.positions.clone(), p.velocities.clone()))
                    .collect();
                trial
                    .command_trajectory(&knots)
                    .map_err(|e| DriverError::rejected(e.to_string()))?;
                Pending::ArmTrajectory(knots)
            }
            // The simulated arm is kinematic: its motion does not depend on what it carries.
            DeviceCommand::Arm(ArmCommand::SetPayload { .. }) => return Ok(()),
            DeviceCommand::Arm(ArmCommand::Stop) => Pending::ArmStop,
            other => {
                return Err(DriverError::new(format!(
                    "sim-arm takes arm commands, not {}",
                    other.kind_name()
                )));
            }
        };
        w.defer(Role::Arm, name, pending);
        Ok(())
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        let mut w = lock(&self.device.world)?;
        w.defer(Role::Arm, &self.device.name, Pending::ArmStop);
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        let model = lock(&self.device.world)
            .ok()
            .and_then(|w| w.arm(&self.device.name).ok().map(|a| a.model.clone()));
        let joints = model
            .iter()
            .flat_map(|m| m.joint_names.iter().zip(&m.limits))
            .map(|(n, l)| JointDescription {
                name: (*n).to_string(),
                min_position: l.lower,
                max_position: l.upper,
                max_velocity: l.max_speed,
                max_acceleration: l.max_accel,
                max_effort: 0.0,
                effort_unit: EffortUnit::NewtonMetre,
                role: JointRole::Arm,
            })
            .collect();
        // The arm's own chain, as a real driver reads it from the controller's calibration.
        let kinematics = model.map(|m| ArmKinematics {
            links: m
                .chain
                .links
                .iter()
                .map(|l| DhLink {
                    a_m: l.a,
                    alpha_rad: l.alpha,
                    d_m: l.d,
                    theta_offset_rad: l.theta_offset,
                })
                .collect(),
            base: pose_to_api(&m.chain.base),
            tool: pose_to_api(&m.chain.tool),
        });
        let rates = Rates {
            default_hz: 500.0,
            max_hz: 1000.0,
            sample_hz: None,
        };
        let mut d = DeviceDescription::new(
            DeviceKind::Arm,
            format!("sim-arm:{}", self.device.name),
            rates,
        );
        d.joints = joints;
        d.kinematics = kinematics;
        d
    }
}

#[cfg(test)]
mod tests {
    use tendon_plugin_api::{ErrorKind, HandCommand, JointTargets};

    use super::*;
    use crate::driver::{SimHand, session, step};
    use crate::trial::{TrialPlan, grasp_trial};

    /// ycb-varied-004 with its tomato soup can made 3.2 kg and grippy, written to a file of
    /// its own (the driver opens worlds by file).
    fn heavy_can_world() -> String {
        let dir = env!("CARGO_MANIFEST_DIR");
        let text = std::fs::read_to_string(format!("{dir}/../../trees/worlds/ycb-varied-004.ron"))
            .unwrap()
            .replace(
                "pose: (xyz: (0.2, 0.02, 0.0)), mass: 0.349,",
                "pose: (xyz: (0.2, 0.02, 0.0)), mass: 3.2, friction: 1.0,",
            );
        assert!(text.contains("mass: 3.2"));
        let path =
            std::env::temp_dir().join(format!("tendon-heavy-can-{}.ron", std::process::id()));
        std::fs::write(&path, text).unwrap();
        path.display().to_string()
    }

    /// The UR5's protective stop through its driver: a fault it can be reset from on every
    /// read, no motion taken, and a reset refused until the hand lets go.
    #[test]
    fn an_overloaded_arm_reports_a_recoverable_fault_until_a_reset_after_the_hand_opens() {
        let file = heavy_can_world();
        let config = |device: &str| SimDeviceConfig {
            world: file.clone(),
            seed: 9,
            device: device.into(),
        };
        let mut arm = SimArm::open(config("arm")).unwrap();
        let mut hand = SimHand::open(config("hand")).unwrap();
        {
            // Grasped with the world's own script; the lift is refused.
            let shared = session(&file, 9).unwrap();
            let mut s = lock(&shared).unwrap();
            let w = s.world_mut();
            let plan = TrialPlan::over(w, "tomato_soup_can", 0.75 + 0.135).unwrap();
            assert!(grasp_trial(w, "arm", "hand", "tomato_soup_can", &plan).is_err());
        }
        let mut readings = Vec::new();
        let fault = arm.read(&mut readings).unwrap_err();
        assert_eq!(fault.kind, ErrorKind::Recoverable, "{fault:?}");
        assert!(fault.message.contains("rated payload of 5 kg"), "{fault:?}");
        assert!(readings.is_empty());
        let joints = DeviceCommand::Arm(ArmCommand::Joint {
            positions: vec![0.0; 6],
            velocities: Vec::new(),
            accelerations: Vec::new(),
        });
        assert_eq!(arm.write(&joints).unwrap_err().kind, ErrorKind::Recoverable);
        let refused = arm.write(&DeviceCommand::ResetFault).unwrap_err();
        assert!(refused.message.contains("open the hand"), "{refused:?}");
        arm.write(&DeviceCommand::Arm(ArmCommand::Stop)).unwrap();
        hand.write(&DeviceCommand::Hand(HandCommand::Move(JointTargets {
            positions: vec![0.0; 4],
            velocities: Vec::new(),
            efforts: Vec::new(),
        })))
        .unwrap();
        for _ in 0..750 {
            step(&file, 9, 0.002).unwrap();
        }
        arm.write(&DeviceCommand::ResetFault).unwrap();
        // Until the next step applies the reset, reads no longer report the fault either.
        arm.read(&mut readings).unwrap();
        step(&file, 9, 0.002).unwrap();
        arm.read(&mut readings).unwrap();
        arm.write(&joints).unwrap();
        drop((arm, hand));
        let _ = std::fs::remove_file(&file);
    }
}
