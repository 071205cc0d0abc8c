//! PLY loader (ascii and binary) on arbitrary bytes.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("/nonexistent/fuzz/mesh.ply");
    proof_fuzz::check_mesh_result(proof::scene::load::parse_mesh_bytes(path, data), path);
});
