//! A plugin of the first plugin ABI: it exports only `tendon_plugin_declaration_v1`. The loader
//! must say which ABI it speaks, not that it is no plugin at all.

#[unsafe(no_mangle)]
pub extern "C" fn tendon_plugin_declaration_v1() -> *const u32 {
    static VERSION: u32 = 1;
    &VERSION
}
