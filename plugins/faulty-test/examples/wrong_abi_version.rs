//! A plugin from a future ABI: the entry point exists, but the declaration it returns has
//! another ABI version and layout. Only the two leading fields are shared by every ABI version,
//! and the loader must refuse after reading them.

#[repr(C)]
pub struct FutureDeclaration {
    abi_version: u32,
    declaration_size: u32,
    something_new: u64,
}

static DECLARATION: FutureDeclaration = FutureDeclaration {
    abi_version: 99,
    declaration_size: size_of::<FutureDeclaration>() as u32,
    something_new: 0,
};

#[unsafe(no_mangle)]
pub extern "C" fn tendon_plugin_declaration_v3() -> *const FutureDeclaration {
    &DECLARATION
}
