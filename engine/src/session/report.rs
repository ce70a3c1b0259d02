//! What a run reports: each trial, and the totals of several.

use std::path::PathBuf;

use crate::tree::Status;

/// One trial: the fields of `tendon run --report`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Trial {
    pub tree: PathBuf,
    pub main: String,
    pub rig: Option<PathBuf>,
    pub world: Option<PathBuf>,
    pub seed: u64,
    /// The root's result: Success, Failure, Skipped, or Idle after a stop or the time limit.
    pub status: Status,
    pub ticks: u64,
    /// Seconds on the tree's clock (simulated or wall).
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub deadline_misses: u64,
    /// Why the run was stopped before the root finished (a stop, the time limit).
    pub stopped: Option<String>,
    /// The blackboard as the run left it.
    pub blackboard: serde_json::Value,
    /// Each device's status at the end.
    pub devices: serde_json::Value,
    /// Each stop the devices' watchdogs made during the trial (none in a sound run: see the
    /// keep-alive contract in `transport/README.md`).
    pub watchdog_stops: Vec<WatchdogStop>,
    /// Each failing leaf's reason, and each Timeout whose time ran out.
    pub failures: Vec<Failure>,
    /// Who stopped the devices, if an e-stop did.
    pub estop: Option<String>,
    /// The simulated world failed (the trial does not count as a success).
    pub simulation_error: Option<String>,
    /// A simulated world's ground truth at the end (null without one).
    pub truth: serde_json::Value,
}

/// A device the watchdog stopped, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WatchdogStop {
    pub device: String,
    pub reason: String,
}

/// A node that failed, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Failure {
    pub node: String,
    pub reason: String,
}

/// Several trials and their totals.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    pub trials: Vec<Trial>,
    pub totals: Totals,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Totals {
    pub trials: u64,
    pub successes: u64,
    pub failures: u64,
    pub success_rate: f64,
}

impl Report {
    pub fn new(trials: Vec<Trial>) -> Report {
        let n = trials.len() as u64;
        let successes = trials.iter().filter(|t| t.succeeded()).count() as u64;
        Report {
            trials,
            totals: Totals {
                trials: n,
                successes,
                failures: n - successes,
                success_rate: successes as f64 / n.max(1) as f64,
            },
        }
    }
}
