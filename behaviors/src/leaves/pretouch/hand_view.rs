//! One consistent view of a BH8 and the arm carrying it: actuators, spread, pad poses and
//! the fingertips' proximity readings. The hand's channels are found by the roles its driver
//! describes (each finger's flexion actuator, the spread, each fingertip's proximity array),
//! not by their positions in its vectors.

use std::sync::Arc;

use nalgebra::Isometry3;
use tendon::transport::api::{DeviceDescription, HandState, JointRole, JointTargets, SensorRole};
use tendon::transport::{ArmClient, CommandId, HandClient, TreeTransport};
use tendon::tree::registry::BuildArgs;

use crate::hands::Bh8;
use crate::hands::bh8::FINGERS;
use crate::leaves::device_moves::{palm_in_tool, pose_to_api, ramp, tool_pose};
use crate::pretouch::calibration::Readings;

/// One consistent view of the hand and the arm.
pub(crate) struct Snapshot {
    pub(crate) hand_sequence: u64,
    pub(crate) actuators: [f64; FINGERS],
    pub(crate) spread: f64,
    pub(crate) efforts: [f64; FINGERS],
    pub(crate) palm: Isometry3<f64>,
    pub(crate) pads: [Isometry3<f64>; FINGERS],
    pub(crate) raw: [Readings; FINGERS],
    /// Sensor 4 of each fingertip (tilted towards the tip), if the hand has it.
    pub(crate) tip: [Option<f64>; FINGERS],
    /// Whether any joint of the hand is moving.
    pub(crate) moving: bool,
}

/// Where a BH8's channels are in its vectors, by the roles its driver describes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Channels {
    /// Each finger's flexion actuator (joint index).
    flexion: [usize; FINGERS],
    /// The spread (joint index).
    spread: usize,
    /// Each fingertip's proximity array (sensor index).
    proximity: [u32; FINGERS],
    /// How many joints the hand has.
    joints: usize,
}

impl Channels {
    /// The channels of the hand `description` describes, or what it lacks.
    fn of(device: &str, description: &DeviceDescription) -> Result<Channels, String> {
        let lacks = |what: &str| {
            format!(
                "hand `{device}` ({}) describes no {what}; the pre-touch leaves need a BH8: \
                 three fingers each closed by a flexion actuator, a spread and a proximity \
                 array on each fingertip",
                description.model
            )
        };
        if description.fingers.len() != FINGERS {
            return Err(lacks("three fingers"));
        }
        let mut flexion = [0; FINGERS];
        let mut proximity = [0; FINGERS];
        for f in 0..FINGERS {
            flexion[f] = description
                .flexion_of(f)
                .ok_or_else(|| lacks(&format!("flexion actuator for finger {f}")))?;
            proximity[f] = description
                .sensor_on(f, SensorRole::Proximity)
                .ok_or_else(|| lacks(&format!("proximity array on finger {f}")))?
                as u32;
        }
        let spread = description
            .joint_with_role(JointRole::Spread)
            .ok_or_else(|| lacks("spread"))?;
        let joints = description.joints.len();
        if joints != FINGERS + 1 {
            return Err(lacks(
                "other joints than the flexion actuators and the spread",
            ));
        }
        Ok(Channels {
            flexion,
            spread,
            proximity,
            joints,
        })
    }
}

/// The hand and arm a pre-touch leaf reads.
pub(crate) struct HandView {
    pub(crate) hand: HandClient,
    pub(crate) arm: ArmClient,
    pub(crate) kin: Bh8,
    channels: Channels,
    /// The palm in the arm's tool frame (the rig's mount).
    mount: Isometry3<f64>,
}

