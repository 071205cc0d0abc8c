//! glTF 2.0: `.gltf` (JSON, buffers in `.bin` files beside it or in base64 `data:` URIs)
//! and `.glb` (binary, buffer 0 in the file's BIN chunk).
//!
//! In: the bytes of the file (plus the external buffers it names). Out: one [`MeshPart`] per
//! triangle primitive per node that shows it, in world coordinates: the default scene is
//! walked (else every scene's root nodes, else — no scenes — every mesh untransformed), each
//! node's world matrix being parent × local. Normals go through the inverse transpose; a
//! mirroring transform (negative determinant) has its triangles' winding flipped so that
//! they keep facing the same way. `kd`/`opacity` are the material's `baseColorFactor` (when
//! the primitive names a material). Textures, skins, morph targets and cameras are ignored.
//!
//! Primitives of other modes (points, lines, strips, fans) are skipped; the count only shows
//! in the error when nothing is left. Accessors are decoded here, not by the `gltf` crate's
//! reader, which panics (debug assertions, overflow, `unreachable!`) on accessors of the
//! wrong type, zero counts or bad strides: every offset, stride and index is checked.

use std::borrow::Cow;
use std::path::Path;

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::buffer::Source;
use ::gltf::mesh::Mode;
use ::gltf::{Accessor, Document, Gltf, Node, Primitive, Semantic};
use glam::{Mat3, Mat4, Vec3};

use super::checked;
use crate::scene::{Mesh, MeshPart, SceneError};

pub(super) fn load(path: &Path, bytes: &[u8]) -> Result<Vec<MeshPart>, SceneError> {
    check_glb_header(path, bytes)?;
    let gltf = parse(bytes).map_err(|e| parse_error(path, bytes, e))?;
    let buffers = Buffers::load(path, &gltf);
    let instances = instances(&gltf.document)
        .map_err(|(place, message)| SceneError::at(path, place, message))?;
    let mut parts = Vec::new();
    let mut skipped = 0;
    let mut budget = Budget::for_file(bytes, &buffers);
    for (mesh, world) in instances {
        for primitive in mesh.primitives() {
            if primitive.mode() != Mode::Triangles {
                // There is no channel for warnings here: the count only reaches the error
                // below, when nothing else is left to draw.
                skipped += 1;
                continue;
            }
            let place = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            let part = primitive_part(&primitive, world, &buffers, &mut budget)
                .map_err(|message| SceneError::at(path, &place, message))?;
            parts.push(checked(path, &place, part)?);
        }
    }
    if parts.is_empty() && skipped > 0 {
        return Err(SceneError::new(
            path,
            format!("no triangle primitives ({skipped} of other modes skipped)"),
        ));
    }
    Ok(parts)
}

/// The `gltf` crate's GLB reader underflows on a header length below 12; check it first.
fn check_glb_header(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    let is_glb_name = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if !bytes.starts_with(b"glTF") {
        if is_glb_name {
            return Err(SceneError::at(
                path,
                "GLB header",
                "no `glTF` magic: not a GLB file",
            ));
        }
        // JSON, or garbage that the JSON parser will place.
        return Ok(());
    }
    let Some(length) = bytes.get(8..12) else {
        return Err(SceneError::at(
            path,
            "GLB header",
            format!("truncated: {} bytes, a GLB header has 12", bytes.len()),
        ));
    };
    let length = u32::from_le_bytes([length[0], length[1], length[2], length[3]]) as usize;
    if length < 20 {
        return Err(SceneError::at(
            path,
            "GLB header",
            format!("length {length} is too small for a header and a JSON chunk"),
        ));
    }
    if length > bytes.len() {
        return Err(SceneError::at(
            path,
            "GLB header",
            format!(
                "truncated: the header says {length} bytes, the file has {}",
                bytes.len()
            ),
        ));
    }
    Ok(())
}

