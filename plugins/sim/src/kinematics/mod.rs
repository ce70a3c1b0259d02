//! Arm kinematics: DH chains, damped-least-squares inverse kinematics, and speed-limited
//! joint-space and Cartesian motion. Our own math on nalgebra (crates.md §6: no mature DH
//! crate on nalgebra 0.35; the chains are short).

pub mod dh;
pub mod ik;
pub mod motion;

pub use dh::{DhChain, DhLink};
pub use ik::{IkOptions, IkSolution, centring_step, solve_ik, solve_ik_best};
pub use motion::{CartesianMotion, JointMotion, TimedMotion, TrapezoidProfile, resolve_caps};

/// Joint range and speed of one revolute joint.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointLimit {
    /// Lower bound [rad].
    pub lower: f64,
    /// Upper bound [rad].
    pub upper: f64,
    /// Maximum speed [rad/s].
    pub max_speed: f64,
    /// Maximum acceleration [rad/s²] used by the motion profiles.
    pub max_accel: f64,
}

impl JointLimit {
    /// Clamp a joint value into the range.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }

    /// Whether `q` is inside the range (inclusive).
    pub fn contains(&self, q: f64) -> bool {
        q >= self.lower && q <= self.upper
    }
}

/// Errors of the kinematics functions; none of them panics on bad input.
#[derive(Debug, Clone, PartialEq)]
pub enum KinematicsError {
    /// A joint vector of the wrong length.
    WrongJointCount { expected: usize, got: usize },
    /// A NaN or infinite joint value or target.
    NonFinite,
    /// A joint target outside the joint's range.
    OutOfRange {
        joint: usize,
        value: f64,
        lower: f64,
        upper: f64,
    },
    /// Inverse kinematics did not reach the tolerance.
    IkNotConverged {
        position_error: f64,
        orientation_error: f64,
        iterations: usize,
    },
    /// A timed command the controller refuses (a speed over a joint's limit, knots out of
    /// order).
    Refused(String),
}

impl std::fmt::Display for KinematicsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Refused(why) => f.write_str(why),
            Self::WrongJointCount { expected, got } => {
                write!(f, "expected {expected} joint values, got {got}")
            }
            Self::NonFinite => write!(f, "joint values and targets must be finite"),
            Self::OutOfRange {
                joint,
                value,
                lower,
                upper,
            } => write!(
                f,
                "joint {joint} target {value:.4} rad is outside its range [{lower:.4}, {upper:.4}]"
            ),
            Self::IkNotConverged {
                position_error,
                orientation_error,
                iterations,
            } => write!(
                f,
                "inverse kinematics did not converge after {iterations} iterations \
                 (position error {position_error:.4} m, orientation error {orientation_error:.4} rad)"
            ),
        }
    }
}

impl std::error::Error for KinematicsError {}
