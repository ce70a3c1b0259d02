//! The one clock every timed node reads: wall time for real rigs, simulated time for
//! simulated rigs and tests.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

pub trait Clock: Send + Sync {
    /// Time since the clock's start.
    fn now(&self) -> Duration;
    /// Waits until `t`: sleeps on a wall clock, jumps on a simulated one.
    fn wait_until(&self, t: Duration);
    /// Whether time is simulated (lock-step runs never miss deadlines).
    fn is_simulated(&self) -> bool;
}

/// Monotonic wall time.
pub struct WallClock {
    start: Instant,
}

impl WallClock {
    pub fn new() -> Self {
        WallClock {
            start: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Duration {
        self.start.elapsed()
    }
    fn wait_until(&self, t: Duration) {
        wake_on_time();
        let now = self.now();
        if t > now {
            std::thread::sleep(t - now);
        }
    }
    fn is_simulated(&self) -> bool {
        false
    }
}

/// Asks the kernel to wake the calling thread within a microsecond of its timers, instead of
/// Linux's default 50 µs timer slack: a periodic loop (a device's I/O, a tree's ticks) then
/// starts each cycle on time. Measured on the 2-core development machine, a 1 ms loop woke
/// p50 96 µs / p99 255 µs late with the default slack, p50 45 µs / p99 106 µs with this
/// (5000 cycles each). Once per thread; elsewhere than Linux, nothing.
pub fn wake_on_time() {
    #[cfg(target_os = "linux")]
    {
        thread_local!(static TIGHTENED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) });
        TIGHTENED.with(|done| {
            if !done.replace(true) {
                // SAFETY: PR_SET_TIMERSLACK takes a value in ns and touches only this thread.
                unsafe {
                    libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
                }
            }
        });
    }
}

/// Simulated time, advanced only by whoever drives the simulation. Clones share the time.
#[derive(Clone, Default)]
pub struct SimClock {
    nanos: Arc<AtomicU64>,
}

impl SimClock {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn set(&self, t: Duration) {
        self.nanos.store(t.as_nanos() as u64, Ordering::Release);
    }

    pub fn advance(&self, dt: Duration) {
        self.nanos.fetch_add(dt.as_nanos() as u64, Ordering::AcqRel);
    }
}

impl Clock for SimClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.nanos.load(Ordering::Acquire))
    }
    fn wait_until(&self, t: Duration) {
        if t > self.now() {
            self.set(t);
        }
    }
    fn is_simulated(&self) -> bool {
        true
    }
}
