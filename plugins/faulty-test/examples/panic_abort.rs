//! A plugin built with `panic = "abort"`, as its declaration says (what `export_plugin!` writes
//! in such a build).

include!("common/broken_declaration.rs");

broken_declaration! {
    api_version: tendon_plugin_api::abi::API_VERSION_C,
    fingerprint: tendon_plugin_api::abi::API_FINGERPRINT,
    panic_unwind: 0,
    name: c"panic-abort",
}
