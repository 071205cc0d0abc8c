//! PLY (Stanford polygon file), ascii and binary little/big endian.
//!
//! In: the bytes of a PLY file with a `vertex` element (`x y z` of any scalar type, optional
//! `nx ny nz`) and a `face` element (a `vertex_indices` or `vertex_index` list of any integer
//! type). Out: one [`MeshPart`], polygons fan-triangulated, with normals when the vertices
//! carry all three of `nx ny nz`. Other elements and properties are read and dropped.
//!
//! Errors name the place: `line N` for the header; for the payload the element and its
//! index (`face 12`), preceded by the line in ascii files (`line 20, face 12`).

use std::path::Path;

use glam::Vec3;
use ply_rs_bw::parser::{ParseError, Parser, Reader};
use ply_rs_bw::ply::{
    ElementDef, Encoding, Header, Property, PropertyAccess, PropertyAccessResult, PropertyType,
    ScalarType,
};

use super::checked;
use crate::scene::{Mesh, MeshPart, SceneError};

pub(super) fn load(path: &Path, bytes: &[u8]) -> Result<Vec<MeshPart>, SceneError> {
    let mut reader = Reader::new(bytes);
    let header = Parser::<Skipped>::new()
        .read_header(&mut reader)
        .map_err(|e| header_error(path, bytes, reader.line(), &e))?;
    let layout = Layout::of(&header).map_err(|message| SceneError::at(path, "header", message))?;
    // Large counts are checked against the bytes that follow the header before any element
    // is read: a header claiming 2^31 vertices in a small file is refused, not believed.
    check_counts(&header, reader.get_ref().len()).map_err(|(element, message)| {
        SceneError::at(path, format!("header, element {element}"), message)
    })?;

    let mut vertices: Vec<Vertex> = Vec::new();
    let mut faces: Vec<Face> = Vec::new();
    let mut faces_first_line = 0;
    // Binary payloads have no lines to quote.
    let ascii_bytes = if header.encoding == Encoding::Ascii {
        bytes
    } else {
        &[]
    };
    for def in header.elements.values() {
        // The reader counts one line per element, in binary files too.
        let first_line = reader.line();
        if header.encoding != Encoding::Ascii && def.properties.is_empty() {
            // No bytes to read, however many of them the header counts.
            continue;
        }
        let result = match def.name.as_str() {
            "vertex" => read_element(&mut reader, def, &header).map(|v| vertices = v),
            "face" => {
                faces_first_line = first_line;
                read_element(&mut reader, def, &header).map(|f| faces = f)
            }
            _ => read_element::<Skipped>(&mut reader, def, &header).map(drop),
        };
        result.map_err(|e| {
            let index = reader.line() - first_line;
            let place = Place::new(header.encoding, reader.line(), &def.name, index);
            SceneError::at(
                path,
                place.to_string(),
                message_of(&e, ascii_bytes, reader.line()),
            )
        })?;
    }

    let mesh = Mesh {
        positions: vertices.iter().map(|v| Vec3::from_array(v.p)).collect(),
        normals: layout
            .normals
            .then(|| vertices.iter().map(|v| Vec3::from_array(v.n)).collect()),
        triangles: triangulate(&faces, vertices.len()).map_err(|(i, message)| {
            let place = Place::new(header.encoding, faces_first_line + i, "face", i);
            SceneError::at(path, place.to_string(), message)
        })?,
        lines: Vec::new(),
    };
    let part = MeshPart {
        mesh,
        kd: None,
        opacity: None,
    };
    Ok(vec![checked(path, "mesh", part)?])
}

/// What the header promises, checked before the payload is read.
struct Layout {
    normals: bool,
}

