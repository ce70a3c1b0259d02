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
//! - [`validation`]: stratified k-fold cross-validation (002 §6).

pub mod collaboration;
pub mod contacts;
pub mod dataset;
pub mod features;
pub mod forest;
pub mod kinematics;
pub mod model;
pub mod parametric;
pub mod polygon;
pub mod record;
pub mod tree;
pub mod validation;
