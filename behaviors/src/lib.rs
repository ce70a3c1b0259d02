//! The grasping behaviours of tendon (see `../shared/SEEDS-DIGEST.md`).
//!
//! Algorithms live in plain modules that depend on nalgebra only; the behaviour-tree
//! wrappers that bind them to ports and devices live in `leaves/`. The leaves arrive with
//! their issues (pre-touch, classification, stability, handover); this crate is the home
//! they plug into.
