//! A simulated parallel-jaw gripper. With `needs_activation` it behaves as a Robotiq 2F does
//! after power-up: it refuses to move until activated, and its activation opens the jaws
//! fully to find their range. It reports what its jaws found (contact) from its own
//! position and target, as the 2F's object detection does.

use std::{sync::Arc, time::Instant};

use serde::Deserialize;
use tendon_plugin_api::{
    CellLayout, DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError,
    EffortUnit, FingerContact, FingerGeometry, HandCommand, HandState, JointDescription,
    JointStates, Rates, Reading, ReadingCounter, SensorArray, SensorLayout,
};

use crate::connection::{ConnectionConfig, SimConnection};
use crate::{ARRIVED, step_toward};

/// The rig file's `config: (...)` for `sim-gripper`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimGripperConfig {
    /// Widest opening (m).
    pub max_aperture_m: f64,
    /// Fastest jaw speed (m/s).
    pub max_speed_m_s: f64,
    /// Strongest grip (N).
    pub max_force_n: f64,
    /// Width of a simulated object between the jaws (m); closing stops on it.
    #[serde(default)]
    pub object_width_m: Option<f64>,
    /// Whether it must be activated before it moves (default: no).
    #[serde(default)]
    pub needs_activation: Option<bool>,
    /// The connection it shares with other devices (a robot's tool port), if any.
    #[serde(default)]
    pub connection: Option<ConnectionConfig>,
}

/// A simulated parallel gripper: one joint, the aperture (m), and one force sensor per pad.
pub struct SimGripper {
    config: SimGripperConfig,
    aperture: f64,
    target: f64,
    speed: f64,
    grip_force: f64,
    last_read: Instant,
    /// This device has no sample counter or clock of its own: the driver numbers and dates
    /// its samples.
    samples: ReadingCounter,
    started: bool,
    /// Whether it may move; false until an activation completes, if it needs one.
    activated: bool,
    /// An activation stroke is under way.
    activating: bool,
    link: Option<Arc<SimConnection>>,
}

impl SimGripper {
    /// The force the pads press with: the commanded grip force while closed on the object.
    fn pad_force(&self) -> f64 {
        match self.config.object_width_m {
            Some(width) if self.aperture <= width + ARRIVED && self.target < width => {
                self.grip_force
            }
            _ => 0.0,
        }
    }

    /// What the jaws found, as the gripper's firmware decides it: stopped short of a closing
    /// target (by the object), at the target, or on the way.
    fn contact(&self, moving: bool) -> FingerContact {
        if moving {
            FingerContact::Moving
        } else if self.aperture > self.target + ARRIVED {
            FingerContact::StoppedClosing
        } else if self.aperture < self.target - ARRIVED {
            FingerContact::StoppedOpening
        } else {
            FingerContact::AtTarget
        }
    }
}

impl Driver for SimGripper {
    const NAME: &'static std::ffi::CStr = c"sim-gripper";
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static std::ffi::CStr =
        c"(max_aperture_m: f64, max_speed_m_s: f64, max_force_n: f64, object_width_m: Option<f64>, needs_activation: Option<bool>, connection: Option<(name: String, lost_after_transfers: Option<u64>)>)";
    type Config = SimGripperConfig;

