//! The grasping behaviours of tendon (see `../shared/SEEDS-DIGEST.md`).
//!
//! Algorithms live in plain modules that depend on nalgebra only; the behaviour-tree
//! wrappers that bind them to ports and devices live in `leaves/`. The leaves arrive with
//! their issues (pre-touch, classification, stability, handover); this crate is the home
//! they plug into.

pub mod classify;
pub mod hands;
pub mod leaves;

pub mod pretouch;

use tendon::tree::Registry;

/// Adds the grasping leaves of this crate to `registry`.
pub fn register(registry: &mut Registry) {
    leaves::register(registry);
}

/// The built-in nodes plus every grasping leaf: the registry `tendon` loads trees with.
pub fn registry() -> Registry {
    let mut r = Registry::with_builtins();
    register(&mut r);
    r
}

/// README.md's Rust example, compiled with the doctests so that it cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeExamples;
