// Included by the broken fixture plugins (each its own cdylib, so they cannot share a crate).
/// Exports a plugin declaration with no drivers and the given header fields, for the broken
/// fixture plugins in `examples/` (each lies about one thing the loader must check).
macro_rules! broken_declaration {
    (api_version: $api:expr, fingerprint: $fingerprint:expr, panic_unwind: $unwind:expr, name: $name:expr $(,)?) => {
        struct Declaration(tendon_plugin_api::abi::PluginDeclaration);
        // Safety: immutable static data, as in a generated declaration.
        unsafe impl Sync for Declaration {}

        static DECLARATION: Declaration = Declaration(tendon_plugin_api::abi::PluginDeclaration {
            abi_version: tendon_plugin_api::abi::ABI_VERSION,
            declaration_size: size_of::<tendon_plugin_api::abi::PluginDeclaration>() as u32,
            api_version: $api.as_ptr(),
            api_fingerprint: $fingerprint,
            panic_unwind: $unwind,
            plugin_name: $name.as_ptr(),
            drivers: std::ptr::null(),
            driver_count: 0,
            free_buffer: tendon_plugin_api::glue::free_buffer,
        });

        #[unsafe(no_mangle)]
        pub extern "C" fn tendon_plugin_declaration_v3() -> *const tendon_plugin_api::abi::PluginDeclaration {
            &DECLARATION.0
        }
    };
}

