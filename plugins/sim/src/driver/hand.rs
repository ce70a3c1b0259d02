//! `sim-hand`: actuator positions (where the hand reports them), grip efforts and the hand's
//! own sensor arrays out; actuator targets (one per finger, then the spread if the hand has
//! one) in. Sensor arrays are numbered as `describe()` lists them: one tactile array per
//! finger with cells, then one proximity array per finger with sensors.

use tendon_plugin_api::{
    CellLayout, DeviceCommand, DeviceDescription, DeviceKind, DeviceState, Driver, DriverError,
    EffortUnit, EnvelopeSphere, FingerContact, FingerGeometry, GraspMode, HandCommand, HandState,
    JointDescription, JointRole, JointStates, LinkageJoint, Rates, Reading, SensorArray,
    SensorLayout, SensorRole,
};

use crate::hands::{FingerModel, HandKind, HandReadings};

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
                // Each finger (and the spread) at its own commanded speed; 0 or left out is
                // the drive's full speed. Each finger presses with at most its commanded
                // effort; left out, its drive's limit.
                let speeds = hand
                    .model
                    .fingers
                    .iter()
                    .map(|f| f.actuator.speed)
                    .chain(std::iter::once(hand.model.spread_speed));
                let speed_scales = speeds
                    .enumerate()
                    .map(|(j, top)| match t.velocities.get(j) {
                        Some(v) if v.is_finite() && *v > 0.0 => (v / top).clamp(1e-3, 1.0),
                        _ => 1.0,
                    })
                    .collect();
                let force_limits = (0..n)
                    .map(|j| match t.efforts.get(j) {
                        Some(e) if e.is_finite() => e.max(0.0),
                        _ => f64::INFINITY,
                    })
                    .collect();
                Pending::HandMove {
                    actuators: t.positions[..n].to_vec(),
                    spread: t.positions.get(n).copied(),
                    speed_scales,
                    force_limits,
                }
            }
            DeviceCommand::Hand(HandCommand::Stop) => Pending::HandStop,
            // The simulated hands are active from the start, and the Robotiq stays in the
            // basic mode 004 used throughout: refused, the hand stays healthy.
            DeviceCommand::Hand(HandCommand::Activate) => {
                return Err(DriverError::rejected(format!("{name} needs no activation")));
            }
            DeviceCommand::Hand(HandCommand::SetMode(mode)) => {
                if hand.model.kind == HandKind::Robotiq3f && *mode == GraspMode::Basic {
                    return Ok(());
                }
                return Err(DriverError::rejected(format!(
                    "{name} has no grasp mode {mode:?}"
                )));
            }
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
        let rates = Rates {
            default_hz: 100.0,
            max_hz: 1000.0,
            sample_hz: None,
        };
        let mut d = DeviceDescription::new(
            DeviceKind::Hand,
            format!("sim-hand:{}", self.device.name),
            rates,
        );
        let Ok(w) = lock(&self.device.world) else {
            return d;
        };
        let Ok(hand) = w.hand(&self.device.name) else {
            return d;
        };
        describe_model(&mut d, &hand.model);
        d
    }
}

/// What a driver of `model` says about it: one flexion actuator per finger, then the spread;
/// each link's joint and each spreading finger's base as linkage joints, none measured (the
/// four hands have motor encoders only; 003 and 004 say so of theirs); sensor arrays by
/// role on their fingers; the Robotiq's one grasp mode (004 never changed its scissor axis).
fn describe_model(d: &mut DeviceDescription, model: &crate::hands::HandModel) {
    d.model = format!("sim-hand:{:?}", model.kind);
    d.open_envelope = open_envelope(model);
    let spreads = model.spread_range.1 > model.spread_range.0;
    let spread_joint = model.fingers.len() as u32;
    for (i, f) in model.fingers.iter().enumerate() {
        d.joints.push(JointDescription {
            name: format!("{}_actuator", f.name),
            min_position: f.actuator.range.0,
            max_position: f.actuator.range.1,
            max_velocity: f.actuator.speed,
            max_acceleration: 0.0,
            max_effort: f.actuator.max_force,
            // The model drives each finger by the force it presses at the tip.
            effort_unit: EffortUnit::Newton,
            role: JointRole::Flexion,
        });
        d.fingers.push(FingerGeometry {
            name: f.name.to_string(),
            joints: vec![i],
            link_lengths_m: f.links.iter().map(|l| l.length).collect(),
        });
        let finger = Some(i as u32);
        if let (Some(coupling), true) = (f.spread, spreads) {
            let (low, high) = (
                model.spread_range.0 * coupling.ratio,
                model.spread_range.1 * coupling.ratio,
            );
            d.linkage.push(LinkageJoint {
                name: format!("{}_spread", f.name),
                role: JointRole::Spread,
                finger,
                actuator: spread_joint,
                free_ratio: coupling.sign * coupling.ratio,
                min_position: low.min(high),
                max_position: low.max(high),
                measured: false,
            });
        }
        for (k, link) in f.links.iter().enumerate() {
            d.linkage.push(LinkageJoint {
                name: format!("{}_joint_{}", f.name, k + 1),
                role: JointRole::Flexion,
                finger,
                actuator: i as u32,
                free_ratio: link.free_rate,
                min_position: link.limit.0,
                max_position: link.limit.1,
                measured: false,
            });
        }
    }
    if spreads {
        d.joints.push(JointDescription {
            name: "spread".into(),
            min_position: model.spread_range.0,
            max_position: model.spread_range.1,
            max_velocity: model.spread_speed,
            max_acceleration: 0.0,
            max_effort: 0.0,
            effort_unit: EffortUnit::NewtonMetre,
            role: JointRole::Spread,
        });
    }
    // One array per finger that has cells: the tactile arrays, then the proximity arrays.
    let mut arrays = |role, suffix: &str, cells: &dyn Fn(&FingerModel) -> Vec<[f64; 3]>| {
        for (i, f) in model.fingers.iter().enumerate() {
            let points = cells(f);
            if !points.is_empty() {
                d.sensors.push(SensorLayout {
                    name: format!("{}_{suffix}", f.name),
                    mounted_on: f.name.to_string(),
                    role,
                    finger: Some(i as u32),
                    cells: CellLayout::Points(points),
                });
            }
        }
    };
    arrays(SensorRole::Tactile, "tactile", &|f| {
        f.tactile
            .iter()
            .map(|c| [c.link as f64, c.along, c.across])
            .collect()
    });
    arrays(SensorRole::Proximity, "proximity", &|f| {
        f.proximity
            .iter()
            .map(|p| [p.position.x, p.position.y, p.position.z])
            .collect()
    });
    if model.kind == HandKind::Robotiq3f {
        d.grasp_modes = vec![GraspMode::Basic];
    }
}

