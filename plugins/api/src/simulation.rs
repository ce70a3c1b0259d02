//! The optional simulation-control interface: how a plugin whose devices live in a simulated
//! world lets the host step that world in lock-step (`sim/reset`, `sim/step`) and read its
//! ground truth (`sim/truth`, for tests and reports only — never for leaves).
//!
//! A plugin opts in with the `simulation:` arm of [`export_plugin!`](crate::export_plugin),
//! naming a type that implements [`Simulation`]. The macro then exports a second entry point,
//! [`abi::SIMULATION_ENTRY_POINT`](crate::abi::SIMULATION_ENTRY_POINT), returning a static
//! [`abi::SimulationDeclaration`](crate::abi::SimulationDeclaration); a plugin without it has
//! no simulation, and the host treats its devices as real hardware.
//!
//! The same rules as for drivers hold: only C strings and bytes cross (the world as UTF-8
//! text, the truth as UTF-8 JSON text, errors as C strings), whoever allocates frees, and the
//! glue catches every panic on the plugin side and reports it as
//! [`CallStatus::PANIC`](crate::abi::CallStatus::PANIC) with its message.
//!
//! ## The lock-step rule
//!
//! A plugin that declares a simulation promises: its world changes only inside
//! [`Simulation::step`] (and [`Simulation::reset`]). Between two steps every device read
//! returns the world as of the last step, and a command a device accepts takes effect at the
//! next step — so the order in which the host's device threads happen to read and write
//! between steps cannot change a run.

use std::time::Duration;

/// A simulated world's lock-step control, implemented by a plugin whose devices share it.
///
/// The functions take no `self`: a plugin's simulated world is the one its open devices
/// share, which the plugin keeps itself (a host opens a plugin's devices for one rig).
pub trait Simulation: 'static {
    /// Starts a new trial: rebuilds the world from `world` (the text of a world file) or, with
    /// `None`, from the world the devices were opened with, seeded with `seed`. Pending
    /// commands are discarded. Returns the world's step count (0).
    fn reset(world: Option<&str>, seed: u64) -> Result<u64, String>;
    /// Applies the commands accepted since the last step, then advances the world by `dt`.
    /// Returns the new step count.
    fn step(dt: Duration) -> Result<u64, String>;
    /// The ground truth now, as JSON text.
    fn truth() -> Result<String, String>;
}

#[cfg(test)]
mod tests {
    use std::{ffi::CStr, ptr, sync::Mutex};

    use super::*;
    use crate::abi::{ByteBuffer, CallStatus, SIMULATION_ABI_VERSION, SimulationDeclaration};

    static STEPS: Mutex<u64> = Mutex::new(0);

    /// Counts steps; refuses a world called "bad"; panics on a zero step.
    struct Counter;

    impl Simulation for Counter {
        fn reset(world: Option<&str>, _seed: u64) -> Result<u64, String> {
            if world == Some("bad") {
                return Err("bad world".to_string());
            }
            *STEPS.lock().unwrap() = 0;
            Ok(0)
        }
        fn step(dt: Duration) -> Result<u64, String> {
            assert!(!dt.is_zero(), "zero step");
            let mut steps = STEPS.lock().unwrap_or_else(|p| p.into_inner());
            *steps += 1;
            Ok(*steps)
        }
        fn truth() -> Result<String, String> {
            Ok(format!("{{\"steps\":{}}}", STEPS.lock().unwrap()))
        }
    }

    /// Takes an error string out of the glue and frees it there.
    fn message(declaration: &SimulationDeclaration, text: *mut std::ffi::c_char) -> String {
        assert!(!text.is_null());
        // Safety: a string from the glue, freed once, right after.
        let owned = unsafe { CStr::from_ptr(text) }
            .to_string_lossy()
            .into_owned();
        unsafe { (declaration.free_string)(text) };
        owned
    }

    #[test]
    fn the_glue_resets_steps_reads_truth_and_catches_panics() {
        let declaration = SimulationDeclaration::of::<Counter>();
        assert_eq!(declaration.abi_version, SIMULATION_ABI_VERSION);
        let (mut steps, mut error) = (7u64, ptr::null_mut());
        // Safety (all calls): valid slots and a world slice valid for the call.
        let status = unsafe { (declaration.reset)(ptr::null(), 0, 1, &mut steps, &mut error) };
        assert_eq!((status, steps), (CallStatus::OK, 0));
        for expected in 1..=3 {
            let status = unsafe { (declaration.step)(2_000_000, &mut steps, &mut error) };
            assert_eq!((status, steps), (CallStatus::OK, expected));
        }
        let mut out = ByteBuffer::EMPTY;
        let status = unsafe { (declaration.truth)(&mut out, &mut error) };
        assert_eq!(status, CallStatus::OK);
        let json = String::from_utf8(unsafe { out.as_bytes() }.to_vec()).unwrap();
        unsafe { (declaration.free_buffer)(out) };
        assert_eq!(json, "{\"steps\":3}");

        let bad = b"bad";
        let status =
            unsafe { (declaration.reset)(bad.as_ptr(), bad.len(), 1, &mut steps, &mut error) };
        assert_eq!(status, CallStatus::ERROR);
        assert_eq!(message(&declaration, error), "bad world");

        let status = unsafe { (declaration.step)(0, &mut steps, &mut error) };
        assert_eq!(status, CallStatus::PANIC);
        let text = message(&declaration, error);
        assert!(
            text.contains("panicked") && text.contains("zero step"),
            "{text}"
        );
    }

    #[test]
    fn a_world_text_that_is_not_utf8_is_an_error() {
        let declaration = SimulationDeclaration::of::<Counter>();
        let (mut steps, mut error) = (0u64, ptr::null_mut());
        let bytes = [0xffu8, 0xfe];
        // Safety: valid slots and slice.
        let status =
            unsafe { (declaration.reset)(bytes.as_ptr(), bytes.len(), 1, &mut steps, &mut error) };
        assert_eq!(status, CallStatus::ERROR);
        assert!(message(&declaration, error).contains("not UTF-8"));
    }
}