impl Layout {
    fn of(header: &Header) -> Result<Layout, String> {
        let vertex = header.elements.get("vertex").ok_or("no `vertex` element")?;
        let scalar = |name: &str| {
            matches!(
                vertex.properties.get(name).map(|p| &p.data_type),
                Some(PropertyType::Scalar(_))
            )
        };
        if let Some(missing) = ["x", "y", "z"].into_iter().find(|&n| !scalar(n)) {
            return Err(format!("`vertex` has no scalar property `{missing}`"));
        }
        if u32::try_from(vertex.count).is_err() {
            return Err(format!("{} vertices is more than 2^32", vertex.count));
        }
        let face = header
            .elements
            .get("face")
            .ok_or("no `face` element (point clouds are not meshes)")?;
        let list = FACE_LISTS
            .iter()
            .find_map(|&n| face.properties.get(n))
            .ok_or("`face` has no `vertex_indices` (or `vertex_index`) property")?;
        match &list.data_type {
            PropertyType::List(_, ScalarType::Float | ScalarType::Double) => Err(format!(
                "`face` property `{}` is a list of floats (need integers)",
                list.name
            )),
            PropertyType::List(..) => Ok(Layout {
                normals: ["nx", "ny", "nz"].into_iter().all(scalar),
            }),
            PropertyType::Scalar(_) => {
                Err(format!("`face` property `{}` is not a list", list.name))
            }
        }
    }
}

/// The fewest payload bytes one element of `def` can take: an ascii line holds at least a
/// one-character token and a separator per property (and a line break); a binary element
/// its scalars and its lists' counts (a list may be empty).
fn min_element_bytes(def: &ElementDef, encoding: Encoding) -> usize {
    if encoding == Encoding::Ascii {
        return (2 * def.properties.len()).max(1);
    }
    let size = |t: &ScalarType| match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    };
    def.properties
        .values()
        .map(|p| match &p.data_type {
            PropertyType::Scalar(t) | PropertyType::List(t, _) => size(t),
        })
        .sum()
}

/// Counts up to this are left to the parser, which reads until the data ends and then names
/// the element it stopped in (`line 12, vertex 2: end of file`): the place a truncated file
/// was cut. Above it a count that the bytes cannot hold is refused from the header.
const TRUSTED_COUNT: usize = 1 << 16;

/// Refuses a header with an element count above [`TRUSTED_COUNT`] whose elements need more
/// bytes than the `payload` bytes left; the error is the element's name and what is wrong.
fn check_counts(header: &Header, payload: usize) -> Result<(), (String, String)> {
    let mut needed: u128 = 0;
    for def in header.elements.values() {
        let min = min_element_bytes(def, header.encoding) as u128;
        needed += min * def.count as u128;
        // One byte of slack: the last line of an ascii file may lack its line break.
        if def.count > TRUSTED_COUNT && needed > payload as u128 + 1 {
            return Err((
                def.name.clone(),
                format!(
                    "the header declares {} `{}` elements (at least {} bytes each), \
                     more than the {payload} bytes after the header can hold",
                    def.count, def.name, min
                ),
            ));
        }
    }
    Ok(())
}

/// The names a face's vertex list goes by in the wild.
const FACE_LISTS: [&str; 2] = ["vertex_indices", "vertex_index"];

fn read_element<E: PropertyAccess>(
    reader: &mut Reader<&[u8]>,
    def: &ElementDef,
    header: &Header,
) -> Result<Vec<E>, ParseError> {
    Parser::<E>::new().read_payload_for_element(reader, def, header)
}

/// Fans each face into triangles; the error is the face's index and what is wrong with it.
fn triangulate(faces: &[Face], vertex_count: usize) -> Result<Vec<[u32; 3]>, (usize, String)> {
    let mut triangles = Vec::with_capacity(faces.len());
    for (i, face) in faces.iter().enumerate() {
        let f = &face.0;
        if f.len() < 3 {
            return Err((
                i,
                format!("face with {} vertices (need at least 3)", f.len()),
            ));
        }
        if let Some(&bad) = f.iter().find(|&&v| v < 0 || v >= vertex_count as i64) {
            return Err((
                i,
                format!("vertex index {bad} out of range (0..{vertex_count})"),
            ));
        }
        let v = |k: usize| f[k] as u32;
        triangles.extend((1..f.len() - 1).map(|k| [v(0), v(k), v(k + 1)]));
    }
    Ok(triangles)
}

/// Where an element is: its line in ascii files (binary ones have no lines), its index.
struct Place<'a> {
    line: Option<usize>,
    element: &'a str,
    index: usize,
}

