//! The runner: ticks a tree's root at a fixed rate on one clock until it finishes, counting
//! missed deadlines, and halts it to a safe state when asked to stop.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::clock::Clock;
use crate::tree::{Halt, Observer, Status, Tree};

/// Called before every tick with the tick's time and period: lock-step simulations step the
/// world here, so that a run is a pure function of its inputs.
pub trait TickHook {
    fn before_tick(&mut self, now: Duration, dt: Duration);
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// The root's final status: Success or Failure, or Halting/Idle when it was stopped.
    pub status: Status,
    pub ticks: u64,
    /// Time on the tree's clock from the first tick to the end.
    pub clock_time_s: f64,
    pub wall_time_s: f64,
    /// Ticks that started after the next tick's deadline (wall clock only).
    pub deadline_misses: u64,
    /// Why the run stopped early, if it did.
    pub stopped: Option<String>,
}

pub struct Runner<'a> {
    pub clock: &'a dyn Clock,
    pub period: Duration,
    /// Stop (and halt the tree) after this much clock time.
    pub time_limit: Option<Duration>,
    /// Set from another thread (Ctrl-C, e-stop) to halt the tree and stop.
    pub stop: Arc<AtomicBool>,
    /// Halting gives up after this many ticks (a node that never reaches a safe state).
    pub max_halt_ticks: u64,
}

impl<'a> Runner<'a> {
    /// A runner ticking at `rate_hz`, clamped to the rates tree files may ask for
    /// ([`RATE_RANGE_HZ`](crate::runtime::RATE_RANGE_HZ)).
    pub fn new(clock: &'a dyn Clock, rate_hz: f64) -> Self {
        let range = crate::runtime::RATE_RANGE_HZ;
        let hz = if rate_hz.is_nan() {
            *range.start()
        } else {
            rate_hz.clamp(*range.start(), *range.end())
        };
        Runner {
            clock,
            period: Duration::from_secs_f64(1.0 / hz),
            time_limit: None,
            stop: Arc::new(AtomicBool::new(false)),
            max_halt_ticks: 10_000,
        }
    }

    /// Ticks `tree` until its root finishes or the run is stopped.
    pub fn run(
        &self,
        tree: &mut Tree,
        mut hook: Option<&mut dyn TickHook>,
        mut observer: Option<&mut dyn Observer>,
    ) -> RunSummary {
        let wall = Instant::now();
        let start = self.clock.now();
        let mut next = start;
        let mut ticks = 0;
        let mut misses = 0;
        let mut stopped = None;
        let status = loop {
            if self.stop.load(Ordering::Acquire) {
                stopped = Some("stopped by request".to_string());
            } else if let Some(limit) = self.time_limit
                && next - start >= limit
            {
                stopped = Some(format!(
                    "time limit of {:.3} s reached",
                    limit.as_secs_f64()
                ));
            }
            if stopped.is_some() {
                break self.halt(tree, &mut next, &mut hook, &mut observer, &mut ticks);
            }
            self.clock.wait_until(next);
            if let Some(h) = hook.as_deref_mut() {
                h.before_tick(next, self.period);
            }
            let now = self.clock.now();
            let s = tree.tick(now, observer.as_deref_mut().map(|o| o as &mut dyn Observer));
            if let Some(o) = observer.as_deref_mut() {
                o.after_tick(&tree.blackboard, now);
            }
            ticks += 1;
            next += self.period;
            if !self.clock.is_simulated() && self.clock.now() > next {
                misses += 1;
                // Skip the deadlines already missed rather than ticking in a burst.
                let behind = self.clock.now() - next;
                next += self.period * (behind.as_nanos() / self.period.as_nanos()) as u32;
            }
            if s.is_done() {
                break s;
            }
            // A skipped root ends the run (BT.CPP's tickWhileRunning stops too); a control
            // node that skipped may still count as running, so bring it to rest.
            if s == Status::Skipped {
                self.halt(tree, &mut next, &mut hook, &mut observer, &mut ticks);
                break s;
            }
        };
        RunSummary {
            status,
            ticks,
            clock_time_s: (self.clock.now() - start).as_secs_f64(),
            wall_time_s: wall.elapsed().as_secs_f64(),
            deadline_misses: misses,
            stopped,
        }
    }

    /// Halts the tree, one halt step per tick period, until every node is at rest.
    fn halt(
        &self,
        tree: &mut Tree,
        next: &mut Duration,
        hook: &mut Option<&mut dyn TickHook>,
        observer: &mut Option<&mut dyn Observer>,
        ticks: &mut u64,
    ) -> Status {
        for _ in 0..self.max_halt_ticks {
            self.clock.wait_until(*next);
            if let Some(h) = hook.as_deref_mut() {
                h.before_tick(*next, self.period);
            }
            let h = tree.halt(
                self.clock.now(),
                observer.as_deref_mut().map(|o| o as &mut dyn Observer),
            );
            *ticks += 1;
            *next += self.period;
            if h == Halt::Done {
                return Status::Idle;
            }
        }
        tracing::error!(
            "the tree did not reach a safe state within {} halt ticks",
            self.max_halt_ticks
        );
        Status::Halting
    }
}
