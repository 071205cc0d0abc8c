//! Inputs the fuzz targets (`fuzz/`) once crashed on, kept in `tests/data/fuzz-regressions/`
//! and fed to the loader their extension names: each must load, or be refused with the
//! one-line `FILE:PLACE: MESSAGE` error — never a panic, never an unbounded allocation.
//! `fuzz/README.md` lists what each one found.

use std::path::{Path, PathBuf};

use proof::scene::load::load_mesh_file;
use proof::scene::{load_scene, SceneError};

fn regressions() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz-regressions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("the regression directory")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e != "md"))
        .collect();
    files.sort();
    files
}

fn check_error(path: &Path, error: &SceneError) {
    let line = error.to_string();
    assert!(
        !line.contains('\n'),
        "{}: not one line: {line:?}",
        path.display()
    );
    assert!(
        line.starts_with(&path.display().to_string()),
        "{}: does not name the file: {line}",
        path.display()
    );
}

#[test]
fn every_fuzz_regression_loads_or_is_refused_cleanly() {
    let files = regressions();
    assert!(!files.is_empty());
    for path in &files {
        eprintln!("{}", path.display());
        let is_scene = path.extension().is_some_and(|e| e == "toml");
        let result = if is_scene {
            load_scene(path).map(drop)
        } else {
            load_mesh_file(path).map(|parts| {
                for part in &parts {
                    part.mesh.validate().expect("a loaded mesh is valid");
                }
            })
        };
        if let Err(e) = result {
            check_error(path, &e);
        }
    }
}
