//! Clipping in homogeneous clip space, before the divide by `w`.
//!
//! In: a polygon of clip-space vertices with attributes. Out: the part of it inside the near
//! and far planes and inside a guard band in x and y, as a convex polygon (possibly empty).
//! Clipping against near keeps every vertex in front of the eye, so no triangle vanishes
//! or flips because one vertex is behind it; the guard band keeps snapped coordinates in
//! the range where the fixed-point edge arithmetic is exact. Attributes are interpolated
//! linearly in clip space, which is perspective-correct at the new vertices.

use glam::DVec4;

/// A vertex on its way through the clipper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipVertex {
    pub clip: DVec4,
    pub attr: [f64; 3],
}

/// Signed distances to the six planes (inside when ≥ 0): near, far, and the guard band
/// `|x|, |y| ≤ guard·w`.
fn plane_distances(c: DVec4, guard: f64) -> [f64; 6] {
    [
        c.z + c.w,
        c.w - c.z,
        guard * c.w - c.x,
        guard * c.w + c.x,
        guard * c.w - c.y,
        guard * c.w + c.y,
    ]
}

/// Whether every vertex is inside every plane (the common case: nothing to do).
pub fn all_inside(vertices: &[ClipVertex], guard: f64) -> bool {
    vertices
        .iter()
        .all(|v| plane_distances(v.clip, guard).iter().all(|&d| d >= 0.0))
}

/// Sutherland–Hodgman against the six planes. `out` receives the clipped polygon.
pub fn clip_polygon(input: &[ClipVertex], guard: f64, out: &mut Vec<ClipVertex>) {
    out.clear();
    out.extend_from_slice(input);
    let mut scratch = Vec::with_capacity(input.len() + 6);
    for plane in 0..6 {
        if out.is_empty() {
            return;
        }
        scratch.clear();
        for k in 0..out.len() {
            let a = out[k];
            let b = out[(k + 1) % out.len()];
            let da = plane_distances(a.clip, guard)[plane];
            let db = plane_distances(b.clip, guard)[plane];
            if da >= 0.0 {
                scratch.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                scratch.push(lerp(&a, &b, t));
            }
        }
        std::mem::swap(out, &mut scratch);
    }
}

fn lerp(a: &ClipVertex, b: &ClipVertex, t: f64) -> ClipVertex {
    ClipVertex {
        clip: a.clip + (b.clip - a.clip) * t,
        attr: [0, 1, 2].map(|k| a.attr[k] + (b.attr[k] - a.attr[k]) * t),
    }
}
