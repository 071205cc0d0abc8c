//! The Utah teapot, tessellated from Newell's 32 bicubic Bézier patches.
//!
//! In: the grid resolution per patch side. Out: a [`Mesh`] with analytic per-vertex normals,
//! in Newell's z-up frame (spout +x, handle -x, bottom z = 0, knob top z = 3.15). What it is
//! for: the test object of the PROOF paper — subdivisions 2 reproduce the appendix's "coarse"
//! pot, 8 or 16 its "fine" one.

use glam::Vec3;

use super::teapot_data::{CONTROL_POINTS, PATCHES};
use crate::scene::Mesh;

/// A bicubic Bézier patch, control points row-major (`points[4 * row + column]`).
///
/// `u` runs along a row (across the columns), `v` down the rows. With Newell's ordering this
/// makes `S_u × S_v` point out of the pot on every patch (checked by a test).
#[derive(Clone, Copy, Debug)]
pub(super) struct Patch {
    points: [Vec3; 16],
}

/// A surface point with the partial derivatives the normal needs.
#[derive(Clone, Copy, Debug)]
pub(super) struct SurfacePoint {
    pub position: Vec3,
    pub du: Vec3,
    pub dv: Vec3,
    /// `∂²S/∂u∂v`: gives the limit normal where `du` or `dv` vanishes (a pole).
    pub duv: Vec3,
}

/// Relative size below which a derivative counts as vanished (a collapsed patch edge).
const TINY: f32 = 1e-6;

/// How far towards the patch centre a last-resort normal is evaluated.
const NUDGE: f32 = 1e-3;

impl Patch {
    /// Patch `index` (0..32) of Newell's teapot.
    pub(super) fn newell(index: usize) -> Patch {
        Patch {
            points: PATCHES[index].map(|i| Vec3::from_array(CONTROL_POINTS[i as usize])),
        }
    }

    /// All 32 patches, in the data's order.
    pub(super) fn all() -> impl Iterator<Item = Patch> {
        (0..PATCHES.len()).map(Patch::newell)
    }

    fn row(&self, r: usize) -> [Vec3; 4] {
        [0, 1, 2, 3].map(|c| self.points[4 * r + c])
    }

    /// Position and derivatives at `(u, v)` in `[0, 1]²`.
    pub(super) fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        // Each row is a cubic in u; the surface is the cubic in v through the row values.
        let rows = [0, 1, 2, 3].map(|r| cubic(self.row(r), u));
        let (position, dv) = cubic(rows.map(|(p, _)| p), v);
        let (du, duv) = cubic(rows.map(|(_, d)| d), v);
        SurfacePoint {
            position,
            du,
            dv,
            duv,
        }
    }

    /// Unit outward normal `normalize(S_u × S_v)` at `(u, v)`, finite everywhere.
    pub(super) fn normal(&self, u: f32, v: f32) -> Vec3 {
        self.limit_normal(u, v)
            .or_else(|| self.limit_normal(lerp(u, 0.5, NUDGE), lerp(v, 0.5, NUDGE)))
            .unwrap_or(Vec3::Z)
    }

    /// `S_u × S_v`, where at a pole the vanished derivative is replaced by its first-order
    /// behaviour: if row 0 collapses, `S_u ≈ v · S_uv` near `v = 0` (and `≈ -(1 - v) · S_uv`
    /// near a collapsed last row), so `S_uv` carries the direction, with that sign.
    fn limit_normal(&self, u: f32, v: f32) -> Option<Vec3> {
        let d = self.eval(u, v);
        let scale = d.du.length() + d.dv.length();
        let vanished = |w: Vec3| w.length() <= TINY * scale;
        let du = if vanished(d.du) {
            d.duv * edge_sign(v)
        } else {
            d.du
        };
        let dv = if vanished(d.dv) {
            d.duv * edge_sign(u)
        } else {
            d.dv
        };
        du.cross(dv).try_normalize()
    }
}

/// +1 near the parameter's 0 edge, -1 near its 1 edge (see [`Patch::limit_normal`]).
fn edge_sign(t: f32) -> f32 {
    if t < 0.5 {
        1.0
    } else {
        -1.0
    }
}

/// Linear interpolation that is exact at both ends and for `a == b`: the pole rows and the
/// patch corners then come out bit-identical to their control points, which is what lets
/// the tessellator recognise degenerate triangles by exact comparison.
fn lerp<T>(a: T, b: T, t: f32) -> T
where
    T: Copy
        + std::ops::Add<Output = T>
        + std::ops::Sub<Output = T>
        + std::ops::Mul<f32, Output = T>,
{
    if t < 0.5 {
        a + (b - a) * t
    } else {
        b - (b - a) * (1.0 - t)
    }
}