impl<'a> Place<'a> {
    fn new(encoding: Encoding, line: usize, element: &'a str, index: usize) -> Self {
        Place {
            line: (encoding == Encoding::Ascii).then_some(line),
            element,
            index,
        }
    }
}

impl std::fmt::Display for Place<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(line) = self.line {
            write!(f, "line {line}, ")?;
        }
        write!(f, "{} {}", self.element, self.index)
    }
}

fn header_error(path: &Path, bytes: &[u8], reader_line: usize, e: &ParseError) -> SceneError {
    let text = e.to_string();
    // The rest of a header error's message is a dump of the header grammar.
    let summary = strip_line(e, &text)
        .lines()
        .next()
        .unwrap_or_default()
        .trim();
    // Errors of reading (invalid UTF-8) carry no line; the reader knows where it stopped.
    let line = e.line().unwrap_or(reader_line);
    let text = line_text(bytes, line);
    let first_line = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
    let message = if line <= 1 && first_line.trim_ascii() != b"ply" {
        // Whatever the parser tripped on (binary bytes are "not UTF-8" to it), the file
        // does not begin as a PLY file does.
        "no `ply` magic: not a PLY file".to_string()
    } else if summary.starts_with("Couldn't parse line") {
        match text {
            Some(t) => format!("`{t}` is not a PLY header line"),
            None => "not a PLY header line".to_string(),
        }
    } else if summary.starts_with("Expected magic number") {
        "no `ply` magic: not a PLY file".to_string()
    } else {
        summary.to_string()
    };
    SceneError::at(path, format!("line {line}"), message)
}

/// The message without the `Line N: ` prefix that `ply-rs` puts before it.
fn strip_line<'t>(e: &ParseError, text: &'t str) -> &'t str {
    match e.line() {
        Some(n) => text.strip_prefix(&format!("Line {n}: ")).unwrap_or(text),
        None => text,
    }
}

/// A one-line account of a parser error. `ply-rs` nests its messages (`Couldn't read element
/// line.` / `String: '…'` / `Error: …`, down to parser-generator dumps); this keeps the
/// outermost summary, the offending text of line `line` (0: none) and the innermost cause.
fn message_of(e: &ParseError, bytes: &[u8], line: usize) -> String {
    let text = e.to_string();
    let text = strip_line(e, &text);
    let summary = text.lines().next().unwrap_or_default().trim();
    if summary.contains("end of file") {
        return summary.to_string();
    }
    let cause = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("Error: "))
        .next_back()
        .map(|c| {
            if c.contains(" {") || c.contains("expected one of") {
                // A `Debug` dump of a grammar or number-parsing error.
                "a value is not a number of the declared type"
            } else {
                c.trim_end_matches([',', ' '])
            }
        });
    let what = match line_text(bytes, line) {
        Some(l) if summary.starts_with("Couldn't") => format!("cannot read `{l}`"),
        _ => summary.trim_end_matches('.').to_string(),
    };
    match cause {
        Some(cause) => format!("{what}: {cause}"),
        None => what,
    }
}

/// Line `n` (1-based) of the file, when it is short printable text.
fn line_text(bytes: &[u8], n: usize) -> Option<&str> {
    let line = bytes.split(|&b| b == b'\n').nth(n.checked_sub(1)?)?;
    let line = std::str::from_utf8(line).ok()?.trim();
    (!line.is_empty() && line.len() <= 80 && !line.chars().any(char::is_control)).then_some(line)
}

/// A vertex: position and normal, whatever scalar type the file stores them in.
struct Vertex {
    p: [f32; 3],
    n: [f32; 3],
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex {
            p: [0.0; 3],
            n: [0.0; 3],
        }
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let slot = match name {
            "x" => &mut self.p[0],
            "y" => &mut self.p[1],
            "z" => &mut self.p[2],
            "nx" => &mut self.n[0],
            "ny" => &mut self.n[1],
            "nz" => &mut self.n[2],
            _ => return PropertyAccessResult::Ignored,
        };
        match property.to_f32_lossy() {
            Some(value) => {
                *slot = value;
                PropertyAccessResult::Set
            }
            // A list where a coordinate should be; the header check keeps it from happening.
            None => PropertyAccessResult::UnsupportedType,
        }
    }
}

