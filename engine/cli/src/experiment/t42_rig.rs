//! 002's rig, simulated at the hand level: the T42 clamped in place, an object standing
//! between its fingers, one open-loop grasp (270° over 3.25 s, held 250 ms) logged at
//! 100 Hz from the hand's own sensors (actuator targets and positions, TakkTile cells).
//!
//! The object stands still: this rig does not push it, so 002's "case 1" (a finger pushing
//! an offset object to the centre before the other arrives) is not reproduced, and an
//! object too wide for the open hand starts pressed between the fingers. The hand's cells
//! are the ideal instance (no dead cells or crosstalk draw; noise 0.01 N).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tendon_behaviors::classify::record::{GraspRecord, RecordLayout};
use tendon_sim::hands::{Hand, Obstacle, ObstacleId, t42};
use tendon_sim::objects::ShapeSpec;

/// Log period (002: 100 Hz).
pub const PERIOD: f64 = 0.01;
/// Samples after the first: the 3.25 s close and the 250 ms hold.
pub const SAMPLES: usize = 350;
/// The last sample of the close.
pub const CLOSE_END: usize = 325;

/// An object standing between the fingers: its axis (the world's z) along the palm's y,
/// across the closing plane; turned `yaw` about that axis, `offset` m to one finger's
/// side, `gap` m clear of the palm.
#[derive(Debug, Clone, Serialize)]
pub struct Placement {
    pub shape: ShapeSpec,
    /// Contact stiffness (N/m).
    pub stiffness: f64,
    pub gap: f64,
    pub offset: f64,
    pub yaw: f64,
}

impl Placement {
    fn orientation(&self) -> UnitQuaternion<f64> {
        let upright =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.yaw) * upright
    }

    /// The object's pose in the palm frame.
    pub fn pose(&self) -> Isometry3<f64> {
        let turned = Isometry3::from_parts(Translation3::identity(), self.orientation());
        let (lo, _) = self.shape.geometry().aabb(&turned);
        Isometry3::from_parts(
            Translation3::new(self.offset, 0.0, self.gap - lo.z),
            self.orientation(),
        )
    }

    /// The object's extent along the line between the fingers (m).
    pub fn width(&self) -> f64 {
        let (lo, hi) = self.shape.geometry().aabb(&self.pose());
        hi.x - lo.x
    }
}

/// One open-loop grasp: the hand's record and the simulator's joint angles at each sample
/// (the experiment's ground truth, for 002's video-frame calibration and for checks).
pub struct Grasp {
    pub record: GraspRecord,
    pub joints: Vec<[[f64; 2]; 2]>,
}

/// Grasps `object` (or nothing) with the hand's sensor noise drawn from `seed`.
pub fn grasp(object: Option<&Placement>, seed: u64) -> Grasp {
    let mut hand = Hand::new(t42::model());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let geometry = object.map(|p| p.shape.geometry());
    let obstacles: Vec<Obstacle<'_>> = match (object, &geometry) {
        (Some(p), Some(g)) => vec![Obstacle::matte(
            ObstacleId::Object(0),
            g,
            p.pose(),
            p.stiffness,
        )],
        _ => Vec::new(),
    };
    let cells = hand.model.fingers.iter().map(|f| f.tactile.len()).sum();
    let mut record = GraspRecord::new(
        PERIOD,
        RecordLayout {
            actuators: 2,
            cells,
        },
    );
    let mut joints = Vec::with_capacity(SAMPLES + 1);
    let rate = t42::STROKE / t42::CLOSE_TIME;
    let palm = Isometry3::identity();
    for k in 0..=SAMPLES {
        let target = (rate * k as f64 * PERIOD).min(t42::STROKE);
        let dt = if k > 0 { PERIOD } else { 0.0 };
        hand.command_actuators(&[target, target]);
        hand.step(dt, &palm, &obstacles, &mut rng);
        let r = &hand.readings;
        record
            .push(
                &[target, target],
                &r.actuator_positions,
                &r.tactile.concat(),
            )
            .expect("the hand's own readings fit its record");
        joints.push([0, 1].map(|f| [hand.fingers[f].joints[0], hand.fingers[f].joints[1]]));
    }
    Grasp { record, joints }
}
