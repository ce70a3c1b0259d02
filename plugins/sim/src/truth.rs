//! Ground truth (`sim/truth`): what really happened, for tests and reports only — leaves
//! never see it. Object poses and motion states, hand contacts, and the outcome flags the
//! reports need (lifted, dropped, handed over, caught after a drop, displaced and knocked
//! over by a push).

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::hands::ObstacleId;
use crate::objects::ObjectMotion;

/// Truth about one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Name.
    pub name: String,
    /// World pose.
    pub pose: Isometry3<f64>,
    /// Velocity [m/s].
    pub velocity: Vector3<f64>,
    /// Motion state.
    pub motion: ObjectMotion,
    /// Height of the object frame above where it first rested [m].
    pub height_above_rest: f64,
    /// Currently held and at least `LIFT_HEIGHT` above its rest height.
    pub lifted: bool,
    /// Was ever lifted.
    pub ever_lifted: bool,
    /// Fell out of a hand after being held (not into a receiver's hands).
    pub dropped: bool,
    /// Taken by the receiver.
    pub handed_over: bool,
    /// Released by a Drop agent and later held by a hand.
    pub caught: bool,
    /// Slipping in the hand in the last step.
    pub slipping: bool,
    /// Displacement of the centre of mass from where the object was first placed [m]
    /// (pushes, knocks, lifts, drops alike); see [`ObjectTruth::pushed_distance`].
    pub displacement: Vector3<f64>,
    /// Was moved by a push (slid or knocked over) while free on the table.
    pub pushed: bool,
    /// Was knocked over by a push (turned 90° about a support edge onto its side).
    pub knocked_over: bool,
}

impl ObjectTruth {
    /// Horizontal distance of the centre of mass from where the object was first placed [m]
    /// ("pushed 2.3 cm").
    pub fn pushed_distance(&self) -> f64 {
        self.displacement.xy().norm()
    }
}

/// Truth about one hand contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactTruth {
    /// Hand name.
    pub hand: String,
    /// Finger name ("palm" for the palm).
    pub finger: String,
    /// Link index.
    pub link: usize,
    /// What is touched.
    pub obstacle: ObstacleId,
    /// Contact point, world.
    pub point: Point3<f64>,
    /// Normal force [N].
    pub force: f64,
}

/// Everything at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Objects, in world-file order.
    pub objects: Vec<ObjectTruth>,
    /// Hand contacts.
    pub contacts: Vec<ContactTruth>,
    /// Finger joint angles per hand, per finger [rad].
    pub finger_joints: Vec<(String, Vec<Vec<f64>>)>,
}

impl Truth {
    /// Truth about the object named `name`.
    pub fn object(&self, name: &str) -> Option<&ObjectTruth> {
        self.objects.iter().find(|o| o.name == name)
    }
}

/// Height above rest that counts as lifted [m].
pub const LIFT_HEIGHT: f64 = 0.02;
