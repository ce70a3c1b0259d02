//! Test fixture (engine/tests/sim_plugin.rs): a plugin whose simulation panics on every step
//! and truth, to show that the glue catches the panic in the plugin and the host reports it.

use std::time::Duration;

use tendon_plugin_api::Simulation;
use tendon_sim::driver::SimArm;

/// A simulation that panics.
pub struct Panicking;

impl Simulation for Panicking {
    fn reset(_world: Option<&str>, _seed: u64) -> Result<u64, String> {
        Ok(0)
    }
    fn step(_dt: Duration) -> Result<u64, String> {
        panic!("the world fell over");
    }
    fn truth() -> Result<String, String> {
        std::panic::panic_any(String::from("no truth today"));
    }
}

tendon_plugin_api::export_plugin! {
    name: "panicking-simulation",
    drivers: [SimArm],
    simulation: Panicking,
}
