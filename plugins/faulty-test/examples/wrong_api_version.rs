//! A plugin built against an incompatible tendon-plugin-api: the right ABI, but an api version
//! whose message types may differ.

include!("common/broken_declaration.rs");

broken_declaration! {
    api_version: c"99.0.0",
    fingerprint: tendon_plugin_api::abi::API_FINGERPRINT,
    panic_unwind: 1,
    name: c"wrong-api-version",
}
