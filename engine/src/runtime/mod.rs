//! Running trees: the clock, the tick loop and its deadlines, halting.

pub mod clock;
pub mod runner;

pub use clock::{Clock, SimClock, WallClock};
pub use runner::{RunSummary, Runner, TickHook};

/// Rates a tree may tick at, and a device's loop may run at: from once in 1000 s to 100 kHz.
pub const RATE_RANGE_HZ: std::ops::RangeInclusive<f64> = 0.001..=100_000.0;