/// `Gltf::from_slice`, with the one check its validation needs before it runs: the
/// validator of `gltf-json` 1.4.1 indexes the accessors by a primitive's POSITION index
/// before anything has checked that index, and panics when it is out of range (found by the
/// `gltf` fuzz target). Such a document is refused here with the validator's own wording.
fn parse(bytes: &[u8]) -> Result<Gltf, ::gltf::Error> {
    use ::gltf::json::{validation::Checked, validation::Error, Path as JsonPath};
    let Gltf { document, blob } = Gltf::from_slice_without_validation(bytes)?;
    let root = document.into_json();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = primitive
                .attributes
                .get(&Checked::Valid(::gltf::json::mesh::Semantic::Positions));
            if position.is_some_and(|i| i.value() >= root.accessors.len()) {
                let at = JsonPath::new()
                    .field("meshes")
                    .index(m)
                    .field("primitives")
                    .index(p)
                    .field("attributes")
                    .key("POSITION");
                return Err(::gltf::Error::Validation(vec![(
                    at,
                    Error::IndexOutOfBounds,
                )]));
            }
        }
    }
    let document = Document::from_json(root)?;
    Ok(Gltf { document, blob })
}

fn parse_error(path: &Path, bytes: &[u8], e: ::gltf::Error) -> SceneError {
    match e {
        ::gltf::Error::Binary(e) => SceneError::at(path, "GLB", format!("invalid GLB: {e}")),
        ::gltf::Error::Deserialize(e) => {
            let chunk = if bytes.starts_with(b"glTF") {
                "JSON chunk "
            } else {
                ""
            };
            let place = format!("{chunk}line {}, column {}", e.line(), e.column());
            let message = e.to_string();
            let suffix = format!(" at line {} column {}", e.line(), e.column());
            let message = message.strip_suffix(&suffix).unwrap_or(&message);
            SceneError::at(path, place, format!("invalid glTF JSON: {message}"))
        }
        ::gltf::Error::Validation(errors) => match errors.first() {
            Some((json_path, error)) => {
                let more = match errors.len() {
                    1 => String::new(),
                    n => format!(" (and {} more problems)", n - 1),
                };
                SceneError::at(path, json_path.to_string(), format!("{error}{more}"))
            }
            None => SceneError::new(path, "invalid glTF"),
        },
        ::gltf::Error::Io(e) => SceneError::new(path, format!("cannot read: {e}")),
        // The variants of the crate's `import` feature, should another crate turn it on.
        #[allow(unreachable_patterns)]
        e => SceneError::new(path, format!("invalid glTF: {e}")),
    }
}

/// Nodes visited in one walk before the scene graph is deemed to explode (shared subtrees).
const MAX_NODE_VISITS: usize = 1 << 20;

/// Every mesh the document shows, with the world matrix of the node showing it.
fn instances(doc: &Document) -> Result<Vec<(::gltf::Mesh<'_>, Mat4)>, (String, String)> {
    let roots: Vec<Node> = match doc.default_scene() {
        Some(scene) => scene.nodes().collect(),
        None if doc.scenes().len() > 0 => doc.scenes().flat_map(|s| s.nodes()).collect(),
        None => return Ok(doc.meshes().map(|m| (m, Mat4::IDENTITY)).collect()),
    };
    enum Visit<'a> {
        Enter(Node<'a>, Mat4),
        Leave(usize),
    }
    // Iterative, with the current path marked, so that a cycle is an error and not a stack
    // overflow.
    let mut on_path = vec![false; doc.nodes().len()];
    let mut stack: Vec<Visit> = roots
        .into_iter()
        .rev()
        .map(|n| Visit::Enter(n, Mat4::IDENTITY))
        .collect();
    let mut out = Vec::new();
    let mut visits = 0;
    while let Some(visit) = stack.pop() {
        let (node, parent) = match visit {
            Visit::Leave(i) => {
                on_path[i] = false;
                continue;
            }
            Visit::Enter(node, parent) => (node, parent),
        };
        let place = || format!("node {}", node.index());
        if on_path[node.index()] {
            return Err((place(), "the node is its own ancestor (cycle)".into()));
        }
        visits += 1;
        if visits > MAX_NODE_VISITS {
            return Err((place(), "scene graph too large (shared subtrees?)".into()));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            out.push((mesh, world));
        }
        on_path[node.index()] = true;
        stack.push(Visit::Leave(node.index()));
        let children: Vec<Node> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| Visit::Enter(c, world)));
    }
    Ok(out)
}

