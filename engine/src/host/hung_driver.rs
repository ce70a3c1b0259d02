//! Stopping a device whose driver call hangs.
//!
//! The supervisor faults the device and gives up on its I/O thread, which stays blocked in the
//! plugin. The motion the device was making must still end, so the host halts it through the
//! driver's emergency stop ([`tendon_plugin_api::EmergencyStop`]), which works without that
//! thread, and then checks that the device came to rest: the driver's own measurement says so
//! within the rig's `rest_timeout_s`, or the fault says plainly that it could not be confirmed.
//! What happened is added to the device's fault message, which every client sees.
//!
//! Each emergency call runs on a thread of its own with the rig's `call_timeout_s`, since a
//! driver whose I/O hangs may hang here too; a thread that does not return is left behind, as
//! the I/O thread was.

use std::{
    sync::Arc,
    time::{Duration, Instant},
};

use super::{device::DeviceShared, driver::EmergencyFailure};

/// How often the device's rest is asked for.
const REST_POLL: Duration = Duration::from_millis(10);

/// Halts the abandoned `device` through its emergency stop, checks that it came to rest, and
/// adds the outcome to its fault message. Blocks up to the emergency calls' timeouts.
pub(crate) fn stop_hung_device(device: &Arc<DeviceShared>) {
    let note = emergency_outcome(device);
    match &note {
        Ok(note) => tracing::warn!(device = %device.spec.name, "{note}"),
        Err(note) => tracing::error!(device = %device.spec.name, "{note}"),
    }
    device.amend_fault(note.as_ref().unwrap_or_else(|e| e));
}

/// What the emergency stop achieved (`Ok`: the device is at rest), in the user's words.
fn emergency_outcome(device: &Arc<DeviceShared>) -> Result<String, String> {
    let watchdog = device.spec.watchdog;
    let Some(line) = device.emergency_line() else {
        return Err("the driver never opened, so there is no motion to stop".to_string());
    };
    let call_timeout = Duration::from_secs_f64(watchdog.call_timeout_s);
    let started = Instant::now();
    // Safety (both calls): the device is abandoned, so its driver instance is never closed.
    match within(call_timeout, move || unsafe { line.halt() }) {
        None => {
            return Err(format!(
                "its emergency stop did not return within {} s (call_timeout_s) either: \
                 motion may continue; use the hardware e-stop",
                watchdog.call_timeout_s
            ));
        }
        Some(Err(EmergencyFailure::Unsupported)) => {
            return Err(
                "the driver has no emergency stop: motion may continue until the device's own \
                 protections stop it; use the hardware e-stop"
                    .to_string(),
            );
        }
        Some(Err(EmergencyFailure::Failed(failure))) => {
            return Err(format!(
                "its emergency stop failed ({failure}): motion may continue; use the hardware \
                 e-stop"
            ));
        }
        Some(Ok(())) => {}
    }
    let patience = Duration::from_secs_f64(watchdog.rest_timeout_s);
    loop {
        let answer = within(call_timeout, move || unsafe { line.at_rest() });
        let waited = started.elapsed().as_secs_f64();
        match answer {
            Some(Ok(Some(true))) => {
                return Ok(format!(
                    "emergency stop: halted, and at rest {waited:.3} s after the halt"
                ));
            }
            Some(Ok(None)) => {
                return Err(
                    "emergency stop: halted, but the driver cannot tell whether the device came \
                     to rest; check it before going near it"
                        .to_string(),
                );
            }
            None => {
                return Err(format!(
                    "emergency stop: halted, but asking whether the device is at rest did not \
                     return within {} s (call_timeout_s); check it before going near it",
                    watchdog.call_timeout_s
                ));
            }
            Some(Err(failure)) => {
                let failure = match failure {
                    EmergencyFailure::Unsupported => "unsupported".to_string(),
                    EmergencyFailure::Failed(f) => f.to_string(),
                };
                return Err(format!(
                    "emergency stop: halted, but asking whether the device is at rest failed \
                     ({failure}); check it before going near it"
                ));
            }
            Some(Ok(Some(false))) if started.elapsed() >= patience => {
                return Err(format!(
                    "emergency stop: halted, but the device was still moving {waited:.3} s \
                     later (rest_timeout_s {}); use the hardware e-stop",
                    watchdog.rest_timeout_s
                ));
            }
            Some(Ok(Some(false))) => std::thread::sleep(REST_POLL),
        }
    }
}

/// Runs `call` on a thread of its own; `None` if it has not returned within `timeout` (the
/// thread is then left behind) or no thread could be started for it (the call is then not
/// made: it must never block the caller).
fn within<T: Send + 'static>(
    timeout: Duration,
    call: impl FnOnce() -> T + Send + 'static,
) -> Option<T> {
    let (tx, rx) = crossbeam_channel::bounded(1);
    let spawned = std::thread::Builder::new()
        .name("tendon-emergency-stop".to_string())
        .spawn(move || {
            let _ = tx.send(call());
        });
    if let Err(e) = spawned {
        tracing::error!("no thread for an emergency call: {e}");
        return None;
    }
    rx.recv_timeout(timeout).ok()
}
