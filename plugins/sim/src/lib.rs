//! tendon-sim
pub mod arms;
pub mod kinematics;