/// How many accessor elements one file may decode in all. Data read once is bounded by the
/// file and its buffers, but one accessor can be shared by many primitives and one mesh
/// shown by a million nodes (shared subtrees), so a few kilobytes could otherwise ask for
/// gigabytes of triangles. Every element takes at least one byte of some buffer, so a file
/// that decodes each of its accessors once always fits; instancing may add this much.
const MAX_INSTANCED_ELEMENTS: usize = 1 << 24;

/// The elements left to decode (see [`MAX_INSTANCED_ELEMENTS`]).
struct Budget(usize);

impl Budget {
    fn for_file(bytes: &[u8], buffers: &Buffers) -> Budget {
        let data: usize = buffers.0.iter().flatten().map(|b| b.len()).sum();
        Budget(
            MAX_INSTANCED_ELEMENTS
                .saturating_add(bytes.len())
                .saturating_add(data),
        )
    }

    /// Takes `count` elements for `accessor`, or says that the file asks for too many.
    fn take(&mut self, accessor: &Accessor) -> Result<(), String> {
        let count = accessor.count();
        self.0 = self.0.checked_sub(count).ok_or_else(|| {
            format!(
                "accessor {} ({count} elements): the file asks for more elements than its \
                 data holds plus {} instanced ones (meshes shown by too many nodes?)",
                accessor.index(),
                MAX_INSTANCED_ELEMENTS
            )
        })?;
        Ok(())
    }
}

fn primitive_part(
    primitive: &Primitive,
    world: Mat4,
    buffers: &Buffers,
    budget: &mut Budget,
) -> Result<MeshPart, String> {
    let positions = primitive
        .get(&Semantic::Positions)
        .ok_or("no POSITION attribute")?;
    budget.take(&positions)?;
    let positions = read_vec3(&positions, buffers, "POSITION")?;
    let normals = match primitive.get(&Semantic::Normals) {
        Some(a) => {
            budget.take(&a)?;
            Some(read_vec3(&a, buffers, "NORMAL")?)
        }
        None => None,
    };
    if let Some(n) = &normals {
        if n.len() != positions.len() {
            return Err(format!(
                "{} normals for {} positions",
                n.len(),
                positions.len()
            ));
        }
    }
    let indices = match primitive.indices() {
        Some(a) => {
            budget.take(&a)?;
            read_indices(&a, buffers)?
        }
        None => (0..positions.len() as u32).collect(),
    };
    if indices.len() % 3 != 0 {
        return Err(format!(
            "{} vertex indices is not a whole number of triangles",
            indices.len()
        ));
    }
    let mirrored = world.determinant() < 0.0;
    let triangles = indices
        .chunks_exact(3)
        .map(|t| {
            if mirrored {
                [t[0], t[2], t[1]]
            } else {
                [t[0], t[1], t[2]]
            }
        })
        .collect();
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    // A singular transform has no normal matrix: leave the normals to the geometry processor.
    let normals = normals
        .filter(|_| normal_matrix.is_finite())
        .map(|ns| ns.into_iter().map(|n| normal_matrix * n).collect());
    let material = primitive.material();
    let factor = material
        .index()
        .map(|_| material.pbr_metallic_roughness().base_color_factor());
    Ok(MeshPart {
        mesh: Mesh {
            positions: positions
                .into_iter()
                .map(|p| world.transform_point3(p))
                .collect(),
            normals,
            triangles,
            lines: Vec::new(),
        },
        kd: factor.map(|f| [f[0], f[1], f[2]]),
        opacity: factor.map(|f| f[3]),
    })
}

