//! `Scripted`: a leaf that plays back a list of results and records every call.
//!
//! For tests of trees and of the engine itself (like BehaviorTree.CPP's `TestNode`): each
//! run plays `results` from the start, one per tick, repeating the last; halting a running
//! script takes `halt_ticks` ticks. Every tick, halt step and reset goes into a shared
//! [`CallLog`] so a test can assert exactly what the engine did.

use std::sync::{Arc, Mutex};

use crate::tree::node::{Behavior, Ctx, Halt, Status};

/// One thing the engine did to a scripted leaf.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Call {
    /// Ticked; the result it returned.
    Tick(String, Status),
    /// Halt step while running; whether the halt finished with it.
    Halt(String, Halt),
    /// Reset after it had finished (a halt of a node that was not running).
    Reset(String),
}

/// A log of calls shared by the scripted leaves of a tree.
#[derive(Clone, Debug, Default)]
pub struct CallLog(Arc<Mutex<Vec<Call>>>);

impl CallLog {
    pub fn push(&self, c: Call) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(c);
    }

    pub fn take(&self) -> Vec<Call> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }

    pub fn snapshot(&self) -> Vec<Call> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

pub struct Scripted {
    name: String,
    results: Vec<Status>,
    halt_ticks: u32,
    /// Position in the script during a run; `None` when at rest.
    step: Option<usize>,
    halt_left: Option<u32>,
    log: Option<CallLog>,
}

impl Scripted {
    /// `results` must not be empty; each is Running, Success or Failure.
    pub fn new(name: &str, results: Vec<Status>, halt_ticks: u32, log: Option<CallLog>) -> Self {
        assert!(!results.is_empty(), "a script needs at least one result");
        Scripted {
            name: name.to_string(),
            results,
            halt_ticks,
            step: None,
            halt_left: None,
            log,
        }
    }

    /// Records a call built by `c`, only when there is a log (no allocation otherwise).
    fn record(&self, c: impl FnOnce(String) -> Call) {
        if let Some(l) = &self.log {
            l.push(c(self.name.clone()));
        }
    }
}

impl Behavior for Scripted {
    fn tick(&mut self, _: &mut Ctx) -> Status {
        let i = self.step.unwrap_or(0);
        let s = self.results[i.min(self.results.len() - 1)];
        self.step = (s == Status::Running).then_some(i + 1);
        self.record(|n| Call::Tick(n, s));
        s
    }

    fn halt(&mut self, _: &mut Ctx) -> Halt {
        if self.step.is_none() {
            self.record(Call::Reset);
            return Halt::Done;
        }
        let left = self.halt_left.get_or_insert(self.halt_ticks);
        let h = if *left <= 1 {
            self.step = None;
            self.halt_left = None;
            Halt::Done
        } else {
            *left -= 1;
            Halt::Pending
        };
        self.record(|n| Call::Halt(n, h));
        h
    }
}
