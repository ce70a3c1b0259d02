//! A plugin built against an incompatible tendon-plugin-api: the right ABI, but an api version
//! whose message types may differ.

use tendon_plugin_api::abi::{ABI_VERSION, PluginDeclaration};

struct Declaration(PluginDeclaration);
// Safety: immutable static data, as in a generated declaration.
unsafe impl Sync for Declaration {}

static DECLARATION: Declaration = Declaration(PluginDeclaration {
    abi_version: ABI_VERSION,
    declaration_size: size_of::<PluginDeclaration>() as u32,
    api_version: c"99.0.0".as_ptr(),
    plugin_name: c"wrong-api-version".as_ptr(),
    drivers: std::ptr::null(),
    driver_count: 0,
    free_buffer: tendon_plugin_api::glue::free_buffer,
});

#[unsafe(no_mangle)]
pub extern "C" fn tendon_plugin_declaration_v1() -> *const PluginDeclaration {
    &DECLARATION.0
}
