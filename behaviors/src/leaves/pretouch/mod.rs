//! The pre-touch leaves of 000 — `Approach`, `EstimatePose`, `PreTouchClose`, and
//! `MeasureReflectivity` for a new object — binding the algorithms of [`crate::pretouch`] to a
//! hand with fingertip proximity sensors and its arm.
//!
//! A reactive grasp in a tree (`trees/pretouch_grasp.ron`):
//!
//! ```text
//! Sequence
//!   MoveArmJoints                   a palm-down ready pose
//!   Retry(attempts: 2)              a failed close opens the hand; try again from {palm}
//!     Approach                      pre-grasp pose, then the straight final segment
//!     Timeout(Parallel(success_count: 1))
//!       EstimatePose  ──{surfaces}──► PreTouchClose     both end when the close succeeds
//!   MoveHand                        close on the object
//!   MoveTool                        lift
//!   HandHolds                       still holding something?
//! ```
//!
//! `trees/pretouch_grasp_fallback.ron` puts a blind close behind the retry (`Fallback`), for
//! objects the sensors cannot see; `trees/pretouch_grasp_new_object.ron` runs
//! `MeasureReflectivity` before it, for an object whose reflectivity is not known.
//!
//! The hand is a Barrett BH8 ([`crate::hands::Bh8`]): its state gives the three flexion
//! actuators and the spread, and its last three sensor arrays are the fingertips' proximity
//! sensors 1–4 (sensor 4 is not used for pose, as in 000). The arm's tool frame must be the
//! palm frame (the rig's tool frame set to the palm), since the pad frames are computed from
//! it. The calibration file is loaded once per process and tabulated for the default belief
//! grid ([`crate::pretouch::PoseGrid::default_belief`]); its path (a `path` port) is
//! relative to the tree file that names it.

mod approach;
mod estimate_pose;
pub(crate) mod hand_view;
mod measure_reflectivity;
mod model;
mod opening;
mod pretouch_close;
mod surfaces;

pub use approach::approach;
pub use estimate_pose::{EstimatePose, estimate_pose};
pub use measure_reflectivity::{MeasureReflectivity, measure_reflectivity};
pub use model::{ProximityModel, StartGate};
pub use pretouch_close::{PreTouchClose, pretouch_close};
pub use surfaces::{FingerSurface, SURFACE_ESTIMATE, SurfaceEstimate};

use std::path::Path;
use std::sync::Arc;

use tendon::transport::TreeTransport;
use tendon::tree::node::{Ctx, Status};
use tendon::tree::ports::Input;
use tendon::tree::registry::BuildArgs;

use crate::pretouch::calibration::Reflectivity;

fn calibration(a: &BuildArgs) -> Result<Arc<ProximityModel>, String> {
    let path: Arc<str> = a.literal("calibration")?;
    ProximityModel::load(Path::new(&*path)).map_err(|e| format!("`calibration`: {e}"))
}

/// The object's reflectivity from the `reflectivity` port (relative to the calibration
/// surface), as the model's peak reading scaled by it.
fn reflectivity(
    model: &ProximityModel,
    port: &Input<f64>,
    ctx: &Ctx,
) -> Result<Reflectivity, String> {
    let relative = port.get(ctx.bb).map_err(|e| e.to_string())?;
    Reflectivity::from_peak(model.reference.peak * relative).ok_or_else(|| {
        format!("`reflectivity` must be a positive brightness relative to the calibration surface, not {relative}")
    })
}

fn fail(t: &TreeTransport, name: &str, reason: &str) -> Status {
    t.report_failure(name, reason);
    Status::Failure
}
