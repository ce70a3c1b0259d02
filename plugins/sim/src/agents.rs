//! Scripted agents: the people and accidents of the experiments, as scripts with times and
//! forces — never reacting to which behaviour runs.
//!
//! - **Receiver** (003 handover tests): from `start`, once the object is in a hand, a person
//!   takes hold of it and pulls along `direction` with a piecewise-linear force profile,
//!   while carrying `weight_share` of the object's weight (a receiver lifting the object
//!   unloads the hand: F_z drops). If the hand lets go while the receiver holds the
//!   object, the receiver has it: handed over.
//! - **Push** (003 perturbation test): a force on the hand for a while (someone pushing the
//!   arm); the F/T sensor feels it.
//! - **Drop** (003 fall test, "dropped in front of the optical sensor"): at `at`, the object
//!   is released at `pose` with `velocity` and falls freely past the palm.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::objects::PoseSpec;
use crate::world_file::RobotSpec;

/// An agent as written in a world file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum AgentSpec {
    /// A receiver pulling on a held object.
    Receiver {
        /// Object name.
        object: String,
        /// Earliest time the receiver takes hold [s].
        start: f64,
        /// Pull direction, world frame (normalised).
        direction: (f64, f64, f64),
        /// (time since taking hold [s], force [N]) points; linear in between, last value held.
        profile: Vec<(f64, f64)>,
        /// Fraction of the object's weight the receiver carries once holding (0..1).
        #[serde(default)]
        weight_share: f64,
    },
    /// A push on a robot's hand.
    Push {
        /// Robot (arm) name.
        robot: String,
        /// Start [s].
        start: f64,
        /// Duration [s].
        duration: f64,
        /// Force, world frame [N].
        force: (f64, f64, f64),
    },
    /// An object released to fall.
    Drop {
        /// Object name.
        object: String,
        /// Time [s].
        at: f64,
        /// Pose at release, world frame.
        pose: PoseSpec,
        /// Initial velocity [m/s].
        #[serde(default)]
        velocity: (f64, f64, f64),
    },
}

impl AgentSpec {
    /// The name a validation error points at.
    pub fn anchor(&self) -> &str {
        match self {
            Self::Receiver { object, .. } | Self::Drop { object, .. } => object,
            Self::Push { robot, .. } => robot,
        }
    }

    /// Check references and numbers.
    pub fn validate(&self, objects: &[&str], robots: &[RobotSpec]) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            Self::Receiver {
                object,
                start,
                direction,
                profile,
                weight_share,
            } => {
                if !objects.contains(&object.as_str()) {
                    return Err(format!("receiver: no object named \"{object}\""));
                }
                let d = Vector3::new(direction.0, direction.1, direction.2);
                if !finite(&[*start, *weight_share]) || !finite(d.as_slice()) || d.norm() < 1e-9 {
                    return Err(
                        "receiver: start, weight_share and a non-zero direction must be finite"
                            .into(),
                    );
                }
                if !(0.0..=1.0).contains(weight_share) {
                    return Err(format!(
                        "receiver: weight_share must be in [0, 1], got {weight_share}"
                    ));
                }
                if profile.is_empty() {
                    return Err(
                        "receiver: the force profile needs at least one (time, force) point".into(),
                    );
                }
                if profile.windows(2).any(|w| w[1].0 < w[0].0)
                    || profile.iter().any(|p| !finite(&[p.0, p.1]))
                {
                    return Err("receiver: profile times must be finite and increasing".into());
                }
                Ok(())
            }
            Self::Push {
                robot,
                start,
                duration,
                force,
            } => {
                if !robots.iter().any(|r| &r.name == robot) {
                    return Err(format!("push: no robot named \"{robot}\""));
                }
                if !finite(&[*start, *duration, force.0, force.1, force.2]) || *duration < 0.0 {
                    return Err("push: start, duration (≥ 0) and force must be finite".into());
                }
                Ok(())
            }
            Self::Drop {
                object,
                at,
                velocity,
                ..
            } => {
                if !objects.contains(&object.as_str()) {
                    return Err(format!("drop: no object named \"{object}\""));
                }
                if !finite(&[*at, velocity.0, velocity.1, velocity.2]) {
                    return Err("drop: time and velocity must be finite".into());
                }
                Ok(())
            }
        }
    }
}

/// Force of a piecewise-linear profile at time `t` since its start.
pub fn profile_force(profile: &[(f64, f64)], t: f64) -> f64 {
    let Some(first) = profile.first() else {
        return 0.0;
    };
    if t <= first.0 {
        return if t < first.0 { 0.0 } else { first.1 };
    }
    for w in profile.windows(2) {
        let (a, b) = (w[0], w[1]);
        if t <= b.0 {
            let span = b.0 - a.0;
            return if span > 0.0 {
                a.1 + (b.1 - a.1) * (t - a.0) / span
            } else {
                b.1
            };
        }
    }
    profile.last().map_or(0.0, |p| p.1)
}

/// A receiver's runtime state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReceiverState {
    /// Object index.
    pub object: usize,
    /// Time it took hold, if it has.
    pub holding_since: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_is_piecewise_linear_and_holds_its_last_value() {
        let p = [(0.0, 0.0), (1.0, 4.0), (2.0, 4.0), (3.0, 10.0)];
        assert_eq!(profile_force(&p, -0.5), 0.0);
        assert!((profile_force(&p, 0.5) - 2.0).abs() < 1e-12);
        assert!((profile_force(&p, 1.5) - 4.0).abs() < 1e-12);
        assert!((profile_force(&p, 2.5) - 7.0).abs() < 1e-12);
        assert_eq!(profile_force(&p, 10.0), 10.0);
    }
}
