//! TOML scene parser and validator on arbitrary text. Mesh paths resolve under a directory
//! that does not exist; built-in meshes are tessellated.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("/nonexistent/fuzz/scene.toml");
    match proof::scene::parse_scene(text, path) {
        Ok(scene) => {
            assert!(scene.image.width >= 1 && scene.image.height >= 1);
            assert!(scene.camera.eye.is_finite() && scene.camera.target.is_finite());
            for model in &scene.models {
                model.mesh.validate().expect("a scene's mesh is valid");
            }
        }
        Err(e) => proof_fuzz::check_error(&e, path),
    }
});