impl HandView {
    pub(crate) fn new(a: &BuildArgs, t: &TreeTransport) -> Result<Self, String> {
        let hand: Arc<str> = a.literal("hand")?;
        let arm: Arc<str> = a.literal("arm")?;
        let hand = t.hand(&hand).map_err(|e| e.to_string())?;
        let channels = match hand.link().info().description.as_ref() {
            Some(description) => Channels::of(hand.device(), description)?,
            None => {
                return Err(format!(
                    "hand `{}` has not described itself yet, so its channels are unknown",
                    hand.device()
                ));
            }
        };
        let mount = palm_in_tool(t, hand.link(), &arm)?;
        Ok(Self {
            hand,
            arm: t.arm(&arm).map_err(|e| e.to_string())?,
            kin: Bh8,
            channels,
            mount,
        })
    }

    /// Moves the palm to `goal` in a straight line at `speed`, reaching it in `ramp_s`: the
    /// arm's tool goes where the palm's mount puts it.
    pub(crate) fn move_palm(
        &self,
        goal: &Isometry3<f64>,
        speed: f64,
        ramp_s: f64,
    ) -> Result<CommandId, String> {
        let tool = goal * self.mount.inverse();
        self.arm
            .move_tool(pose_to_api(&tool), speed, ramp(speed, ramp_s))
            .map_err(|e| e.to_string())
    }

