//! Fingerprints this crate's source (`API_FINGERPRINT`): the ABI, the codec and every type
//! that crosses the plugin boundary are defined here, so a host and a plugin built from
//! different sources of it (a changed field order, a changed signature) get different
//! fingerprints, and the loader refuses the pair even where nobody bumped a version. Comment
//! lines and line endings are left out; any other change to the code counts, so host and
//! plugin must be built from the same code of this crate, not only the same version. Hand
//! written FNV-1a: a build script should not need dependencies for a 64-bit hash.

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut sources = Vec::new();
    files(&src, &mut sources);
    sources.sort();
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for path in &sources {
        let name = path
            .strip_prefix(&src)
            .unwrap_or(path)
            .to_string_lossy()
            .into_owned();
        // Code only: comment lines and line endings do not change what crosses the boundary.
        let text: Vec<u8> = std::fs::read_to_string(path)
            .unwrap_or_default()
            .lines()
            .map(str::trim_end)
            .filter(|l| !l.trim_start().starts_with("//"))
            .flat_map(|l| l.bytes().chain([b'\n']))
            .collect();
        for byte in name.bytes().chain([0]).chain(text).chain([0]) {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(out.join("fingerprint.rs"), format!("0x{hash:016x}_u64"))
        .expect("write the fingerprint");
}
