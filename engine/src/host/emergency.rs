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

/// Brings every live device of the process to its safe state, with `reason`; returns each
/// device's name and whether its loop took the halt (within its own patience).
pub fn halt_all(reason: &str) -> Vec<(String, bool)> {
    let devices: Vec<Arc<DeviceShared>> = {
        let live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
        live.iter().filter_map(Weak::upgrade).collect()
    };
    for d in &devices {
        d.request_halt(reason.to_string());
    }
    devices
        .iter()
        .map(|d| (d.spec.name.clone(), d.await_delivery().is_ok()))
        .collect()
}
