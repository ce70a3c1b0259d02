//! A simulated arm: a toy without kinematics. Joints move toward their joint targets; the
//! tool point moves in a straight line toward its Cartesian target.

use std::{sync::Arc, time::Instant};

use serde::Deserialize;
use tendon_plugin_api::{
    ArmCommand, ArmState, CartesianPose, DeviceCommand, DeviceDescription, DeviceKind, DeviceState,
    Driver, DriverError, EffortUnit, JointDescription, JointStates, Rates, Reading, ReadingCounter,
};

use crate::connection::{ConnectionConfig, SimConnection};
use crate::{ARRIVED, step_toward};

/// The rig file's `config: (...)` for `sim-arm`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimArmConfig {
    /// Number of joints.
    pub joints: usize,
    /// Where the tool starts, in the base frame (m).
    pub tool_start_m: [f64; 3],
    /// The connection it shares with other devices (its controller's), if any.
    #[serde(default)]
    pub connection: Option<ConnectionConfig>,
}

/// A simulated arm.
pub struct SimArm {
    positions: Vec<f64>,
    targets: Vec<f64>,
    speeds: Vec<f64>,
    tool: CartesianPose,
    tool_target: [f64; 3],
    tool_speed: f64,
    last_read: Instant,
    /// This device has no sample counter or clock of its own: the driver numbers and dates
    /// its samples.
    samples: ReadingCounter,
    link: Option<Arc<SimConnection>>,
}

/// Joint range of the simulated arm (rad).
const JOINT_RANGE: f64 = 2.0 * std::f64::consts::PI;
/// Fastest joint of the simulated arm (rad/s).
const JOINT_SPEED: f64 = std::f64::consts::PI;

impl Driver for SimArm {
    const NAME: &'static std::ffi::CStr = c"sim-arm";
    const KIND: DeviceKind = DeviceKind::Arm;
    const CONFIG_SCHEMA: &'static std::ffi::CStr =
        c"(joints: usize, tool_start_m: (f64, f64, f64), connection: Option<(name: String, lost_after_transfers: Option<u64>)>)";
    type Config = SimArmConfig;

    fn open(config: SimArmConfig) -> Result<Self, DriverError> {
        if config.joints == 0 {
            return Err(DriverError::new("an arm needs at least one joint"));
        }
        Ok(SimArm {
            positions: vec![0.0; config.joints],
            targets: vec![0.0; config.joints],
            speeds: vec![0.0; config.joints],
            tool: CartesianPose {
                position: config.tool_start_m,
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            tool_target: config.tool_start_m,
            tool_speed: 0.0,
            last_read: Instant::now(),
            samples: ReadingCounter::default(),
            link: config
                .connection
                .as_ref()
                .map(SimConnection::open)
                .transpose()?,
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        self.last_read = Instant::now();
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        if let Some(link) = &self.link {
            link.transfer()?;
        }
        let now = Instant::now();
        let dt = now.duration_since(self.last_read).as_secs_f64();
        self.last_read = now;
        let mut velocities = Vec::with_capacity(self.positions.len());
        for ((position, &target), &speed) in self
            .positions
            .iter_mut()
            .zip(&self.targets)
            .zip(&self.speeds)
        {
            let next = step_toward(*position, target, speed, dt);
            velocities.push(if dt > 0.0 {
                (next - *position) / dt
            } else {
                0.0
            });
            *position = next;
        }
        let offset: Vec<f64> = (0..3)
            .map(|i| self.tool_target[i] - self.tool.position[i])
            .collect();
        let distance = offset.iter().map(|d| d * d).sum::<f64>().sqrt();
        let step = (self.tool_speed * dt).min(distance);
        if distance > 0.0 {
            for (i, d) in offset.iter().enumerate() {
                self.tool.position[i] += d / distance * step;
            }
        }
        let joints_moving = self
            .positions
            .iter()
            .zip(&self.targets)
            .any(|(p, t)| (p - t).abs() > ARRIVED);
        let state = DeviceState::Arm(ArmState {
            joints: JointStates {
                positions: self.positions.clone(),
                velocities,
                efforts: vec![0.0; self.positions.len()],
            },
            tool: Some(self.tool),
            moving: joints_moving || distance - step > ARRIVED,
        });
        readings.push(self.samples.now(state));
        Ok(())
    }

    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        if let Some(link) = &self.link {
            link.transfer()?;
        }
        match command {
            // This example moves at constant speed: it starts and stops at once, whatever
            // acceleration a command states (the host has held that to the rig's limit).
            DeviceCommand::Arm(ArmCommand::Joint {
                positions,
                velocities,
                ..
            }) => {
                if positions.len() != self.positions.len() || velocities.len() != positions.len() {
                    return Err(DriverError::new(format!(
                        "sim-arm has {} joints",
                        self.positions.len()
                    )));
                }
                self.targets.clone_from(positions);
                self.speeds.clone_from(velocities);
                Ok(())
            }
            DeviceCommand::Arm(ArmCommand::Servo {
                positions,
                period_s,
                ..
            }) => {
                if positions.len() != self.positions.len() {
                    return Err(DriverError::new(format!(
                        "sim-arm has {} joints",
                        self.positions.len()
                    )));
                }
                // Each joint at the speed that reaches the setpoint in one period.
                self.speeds = positions
                    .iter()
                    .zip(&self.positions)
                    .map(|(goal, at)| (goal - at).abs() / period_s)
                    .collect();
                self.targets.clone_from(positions);
                Ok(())
            }
            DeviceCommand::Arm(ArmCommand::Cartesian {
                pose, speed_m_s, ..
            }) => {
                self.tool_target = pose.position;
                self.tool.orientation = pose.orientation;
                self.tool_speed = *speed_m_s;
                Ok(())
            }
            DeviceCommand::Arm(ArmCommand::Stop) => self.stop(),
            // What the device cannot do is refused, and the device stays healthy.
            DeviceCommand::Arm(
                ArmCommand::Speed { .. }
                | ArmCommand::Trajectory { .. }
                | ArmCommand::SetPayload { .. },
            ) => Err(DriverError::rejected(
                "this example arm takes joint, Cartesian and servo moves only",
            )),
            other => Err(DriverError::new(format!(
                "sim-arm takes arm commands, not {:?}",
                other.kind_name()
            ))),
        }
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        // Safe state of an arm: stop where it is.
        self.targets.clone_from(&self.positions);
        self.tool_target = self.tool.position;
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        DeviceDescription {
            kind: DeviceKind::Arm,
            model: "sim-arm".to_string(),
            joints: (0..self.positions.len())
                .map(|i| JointDescription {
                    name: format!("joint_{}", i + 1),
                    min_position: -JOINT_RANGE,
                    max_position: JOINT_RANGE,
                    max_velocity: JOINT_SPEED,
                    max_acceleration: 0.0,
                    max_effort: 150.0,
                    effort_unit: EffortUnit::NewtonMetre,
                    role: tendon_plugin_api::JointRole::Arm,
                })
                .collect(),
            fingers: Vec::new(),
            sensors: Vec::new(),
            rates: Rates {
                default_hz: 125.0,
                max_hz: 500.0,
                sample_hz: None,
            },
            kinematics: None,
            open_envelope: Vec::new(),
            linkage: Vec::new(),
            grasp_modes: Vec::new(),
            needs_activation: false,
        }
    }
}
