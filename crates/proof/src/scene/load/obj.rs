//! Wavefront OBJ.
//!
//! In: the bytes of an OBJ file. Out: one [`MeshPart`] per `tobj` model (a run of faces
//! under one `o`/`g`/`usemtl`), polygons fan-triangulated, with the model's normals when
//! every one of its vertices has a `vn`; plus one part holding all `l` elements as segments
//! (a polyline `l 1 2 3` gives 1-2, 2-3). Material libraries are not read.
//!
//! `tobj` reports no line numbers and can overflow (panic in debug builds) on some
//! out-of-range `vt`/`vn` indices, so a validator pass runs over the lines first: it finds
//! the first malformed `v`/`vt`/`vn`/`f`/`l`/`usemtl` line and names it. Indices must refer to
//! elements defined earlier in the file (negative ones count back from the last). `nan` and
//! `inf` coordinates are accepted; the geometry processor deals with them.
//!
//! `tobj` reads `l` elements as faces (a three-point polyline would become a triangle), so
//! those lines are removed from the text it sees and the validator's pass supplies them.

use std::borrow::Cow;
use std::path::Path;
use std::str::SplitWhitespace;

use glam::Vec3;

use super::checked;
use crate::scene::{Mesh, MeshPart, SceneError};

pub(super) fn load(path: &Path, bytes: &[u8]) -> Result<Vec<MeshPart>, SceneError> {
    let text = as_text(path, bytes)?;
    let scan = Scan::run(text)
        .map_err(|(line, message)| SceneError::at(path, format!("line {line}"), message))?;
    let mut parts = Vec::new();
    if scan.faces > 0 {
        for (i, model) in tobj_models(path, &without_line_elements(text))?
            .iter()
            .enumerate()
        {
            parts.push(checked(path, &format!("object {i}"), model_part(model))?);
        }
    }
    if !scan.lines.is_empty() {
        parts.push(checked(path, "line elements", scan.line_part())?);
    }
    Ok(parts)
}

/// The file as text; binary data is refused with the line it starts on.
fn as_text<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, SceneError> {
    let line_of = |offset: usize| bytes[..offset].iter().filter(|&&b| b == b'\n').count() + 1;
    if let Some(offset) = bytes.iter().position(|&b| b == 0) {
        return Err(SceneError::at(
            path,
            format!("line {}", line_of(offset)),
            "NUL byte: binary data, not an OBJ text file",
        ));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        SceneError::at(
            path,
            format!("line {}", line_of(e.valid_up_to())),
            "invalid UTF-8: binary data, not an OBJ text file",
        )
    })?;
    // A byte-order mark would hide the first keyword from both passes.
    Ok(text.strip_prefix('\u{feff}').unwrap_or(text))
}

/// What the validator pass learns: element counts for resolving indices, and the line
/// elements (with all positions, which they index globally).
#[derive(Default)]
struct Scan {
    positions: Vec<Vec3>,
    texcoords: usize,
    normals: usize,
    faces: usize,
    lines: Vec<[u32; 2]>,
    /// Whether the first `v` line had a colour: `tobj` fails on files that mix both.
    coloured: Option<bool>,
}

impl Scan {
    /// Checks every line; the error is the first bad line's 1-based number and what is wrong.
    fn run(text: &str) -> Result<Scan, (usize, String)> {
        let mut scan = Scan::default();
        for (i, line) in text.lines().enumerate() {
            scan.line(line).map_err(|message| (i + 1, message))?;
        }
        Ok(scan)
    }

