//! Mesh file loaders.
//!
//! In: a path to a Wavefront OBJ, PLY (ascii or binary) or glTF 2.0 (`.gltf` + buffers, or
//! `.glb`) file. Out: the file's geometry as [`MeshPart`]s — indexed triangles (polygons
//! fan-triangulated), OBJ line elements as segments, optional per-vertex normals, and for glTF
//! the material's base colour — each part checked by [`Mesh::validate`](crate::scene::Mesh).
//!
//! Every failure is a [`SceneError`] naming the file and, where the format allows, the place
//! (`line 12`, `face 7`, `mesh 0 primitive 1`). No input makes a loader panic: the files are
//! validated before they reach a parser crate that could.

mod gltf;
mod obj;
mod ply;

use std::path::Path;

use crate::scene::{MeshPart, SceneError};

/// Loads a mesh file by its extension (.obj, .ply, .gltf, .glb; case-insensitive).
/// Unknown extension, missing file, a directory, an empty file, garbage, a truncated file,
/// an out-of-range index, a malformed line: Err(SceneError) naming the file and the place.
///
/// Parts: OBJ gives one part per object/group/material run (as `tobj` splits the file) plus,
/// when the file has `l` elements, one more part holding all line segments; PLY gives one
/// part; glTF one part per triangle primitive instance. Parts with neither triangles nor
/// segments are dropped; a file that leaves no part at all is an error.
pub fn load_mesh_file(path: &Path) -> Result<Vec<MeshPart>, SceneError> {
    let format = Format::of(path)?;
    let bytes = read_file(path)?;
    parse(format, path, &bytes)
}

/// Parses the bytes of a mesh file, the format chosen by `path`'s extension as in
/// [`load_mesh_file`]; `path` names the file in errors and anchors a `.gltf`'s external
/// buffers. The fuzz targets (`fuzz/`) enter here.
pub fn parse_mesh_bytes(path: &Path, bytes: &[u8]) -> Result<Vec<MeshPart>, SceneError> {
    let format = Format::of(path)?;
    if bytes.is_empty() {
        return Err(SceneError::new(path, "empty file"));
    }
    parse(format, path, bytes)
}

fn parse(format: Format, path: &Path, bytes: &[u8]) -> Result<Vec<MeshPart>, SceneError> {
    let parts = match format {
        Format::Obj => obj::load(path, bytes)?,
        Format::Ply => ply::load(path, bytes)?,
        Format::Gltf => gltf::load(path, bytes)?,
    };
    let parts: Vec<MeshPart> = parts
        .into_iter()
        .filter(|p| !p.mesh.triangles.is_empty() || !p.mesh.lines.is_empty())
        .collect();
    if parts.is_empty() {
        return Err(SceneError::new(
            path,
            "no triangles or line segments in the file",
        ));
    }
    Ok(parts)
}

/// The loader chosen by a file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Obj,
    Ply,
    /// `.gltf` and `.glb`: the `gltf` crate tells them apart by the GLB magic.
    Gltf,
}

impl Format {
    fn of(path: &Path) -> Result<Format, SceneError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("ply") => Ok(Format::Ply),
            Some("gltf") | Some("glb") => Ok(Format::Gltf),
            Some(other) => Err(SceneError::new(
                path,
                format!(
                    "unknown mesh file extension `.{other}` (expected .obj, .ply, .gltf or .glb)"
                ),
            )),
            None => Err(SceneError::new(
                path,
                "mesh file has no extension (expected .obj, .ply, .gltf or .glb)",
            )),
        }
    }
}

/// Reads the whole file; a directory, a missing file, a device or pipe (`/dev/zero` would
/// never end) and an empty file are errors here so that the parsers only ever see real
/// content.
fn read_file(path: &Path) -> Result<Vec<u8>, SceneError> {
    let bytes = read_regular_file(path, u64::MAX).map_err(|m| SceneError::new(path, m))?;
    if bytes.is_empty() {
        return Err(SceneError::new(path, "empty file"));
    }
    Ok(bytes)
}

