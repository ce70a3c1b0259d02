//! `Parallel`: tick every unfinished child each tick; succeed or fail on thresholds.
//!
//! `success_count` children must succeed (negative counts from the end: -1 = all);
//! `failure_count` failures end it with Failure (default 1), as does success becoming
//! impossible. Thresholds are checked after each child, as in BehaviorTree.CPP. On a
//! result, the still-running children are halted and the result is reported once they
//! are all at rest.
//!
//! `ParallelAll` (BT.CPP's) runs every child to its end and then fails if `max_failures`
//! of them failed, else succeeds.

use crate::tree::node::{Behavior, Ctx, Finishing, Halt, Node, Status};

pub struct Parallel {
    children: Vec<Node>,
    success_threshold: i64,
    failure_threshold: i64,
    /// ParallelAll: decide only once every child has finished.
    wait_for_all: bool,
    /// Which children have finished in this run (allocated once, at build).
    finished: Vec<bool>,
    successes: usize,
    failures: usize,
    finishing: Finishing,
}

/// Resolves a Python-style threshold (negative counts from the end) for `n` children.
pub fn resolve_threshold(t: i64, n: usize) -> usize {
    if t < 0 {
        (n as i64 + t + 1).max(0) as usize
    } else {
        t as usize
    }
}

impl Parallel {
    pub fn new(children: Vec<Node>, success_threshold: i64, failure_threshold: i64) -> Self {
        let n = children.len();
        Parallel {
            children,
            success_threshold,
            failure_threshold,
            wait_for_all: false,
            finished: vec![false; n],
            successes: 0,
            failures: 0,
            finishing: Finishing::default(),
        }
    }

    /// BT.CPP's `ParallelAll`: every child runs to its end; Failure if `max_failures` of
    /// them failed (negative counts from the end).
    pub fn all(children: Vec<Node>, max_failures: i64) -> Self {
        Parallel {
            wait_for_all: true,
            ..Self::new(children, -1, max_failures)
        }
    }

    fn reset_counts(&mut self) {
        self.finished.iter_mut().for_each(|f| *f = false);
        self.successes = 0;
        self.failures = 0;
    }
}

impl Behavior for Parallel {
    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if let Some(s) = self.finishing.poll(&mut self.children, ctx) {
            return s;
        }
        let n = self.children.len();
        let need_success = resolve_threshold(self.success_threshold, n);
        let need_failure = resolve_threshold(self.failure_threshold, n);
        // Skipped children are not finished: they are ticked again next time (BT.CPP).
        let mut skipped = 0;
        for i in 0..n {
            if !self.finished[i] {
                match self.children[i].tick(ctx) {
                    Status::Success => {
                        self.finished[i] = true;
                        self.successes += 1;
                    }
                    Status::Failure => {
                        self.finished[i] = true;
                        self.failures += 1;
                    }
                    Status::Skipped => skipped += 1,
                    _ => {}
                }
            }
            // Parallel decides after each child, as BT.CPP does; ParallelAll once all ended.
            if self.wait_for_all {
                continue;
            }
            // With a count from the end (-1: all), skipped children count as succeeded.
            let enough = self.successes >= need_success
                || (self.success_threshold < 0 && self.successes + skipped >= need_success);
            let result = if enough {
                Some(Status::Success)
            } else if n - self.failures < need_success || self.failures >= need_failure.max(1) {
                Some(Status::Failure)
            } else {
                None
            };
            if let Some(r) = result {
                self.reset_counts();
                return self.finishing.begin(r, &mut self.children, ctx);
            }
        }
        if skipped == n {
            return Status::Skipped;
        }
        if self.wait_for_all && self.successes + self.failures + skipped >= n {
            let r = match self.failures >= need_failure.max(1) {
                true => Status::Failure,
                false => Status::Success,
            };
            self.reset_counts();
            return self.finishing.begin(r, &mut self.children, ctx);
        }
        Status::Running
    }

    fn halt(&mut self, ctx: &mut Ctx) -> Halt {
        let h = self.finishing.halt(&mut self.children, ctx);
        if h == Halt::Done {
            self.reset_counts();
        }
        h
    }

    fn children(&self) -> &[Node] {
        &self.children
    }

    fn marks_running(&self) -> bool {
        true
    }
}