    fn line(&mut self, line: &str) -> Result<(), String> {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => self.vertex(words),
            Some("vt") => {
                numbers::<2>(&mut words, "texture coordinate").map(|_| self.texcoords += 1)
            }
            Some("vn") => numbers::<3>(&mut words, "normal").map(|_| self.normals += 1),
            Some("f") => self.face(words),
            Some("l") => self.polyline(words),
            Some("usemtl") if !names_a_material(line) => {
                Err("`usemtl` without a material name".into())
            }
            // Comments, names, groups, material libraries and unknown keywords: ignored, as
            // `tobj` ignores them.
            _ => Ok(()),
        }
    }

    /// `v x y z`, `v x y z w` (divided by w, as `tobj` does) or `v x y z r g b`.
    fn vertex(&mut self, mut words: SplitWhitespace) -> Result<(), String> {
        let p = Vec3::from_array(numbers::<3>(&mut words, "vertex")?);
        let (p, coloured) = match (words.next(), words.next(), words.next(), words.next()) {
            (None, ..) => (p, false),
            (Some(w), None, ..) => {
                let w = number(w)?;
                if w == 0.0 {
                    return Err("vertex with w = 0".into());
                }
                (p / w, false)
            }
            (Some(r), Some(g), Some(b), None) => {
                [r, g, b]
                    .into_iter()
                    .try_for_each(|c| number(c).map(drop))?;
                (p, true)
            }
            _ => return Err("expected `v x y z`, `v x y z w` or `v x y z r g b`".into()),
        };
        if *self.coloured.get_or_insert(coloured) != coloured {
            return Err("vertex colours on some `v` lines but not on others".into());
        }
        self.positions.push(p);
        Ok(())
    }

    fn face(&mut self, words: SplitWhitespace) -> Result<(), String> {
        let mut n = 0;
        for token in words {
            self.vertex_ref(token)?;
            n += 1;
        }
        if n < 3 {
            return Err(format!("face with {n} vertices (need at least 3)"));
        }
        self.faces += 1;
        Ok(())
    }

    fn polyline(&mut self, words: SplitWhitespace) -> Result<(), String> {
        let mut previous = None;
        let mut n = 0;
        for token in words {
            let v = self.vertex_ref(token)?;
            if let Some(p) = previous {
                self.lines.push([p, v]);
            }
            previous = Some(v);
            n += 1;
        }
        if n < 2 {
            return Err(format!("line element with {n} vertices (need at least 2)"));
        }
        Ok(())
    }

    /// One `v`, `v/vt`, `v//vn` or `v/vt/vn` reference, checked against the elements
    /// defined so far; returns the 0-based position index.
    fn vertex_ref(&self, token: &str) -> Result<u32, String> {
        let mut fields = token.split('/');
        let v = fields.next().unwrap_or_default();
        let v = index(v, self.positions.len(), "vertex")?
            .ok_or_else(|| format!("`{token}` has no vertex index"))?;
        if let Some(vt) = fields.next() {
            index(vt, self.texcoords, "texture coordinate")?;
        }
        if let Some(vn) = fields.next() {
            index(vn, self.normals, "normal")?;
        }
        if fields.next().is_some() {
            return Err(format!("`{token}` has more than three indices"));
        }
        Ok(v)
    }

    /// All `l` segments as one part, over just the positions they use.
    fn line_part(&self) -> MeshPart {
        let mut local = vec![u32::MAX; self.positions.len()];
        let mut positions = Vec::new();
        let mut renumber = |i: u32| {
            let slot = &mut local[i as usize];
            if *slot == u32::MAX {
                *slot = positions.len() as u32;
                positions.push(self.positions[i as usize]);
            }
            *slot
        };
        let lines = self.lines.iter().map(|s| s.map(&mut renumber)).collect();
        MeshPart {
            mesh: Mesh {
                positions,
                normals: None,
                triangles: Vec::new(),
                lines,
            },
            kd: None,
            opacity: None,
        }
    }
}

/// Whether a `usemtl` line has a name as `tobj` reads it (after the first space; `tobj`
/// refuses an empty one).
fn names_a_material(line: &str) -> bool {
    line.split_once(' ')
        .is_some_and(|(_, name)| !name.trim().is_empty())
}

/// Resolves one OBJ index (1-based, or negative counting back from the last of `count`
/// elements defined so far) to 0-based; an empty field is an absent index.
fn index(field: &str, count: usize, what: &str) -> Result<Option<u32>, String> {
    if field.is_empty() {
        return Ok(None);
    }
    let i: i64 = field
        .parse()
        .map_err(|_| format!("`{field}` is not a {what} index"))?;
    let resolved = match i {
        0 => return Err(format!("{what} index 0 (OBJ indices start at 1)")),
        i if i > 0 => i - 1,
        i => count as i64 + i,
    };
    if !(0..count as i64).contains(&resolved) {
        return Err(format!(
            "{what} index {i} out of range ({count} defined so far)"
        ));
    }
    Ok(Some(resolved as u32))
}