/// The bytes of a regular file (symbolic links followed), at most `limit` of them; the
/// error says what is wrong in words for a message.
pub(crate) fn read_regular_file(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => "file not found".to_string(),
        _ => format!("cannot read file: {e}"),
    })?;
    if meta.is_dir() {
        return Err("is a directory, not a file".into());
    }
    if !meta.is_file() {
        return Err("not a regular file (a device, pipe or socket)".into());
    }
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read file: {e}"))?;
    let mut bytes = Vec::with_capacity(meta.len().min(limit).min(1 << 30) as usize);
    file.take(limit)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read file: {e}"))?;
    Ok(bytes)
}

/// Checks a part's invariants before it leaves a loader; `place` names the part in the file.
fn checked(path: &Path, place: &str, part: MeshPart) -> Result<MeshPart, SceneError> {
    part.mesh
        .validate()
        .map_err(|message| SceneError::at(path, place, message))?;
    Ok(part)
}

/// Helpers for the loaders' tests: the corpus in `tests/data/meshes/`, scratch directories,
/// and the checks every bad file must pass.
#[cfg(test)]
pub(super) mod testing {
    use std::path::{Path, PathBuf};

    use super::load_mesh_file;
    use crate::scene::MeshPart;

    /// A file of the corpus.
    pub fn data(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/meshes")
            .join(name)
    }

    /// A fresh directory under the system's temporary one, removed when dropped.
    pub struct TempDir(tempfile::TempDir);

    impl TempDir {
        pub fn new() -> TempDir {
            TempDir(tempfile::tempdir().expect("create a temporary directory"))
        }

        pub fn path(&self) -> &Path {
            self.0.path()
        }

        pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
            let path = self.path().join(name);
            std::fs::write(&path, bytes).expect("write a temporary file");
            path
        }
    }

    pub fn load_ok(path: &Path) -> Vec<MeshPart> {
        load_mesh_file(path).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Loads a file that must be refused: the error is one line that names the file, the
    /// place (when given, as `FILE:PLACE: `) and contains `message`. Returns the line.
    pub fn load_err(path: &Path, place: Option<&str>, message: &str) -> String {
        let error = match load_mesh_file(path) {
            Ok(parts) => panic!("{} loaded ({} parts)", path.display(), parts.len()),
            Err(e) => e,
        };
        let line = error.to_string();
        assert!(!line.contains('\n'), "not one line: {line:?}");
        assert!(
            line.starts_with(&path.display().to_string()),
            "does not name the file: {line}"
        );
        if let Some(place) = place {
            assert_eq!(error.place.as_deref(), Some(place), "wrong place: {line}");
            assert!(line.contains(&format!(":{place}: ")), "{line}");
        }
        assert!(line.contains(message), "`{line}` does not say `{message}`");
        line
    }
}

#[cfg(test)]
mod tests {
    use super::testing::{data, load_err, load_ok, TempDir};

    #[test]
    fn unknown_or_missing_extension_is_refused() {
        load_err(
            &data("unknown.stl"),
            None,
            "unknown mesh file extension `.stl`",
        );
        load_err(&data("no_extension"), None, "no extension");
    }

    #[test]
    fn extension_is_case_insensitive() {
        let dir = TempDir::new();
        let text = std::fs::read(data("triangle.obj")).unwrap();
        assert_eq!(load_ok(&dir.write("TRIANGLE.OBJ", text)).len(), 1);
    }

    #[test]
    fn missing_file_is_refused() {
        for name in ["missing.obj", "missing.ply", "missing.gltf", "missing.glb"] {
            load_err(&data(name), None, "file not found");
        }
    }

    #[test]
    fn directory_is_refused() {
        let dir = TempDir::new();
        let sub = dir.path().join("meshes.obj");
        std::fs::create_dir(&sub).unwrap();
        load_err(&sub, None, "is a directory");
    }

    #[test]
    fn empty_file_is_refused_in_every_format() {
        load_err(&data("empty.obj"), None, "empty file");
        let dir = TempDir::new();
        for name in ["empty.ply", "empty.gltf", "empty.glb"] {
            load_err(&dir.write(name, b""), None, "empty file");
        }
    }
}
