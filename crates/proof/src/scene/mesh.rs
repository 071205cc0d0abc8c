//! Meshes as the scene hands them to the geometry processor.
//!
//! In: nothing (plain data). Out: indexed triangles and line segments in the model's own
//! coordinates, with optional per-vertex normals. A mesh is part of a *model* (an entry of a
//! scene's `[[objects]]` table); each of its triangles and segments becomes one *object* (one
//! primitive, held by one object processor) in the geometry processor.

use glam::Vec3;

/// An indexed mesh: triangles and line segments over one vertex array.
///
/// Invariants (checked by [`Mesh::validate`], which every loader calls): every index is in
/// range; `normals`, when present, has one entry per position.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex normals (any length; the geometry processor normalises). `None`: the
    /// geometry processor derives smooth area-weighted normals.
    pub normals: Option<Vec<Vec3>>,
    pub triangles: Vec<[u32; 3]>,
    /// Line segments (vectors, §4.4), drawn `width_px` pixels wide.
    pub lines: Vec<[u32; 2]>,
}

impl Mesh {
    /// Checks the invariants above; the error says which element is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if let Some(normals) = &self.normals {
            if normals.len() != n {
                return Err(format!(
                    "{} normals for {} positions (need one per position)",
                    normals.len(),
                    n
                ));
            }
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(format!(
                    "triangle {t}: vertex index {i} out of range (0..{n})"
                ));
            }
        }
        for (l, seg) in self.lines.iter().enumerate() {
            if let Some(&i) = seg.iter().find(|&&i| i as usize >= n) {
                return Err(format!("line {l}: vertex index {i} out of range (0..{n})"));
            }
        }
        Ok(())
    }

    /// Appends `other`, re-indexing its elements. Normals survive only if both have them.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.normals = if self.positions.is_empty() {
            other.normals.clone()
        } else {
            match (self.normals.take(), &other.normals) {
                (Some(mut a), Some(b)) => {
                    a.extend_from_slice(b);
                    Some(a)
                }
                _ => None,
            }
        };
        self.positions.extend_from_slice(&other.positions);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
        self.lines
            .extend(other.lines.iter().map(|l| l.map(|i| i + base)));
    }

    /// Smooth per-vertex normals: the area-weighted sum of the adjacent faces' normals,
    /// normalised; a vertex with no (non-degenerate) face gets `+z`.
    pub fn smooth_normals(&self) -> Vec<Vec3> {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for tri in &self.triangles {
            let [a, b, c] = tri.map(|i| self.positions[i as usize]);
            let n = (b - a).cross(c - a);
            if n.is_finite() {
                for &i in tri {
                    acc[i as usize] += n;
                }
            }
        }
        acc.into_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
            .collect()
    }
}

/// A mesh together with the material factors its file carries (glTF base colour and alpha);
/// the scene's own `material` table, when given, wins over these.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshPart {
    pub mesh: Mesh,
    /// Diffuse colour from the file (glTF `baseColorFactor` RGB), linear.
    pub kd: Option<[f32; 3]>,
    /// Opacity from the file (glTF `baseColorFactor` alpha).
    pub opacity: Option<f32>,
}
