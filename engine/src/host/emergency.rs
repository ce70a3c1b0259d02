//! Halting every device of the process at once, from any thread: what a second Ctrl-C does
//! before the process exits, so that no driver is left without its `stop()`.
//!
//! Every [`super::DriverHost`] lists its devices here while it runs. [`halt_all`] asks each
//! device loop for its safe state (the driver's one `stop()` routine) and waits, within a
//! patience, until each has taken the halt or stopped cycling. A device whose loop is stuck
//! in a driver call cannot be reached this way; the call supervisor faults it.

use std::sync::{Arc, Mutex, Weak};

use super::device::DeviceShared;

static LIVE: Mutex<Vec<Weak<DeviceShared>>> = Mutex::new(Vec::new());

/// Lists `devices` for [`halt_all`] (dropped devices fall out by themselves).
pub(crate) fn register(devices: &[Arc<DeviceShared>]) {
    let mut live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
    live.retain(|d| d.strong_count() > 0);
    live.extend(devices.iter().map(Arc::downgrade));
}

/// What became of one device's emergency halt.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HaltOutcome {
    /// Its loop took the halt: the driver's `stop()` ran.
    Stopped,
    /// Its loop was not cycling (starting, faulted, stopped, or stuck in a driver call): the
    /// halt could not reach its driver. The status says which.
    NotReached(String),
    /// Its loop did not take the halt within its patience.
    Late,
}

/// Brings every live device of the process that takes commands to its safe state, with
/// `reason`; says, per device, whether its driver's `stop()` ran.
pub fn halt_all(reason: &str) -> Vec<(String, HaltOutcome)> {
    let devices: Vec<Arc<DeviceShared>> = {
        let live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
        live.iter()
            .filter_map(Weak::upgrade)
            .filter(|d| d.spec.kind.takes_commands())
            .collect()
    };
    let reachable: Vec<bool> = devices.iter().map(|d| d.is_cycling()).collect();
    for (d, reachable) in devices.iter().zip(&reachable) {
        if *reachable {
            d.request_halt(reason.to_string());
        }
    }
    // Every loop is woken before any is waited for: the halts reach the devices together.
    let marks: Vec<u64> = devices.iter().map(|d| d.ask_delivery()).collect();
    devices
        .iter()
        .zip(reachable)
        .zip(marks)
        .map(|((d, reachable), mark)| {
            let outcome = if !reachable {
                HaltOutcome::NotReached(format!("{:?}", d.status()))
            } else if d.await_delivery_of(mark).is_ok() && d.is_cycling() {
                HaltOutcome::Stopped
            } else if d.is_cycling() {
                HaltOutcome::Late
            } else {
                HaltOutcome::NotReached(format!("{:?}", d.status()))
            };
            (d.spec.name.clone(), outcome)
        })
        .collect()
}
