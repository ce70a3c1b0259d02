//! Single-grasp object classification (seed 002: two ReFlex fingers on a Yale OpenHand T42
//! base, 8 TakkTile cells per finger, no joint sensors).
//!
//! Plain modules that know nothing of trees or devices:
//! - [`record`]: the grasp record, actuator targets, positions and cell readings over time;
//! - [`features`]: t1, t2 and the features taken at them (002 §5.2.2);
//! - [`dataset`]: labelled feature rows;
//! - [`tree`], [`forest`]: Breiman's random forest with out-of-bag error and out-of-bag
//!   permutation importance (002 §5.2);
//! - [`kinematics`]: joint angles without joint sensors, by 002's mode-switching estimator,
//!   and the fit of its gains (002 §5.3.1);
//! - [`contacts`]: SC(t), grasp type, G_S and the stiffness metric S_M (002 §5.3.2, §5.3.4);
//! - [`polygon`]: the grasp polygon, its aperture and a round object's pose (002 §5.3.3, §5.3.5);
//! - [`parametric`]: the parametric scheme end to end (002 Fig. 11);
//! - [`collaboration`]: which classes a measured aperture rules out (002 §6.3.1);
//! - [`model`]: the versioned model file, and classification with the collaboration step;
//! - [`lda`], [`mlp`] (on [`standardise`]d features): two of 002's Table 5 baselines that
//!   no crate provides as classifiers;
//! - [`validation`]: stratified k-fold cross-validation (002 §6).
//!
//! ```text
//!   grasp record ──► features (t1, t2) ──► Forest / Classifier ──► class, probability
//!   (raw cells)                                       ▲ ruled-out classes
//!        │ calibrate                                   │
//!        └──► parametric: joints, SC(t), grasp type, G_S, polygon ──► aperture, S_M, pose
//! ```
//!
//! # Cost
//!
//! `cargo bench -p tendon-behaviors --bench classify -- --warm-up-time 1 --measurement-time 3`
//! on the 2-vCPU build machine, 2026-12-22 (synthetic record and rows; see the bench):
//! features of a 3250-sample record 9 µs; the parametric scheme on it, calibration
//! included, 98 µs (002: < 30 ms in Matlab); one classification 0.14 µs with 10 trees and
//! 1.5 µs with 100; growing 100 trees on 240 grasps of 36 features 17 ms. The
//! collaboration step as 002 does it, retraining on 11 of 12 classes and classifying
//! again, takes 1.5 ms with 10 trees and 15 ms with 100 (002: < 65 ms); with the forests
//! grown in advance ([`model::Classifier`]) it takes 0.43 µs and 2.9 µs.

pub mod collaboration;
pub mod contacts;
pub mod dataset;
pub mod features;
pub mod forest;
pub mod kinematics;
pub mod lda;
pub mod mlp;
pub mod model;
pub mod parametric;
pub mod polygon;
pub mod record;
pub mod standardise;
pub mod tree;
pub mod validation;

/// Index of the largest value, the lowest index on a tie (a vote's winner: the forest's,
/// a tree leaf's majority, a one-against-one vote's).
pub fn argmax<T: PartialOrd + Copy>(values: &[T]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = i;
        }
    }
    best
}
