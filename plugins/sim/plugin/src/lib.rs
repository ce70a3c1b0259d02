//! # tendon-sim-plugin
//!
//! The simulated world of `tendon-sim` as a tendon driver plugin, loaded like any vendor's:
//! a rig names `plugin: "tendon-sim-plugin"` (the library `libtendon_sim_plugin.so`) and one
//! of its drivers — `sim-arm`, `sim-hand`, `sim-ft`, `sim-mouse` — with config
//! `(world: "../worlds/x.ron", seed: 1, device: "hand")`, the world relative to the rig file.
//!
//! It also exports the optional simulation interface of the plugin ABI
//! (`tendon_plugin_simulation_v1`), so the host can step the world the rig's devices share in
//! lock-step (`sim/reset`, `sim/step`) and publish its ground truth (`sim/truth`). The
//! lock-step rule — reads see the world as of the last step, commands take effect at the next
//! — is documented in `tendon_sim::driver`.
//!
//! All the code lives in `tendon-sim`; this crate only exports it, so that the rlib carries no
//! exported plugin symbols into the programs that link it.

use tendon_sim::driver::{LockStep, SimArm, SimHand, SimMotion, SimWrench};

tendon_plugin_api::export_plugin! {
    name: "tendon-sim-plugin",
    drivers: [SimArm, SimHand, SimWrench, SimMotion],
    simulation: LockStep,
}