/// A cubic Bézier curve's value and derivative at `t`, by de Casteljau.
fn cubic(p: [Vec3; 4], t: f32) -> (Vec3, Vec3) {
    let q = [
        lerp(p[0], p[1], t),
        lerp(p[1], p[2], t),
        lerp(p[2], p[3], t),
    ];
    let r = [lerp(q[0], q[1], t), lerp(q[1], q[2], t)];
    (lerp(r[0], r[1], t), (r[1] - r[0]) * 3.0)
}

/// Newell's teapot with a `subdivisions × subdivisions` grid of cells per patch (0 counts
/// as 1). Triangles: `64 s² - 8 s` — each of the 8 pole patches loses the `s` triangles
/// that collapse onto its pole.
pub fn teapot(subdivisions: u32) -> Mesh {
    let s = subdivisions.max(1);
    let mut mesh = Mesh::default();
    let mut normals = Vec::new();
    for patch in Patch::all() {
        tessellate(&patch, s, &mut mesh, &mut normals);
    }
    mesh.normals = Some(normals);
    mesh
}

/// Appends one patch's `(s+1)²` grid vertices and its non-degenerate triangles.
fn tessellate(patch: &Patch, s: u32, mesh: &mut Mesh, normals: &mut Vec<Vec3>) {
    let base = mesh.positions.len() as u32;
    let param = |k: u32| k as f32 / s as f32;
    for row in 0..=s {
        for col in 0..=s {
            let (u, v) = (param(col), param(row));
            mesh.positions.push(patch.eval(u, v).position);
            normals.push(patch.normal(u, v));
        }
    }
    let index = |row: u32, col: u32| base + row * (s + 1) + col;
    for row in 0..s {
        for col in 0..s {
            // Counter-clockwise about S_u × S_v: +u first, then +v.
            let (a, b) = (index(row, col), index(row, col + 1));
            let (c, d) = (index(row + 1, col + 1), index(row + 1, col));
            for tri in [[a, b, c], [a, c, d]] {
                if !is_degenerate(&mesh.positions, tri) {
                    mesh.triangles.push(tri);
                }
            }
        }
    }
}

/// Two corners at the same position: the triangle has collapsed onto a pole.
fn is_degenerate(positions: &[Vec3], [a, b, c]: [u32; 3]) -> bool {
    let [a, b, c] = [a, b, c].map(|i| positions[i as usize]);
    a == b || b == c || c == a
}

#[cfg(test)]
mod tests {
    use super::super::checks::{assert_normals_consistent, bounding_box};
    use super::*;

    fn assert_near(a: Vec3, b: Vec3, tol: f32) {
        assert!(
            (a - b).abs().max_element() <= tol,
            "{a} vs {b} (tolerance {tol})"
        );
    }

    #[test]
    fn control_data_is_newells() {
        assert_eq!(PATCHES.len(), 32);
        assert!(PATCHES
            .iter()
            .flatten()
            .all(|&i| (i as usize) < CONTROL_POINTS.len()));
        let points: Vec<Vec3> = CONTROL_POINTS
            .iter()
            .map(|&p| Vec3::from_array(p))
            .collect();
        let (lo, hi) = bounding_box(&points);
        assert_near(lo, Vec3::new(-3.0, -2.0, 0.0), 1e-6);
        assert_near(hi, Vec3::new(3.525, 2.0, 3.15), 1e-6);
    }

