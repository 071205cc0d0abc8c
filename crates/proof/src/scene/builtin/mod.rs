//! Built-in meshes, named in scene files as `builtin:NAME`.
//!
//! In: a name (`teapot`, `sphere`, `cube`, `plane`) and an optional subdivision count. Out: a
//! [`Mesh`] with per-vertex normals, counter-clockwise seen from outside. For: scenes that need
//! the paper's test object (Newell's teapot) or a simple shape without a mesh file.

#[cfg(test)]
mod checks;
mod shapes;
mod teapot;
mod teapot_data;

pub use shapes::{cube, plane, sphere};
pub use teapot::teapot;

use crate::scene::Mesh;

/// The names `builtin_mesh` knows.
pub const BUILTIN_NAMES: [&str; 4] = ["teapot", "sphere", "cube", "plane"];

/// Teapot grid cells per Bézier patch side when a scene gives no `subdivisions`.
pub const DEFAULT_TEAPOT_SUBDIVISIONS: u32 = 8;

/// Sphere rings when a scene gives no `subdivisions`.
pub const DEFAULT_SPHERE_RINGS: u32 = 32;

/// Largest accepted `subdivisions` (a teapot at 256 already has about 4 million triangles).
pub const MAX_SUBDIVISIONS: u32 = 256;

/// Looks up a built-in mesh by the name after `builtin:` ("teapot", "sphere", "cube", "plane").
///
/// `subdivisions`: teapot = grid per Bézier patch side (default 8), sphere = rings (default
/// 32); ignored by cube/plane. `Err(message)` names the unknown mesh and lists the known ones,
/// or says why subdivisions is out of range (must be `1..=256`).
pub fn builtin_mesh(name: &str, subdivisions: Option<u32>) -> Result<Mesh, String> {
    match name {
        "teapot" => Ok(teapot(checked(subdivisions, DEFAULT_TEAPOT_SUBDIVISIONS)?)),
        "sphere" => Ok(sphere(checked(subdivisions, DEFAULT_SPHERE_RINGS)?)),
        "cube" => Ok(cube()),
        "plane" => Ok(plane()),
        _ => Err(format!(
            "unknown built-in mesh `builtin:{name}` (known: {}){}",
            BUILTIN_NAMES.map(|n| format!("builtin:{n}")).join(", "),
            super::hint::nearest(name, BUILTIN_NAMES)
                .map(|n| format!("; did you mean `builtin:{n}`?"))
                .unwrap_or_default()
        )),
    }
}

/// `subdivisions` or the default, if within `1..=MAX_SUBDIVISIONS`.
fn checked(subdivisions: Option<u32>, default: u32) -> Result<u32, String> {
    match subdivisions.unwrap_or(default) {
        n @ 1..=MAX_SUBDIVISIONS => Ok(n),
        n => Err(format!(
            "subdivisions = {n} is out of range: must be 1..={MAX_SUBDIVISIONS}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_names_build_valid_meshes() {
        for name in BUILTIN_NAMES {
            let mesh = builtin_mesh(name, Some(2)).unwrap();
            assert!(mesh.validate().is_ok(), "{name}");
            assert!(!mesh.triangles.is_empty(), "{name}");
            assert!(mesh.normals.is_some(), "{name}");
        }
    }

    #[test]
    fn defaults_and_explicit_subdivisions() {
        assert_eq!(
            builtin_mesh("teapot", None),
            Ok(teapot(DEFAULT_TEAPOT_SUBDIVISIONS))
        );
        assert_eq!(builtin_mesh("teapot", Some(2)), Ok(teapot(2)));
        assert_eq!(
            builtin_mesh("sphere", None),
            Ok(sphere(DEFAULT_SPHERE_RINGS))
        );
        assert_eq!(builtin_mesh("sphere", Some(5)), Ok(sphere(5)));
        assert_eq!(builtin_mesh("cube", Some(7)), Ok(cube()));
        assert_eq!(builtin_mesh("plane", None), Ok(plane()));
    }

    #[test]
    fn unknown_name_is_an_error_listing_the_known_ones() {
        let err = builtin_mesh("teacup", None).unwrap_err();
        assert!(err.contains("teacup"), "{err}");
        for name in BUILTIN_NAMES {
            assert!(err.contains(name), "{err}");
        }
        assert!(builtin_mesh("", None).is_err());
        assert!(builtin_mesh("Teapot", None).is_err());
    }

    #[test]
    fn subdivisions_out_of_range_are_errors() {
        for name in ["teapot", "sphere"] {
            let err = builtin_mesh(name, Some(0)).unwrap_err();
            assert!(err.contains("1..=256"), "{err}");
            assert!(builtin_mesh(name, Some(MAX_SUBDIVISIONS + 1)).is_err());
            assert!(builtin_mesh(name, Some(1)).is_ok());
        }
    }
}