fn read_vec3(accessor: &Accessor, buffers: &Buffers, what: &str) -> Result<Vec<Vec3>, String> {
    if (accessor.data_type(), accessor.dimensions()) != (DataType::F32, Dimensions::Vec3) {
        return Err(format!(
            "{what} accessor {} is {:?} {:?} (need F32 Vec3; quantized meshes are not supported)",
            accessor.index(),
            accessor.data_type(),
            accessor.dimensions()
        ));
    }
    let f = |b: &[u8], i: usize| {
        f32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]])
    };
    read_accessor(accessor, buffers, 12, |b| {
        Vec3::new(f(b, 0), f(b, 1), f(b, 2))
    })
}

fn read_indices(accessor: &Accessor, buffers: &Buffers) -> Result<Vec<u32>, String> {
    let (size, decode): (usize, fn(&[u8]) -> u32) =
        match (accessor.data_type(), accessor.dimensions()) {
            (DataType::U8, Dimensions::Scalar) => (1, |b| b[0].into()),
            (DataType::U16, Dimensions::Scalar) => (2, |b| u16::from_le_bytes([b[0], b[1]]).into()),
            (DataType::U32, Dimensions::Scalar) => {
                (4, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            }
            (t, d) => {
                return Err(format!(
                    "index accessor {} is {t:?} {d:?} (need U8, U16 or U32 Scalar)",
                    accessor.index()
                ))
            }
        };
    read_accessor(accessor, buffers, size, decode)
}

/// Accessors without a buffer view are zeros; more of them than this is taken as an attack.
const MAX_VIEWLESS_COUNT: usize = 1 << 24;

/// Decodes an accessor's `count` elements of `size` bytes each, sparse substitution included.
fn read_accessor<T: Copy + Default>(
    accessor: &Accessor,
    buffers: &Buffers,
    size: usize,
    decode: impl Fn(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    let what = format!("accessor {}", accessor.index());
    let count = accessor.count();
    let mut values = match accessor.view() {
        Some(view) => {
            let stride = view.stride().unwrap_or(size);
            let bytes = view_bytes(&view, buffers)?;
            strided(bytes, accessor.offset(), stride, size, count, &what)?
                .map(&decode)
                .collect()
        }
        None if count <= MAX_VIEWLESS_COUNT => vec![T::default(); count],
        None => return Err(format!("{what}: {count} elements and no buffer view")),
    };
    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        let (indices, values_at) = (sparse.indices(), sparse.values());
        let index_size = indices.index_type().size();
        let index_bytes = view_bytes(&indices.view(), buffers)?;
        let value_bytes = view_bytes(&values_at.view(), buffers)?;
        let index_iter = strided(
            index_bytes,
            indices.offset(),
            index_size,
            index_size,
            n,
            &what,
        )?;
        let value_iter = strided(value_bytes, values_at.offset(), size, size, n, &what)?;
        for (i, v) in index_iter.zip(value_iter) {
            let i = i.iter().rev().fold(0usize, |acc, &b| acc << 8 | b as usize);
            let slot = values
                .get_mut(i)
                .ok_or_else(|| format!("{what}: sparse index {i} out of range (0..{count})"))?;
            *slot = decode(v);
        }
    }
    Ok(values)
}

/// The `count` element slices of `size` bytes, `stride` apart from `offset` on, all of them
/// checked to lie inside `bytes`.
fn strided<'b>(
    bytes: &'b [u8],
    offset: usize,
    stride: usize,
    size: usize,
    count: usize,
    what: &str,
) -> Result<impl Iterator<Item = &'b [u8]> + 'b, String> {
    if stride < size {
        return Err(format!(
            "{what}: stride {stride} is less than the element size {size}"
        ));
    }
    let end = match count {
        0 => Some(offset),
        _ => stride
            .checked_mul(count - 1)
            .and_then(|s| s.checked_add(offset))
            .and_then(|s| s.checked_add(size)),
    };
    match end {
        Some(end) if end <= bytes.len() => {}
        _ => {
            return Err(format!(
                "{what}: {count} elements of {size} bytes (stride {stride}, offset {offset}) \
                 do not fit the buffer view's {} bytes",
                bytes.len()
            ))
        }
    }
    Ok((0..count).map(move |i| &bytes[offset + i * stride..][..size]))
}