/// The next `N` words as numbers (`f32`, as `tobj` parses them: `nan` and `inf` included).
fn numbers<const N: usize>(words: &mut SplitWhitespace, what: &str) -> Result<[f32; N], String> {
    let mut out = [0.0; N];
    for (i, slot) in out.iter_mut().enumerate() {
        let word = words
            .next()
            .ok_or_else(|| format!("{what} with {i} numbers (need {N})"))?;
        *slot = number(word)?;
    }
    Ok(out)
}

fn number(word: &str) -> Result<f32, String> {
    word.parse()
        .map_err(|_| format!("`{word}` is not a number"))
}

/// The text without its `l` lines (see the module doc).
fn without_line_elements(text: &str) -> Cow<'_, str> {
    let is_l = |line: &str| line.split_whitespace().next() == Some("l");
    if !text.lines().any(is_l) {
        return Cow::Borrowed(text);
    }
    Cow::Owned(
        text.lines()
            .filter(|line| !is_l(line))
            .collect::<Vec<_>>()
            .join("\n"),
    )
}

/// Runs `tobj` on validated text; it should not fail, but if it does, it has no line.
fn tobj_models(path: &Path, text: &str) -> Result<Vec<tobj::Model>, SceneError> {
    // The struct update is for the fields that `tobj`'s optional features add.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials are the scene's business: the loader is handed no library.
    let no_materials = |_: &Path| Ok((Vec::new(), Default::default()));
    tobj::load_obj_buf(&mut text.as_bytes(), &options, no_materials)
        .map(|(models, _)| models)
        .map_err(|e| SceneError::new(path, format!("OBJ parser (tobj): {e}")))
}