/// A face: its vertex indices, widened so that negative ones can be reported.
struct Face(Vec<i64>);

impl PropertyAccess for Face {
    fn new() -> Self {
        Face(Vec::new())
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if !FACE_LISTS.contains(&name) {
            return PropertyAccessResult::Ignored;
        }
        fn widen<T: Copy + Into<i64>>(v: &[T]) -> Vec<i64> {
            v.iter().map(|&i| i.into()).collect()
        }
        self.0 = match &property {
            Property::ListChar(v) => widen(v),
            Property::ListUChar(v) => widen(v),
            Property::ListShort(v) => widen(v),
            Property::ListUShort(v) => widen(v),
            Property::ListInt(v) => widen(v),
            Property::ListUInt(v) => widen(v),
            _ => return PropertyAccessResult::UnsupportedType,
        };
        PropertyAccessResult::Set
    }
}

/// Any other element: parsed (the format leaves no way to skip it) and dropped.
struct Skipped;

impl PropertyAccess for Skipped {
    fn new() -> Self {
        Skipped
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use crate::scene::load::testing::{data, load_err, load_ok, TempDir};

    /// A binary PLY: 4 vertices (double x y z, an ignored uchar), an `edge` element to skip,
    /// then `faces` as `list uchar int` (any length, any value, for the bad cases).
    fn binary_ply(big_endian: bool, faces: &[&[i32]]) -> Vec<u8> {
        let order = if big_endian { "big" } else { "little" };
        let mut out = format!(
            "ply\nformat binary_{order}_endian 1.0\nelement vertex 4\n\
             property double x\nproperty double y\nproperty double z\nproperty uchar red\n\
             element edge 1\nproperty int vertex1\nproperty int vertex2\n\
             element face {}\nproperty list uchar int vertex_indices\nend_header\n",
            faces.len()
        )
        .into_bytes();
        let f64_bytes = |v: f64| {
            if big_endian {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        let i32_bytes = |v: i32| {
            if big_endian {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        for p in [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.5],
        ] {
            p.iter().for_each(|&c| out.extend(f64_bytes(c)));
            out.push(7);
        }
        [0, 1].iter().for_each(|&v| out.extend(i32_bytes(v)));
        for face in faces {
            out.push(face.len() as u8);
            face.iter().for_each(|&v| out.extend(i32_bytes(v)));
        }
        out
    }

    #[test]
    fn ascii_cube_with_normals() {
        let parts = load_ok(&data("cube_ascii.ply"));
        assert_eq!(parts.len(), 1);
        let mesh = &parts[0].mesh;
        assert_eq!(mesh.positions.len(), 8);
        assert_eq!(mesh.triangles.len(), 12);
        assert_eq!(mesh.positions[6], Vec3::ONE);
        assert_eq!(mesh.normals.as_ref().map(|n| n[0]), Some(Vec3::NEG_ONE));
        assert_eq!(mesh.triangles[0], [0, 3, 2]);
        assert_eq!(mesh.triangles[1], [0, 2, 1]);
    }

    #[test]
    fn binary_little_and_big_endian() {
        let dir = TempDir::new();
        for big_endian in [false, true] {
            let bytes = binary_ply(big_endian, &[&[0, 1, 2, 3], &[0, 2, 3]]);
            let parts = load_ok(&dir.write(&format!("quad{big_endian}.ply"), bytes));
            let mesh = &parts[0].mesh;
            assert_eq!(mesh.positions[3], Vec3::new(0.0, 1.0, 0.5));
            assert_eq!(mesh.triangles, [[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
            assert_eq!(mesh.normals, None);
        }
    }

    #[test]
    fn integer_coordinates_and_other_index_types() {
        let dir = TempDir::new();
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty int x\nproperty short y\n\
                    property uchar z\nelement face 1\nproperty list int ushort vertex_index\n\
                    end_header\n0 0 0\n2 0 1\n0 -3 0\n3 0 1 2\n";
        let parts = load_ok(&dir.write("ints.ply", text));
        let mesh = &parts[0].mesh;
        assert_eq!(
            mesh.positions,
            [Vec3::ZERO, Vec3::new(2.0, 0.0, 1.0), -3.0 * Vec3::Y]
        );
        assert_eq!(mesh.triangles, [[0, 1, 2]]);
    }

    #[test]
    fn corpus_of_bad_ascii_files_names_line_and_element() {
        let cases = [
            ("ply_truncated.ply", "line 15, face 1", "end of file"),
            (
                "ply_bad_index.ply",
                "line 14, face 1",
                "vertex index 7 out of range",
            ),
            (
                "ply_bad_number.ply",
                "line 11, vertex 1",
                "cannot read `1 zero 0`",
            ),
            (
                "ply_bad_header.ply",
                "line 6",
                "`propertee float z` is not a PLY header line",
            ),
        ];
        for (name, place, message) in cases {
            load_err(&data(name), Some(place), message);
        }
    }

    #[test]
    fn bad_binary_files_name_the_element() {
        let dir = TempDir::new();
        let good = binary_ply(false, &[&[0, 1, 2], &[0, 2, 3]]);
        let cut = dir.write("cut.ply", &good[..good.len() - 5]);
        load_err(&cut, Some("face 1"), "end of file");
        let cut = dir.write("cut_vertex.ply", &good[..good.len() - 60]);
        load_err(&cut, Some("vertex 2"), "end of file");
        let cases: [(&[&[i32]], &str, &str); 3] = [
            (
                &[&[0, 1, 2], &[0, 4, 3]],
                "face 1",
                "vertex index 4 out of range (0..4)",
            ),
            (&[&[0, -1, 2]], "face 0", "vertex index -1 out of range"),
            (&[&[0, 1, 2], &[0, 1]], "face 1", "face with 2 vertices"),
        ];
        for (i, (faces, place, message)) in cases.into_iter().enumerate() {
            let path = dir.write(&format!("bad{i}.ply"), binary_ply(true, faces));
            load_err(&path, Some(place), message);
        }
    }

    #[test]
    fn huge_counts_are_checked_against_the_payload() {
        let dir = TempDir::new();
        // An element with no properties takes no bytes: four billion of them are nothing
        // to read (and were once four billion iterations).
        let mut empty_element = binary_ply(false, &[&[0, 1, 2]]);
        let at = empty_element
            .windows(12)
            .position(|w| w == b"element face")
            .unwrap();
        empty_element.splice(at..at, b"element nothing 4000000000\n".iter().copied());
        let parts = load_ok(&dir.write("nothing.ply", empty_element));
        assert_eq!(parts[0].mesh.triangles, [[0, 1, 2]]);
        // 2^31 faces of at least one byte each in a file of a few hundred bytes.
        let mut huge = binary_ply(false, &[&[0, 1, 2]]);
        let at = huge
            .windows(14)
            .position(|w| w == b"element face 1")
            .unwrap();
        huge.splice(at + 13..at + 14, b"2147483648".iter().copied());
        load_err(
            &dir.write("huge.ply", huge),
            Some("header, element face"),
            "declares 2147483648 `face` elements (at least 1 bytes each)",
        );
    }

    #[test]
    fn bad_headers_are_refused() {
        let dir = TempDir::new();
        let head = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n";
        let cases = [
            (
                "garbage.ply",
                b"\x00\x01\x02 not a ply".to_vec(),
                Some("line 1"),
                "magic",
            ),
            (
                "text.ply",
                b"solid cube\n".to_vec(),
                Some("line 1"),
                "not a PLY file",
            ),
            (
                "no_end.ply",
                head.into(),
                Some("line 6"),
                "missing 'end_header'",
            ),
            (
                "no_z.ply",
                format!("{head}end_header\n0 0\n").into_bytes(),
                Some("header"),
                "no scalar property `z`",
            ),
            (
                "no_faces.ply",
                format!("{head}property float z\nend_header\n0 0 0\n").into_bytes(),
                Some("header"),
                "no `face` element",
            ),
            (
                "float_faces.ply",
                format!(
                    "{head}property float z\nelement face 1\n\
                     property list uchar float vertex_indices\nend_header\n0 0 0\n3 0 0 0\n"
                )
                .into_bytes(),
                Some("header"),
                "list of floats",
            ),
        ];
        for (name, bytes, place, message) in cases {
            load_err(&dir.write(name, bytes), place, message);
        }
    }
}
