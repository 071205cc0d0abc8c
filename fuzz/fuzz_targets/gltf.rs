//! glTF loader on arbitrary bytes: `.glb` when they start with the GLB magic, else `.gltf`
//! (JSON). External buffers resolve under a directory that does not exist.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = if data.starts_with(b"glTF") {
        Path::new("/nonexistent/fuzz/mesh.glb")
    } else {
        Path::new("/nonexistent/fuzz/mesh.gltf")
    };
    proof_fuzz::check_mesh_result(proof::scene::load::parse_mesh_bytes(path, data), path);
});