    #[test]
    fn patches_interpolate_their_corner_control_points() {
        for (p, patch) in Patch::all().enumerate() {
            let corners = [(0.0, 0.0, 0), (1.0, 0.0, 3), (0.0, 1.0, 12), (1.0, 1.0, 15)];
            for (u, v, k) in corners {
                let expected = Vec3::from_array(CONTROL_POINTS[PATCHES[p][k] as usize]);
                assert_eq!(patch.eval(u, v).position, expected, "patch {p} corner {k}");
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let patch = Patch::newell(5);
        let (u, v, h) = (0.3, 0.6, 1e-3);
        let d = patch.eval(u, v);
        let at = |u, v| patch.eval(u, v).position;
        assert_near(d.du, (at(u + h, v) - at(u - h, v)) / (2.0 * h), 1e-2);
        assert_near(d.dv, (at(u, v + h) - at(u, v - h)) / (2.0 * h), 1e-2);
    }

    #[test]
    fn every_patch_faces_outward() {
        // An inside point per patch: the tube centre for the handle (12..16) and the spout's
        // body (16..18), a point under the spout's lip (18..20) and the knob's centre for the
        // knob (20..24); for the rest (rim, body, lid, bottom) a point in the belly.
        for (p, patch) in Patch::all().enumerate() {
            let centre = patch.eval(0.5, 0.5).position;
            let inside = match p {
                12..18 => (patch.eval(0.0, 0.5).position + patch.eval(1.0, 0.5).position) / 2.0,
                18..20 => Vec3::new(3.0, 0.0, 2.3),
                20..24 => Vec3::new(0.0, 0.0, 2.95),
                _ => Vec3::new(0.0, 0.0, 1.5),
            };
            let outward = patch.normal(0.5, 0.5).dot((centre - inside).normalize());
            assert!(outward > 0.0, "patch {p} faces inward ({outward})");
        }
    }

    /// A patch boundary: its control-point indices and where it lies in `(u, v)`.
    type Edge = ([u16; 4], fn(f32) -> (f32, f32));

    fn edges(p: usize) -> [Edge; 4] {
        let i = PATCHES[p];
        [
            ([i[0], i[1], i[2], i[3]], |t| (t, 0.0)),
            ([i[12], i[13], i[14], i[15]], |t| (t, 1.0)),
            ([i[0], i[4], i[8], i[12]], |t| (0.0, t)),
            ([i[3], i[7], i[11], i[15]], |t| (1.0, t)),
        ]
    }

    #[test]
    fn normals_agree_across_shared_patch_edges() {
        // Patches sharing a boundary must face the same way there (the teapot is smooth
        // across them), whichever direction each runs along it.
        let mut shared = 0;
        for p in 0..32 {
            for q in p + 1..32 {
                for (a, at_a) in edges(p) {
                    if a.iter().all(|&i| i == a[0]) {
                        continue; // a pole, not an edge
                    }
                    for (b, at_b) in edges(q) {
                        let reversed = [b[3], b[2], b[1], b[0]];
                        if a != b && a != reversed {
                            continue;
                        }
                        shared += 1;
                        for t in [0.25, 0.5, 0.75] {
                            let tb = if a == b { t } else { 1.0 - t };
                            let ((ua, va), (ub, vb)) = (at_a(t), at_b(tb));
                            let (pa, pb) = (Patch::newell(p), Patch::newell(q));
                            assert_near(pa.eval(ua, va).position, pb.eval(ub, vb).position, 1e-6);
                            let agree = pa.normal(ua, va).dot(pb.normal(ub, vb));
                            assert!(agree > 0.99, "patches {p} and {q} at t = {t}: {agree}");
                        }
                    }
                }
            }
        }
        // Rim 8, body 16, bottom 4, lid 12, handle 6, spout 6.
        assert_eq!(shared, 52);
    }

    #[test]
    fn triangle_and_vertex_counts() {
        for s in [1, 2, 3, 8] {
            let mesh = teapot(s);
            assert_eq!(
                mesh.positions.len() as u32,
                32 * (s + 1) * (s + 1),
                "s = {s}"
            );
            assert_eq!(mesh.triangles.len() as u32, 64 * s * s - 8 * s, "s = {s}");
            assert!(mesh.validate().is_ok());
            assert!(mesh.lines.is_empty());
        }
        assert_eq!(teapot(0), teapot(1));
    }

    #[test]
    fn normals_are_unit_and_agree_with_winding() {
        for s in [4, 8] {
            assert_normals_consistent(&teapot(s));
        }
    }

    #[test]
    fn no_degenerate_triangles_remain() {
        let mesh = teapot(8);
        for tri in &mesh.triangles {
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            assert!((b - a).cross(c - a).length() > 0.0, "degenerate {tri:?}");
        }
    }

    #[test]
    fn surface_bounding_box() {
        let (lo, hi) = bounding_box(&teapot(16).positions);
        assert_near(lo, Vec3::new(-3.0, -2.0, 0.0), 1e-3);
        assert_near(hi, Vec3::new(3.4335, 2.0, 3.15), 1e-3);
    }

    #[test]
    fn pole_normals_point_along_the_axis() {
        let mesh = teapot(8);
        let normals = mesh.normals.as_ref().unwrap();
        let at = |pole: Vec3| {
            let found: Vec<Vec3> = (mesh.positions.iter().zip(normals))
                .filter(|(p, _)| p.distance(pole) < 1e-6)
                .map(|(_, &n)| n)
                .collect();
            assert!(!found.is_empty(), "no vertex at {pole}");
            found
        };
        for n in at(Vec3::new(0.0, 0.0, 3.15)) {
            assert_near(n, Vec3::Z, 1e-5);
        }
        for n in at(Vec3::ZERO) {
            assert_near(n, -Vec3::Z, 1e-5);
        }
    }
}
