//! What every fuzz target checks besides "no panic": a refused input gets the one-line
//! `FILE:PLACE: MESSAGE` error of [`proof::scene::SceneError`], naming the file it was given.

use std::path::Path;

use proof::scene::{MeshPart, SceneError};

/// The error is one line and starts with the file's name.
pub fn check_error(error: &SceneError, path: &Path) {
    let line = error.to_string();
    assert!(!line.contains('\n'), "not one line: {line:?}");
    assert!(
        line.starts_with(&path.display().to_string()),
        "does not name {}: {line}",
        path.display()
    );
    assert!(!error.message.trim().is_empty(), "no message: {line}");
}

/// A loader's result: an error as above, or parts whose meshes keep their invariants.
pub fn check_mesh_result(result: Result<Vec<MeshPart>, SceneError>, path: &Path) {
    match result {
        Ok(parts) => {
            assert!(!parts.is_empty(), "Ok with no parts");
            for part in &parts {
                part.mesh.validate().expect("a loaded mesh is valid");
            }
        }
        Err(e) => check_error(&e, path),
    }
}