    /// Finger `finger`'s proximity array in `state`, if it reports it.
    pub(crate) fn proximity<'a>(&self, state: &'a HandState, finger: usize) -> Option<&'a [f64]> {
        state
            .sensors
            .iter()
            .find(|a| a.sensor == self.channels.proximity[finger])
            .map(|a| a.values.as_slice())
    }

    /// Targets for the hand: each finger's flexion at `flexion` at `rates`, the spread at
    /// `spread` at `spread_rate`, with at most `force`; in the hand's own joint order.
    pub(crate) fn targets(
        &self,
        flexion: [f64; FINGERS],
        rates: [f64; FINGERS],
        (spread, spread_rate): (f64, f64),
        force: f64,
    ) -> JointTargets {
        let c = &self.channels;
        let mut positions = vec![0.0; c.joints];
        let mut velocities = vec![0.0; c.joints];
        for f in 0..FINGERS {
            positions[c.flexion[f]] = flexion[f];
            velocities[c.flexion[f]] = rates[f];
        }
        positions[c.spread] = spread;
        velocities[c.spread] = spread_rate;
        JointTargets {
            positions,
            velocities,
            efforts: vec![force; c.joints],
        }
    }

    /// Commands the three flexion actuators and then the spread to `positions` at `rate`
    /// with at most `force`.
    pub(crate) fn command(
        &self,
        positions: [f64; FINGERS + 1],
        rate: f64,
        force: f64,
    ) -> Result<(), String> {
        let flexion = [positions[0], positions[1], positions[2]];
        let targets = self.targets(flexion, [rate; FINGERS], (positions[FINGERS], rate), force);
        self.hand
            .move_to(targets)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// Opens the fingers and keeps the spread where it is: the safe state the pre-touch
    /// leaves leave the hand in when they fail or are halted. Best effort: a hand that cannot
    /// be reached is being brought to its safe state by the host anyway.
    pub(crate) fn open(&self, rate: f64, force: f64) {
        let spread = self
            .hand
            .state()
            .ok()
            .and_then(|s| s.value.joints.positions.get(self.channels.spread).copied())
            .unwrap_or(0.0);
        let mut open = [0.0; FINGERS + 1];
        open[FINGERS] = spread;
        let _ = self.command(open, rate, force);
    }

    pub(crate) fn read(&self) -> Result<Snapshot, String> {
        let s = self.hand.state().map_err(|e| e.to_string())?;
        let palm = tool_pose(&self.arm)? * self.mount;
        let device = self.hand.device();
        let c = &self.channels;
        let j = &s.value.joints.positions;
        if j.len() != c.joints {
            return Err(format!(
                "hand `{device}` reports {} joint positions for the {} it describes",
                j.len(),
                c.joints
            ));
        }
        if let Some(bad) = j.iter().find(|v| !v.is_finite()) {
            return Err(format!("hand `{device}` reports a joint position of {bad}"));
        }
        let array = |f: usize| {
            self.proximity(&s.value, f)
                .filter(|v| v.len() >= 3)
                .ok_or_else(|| {
                    format!(
                        "hand `{device}` reports no proximity array {} (finger {f}'s) with at \
                         least three sensors",
                        c.proximity[f]
                    )
                })
        };
        let prox = [array(0)?, array(1)?, array(2)?];
        let actuators = c.flexion.map(|i| j[i]);
        let spread = j[c.spread];
        let effort = |f: usize| {
            s.value
                .joints
                .efforts
                .get(c.flexion[f])
                .copied()
                .unwrap_or(0.0)
        };
        Ok(Snapshot {
            hand_sequence: s.sequence,
            moving: s.value.moving,
            actuators,
            spread,
            efforts: [effort(0), effort(1), effort(2)],
            palm,
            pads: std::array::from_fn(|f| palm * self.kin.pad_in_palm(f, actuators[f], spread)),
            tip: std::array::from_fn(|f| prox[f].get(3).copied()),
            raw: std::array::from_fn(|f| [prox[f][0], prox[f][1], prox[f][2]]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tendon::transport::api::{
        CellLayout, DeviceKind, EffortUnit, FingerGeometry, JointDescription, Rates, SensorLayout,
    };

    /// A BH8 described in an unusual order: the spread first, then the fingers' actuators
    /// in reverse, and the proximity arrays before a strain array.
    fn shuffled_bh8() -> DeviceDescription {
        let rates = Rates {
            default_hz: 100.0,
            max_hz: 1000.0,
            sample_hz: None,
        };
        let mut d = DeviceDescription::new(DeviceKind::Hand, "BH8-shuffled", rates);
        let joint = |name: &str, role| JointDescription {
            name: name.into(),
            min_position: 0.0,
            max_position: 3.0,
            max_velocity: 1.0,
            max_acceleration: 0.0,
            max_effort: 10.0,
            effort_unit: EffortUnit::Newton,
            role,
        };
        d.joints = vec![
            joint("spread", JointRole::Spread),
            joint("F3", JointRole::Flexion),
            joint("F2", JointRole::Flexion),
            joint("F1", JointRole::Flexion),
        ];
        d.fingers = (0..FINGERS)
            .map(|f| FingerGeometry {
                name: format!("F{}", f + 1),
                joints: vec![3 - f],
                link_lengths_m: vec![0.07, 0.058],
            })
            .collect();
        let sensor = |name: String, role, finger| SensorLayout {
            name,
            mounted_on: "fingertip".into(),
            role,
            finger,
            cells: CellLayout::Single,
        };
        d.sensors = (0..FINGERS)
            .rev()
            .map(|f| {
                sensor(
                    format!("F{}_prox", f + 1),
                    SensorRole::Proximity,
                    Some(f as u32),
                )
            })
            .chain([sensor("strain".into(), SensorRole::Strain, Some(0))])
            .collect();
        d
    }

    #[test]
    fn a_bh8s_channels_are_found_by_role_not_position() {
        let c = Channels::of("hand", &shuffled_bh8()).unwrap();
        assert_eq!(c.flexion, [3, 2, 1]);
        assert_eq!(c.spread, 0);
        assert_eq!(c.proximity, [2, 1, 0]);
    }

    #[test]
    fn a_hand_without_a_bh8s_channels_is_refused_by_name() {
        let mut d = shuffled_bh8();
        d.sensors
            .retain(|s| s.finger != Some(1) || s.role != SensorRole::Proximity);
        let err = Channels::of("hand", &d).unwrap_err();
        assert!(err.contains("no proximity array on finger 1"), "{err}");
        let mut d = shuffled_bh8();
        d.joints[0].role = JointRole::Flexion;
        let err = Channels::of("hand", &d).unwrap_err();
        assert!(err.contains("describes no spread"), "{err}");
    }
}