fn model_part(model: &tobj::Model) -> MeshPart {
    let m = &model.mesh;
    let vec3s = |v: &[f32]| v.chunks_exact(3).map(Vec3::from_slice).collect::<Vec<_>>();
    // With `single_index`, `tobj` pushes a normal only for vertices that have one, so equal
    // lengths mean every vertex has its own.
    let normals =
        (!m.normals.is_empty() && m.normals.len() == m.positions.len()).then(|| vec3s(&m.normals));
    MeshPart {
        mesh: Mesh {
            positions: vec3s(&m.positions),
            normals,
            triangles: m
                .indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
            lines: Vec::new(),
        },
        kd: None,
        opacity: None,
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use crate::scene::load::testing::{data, load_err, load_ok, TempDir};

    #[test]
    fn triangle_without_normals() {
        let parts = load_ok(&data("triangle.obj"));
        assert_eq!(parts.len(), 1);
        let mesh = &parts[0].mesh;
        assert_eq!(mesh.positions, [Vec3::ZERO, Vec3::X, Vec3::Y]);
        assert_eq!(mesh.triangles, [[0, 1, 2]]);
        assert_eq!(mesh.normals, None);
        assert!(mesh.lines.is_empty());
        assert_eq!((parts[0].kd, parts[0].opacity), (None, None));
    }

    #[test]
    fn quad_is_triangulated_and_keeps_its_normals() {
        let parts = load_ok(&data("quad_normals.obj"));
        assert_eq!(parts.len(), 1);
        let mesh = &parts[0].mesh;
        assert_eq!(mesh.triangles.len(), 2);
        assert_eq!(mesh.positions.len(), 4);
        assert_eq!(mesh.normals.as_deref(), Some(&[Vec3::Z; 4][..]));
        // A fan: both triangles share the first corner, and together use all four.
        let [a, b] = [mesh.triangles[0], mesh.triangles[1]];
        assert_eq!(a[0], b[0]);
        let mut used: Vec<u32> = a.iter().chain(&b).copied().collect();
        used.sort();
        used.dedup();
        assert_eq!(used, [0, 1, 2, 3]);
    }

    #[test]
    fn each_object_is_a_part_with_its_own_normals() {
        let parts = load_ok(&data("two_objects.obj"));
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0].mesh.triangles.len(), 1);
        assert!(parts[0].mesh.normals.is_some());
        // Relative indices and a quad.
        let second = &parts[1].mesh;
        assert_eq!(second.triangles.len(), 3);
        assert_eq!(second.normals, None);
        assert_eq!(second.positions.len(), 4);
        assert!(second.positions.iter().all(|p| p.z == 1.0));
    }

    #[test]
    fn line_elements_become_segments() {
        let parts = load_ok(&data("lines.obj"));
        assert_eq!(parts.len(), 2);
        assert_eq!(
            parts[0].mesh.triangles.len(),
            1,
            "`l 1 2 3 4` is no triangle"
        );
        let lines = &parts[1].mesh;
        assert!(lines.triangles.is_empty());
        let ends: Vec<[Vec3; 2]> = lines
            .lines
            .iter()
            .map(|s| s.map(|i| lines.positions[i as usize]))
            .collect();
        let (p0, p1, p2, p3) = (Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y);
        let p4 = Vec3::splat(5.0);
        assert_eq!(ends, [[p0, p1], [p1, p2], [p2, p3], [p3, p4]]);
    }

    #[test]
    fn nan_and_inf_coordinates_pass_through() {
        let parts = load_ok(&data("nan.obj"));
        let mesh = &parts[0].mesh;
        assert_eq!(mesh.triangles.len(), 2);
        assert!(mesh.positions.iter().any(|p| p.x.is_nan()));
        assert!(mesh.positions.iter().any(|p| p.y.is_infinite()));
    }

    #[test]
    fn homogeneous_w_divides_the_position() {
        let dir = TempDir::new();
        let path = dir.write("w.obj", "v 2 4 6 2\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        let parts = load_ok(&path);
        assert!(parts[0].mesh.positions.contains(&Vec3::new(1.0, 2.0, 3.0)));
    }

    #[test]
    fn corpus_of_bad_files_names_the_line() {
        let cases = [
            ("truncated.obj", "line 6", "face with 2 vertices"),
            ("truncated_vertex.obj", "line 3", "vertex with 2 numbers"),
            ("bad_number.obj", "line 3", "`1.0.0` is not a number"),
            (
                "face_out_of_range.obj",
                "line 5",
                "vertex index 9 out of range",
            ),
            ("face_index_zero.obj", "line 4", "vertex index 0"),
            (
                "normal_out_of_range.obj",
                "line 6",
                "normal index -9 out of range",
            ),
            ("garbage.obj", "line 2", "binary data"),
        ];
        for (name, place, message) in cases {
            load_err(&data(name), Some(place), message);
        }
        load_err(&data("no_faces.obj"), None, "no triangles or line segments");
        load_err(&data("empty.obj"), None, "empty file");
    }

    #[test]
    fn malformed_lines_name_the_line() {
        let cases = [
            ("v 0 0 0\nv 1 0 0 1 2\n", "expected `v x y z`"),
            ("v 0 0 0\nv 1 0 0 0\n", "w = 0"),
            ("v 0 0 0\nv 1 0 0 1 1 1\n", "vertex colours on some"),
            ("v 0 0 0\nvt 0.5\n", "texture coordinate with 1 numbers"),
            ("v 0 0 0\nvn 0 x 1\n", "`x` is not a number"),
            ("v 0 0 0\nf 1 1 one\n", "`one` is not a vertex index"),
            ("v 0 0 0\nf 1 1 -2\n", "vertex index -2 out of range"),
            (
                "v 0 0 0\nf 1/1 1 1\n",
                "texture coordinate index 1 out of range",
            ),
            ("v 0 0 0\nf 1/// 1 1\n", "more than three indices"),
            ("v 0 0 0\nf /1 1 1\n", "has no vertex index"),
            (
                "v 0 0 0\nf 1 1 99999999999999999999\n",
                "is not a vertex index",
            ),
            ("v 0 0 0\nl 1\n", "line element with 1 vertices"),
            ("v 0 0 0\nl 1 2\n", "vertex index 2 out of range"),
            ("v 0 0 0\nusemtl\n", "without a material name"),
            ("v 0 0 0\n\u{7f}\u{80}\n", ""),
        ];
        let dir = TempDir::new();
        for (i, (text, message)) in cases.iter().enumerate() {
            let path = dir.write(&format!("bad{i}.obj"), text);
            if text.contains('\u{80}') {
                // Valid UTF-8, unknown keyword: ignored, so the file has nothing to draw.
                load_err(&path, None, "no triangles");
            } else {
                load_err(&path, Some("line 2"), message);
            }
        }
        let path = dir.write("latin1.obj", b"v 0 0 0\n# caf\xe9\n");
        load_err(&path, Some("line 2"), "invalid UTF-8");
    }
}
