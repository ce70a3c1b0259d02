//! Control nodes: nodes with several children that decide which to tick.

pub mod conditional;
pub mod parallel;
pub mod reactive;
pub mod sequence;
pub mod switch;
pub mod try_catch;
