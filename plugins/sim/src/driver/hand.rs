//! `sim-hand`: actuator positions (where the hand reports them), grip efforts and the hand's
//! own sensor arrays out; actuator targets (one per finger, then the spread if the hand has
//! one) in. Sensor arrays are numbered as `describe()` lists them: one tactile array per
//! finger with cells, then one proximity array per finger with sensors.

use tendon_plugin_api::{
    CellLayout, DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError,
    FingerGeometry, HandCommand, HandState, JointDescription, JointStates, Rates, SensorArray,
    SensorLayout,
};

use super::{CONFIG_SCHEMA, SharedWorld, SimDeviceConfig, lock, session};

/// A simulated hand of the world.
pub struct SimHand {
    world: SharedWorld,
    name: String,
}

impl Driver for SimHand {
    const NAME: &'static std::ffi::CStr = c"sim-hand";
    const KIND: DeviceKind = DeviceKind::Hand;
    const CONFIG_SCHEMA: &'static std::ffi::CStr = CONFIG_SCHEMA;
    type Config = SimDeviceConfig;

    fn open(config: SimDeviceConfig) -> Result<Self, DriverError> {
        let world = session(&config.world, config.seed)?;
        lock(&world)?
            .hand(&config.device)
            .map_err(|e| DriverError::new(e.to_string()))?;
        Ok(Self {
            world,
            name: config.device,
        })
    }

    fn start(&mut self) -> Result<(), DriverError> {
        Ok(())
    }

    fn read(&mut self) -> Result<DeviceState, DriverError> {
        let w = lock(&self.world)?;
        let hand = w
            .hand(&self.name)
            .map_err(|e| DriverError::new(e.to_string()))?;
        let r = &hand.readings;
        let mut positions = r.actuator_positions.clone();
        if hand.model.spread_range.1 > hand.model.spread_range.0 {
            positions.push(r.spread);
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
        Ok(DeviceState::Hand(HandState {
            joints: JointStates {
                positions,
                velocities: Vec::new(),
                efforts: hand.fingers.iter().map(|f| f.drive_force).collect(),
            },
            sensors,
            moving: !r.finger_done.iter().all(|d| *d),
        }))
    }

    fn write(&mut self, command: &DeviceCommand) -> Result<(), DriverError> {
        let mut w = lock(&self.world)?;
        let hand = w
            .hand_mut(&self.name)
            .map_err(|e| DriverError::new(e.to_string()))?;
        let n = hand.fingers.len();
        match command {
            DeviceCommand::Hand(HandCommand::Move(t)) => {
                if t.positions.len() < n || t.positions.iter().any(|v| !v.is_finite()) {
                    return Err(DriverError::new(format!(
                        "{} needs {n} finite actuator targets",
                        self.name
                    )));
                }
                hand.command_actuators(&t.positions[..n]);
                if let Some(s) = t.positions.get(n) {
                    hand.command_spread(*s);
                }
                let scale = t
                    .velocities
                    .iter()
                    .zip(&hand.model.fingers)
                    .map(|(v, f)| v.abs() / f.actuator.speed)
                    .fold(0.0, f64::max);
                hand.set_speed_scale(if scale > 0.0 { scale } else { 1.0 });
                Ok(())
            }
            DeviceCommand::Hand(HandCommand::Stop) => {
                let here: Vec<f64> = hand.fingers.iter().map(|f| f.actuator).collect();
                hand.command_actuators(&here);
                Ok(())
            }
            other => Err(DriverError::new(format!(
                "sim-hand takes hand commands, not {}",
                other.kind()
            ))),
        }
    }

    fn stop(&mut self) -> Result<(), DriverError> {
        self.write(&DeviceCommand::Hand(HandCommand::Stop))
    }

    fn describe(&self) -> DeviceDescription {
        let mut d = DeviceDescription {
            kind: DeviceKind::Hand,
            model: format!("sim-hand:{}", self.name),
            joints: Vec::new(),
            fingers: Vec::new(),
            sensors: Vec::new(),
            rates: Rates {
                default_hz: 100.0,
                max_hz: 1000.0,
            },
        };
        let Ok(w) = lock(&self.world) else { return d };
        let Ok(hand) = w.hand(&self.name) else {
            return d;
        };
        d.model = format!("sim-hand:{:?}", hand.model.kind);
        for (i, f) in hand.model.fingers.iter().enumerate() {
            d.joints.push(JointDescription {
                name: format!("{}_actuator", f.name),
                min_position: f.actuator.range.0,
                max_position: f.actuator.range.1,
                max_velocity: f.actuator.speed,
                max_effort: f.actuator.max_force,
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
                max_effort: 0.0,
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