fn view_bytes<'b>(view: &::gltf::buffer::View, buffers: &'b Buffers) -> Result<&'b [u8], String> {
    let data = buffers.get(view.buffer().index())?;
    let start = view.offset();
    start
        .checked_add(view.length())
        .and_then(|end| data.get(start..end))
        .ok_or_else(|| {
            format!(
                "buffer view {} (offset {start}, length {}) exceeds buffer {} ({} bytes)",
                view.index(),
                view.length(),
                view.buffer().index(),
                data.len()
            )
        })
}

/// Each buffer's bytes, or why they could not be had; a buffer that no primitive uses
/// (an image's, say) may fail without failing the load.
struct Buffers<'a>(Vec<Result<Cow<'a, [u8]>, String>>);

impl<'a> Buffers<'a> {
    fn load(path: &Path, gltf: &'a Gltf) -> Buffers<'a> {
        let blob = gltf.blob.as_deref();
        Buffers(
            gltf.document
                .buffers()
                .map(|b| buffer_bytes(path, &b, blob))
                .collect(),
        )
    }

    fn get(&self, index: usize) -> Result<&[u8], String> {
        match self.0.get(index) {
            Some(Ok(bytes)) => Ok(bytes),
            Some(Err(message)) => Err(message.clone()),
            None => Err(format!("no buffer {index}")),
        }
    }
}

fn buffer_bytes<'a>(
    path: &Path,
    buffer: &::gltf::Buffer,
    blob: Option<&'a [u8]>,
) -> Result<Cow<'a, [u8]>, String> {
    let i = buffer.index();
    let bytes = match buffer.source() {
        Source::Bin => Cow::Borrowed(blob.ok_or_else(|| {
            format!("buffer {i} is the GLB binary chunk, which the file does not have")
        })?),
        Source::Uri(uri) if uri.starts_with("data:") => {
            Cow::Owned(data_uri(uri).map_err(|m| format!("buffer {i}: {m}"))?)
        }
        Source::Uri(uri) if uri.contains("://") => {
            return Err(format!("buffer {i}: `{uri}` is not a local file"))
        }
        Source::Uri(uri) => {
            let name = percent_decoded(uri).map_err(|m| format!("buffer {i}: {m}"))?;
            let file = path.parent().unwrap_or(Path::new("")).join(name);
            // Only a regular file, and only the bytes the buffer declares: a URI naming
            // `/dev/zero` or a huge unrelated file must not be read to its end.
            Cow::Owned(
                super::read_regular_file(&file, buffer.length() as u64)
                    .map_err(|m| format!("buffer {i}: `{}`: {m}", file.display()))?,
            )
        }
    };
    if bytes.len() < buffer.length() {
        return Err(format!(
            "buffer {i} has {} bytes, its byteLength says {}",
            bytes.len(),
            buffer.length()
        ));
    }
    Ok(bytes)
}

/// The payload of a base64 `data:` URI (`data:[type];base64,PAYLOAD`).
fn data_uri(uri: &str) -> Result<Vec<u8>, String> {
    let (meta, payload) = uri.split_once(',').ok_or("`data:` URI without a `,`")?;
    if !meta.ends_with(";base64") {
        return Err("`data:` URI that is not base64".into());
    }
    base64(payload)
}

