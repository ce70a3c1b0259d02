//! A shared library that is not a tendon plugin: it exports a function, but not the entry
//! point.

#[unsafe(no_mangle)]
pub extern "C" fn some_other_library_function() -> u32 {
    42
}
