//! Fuzzes the tree-file loader: any text must give a tree or located errors, never a panic.
//! Run from `engine/`: `cargo fuzz run -s none tree_loader fuzz/seeds` (see README). The
//! body is `tree_loader_input.rs`, which the engine's tests also build and run.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "tree_loader_input.rs"]
mod input;

fuzz_target!(|data: &[u8]| input::run(data));
