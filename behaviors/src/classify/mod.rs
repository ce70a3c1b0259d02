//! Single-grasp object classification (seed 002: two ReFlex fingers on a Yale OpenHand T42
//! base, 8 TakkTile cells per finger, no joint sensors).
//!
//! Plain modules that know nothing of trees or devices:
//! - [`dataset`]: labelled feature rows;
//! - [`tree`], [`forest`]: Breiman's random forest with out-of-bag error and out-of-bag
//!   permutation importance (002 §5.2);
//! - [`validation`]: stratified k-fold cross-validation (002 §6).

pub mod dataset;
pub mod forest;
pub mod tree;
pub mod validation;
