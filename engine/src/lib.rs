//! # tendon — a behaviour-tree task engine for robot grasping
//!
//! A task is a declarative RON tree file ([`file`]); it is validated before anything moves,
//! built into a [`tree::Tree`] of nodes with a typed blackboard, and ticked at a fixed rate
//! on one clock by the [`runtime`]. Hardware comes from driver plugins run by the host.
//!
//! The semantics of every built-in node are in the table of `docs/semantics.md`, included
//! below, and each row has a test in `engine/tests/semantics.rs`.
#![doc = include_str!("../docs/semantics.md")]

pub mod file;
pub mod host;
pub mod runtime;
pub mod session;
pub mod trace;
pub mod transport;
pub mod tree;
