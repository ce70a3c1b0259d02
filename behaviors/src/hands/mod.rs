//! What the leaves know of each hand: its finger kinematics, as far as an algorithm needs
//! them. The simulated world has its own model of each hand (`tendon-sim`); the two are kept
//! in agreement by tests, as a real hand's manual and its driver would be.

pub mod bh8;
pub mod t42;

pub use bh8::Bh8;
