//! One consistent view of a BH8 and the arm carrying it: actuators, spread, pad poses and
//! the fingertips' proximity readings.

use std::sync::Arc;

use nalgebra::Isometry3;
use tendon::transport::api::JointTargets;
use tendon::transport::{ArmClient, HandClient, TreeTransport};
use tendon::tree::registry::BuildArgs;

use crate::hands::Bh8;
use crate::hands::bh8::FINGERS;
use crate::leaves::device_moves::tool_pose;
use crate::pretouch::calibration::Readings;

/// One consistent view of the hand and the arm.
pub(super) struct Snapshot {
    pub(super) hand_sequence: u64,
    pub(super) actuators: [f64; FINGERS],
    pub(super) spread: f64,
    pub(super) efforts: [f64; FINGERS],
    pub(super) palm: Isometry3<f64>,
    pub(super) pads: [Isometry3<f64>; FINGERS],
    pub(super) raw: [Readings; FINGERS],
    /// Sensor 4 of each fingertip (tilted towards the tip), if the hand has it.
    pub(super) tip: [Option<f64>; FINGERS],
    /// Whether any joint of the hand is moving.
    pub(super) moving: bool,
}

/// The hand and arm a pre-touch leaf reads.
pub(super) struct HandView {
    pub(super) hand: HandClient,
    pub(super) arm: ArmClient,
    pub(super) kin: Bh8,
}

impl HandView {
    pub(super) fn new(a: &BuildArgs, t: &TreeTransport) -> Result<Self, String> {
        let hand: Arc<str> = a.literal("hand")?;
        let arm: Arc<str> = a.literal("arm")?;
        Ok(Self {
            hand: t.hand(&hand).map_err(|e| e.to_string())?,
            arm: t.arm(&arm).map_err(|e| e.to_string())?,
            kin: Bh8,
        })
    }

    /// Commands the hand's joints — the three flexion actuators, then the spread — at
    /// `rate` with at most `force`.
    pub(super) fn command(
        &self,
        positions: [f64; FINGERS + 1],
        rate: f64,
        force: f64,
    ) -> Result<(), String> {
        self.hand
            .move_to(JointTargets {
                positions: positions.to_vec(),
                velocities: vec![rate; FINGERS + 1],
                efforts: vec![force; FINGERS + 1],
            })
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// Opens the fingers and keeps the spread where it is: the safe state the pre-touch
    /// leaves leave the hand in when they fail or are halted. Best effort: a hand that cannot
    /// be reached is being brought to its safe state by the host anyway.
    pub(super) fn open(&self, rate: f64, force: f64) {
        let spread = self
            .hand
            .state()
            .ok()
            .and_then(|s| s.value.joints.positions.get(FINGERS).copied())
            .unwrap_or(0.0);
        let mut open = [0.0; FINGERS + 1];
        open[FINGERS] = spread;
        let _ = self.command(open, rate, force);
    }

    pub(super) fn read(&self) -> Result<Snapshot, String> {
        let s = self.hand.state().map_err(|e| e.to_string())?;
        let palm = tool_pose(&self.arm)?;
        let device = self.hand.device();
        let j = &s.value.joints.positions;
        if j.len() < FINGERS + 1 || j.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "hand `{device}` reports {} joint positions; a BH8 has {} (three flexion \
                 actuators and the spread)",
                j.len(),
                FINGERS + 1
            ));
        }
        let arrays = &s.value.sensors;
        if arrays.len() < FINGERS
            || arrays[arrays.len() - FINGERS..]
                .iter()
                .any(|a| a.values.len() < 3)
        {
            return Err(format!(
                "hand `{device}` reports no fingertip proximity arrays (three arrays of at \
                 least three sensors expected as its last sensor arrays)"
            ));
        }
        let prox = &arrays[arrays.len() - FINGERS..];
        let actuators = [j[0], j[1], j[2]];
        let spread = j[FINGERS];
        let effort = |f: usize| s.value.joints.efforts.get(f).copied().unwrap_or(0.0);
        Ok(Snapshot {
            hand_sequence: s.sequence,
            moving: s.value.moving,
            actuators,
            spread,
            efforts: [effort(0), effort(1), effort(2)],
            palm,
            pads: std::array::from_fn(|f| palm * self.kin.pad_in_palm(f, actuators[f], spread)),
            tip: std::array::from_fn(|f| prox[f].values.get(3).copied()),
            raw: std::array::from_fn(|f| {
                let v = &prox[f].values;
                [v[0], v[1], v[2]]
            }),
        })
    }
}