    fn open(config: SimGripperConfig) -> Result<Self, DriverError> {
        if !(config.max_aperture_m > 0.0 && config.max_speed_m_s > 0.0) {
            return Err(DriverError::new(
                "max_aperture_m and max_speed_m_s must be positive",
            ));
        }
        Ok(SimGripper {
            aperture: config.max_aperture_m,
            target: config.max_aperture_m,
            speed: 0.0,
            grip_force: 0.0,
            last_read: Instant::now(),
            samples: ReadingCounter::default(),
            started: false,
            activated: !config.needs_activation.unwrap_or(false),
            activating: false,
            link: config
                .connection
                .as_ref()
                .map(SimConnection::open)
                .transpose()?,
            config,
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        self.started = true;
        self.last_read = Instant::now();
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        if !self.started {
            return Err(DriverError::new("read before start"));
        }
        if let Some(link) = &self.link {
            link.transfer()?;
        }
        let now = Instant::now();
        let dt = now.duration_since(self.last_read).as_secs_f64();
        self.last_read = now;
        // The jaws cannot close past the object.
        let floor = self.config.object_width_m.unwrap_or(0.0);
        let target = self.target.max(floor.min(self.aperture));
        let previous = self.aperture;
        self.aperture = step_toward(self.aperture, target, self.speed, dt);
        let velocity = if dt > 0.0 {
            (self.aperture - previous) / dt
        } else {
            0.0
        };
        let moving = (self.aperture - target).abs() > ARRIVED;
        if self.activating && !moving {
            self.activating = false;
            self.activated = true;
        }
        let force = self.pad_force();
        let contact = self.contact(moving);
        let state = DeviceState::Hand(HandState {
            joints: JointStates {
                positions: vec![self.aperture],
                velocities: vec![velocity],
                efforts: vec![force],
            },
            sensors: vec![
                SensorArray {
                    sensor: 0,
                    values: vec![force],
                },
                SensorArray {
                    sensor: 1,
                    values: vec![force],
                },
            ],
            moving,
            activated: self.activated,
            contact: vec![contact, contact],
            ..HandState::default()
        });
        readings.push(self.samples.now(state));
        Ok(())
    }

    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        if let Some(link) = &self.link {
            link.transfer()?;
        }
        match command {
            DeviceCommand::Hand(HandCommand::Move(_)) if !self.activated => Err(
                DriverError::rejected("the gripper is not activated: send Activate first"),
            ),
            DeviceCommand::Hand(HandCommand::Activate) => {
                if self.config.needs_activation != Some(true) {
                    return Err(DriverError::rejected("this gripper needs no activation"));
                }
                // The activation stroke: fully open, at full speed, with no grip.
                self.activated = false;
                self.activating = true;
                self.target = self.config.max_aperture_m;
                self.speed = self.config.max_speed_m_s;
                self.grip_force = 0.0;
                Ok(())
            }
            DeviceCommand::Hand(HandCommand::SetMode(mode)) => Err(DriverError::rejected(format!(
                "a parallel gripper has one grasp mode, not {mode:?}"
            ))),
            DeviceCommand::Hand(HandCommand::Move(targets)) => {
                let (Some(&position), Some(&speed), Some(&force)) = (
                    targets.positions.first(),
                    targets.velocities.first(),
                    targets.efforts.first(),
                ) else {
                    return Err(DriverError::new(
                        "a move needs one position, velocity and effort",
                    ));
                };
                self.target = position.clamp(0.0, self.config.max_aperture_m);
                self.speed = speed.min(self.config.max_speed_m_s);
                self.grip_force = force.min(self.config.max_force_n);
                Ok(())
            }
            DeviceCommand::Hand(HandCommand::Stop) => self.stop(),
            DeviceCommand::Sensor(c) => Err(DriverError::rejected(format!(
                "sim-gripper cannot {c:?} its pad sensors"
            ))),
            other => Err(DriverError::new(format!(
                "sim-gripper takes hand commands, not {:?}",
                other.kind_name()
            ))),
        }
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        // Safe state of a gripper: stop the jaws where they are and keep the grip (opening
        // would drop what it holds). An activation stopped part way has not activated it.
        self.target = self.aperture;
        self.speed = 0.0;
        self.activating = false;
        Ok(())
    }

    fn describe(&self) -> DeviceDescription {
        let pad = |name: &str, mounted_on: &str, finger: u32| SensorLayout {
            name: name.to_string(),
            mounted_on: mounted_on.to_string(),
            role: tendon_plugin_api::SensorRole::Tactile,
            finger: Some(finger),
            cells: CellLayout::Single,
        };
        DeviceDescription {
            kind: DeviceKind::Hand,
            model: "sim-gripper".to_string(),
            joints: vec![JointDescription {
                name: "aperture".to_string(),
                min_position: 0.0,
                max_position: self.config.max_aperture_m,
                max_velocity: self.config.max_speed_m_s,
                max_acceleration: 0.0,
                max_effort: self.config.max_force_n,
                effort_unit: EffortUnit::Newton,
                role: tendon_plugin_api::JointRole::Aperture,
            }],
            fingers: vec![
                FingerGeometry {
                    name: "left".to_string(),
                    joints: vec![0],
                    link_lengths_m: vec![0.05],
                },
                FingerGeometry {
                    name: "right".to_string(),
                    joints: vec![0],
                    link_lengths_m: vec![0.05],
                },
            ],
            sensors: vec![
                pad("left_pad_force", "left", 0),
                pad("right_pad_force", "right", 1),
            ],
            rates: Rates {
                default_hz: 100.0,
                max_hz: 1000.0,
                sample_hz: None,
            },
            kinematics: None,
            open_envelope: Vec::new(),
            linkage: Vec::new(),
            grasp_modes: Vec::new(),
            needs_activation: self.config.needs_activation.unwrap_or(false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tendon_plugin_api::JointTargets;

    fn gripper(object_width_m: Option<f64>) -> SimGripper {
        let mut gripper = SimGripper::open(SimGripperConfig {
            max_aperture_m: 0.08,
            max_speed_m_s: 1000.0,
            max_force_n: 40.0,
            object_width_m,
            needs_activation: None,
            connection: None,
        })
        .unwrap();
        gripper.start().unwrap();
        gripper
    }

    fn close(gripper: &mut SimGripper, force: f64) {
        let command = DeviceCommand::Hand(HandCommand::Move(JointTargets {
            positions: vec![0.0],
            velocities: vec![1000.0],
            efforts: vec![force],
        }));
        gripper.write(&command).unwrap();
    }

    /// The one sample a read delivers, as a hand's state.
    fn read_hand(gripper: &mut SimGripper) -> HandState {
        let mut readings = Vec::new();
        gripper.read(&mut readings).unwrap();
        assert_eq!(readings.len(), 1, "one sample per read");
        match readings.pop().unwrap().state {
            DeviceState::Hand(hand) => hand,
            other => panic!("not a hand state: {other:?}"),
        }
    }

    #[test]
    fn closes_on_the_object_and_presses_with_the_commanded_force() {
        let mut gripper = gripper(Some(0.03));
        close(&mut gripper, 25.0);
        std::thread::sleep(std::time::Duration::from_millis(5));
        let state = read_hand(&mut gripper);
        assert!((state.joints.positions[0] - 0.03).abs() < 1e-9);
        assert_eq!(state.joints.efforts[0], 25.0);
        assert!(!state.moving);
    }

    #[test]
    fn its_jaws_report_the_object_they_stopped_on() {
        let mut gripper = gripper(Some(0.03));
        assert_eq!(
            read_hand(&mut gripper).contact,
            [FingerContact::AtTarget; 2]
        );
        close(&mut gripper, 25.0);
        std::thread::sleep(std::time::Duration::from_millis(5));
        let state = read_hand(&mut gripper);
        assert_eq!(state.contact, [FingerContact::StoppedClosing; 2]);
        assert!(state.activated);
    }

    #[test]
    fn an_activation_stopped_part_way_leaves_it_not_activated() {
        let mut gripper = SimGripper::open(SimGripperConfig {
            max_aperture_m: 0.08,
            max_speed_m_s: 0.01,
            max_force_n: 40.0,
            object_width_m: None,
            needs_activation: Some(true),
            connection: None,
        })
        .unwrap();
        gripper.start().unwrap();
        gripper.aperture = 0.0;
        gripper
            .write(&DeviceCommand::Hand(HandCommand::Activate))
            .unwrap();
        assert!(read_hand(&mut gripper).moving);
        gripper.stop().unwrap();
        let state = read_hand(&mut gripper);
        assert!(!state.moving && !state.activated, "{state:?}");
    }

    #[test]
    fn stop_holds_the_jaws_where_they_are() {
        let mut gripper = gripper(None);
        close(&mut gripper, 10.0);
        gripper.stop().unwrap();
        let state = read_hand(&mut gripper);
        assert!(!state.moving);
        assert_eq!(state.joints.positions[0], 0.08);
    }
}