/// Standard (or URL-safe) base64; padding optional. Small enough not to need a crate.
fn base64(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in text.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            _ => return Err(format!("invalid base64 character at offset {i}")),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// A relative URI's `%XX` escapes decoded into a file name.
fn percent_decoded(uri: &str) -> Result<String, String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let byte = uri
                .get(i + 1..i + 3)
                .and_then(|hex| u8::from_str_radix(hex, 16).ok())
                .ok_or_else(|| format!("bad `%` escape in URI `{uri}`"))?;
            out.push(byte);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("URI `{uri}` is not UTF-8 once decoded"))
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::base64;
    use crate::scene::load::testing::{data, load_err, load_ok, TempDir};

    /// Buffer of the test files: a triangle's positions (0..36), normals (36..72) and u16
    /// indices (72..78), padded to 80 bytes.
    fn triangle_bin(indices: [u16; 3]) -> Vec<u8> {
        let mut out = Vec::new();
        let positions = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let normals = [[0.0f32, 0.0, 1.0]; 3];
        for v in positions.iter().chain(&normals) {
            v.iter().for_each(|c| out.extend(c.to_le_bytes()));
        }
        out.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
        out.extend([0, 0]);
        out
    }

    /// A glTF document over `triangle_bin`: its buffer at `uri` (none: the GLB chunk), the
    /// given `nodes` and `scenes` (JSON), a material, and a points primitive to skip.
    /// `position` overrides the component type and count of the POSITION accessor.
    fn document(
        uri: Option<&str>,
        nodes: &str,
        scenes: &str,
        position: Option<(u32, usize)>,
    ) -> String {
        let uri = uri
            .map(|u| format!(r#", "uri": "{u}""#))
            .unwrap_or_default();
        let (component, count) = position.unwrap_or((5126, 3));
        let position = format!(
            r#"{{"bufferView": 0, "componentType": {component}, "count": {count},
                "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}}"#
        );
        format!(
            r#"{{
  "asset": {{"version": "2.0"}},
  {scenes}
  "nodes": {nodes},
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.25, 1.0, 0.75]}}}}],
  "meshes": [{{"primitives": [
    {{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 2, "material": 0}},
    {{"attributes": {{"POSITION": 0}}, "mode": 0}}
  ]}}],
  "accessors": [
    {position},
    {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}},
    {{"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 72, "byteLength": 6}}
  ],
  "buffers": [{{"byteLength": 80{uri}}}]
}}"#
        )
    }

    /// A parent translated by +10 x with a child scaled by 2 that shows the mesh.
    const NODES: &str =
        r#"[{"children": [1], "translation": [10, 0, 0]}, {"mesh": 0, "scale": [2, 2, 2]}]"#;
    const SCENES: &str = r#""scene": 0, "scenes": [{"nodes": [0]}],"#;

    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut json = json.as_bytes().to_vec();
        json.resize(json.len().next_multiple_of(4), b' ');
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((json.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(json);
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(bin);
        out
    }

    fn base64_encode(bytes: &[u8]) -> String {
        const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for chunk in bytes.chunks(3) {
            let n = chunk.iter().fold(0u32, |acc, &b| acc << 8 | u32::from(b))
                << (8 * (3 - chunk.len()));
            for k in 0..=chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            }
        }
        while !out.len().is_multiple_of(4) {
            out.push('=');
        }
        out
    }

    /// The triangle as `NODES` places it, with the material's factors.
    fn assert_transformed_triangle(parts: &[crate::scene::MeshPart]) {
        assert_eq!(parts.len(), 1, "the points primitive is skipped");
        let part = &parts[0];
        let mesh = &part.mesh;
        let expected = [
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(12.0, 0.0, 0.0),
            Vec3::new(10.0, 2.0, 0.0),
        ];
        assert_eq!(mesh.positions, expected);
        assert_eq!(mesh.triangles, [[0, 1, 2]]);
        // The inverse transpose of a uniform scale by 2 halves the normals.
        assert_eq!(
            mesh.normals.as_deref(),
            Some(&[Vec3::new(0.0, 0.0, 0.5); 3][..])
        );
        assert_eq!(part.kd, Some([0.5, 0.25, 1.0]));
        assert_eq!(part.opacity, Some(0.75));
    }

    #[test]
    fn gltf_with_external_buffer_applies_node_transforms() {
        let dir = TempDir::new();
        dir.write("tri angle.bin", triangle_bin([0, 1, 2]));
        let json = document(Some("tri%20angle.bin"), NODES, SCENES, None);
        assert_transformed_triangle(&load_ok(&dir.write("tri.gltf", json)));
    }

    #[test]
    fn glb_with_binary_chunk() {
        let dir = TempDir::new();
        let bytes = glb(
            &document(None, NODES, SCENES, None),
            &triangle_bin([0, 1, 2]),
        );
        assert_transformed_triangle(&load_ok(&dir.write("tri.glb", bytes)));
    }

    #[test]
    fn gltf_with_data_uri() {
        let dir = TempDir::new();
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64_encode(&triangle_bin([0, 1, 2]))
        );
        let json = document(Some(&uri), NODES, SCENES, None);
        assert_transformed_triangle(&load_ok(&dir.write("tri.gltf", json)));
    }

    #[test]
    fn base64_round_trip() {
        for n in 0..10 {
            let bytes: Vec<u8> = (0..n).map(|i| (i * 37 + 200) as u8).collect();
            assert_eq!(base64(&base64_encode(&bytes)).unwrap(), bytes);
        }
        assert!(base64("ab*c").is_err());
    }

    #[test]
    fn mirroring_transform_flips_the_winding() {
        let dir = TempDir::new();
        dir.write("tri.bin", triangle_bin([0, 1, 2]));
        let nodes = r#"[{"mesh": 0, "scale": [-1, 1, 1]}]"#;
        let parts = load_ok(&dir.write("tri.gltf", document(Some("tri.bin"), nodes, SCENES, None)));
        let mesh = &parts[0].mesh;
        assert_eq!(mesh.triangles, [[0, 2, 1]]);
        assert_eq!(mesh.positions[1], Vec3::new(-1.0, 0.0, 0.0));
        // Still +z: the flipped triangle (0, -x, +y) faces +z, as the normals do.
        let [a, b, c] = mesh.triangles[0].map(|i| mesh.positions[i as usize]);
        assert!((b - a).cross(c - a).z > 0.0);
        assert_eq!(mesh.normals.as_ref().unwrap()[0], Vec3::Z);
    }

    #[test]
    fn without_scenes_every_mesh_is_loaded_untransformed() {
        let dir = TempDir::new();
        dir.write("tri.bin", triangle_bin([0, 1, 2]));
        let json = document(Some("tri.bin"), NODES, "", None);
        let parts = load_ok(&dir.write("tri.gltf", json));
        assert_eq!(parts[0].mesh.positions, [Vec3::ZERO, Vec3::X, Vec3::Y]);
    }

    #[test]
    fn without_a_default_scene_all_scenes_are_walked() {
        let dir = TempDir::new();
        dir.write("tri.bin", triangle_bin([0, 1, 2]));
        let scenes = r#""scenes": [{"nodes": [0]}, {"nodes": [1]}],"#;
        let parts = load_ok(&dir.write("tri.gltf", document(Some("tri.bin"), NODES, scenes, None)));
        assert_eq!(parts.len(), 2, "node 1 is shown by both scenes");
        assert_eq!(parts[1].mesh.positions[1], Vec3::new(2.0, 0.0, 0.0));
    }

    #[test]
    fn primitive_without_material_has_no_colour() {
        let dir = TempDir::new();
        let json =
            document(None, r#"[{"mesh": 0}]"#, SCENES, None).replace(r#", "material": 0"#, "");
        let parts = load_ok(&dir.write("plain.glb", glb(&json, &triangle_bin([0, 1, 2]))));
        assert_eq!((parts[0].kd, parts[0].opacity), (None, None));
    }

    #[test]
    fn bad_glb_files_are_refused() {
        let dir = TempDir::new();
        let good = glb(
            &document(None, NODES, SCENES, None),
            &triangle_bin([0, 1, 2]),
        );
        let cases: [(&str, Vec<u8>, &str, &str); 5] = [
            (
                "cut.glb",
                good[..good.len() / 2].to_vec(),
                "GLB header",
                "truncated",
            ),
            ("header.glb", good[..10].to_vec(), "GLB header", "truncated"),
            (
                "tiny.glb",
                [&b"glTF"[..], &2u32.to_le_bytes(), &4u32.to_le_bytes()].concat(),
                "GLB header",
                "too small",
            ),
            (
                "version.glb",
                [&b"glTF"[..], &7u32.to_le_bytes(), &good[8..]].concat(),
                "GLB",
                "unsupported version",
            ),
            (
                "json.glb",
                glb("{ not json", &[]),
                "JSON chunk line 1, column 3",
                "invalid glTF JSON",
            ),
        ];
        for (name, bytes, place, message) in cases {
            load_err(&dir.write(name, bytes), Some(place), message);
        }
        load_err(&data("garbage.glb"), Some("GLB header"), "not a GLB file");
    }

    #[test]
    fn bad_gltf_files_are_refused() {
        let dir = TempDir::new();
        dir.write("tri.bin", triangle_bin([0, 1, 2]));
        dir.write("short.bin", &triangle_bin([0, 1, 2])[..40]);
        dir.write("bad_index.bin", triangle_bin([0, 1, 7]));
        let prim = "mesh 0 primitive 0";
        let doc = |uri: &str, position| document(Some(uri), NODES, SCENES, position);
        let cases = [
            (
                "garbage.gltf",
                "\u{1}\u{2} garbage".to_string(),
                "line 1, column 1",
                "invalid glTF JSON",
            ),
            (
                "missing_bin.gltf",
                doc("nowhere.bin", None),
                prim,
                "nowhere.bin`: file not found",
            ),
            (
                "short_bin.gltf",
                doc("short.bin", None),
                prim,
                "buffer 0 has 40 bytes, its byteLength says 80",
            ),
            (
                "remote.gltf",
                doc("https://example.invalid/x.bin", None),
                prim,
                "not a local file",
            ),
            (
                "bad_base64.gltf",
                doc("data:application/octet-stream;base64,AA*A", None),
                prim,
                "invalid base64",
            ),
            (
                "not_base64.gltf",
                doc("data:text/plain,hello", None),
                prim,
                "not base64",
            ),
            (
                "bad_index.gltf",
                doc("bad_index.bin", None),
                prim,
                "vertex index 7 out of range",
            ),
            (
                "overrun.gltf",
                doc("tri.bin", Some((5126, 5))),
                prim,
                "do not fit the buffer view",
            ),
            (
                "wrong_type.gltf",
                doc("tri.bin", Some((5123, 3))),
                prim,
                "need F32 Vec3",
            ),
            (
                "empty_accessor.gltf",
                doc("tri.bin", Some((5126, 0))),
                prim,
                "3 normals for 0 positions",
            ),
        ];
        for (name, json, place, message) in cases {
            load_err(&dir.write(name, json), Some(place), message);
        }
        let bad_mesh = document(Some("tri.bin"), r#"[{"mesh": 5}]"#, SCENES, None);
        load_err(
            &dir.write("bad_mesh.gltf", bad_mesh),
            Some("nodes[0].mesh"),
            "Index out of bounds",
        );
        let cycle = document(
            Some("tri.bin"),
            r#"[{"children": [1]}, {"children": [0], "mesh": 0}]"#,
            SCENES,
            None,
        );
        load_err(
            &dir.write("cycle.gltf", cycle),
            Some("node 0"),
            "own ancestor (cycle)",
        );
        let points = document(Some("tri.bin"), NODES, SCENES, None)
            .replace(r#""indices": 2, "#, r#""mode": 0, "#);
        load_err(
            &dir.write("points.gltf", points),
            None,
            "no triangle primitives (2 of other modes skipped)",
        );
    }
}
