//! What `EstimatePose` writes to the blackboard for `PreTouchClose` and reports.

use serde::{Deserialize, Serialize};
use tendon::tree::value::Value;

/// The blackboard type name of [`SurfaceEstimate`].
pub const SURFACE_ESTIMATE: &str = "SurfaceEstimate";

/// What `EstimatePose` writes each cycle: per finger, the belief's estimate of the surface
/// in front of it (`None` until the finger's sensors have seen something).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SurfaceEstimate {
    pub fingers: Vec<Option<FingerSurface>>,
}

/// One finger's surface estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerSurface {
    /// Observations combined so far.
    pub updates: u64,
    /// The expected surface pose seen from the finger's pad now: distance (m), x_rot, z_rot
    /// (rad) (000 §III).
    pub d: f64,
    pub x_rot: f64,
    pub z_rot: f64,
    /// The same in the finger's pad frame at its first observation, the frame the belief
    /// lives in (000 eq. 3).
    pub reference: [f64; 3],
    /// Standard deviations of (d, x_rot, z_rot) under the belief: the estimate's spread.
    pub spread: [f64; 3],
    /// A point of the estimated plane and its unit normal (towards the finger), world.
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

impl SurfaceEstimate {
    /// The estimate on a blackboard value, if it holds one.
    pub fn from_value(v: &Value) -> Option<&SurfaceEstimate> {
        match v {
            Value::Data(_, d) => d.as_any().downcast_ref(),
            _ => None,
        }
    }
}
