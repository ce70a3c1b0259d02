//! tendon-sim
pub mod agents;
pub mod arms;
pub mod geometry;
pub mod grasp;
pub mod hands;
pub mod kinematics;
pub mod objects;
pub mod outcomes;
pub mod sensors;
pub mod trial;
pub mod truth;
pub mod world;
pub mod world_file;
