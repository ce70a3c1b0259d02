//! Ground truth (`sim/truth`): what really happened, for tests and reports only — leaves
//! never see it. Object poses and motion states, hand contacts, and the outcome flags the
//! reports need (lifted, dropped, handed over, caught after a drop, displaced and knocked
//! over by a push), and the outcome verdicts of [`crate::outcomes`].
//!
//! ## JSON (`sim/truth`, embedded in `tendon run --report`)
//!
//! The serde encoding of [`Truth`]; field names are stable: `time`, `steps`, `objects`
//! ([`ObjectTruth`]), `contacts` ([`ContactTruth`]), `finger_joints`, and `outcomes`
//! ([`Outcomes`]):
//!
//! ```json
//! "outcomes": {
//!   "shake_test": {"amplitude": 0.05, "strokes": 6, "speed": 0.5, "acceleration": 12.0, "dt": 0.002},
//!   "objects": [
//!     {"name": "tomato_soup_can", "handed_over": false, "fall_caught": false,
//!      "shake_stable": true, "shake_slipped": false, "shake_error": null}
//!   ]
//! }
//! ```
//!
//! One entry per object, in world-file order. `handed_over` is
//! [`crate::outcomes::handover_completed`], `fall_caught` is [`crate::outcomes::fall_caught`].
//! `shake_stable` / `shake_slipped` are the verdict of [`crate::outcomes::lift_and_shake`] with
//! the default [`ShakeTest`] (`shake_test`), run by the arm of the holding hand on a **clone**
//! of the world (the hand keeping its current command, agents acting by time as usual): the
//! run itself is not touched. They are `null` unless the object is `lifted` now, and in
//! [`crate::world::World::state_truth`] (the per-step snapshot, which skips the shake);
//! `shake_error` says why the shake could not be run (a move the arm refused), else `null`.
//! Everything comes from the physical model, never from which tree runs.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::hands::ObstacleId;
use crate::objects::ObjectMotion;
use crate::outcomes::ShakeTest;

/// Truth about one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Name.
    pub name: String,
    /// World pose.
    pub pose: Isometry3<f64>,
    /// Velocity [m/s].
    pub velocity: Vector3<f64>,
    /// Motion state (JSON `"Resting"`, `"Falling"`, `{"Held": {"hand": 0}}`,
    /// `"WithReceiver"`, or `"Fixed"` for a fixed object — a fixture that never moves, whose
    /// `lifted`, `ever_lifted`, `dropped`, `pushed` and `knocked_over` are always false).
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
    /// Outcome verdicts (absent in truth JSON written before they existed: empty).
    #[serde(default)]
    pub outcomes: Outcomes,
}

/// The outcome checks of reports, per object (see the module docs for the JSON).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Outcomes {
    /// The shake test the `shake_*` verdicts ran.
    pub shake_test: ShakeTest,
    /// One per object, in world-file order.
    pub objects: Vec<ObjectOutcome>,
}

/// Outcome verdicts about one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectOutcome {
    /// Object name.
    pub name: String,
    /// The receiver ended up with it ([`crate::outcomes::handover_completed`]).
    pub handed_over: bool,
    /// Released by a Drop agent and held by a hand now ([`crate::outcomes::fall_caught`]).
    pub fall_caught: bool,
    /// Lift-and-shake verdict on a clone of the world: still lifted in the hand after the
    /// shake. `None` unless the object is lifted now (or in a per-step snapshot).
    pub shake_stable: Option<bool>,
    /// It slipped in the hand during that shake. `None` when `shake_stable` is.
    pub shake_slipped: Option<bool>,
    /// Why the shake could not be run, if it could not (then the verdicts are `None`).
    pub shake_error: Option<String>,
}

impl Outcomes {
    /// The verdicts about the object named `name`.
    pub fn object(&self, name: &str) -> Option<&ObjectOutcome> {
        self.objects.iter().find(|o| o.name == name)
    }
}

impl Truth {
    /// Truth about the object named `name`.
    pub fn object(&self, name: &str) -> Option<&ObjectTruth> {
        self.objects.iter().find(|o| o.name == name)
    }
}

/// Height above rest that counts as lifted [m].
pub const LIFT_HEIGHT: f64 = 0.02;