/// How far short of its target (actuator rad) a stopped finger is taken to have been
/// stopped by an object, as a Robotiq's firmware decides from its encoder.
const CONTACT_SHORTFALL: f64 = 0.02;

/// What each finger found, as a Robotiq reports it (`gDTA`..`gDTC`): from its actuator's
/// position, target and whether it stopped; nothing the hand could not measure.
fn finger_contacts(readings: &HandReadings) -> Vec<FingerContact> {
    readings
        .actuator_positions
        .iter()
        .zip(&readings.actuator_targets)
        .zip(&readings.finger_done)
        .map(|((&at, &target), &done)| {
            if !done {
                FingerContact::Moving
            } else if (target - at).abs() <= CONTACT_SHORTFALL {
                FingerContact::AtTarget
            } else if target > at {
                FingerContact::StoppedClosing
            } else {
                FingerContact::StoppedOpening
            }
        })
        .collect()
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
            linkage: Vec::new(),
            activated: true,
            mode: (hand.model.kind == HandKind::Robotiq3f).then_some(GraspMode::Basic),
            contact: if hand.model.kind == HandKind::Robotiq3f {
                finger_contacts(r)
            } else {
                Vec::new()
            },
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hands::{bh8, robotiq3f};
    use crate::world_file::RobotiqPadsSpec;

    fn described(model: &crate::hands::HandModel) -> DeviceDescription {
        let rates = Rates {
            default_hz: 100.0,
            max_hz: 1000.0,
            sample_hz: None,
        };
        let mut d = DeviceDescription::new(DeviceKind::Hand, "", rates);
        describe_model(&mut d, model);
        d
    }

    #[test]
    fn a_bh8_has_four_actuators_and_eight_joints_found_by_role() {
        let d = described(&bh8::model());
        assert_eq!(d.problem(), None);
        assert_eq!(d.joints.len(), 4);
        assert_eq!(d.linkage.len(), 8, "{:#?}", d.linkage);
        assert_eq!(d.measured_linkage(), 0);
        assert_eq!(d.joint_with_role(JointRole::Spread), Some(3));
        for f in 0..3 {
            assert_eq!(d.flexion_of(f), Some(f));
            let prox = d.sensor_on(f, SensorRole::Proximity).unwrap();
            assert_eq!(d.sensors[prox].mounted_on, d.fingers[f].name);
        }
        // The outer link follows its actuator at a third of its rate while free, and only
        // fingers 1 and 2 spread.
        let outer = d.linkage.iter().find(|j| j.name == "F1_joint_2").unwrap();
        assert_eq!((outer.actuator, outer.free_ratio), (0, bh8::OUTER_COUPLING));
        let spreading: Vec<_> = d
            .linkage
            .iter()
            .filter(|j| j.role == JointRole::Spread)
            .map(|j| (j.finger, j.actuator))
            .collect();
        assert_eq!(spreading, [(Some(0), 3), (Some(1), 3)]);
    }

    #[test]
    fn the_robotiq_reports_its_mode_and_what_each_finger_found() {
        let d = described(&robotiq3f::model(RobotiqPadsSpec::RobotiqPads));
        assert_eq!(d.problem(), None);
        assert_eq!(d.grasp_modes, [GraspMode::Basic]);
        assert_eq!(d.joint_with_role(JointRole::Spread), None);
        assert_eq!(d.sensor_on(2, SensorRole::Tactile), Some(2));
        let readings = HandReadings {
            actuator_positions: vec![0.5, 1.2, 0.3, 0.0],
            actuator_targets: vec![1.5, 1.2, 0.0, 0.0],
            finger_done: vec![true, true, true, false],
            ..HandReadings::default()
        };
        assert_eq!(
            finger_contacts(&readings),
            [
                FingerContact::StoppedClosing,
                FingerContact::AtTarget,
                FingerContact::StoppedOpening,
                FingerContact::Moving,
            ]
        );
    }
}
