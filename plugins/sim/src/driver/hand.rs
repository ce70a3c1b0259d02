//! `sim-hand`: actuator positions (where the hand reports them), grip efforts and the hand's
//! own sensor arrays out; actuator targets (one per finger, then the spread if the hand has
//! one) in. Sensor arrays are numbered as `describe()` lists them: one tactile array per
//! finger with cells, then one proximity array per finger with sensors.

use tendon_plugin_api::{
    CellLayout, DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError,
    EffortUnit, EnvelopeSphere, FingerGeometry, HandCommand, HandState, JointDescription,
    JointStates, Rates, Reading, SensorArray, SensorLayout,
};

use super::{Attachment, CONFIG_SCHEMA, Pending, Role, SimDeviceConfig, lock};

/// A simulated hand of the world. Its commands take effect at the next step (see the
/// lock-step rule in [`super`]).
pub struct SimHand {
    device: Attachment,
}

impl Driver for SimHand {
    const NAME: &'static std::ffi::CStr = c"sim-hand";
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static std::ffi::CStr = CONFIG_SCHEMA;
    type Config = SimDeviceConfig;

    fn open(config: SimDeviceConfig) -> Result<Self, DriverError> {
        Ok(Self {
            device: Attachment::open(&config, Role::Hand)?,
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self, readings: &mut Vec<Reading>) -> Result<(), DriverError> {
        let (state, time) = self.state()?;
        readings.push(self.device.reading(state, time));
        Ok(())
    }

    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        let name = self.device.name.as_str();
        let mut w = lock(&self.device.world)?;
        w.take_fault(Role::Hand, name)?;
        let hand = w.hand(name).map_err(|e| DriverError::new(e.to_string()))?;
        let n = hand.fingers.len();
        // Checked now against the hand as of the last step, applied at the next step.
        let pending = match command {
            DeviceCommand::Hand(HandCommand::Move(t)) => {
                if t.positions.len() < n || t.positions.iter().any(|v| !v.is_finite()) {
                    return Err(DriverError::new(format!(
                        "{name} needs {n} finite actuator targets"
                    )));
                }
                let scale = t
                    .velocities
                    .iter()
                    .zip(&hand.model.fingers)
                    .map(|(v, f)| v.abs() / f.actuator.speed)
                    .fold(0.0, f64::max);
                Pending::HandMove {
                    actuators: t.positions[..n].to_vec(),
                    spread: t.positions.get(n).copied(),
                    speed_scale: if scale > 0.0 { scale } else { 1.0 },
                }
            }
            DeviceCommand::Hand(HandCommand::Stop) => Pending::HandStop,
            // Its sensor arrays report raw values; refused, the hand stays healthy.
            DeviceCommand::Sensor(c) => {
                return Err(DriverError::rejected(format!(
                    "sim-hand cannot {c:?} its sensor arrays: they report raw values"
                )));
            }
            other => {
                return Err(DriverError::new(format!(
                    "sim-hand takes hand commands, not {}",
                    other.kind_name()
                )));
            }
        };
        w.defer(Role::Hand, name, pending);
        Ok(())
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        self.write(&DeviceCommand::Hand(HandCommand::Stop))
    }

    fn describe(&self) -> DeviceDescription {
        let mut d = DeviceDescription {
            kind: DeviceKind::Hand,
            model: format!("sim-hand:{}", self.device.name),
            joints: Vec::new(),
            fingers: Vec::new(),
            sensors: Vec::new(),
            rates: Rates {
                default_hz: 100.0,
                max_hz: 1000.0,
                sample_hz: None,
            },
            kinematics: None,
            open_envelope: Vec::new(),
        };
        let Ok(w) = lock(&self.device.world) else {
            return d;
        };
        let Ok(hand) = w.hand(&self.device.name) else {
            return d;
        };
        d.model = format!("sim-hand:{:?}", hand.model.kind);
        d.open_envelope = open_envelope(&hand.model);
        for (i, f) in hand.model.fingers.iter().enumerate() {
            d.joints.push(JointDescription {
                name: format!("{}_actuator", f.name),
                min_position: f.actuator.range.0,
                max_position: f.actuator.range.1,
                max_velocity: f.actuator.speed,
                max_acceleration: 0.0,
                max_effort: f.actuator.max_force,
                // The model drives each finger by the force it presses at the tip.
                effort_unit: EffortUnit::Newton,
            });
            d.fingers.push(FingerGeometry {
                name: f.name.to_string(),
                joints: vec![i],
                link_lengths_m: f.links.iter().map(|l| l.length).collect(),
            });
        }
        if hand.model.spread_range.1 > hand.model.spread_range.0 {
            d.joints.push(JointDescription {
                name: "spread".into(),
                min_position: hand.model.spread_range.0,
                max_position: hand.model.spread_range.1,
                max_velocity: hand.model.spread_speed,
                max_acceleration: 0.0,
                max_effort: 0.0,
                effort_unit: EffortUnit::NewtonMetre,
            });
        }
        for f in hand.model.fingers.iter().filter(|f| !f.tactile.is_empty()) {
            d.sensors.push(SensorLayout {
                name: format!("{}_tactile", f.name),
                mounted_on: f.name.to_string(),
                cells: CellLayout::Points(
                    f.tactile
                        .iter()
                        .map(|c| [c.link as f64, c.along, c.across])
                        .collect(),
                ),
            });
        }
        for f in hand
            .model
            .fingers
            .iter()
            .filter(|f| !f.proximity.is_empty())
        {
            d.sensors.push(SensorLayout {
                name: format!("{}_proximity", f.name),
                mounted_on: f.name.to_string(),
                cells: CellLayout::Points(
                    f.proximity
                        .iter()
                        .map(|p| [p.position.x, p.position.y, p.position.z])
                        .collect(),
                ),
            });
        }
        d
    }
}

impl SimHand {
    /// The hand's state as of the world's last step, and that step's time.
    fn state(&self) -> Result<(DeviceState, f64), DriverError> {
        let mut w = lock(&self.device.world)?;
        w.take_fault(Role::Hand, &self.device.name)?;
        let hand = w
            .hand(&self.device.name)
            .map_err(|e| DriverError::new(e.to_string()))?;
        let r = &hand.readings;
        let mut positions = r.actuator_positions.clone();
        let mut efforts: Vec<f64> = hand.fingers.iter().map(|f| f.drive_force).collect();
        if hand.model.spread_range.1 > hand.model.spread_range.0 {
            positions.push(r.spread);
            // One effort per joint, as the reading's contract says: the model's spread moves
            // under no load, so its torque is zero.
            efforts.push(0.0);
        }
        let mut sensors = Vec::new();
        let mut id = 0u32;
        for cells in &r.tactile {
            sensors.push(SensorArray {
                sensor: id,
                values: cells.clone(),
            });
            id += 1;
        }
        for prox in &r.proximity {
            sensors.push(SensorArray {
                sensor: id,
                values: prox.iter().map(|v| f64::from(*v)).collect(),
            });
            id += 1;
        }
        let state = DeviceState::Hand(HandState {
            joints: JointStates {
                positions,
                velocities: Vec::new(),
                efforts,
            },
            sensors,
            moving: !r.finger_done.iter().all(|d| *d),
        });
        Ok((state, w.time()))
    }
}

/// The open hand as spheres in the palm frame: the palm box's bounding sphere, and each
/// finger's links at the open actuator position, at both ends of the spread range, as
/// spheres of the link's radius no more than a radius apart along it.
fn open_envelope(model: &crate::hands::HandModel) -> Vec<EnvelopeSphere> {
    let half = model.palm_half;
    let mut spheres = vec![EnvelopeSphere {
        centre: [0.0, 0.0, -half.z],
        radius_m: half.norm(),
    }];
    let (low, high) = model.spread_range;
    let spreads: &[f64] = if high > low { &[low, high] } else { &[low] };
    for finger in &model.fingers {
        let joints = finger.free_joints(finger.actuator.range.0);
        for &spread in spreads {
            for (frame, link) in finger
                .link_frames(spread, &joints)
                .iter()
                .zip(&finger.links)
            {
                let steps = (link.length / link.radius.max(1e-3)).ceil().max(1.0) as usize;
                for k in 0..=steps {
                    let along = link.length * k as f64 / steps as f64;
                    let p = frame * nalgebra::Point3::new(0.0, 0.0, along);
                    spheres.push(EnvelopeSphere {
                        centre: [p.x, p.y, p.z],
                        radius_m: link.radius,
                    });
                }
            }
        }
    }
    spheres
}
