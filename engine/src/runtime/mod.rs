//! Running trees: the clock, the tick loop and its deadlines, halting.

pub mod clock;
pub mod runner;

pub use clock::{Clock, SimClock, WallClock};
pub use runner::{RunSummary, Runner, TickHook};
