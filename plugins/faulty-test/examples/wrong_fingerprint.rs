//! A plugin built from another source of tendon-plugin-api with the same version number: the
//! declaration's fingerprint differs from the host's.

include!("common/broken_declaration.rs");

broken_declaration! {
    api_version: tendon_plugin_api::abi::API_VERSION_C,
    fingerprint: tendon_plugin_api::abi::API_FINGERPRINT ^ 1,
    panic_unwind: 1,
    name: c"wrong-fingerprint",
}
