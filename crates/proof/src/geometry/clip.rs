//! Clipping in homogeneous clip space, before the divide by `w`.
//!
//! In: a polygon of clip-space vertices with attributes. Out: the part of it inside the near
//! and far planes and inside a guard band in x and y, as a convex polygon (possibly empty).
//! Clipping against near keeps every vertex in front of the eye, so no triangle vanishes
//! or flips because one vertex is behind it; the guard band keeps snapped coordinates in
//! the range where the fixed-point edge arithmetic is exact. Attributes are interpolated
//! linearly in clip space, which is perspective-correct at the new vertices.
//!
//! Two rules make clipping exact enough for watertight meshes and huge coordinates
//! (docs/hardening-geometry.md):
//!
//! * **From the smaller endpoint.** The point where an edge crosses a plane is computed from
//!   the endpoint with the smaller coordinates (the larger `max |x|, |y|, |z|, |w|` is the
//!   other; on a tie, from the one inside the plane), whichever way the polygon walks the
//!   edge. Two triangles sharing an edge walk it in opposite directions; computed this way
//!   they get the same bits for the new vertex, so the clipped mesh still shares its edges
//!   (no cracks, no double hits). And the rounding error is relative to the smaller endpoint
//!   and to the new point, never to the larger endpoint, which may be at 1e30: an edge from
//!   1e30 to a vertex beside the eye crosses the near plane where it should, to 2⁻⁵².
//!   (Only an edge whose *both* ends are huge, passing close to the eye, loses its
//!   precision: its crossing is off by ~2⁻⁵² of its ends' size; see
//!   docs/hardening-geometry.md.)
//! * **On the plane.** The new vertex's coordinate across the plane is then set so that its
//!   distance to the plane is exactly zero (`x = guard·w`, `z = −w`, …). On the near and far
//!   planes `w` itself is known exactly — every projection here makes `w` a function of the
//!   eye-space depth alone, so it is constant on those planes ([`ClipPlanes`]) — and is set
//!   too: with a near plane of 1e-30, a crossing computed from vertices of size 1 would
//!   otherwise get `w = 0 ± 2⁻⁵²`, which no divide by `w` survives. Whatever the
//!   magnitudes, every vertex that leaves the clipper is inside every plane but for the
//!   rounding of one convex combination of vertices inside it (relative error ~2⁻⁵²), which
//!   the guard band's margin (geometry/mod.rs) absorbs many times over.

use glam::DVec4;

/// A vertex on its way through the clipper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipVertex {
    pub clip: DVec4,
    pub attr: [f64; 3],
}

/// The clipping planes: the guard band `|x|, |y| ≤ guard·w`, and the value `w` takes on the
/// near plane (`z = −w`) and on the far plane (`z = w`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipPlanes {
    pub guard: f64,
    pub near_w: f64,
    pub far_w: f64,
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
pub fn clip_polygon(input: &[ClipVertex], planes: &ClipPlanes, out: &mut Vec<ClipVertex>) {
    let guard = planes.guard;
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
                scratch.push(crossing(&a, da, &b, db, plane, planes));
            }
        }
        std::mem::swap(out, &mut scratch);
    }
}

/// Clips the segment `a`–`b` against the six planes, one after the other, with the same
/// crossing rule as [`clip_polygon`]; `None` if nothing of it is inside.
pub fn clip_segment(
    mut a: ClipVertex,
    mut b: ClipVertex,
    planes: &ClipPlanes,
) -> Option<(ClipVertex, ClipVertex)> {
    let guard = planes.guard;
    for plane in 0..6 {
        let da = plane_distances(a.clip, guard)[plane];
        let db = plane_distances(b.clip, guard)[plane];
        match (da >= 0.0, db >= 0.0) {
            (true, true) => {}
            (false, false) => return None,
            (true, false) => b = crossing(&a, da, &b, db, plane, planes),
            (false, true) => a = crossing(&a, da, &b, db, plane, planes),
        }
    }
    Some((a, b))
}

/// Where the edge `a`–`b`, with distances `da`, `db` of opposite signs, crosses `plane`: from
/// the smaller endpoint (whichever way the edge is given), then put exactly on the plane
/// (module doc).
fn crossing(
    a: &ClipVertex,
    da: f64,
    b: &ClipVertex,
    db: f64,
    plane: usize,
    planes: &ClipPlanes,
) -> ClipVertex {
    let guard = planes.guard;
    let size = |v: &ClipVertex| v.clip.abs().max_element();
    let (sa, sb) = (size(a), size(b));
    let a_first = sa < sb || (sa == sb && da >= 0.0);
    let (from, d_from, to, d_to) = if a_first {
        (a, da, b, db)
    } else {
        (b, db, a, da)
    };
    // The distances have opposite signs, so t = d_from / (d_from − d_to) ∈ [0, 1] and the
    // denominator does not cancel.
    let t = d_from / (d_from - d_to);
    // `t` rounds to 1 when `to` is on the plane but for rounding: the crossing is `to`
    // itself. `from + (to − from)·1` is not `to` when `from` is much the larger in some
    // coordinate (a `w` of 3e29 against the near plane's 1e-30 became 0, and its divide
    // NaN), so `to` is taken as it is.
    let mut v = if t == 1.0 { *to } else { lerp(from, to, t) };
    let c = &mut v.clip;
    match plane {
        0 => (c.w, c.z) = (planes.near_w, -planes.near_w),
        1 => (c.w, c.z) = (planes.far_w, planes.far_w),
        2 => c.x = guard * c.w,
        3 => c.x = -(guard * c.w),
        4 => c.y = guard * c.w,
        _ => c.y = -(guard * c.w),
    }
    debug_assert_eq!(
        plane_distances(v.clip, guard)[plane],
        0.0,
        "{v:?} is off plane {plane}"
    );
    v
}

fn lerp(a: &ClipVertex, b: &ClipVertex, t: f64) -> ClipVertex {
    ClipVertex {
        clip: a.clip + (b.clip - a.clip) * t,
        attr: [0, 1, 2].map(|k| a.attr[k] + (b.attr[k] - a.attr[k]) * t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64, w: f64) -> ClipVertex {
        ClipVertex {
            clip: DVec4::new(x, y, z, w),
            attr: [x, y, z],
        }
    }

    fn planes(guard: f64) -> ClipPlanes {
        ClipPlanes {
            guard,
            near_w: 1.0,
            far_w: 1.0,
        }
    }

    #[test]
    fn an_edge_clipped_either_way_gives_the_same_bits() {
        let (a, b) = (v(0.3, -0.2, 0.1, 1.0), v(1e30, 3e29, -2e30, 7e29));
        let pairs = [(a, b), (b, a)];
        let [ab, ba] = pairs.map(|(p, q)| clip_segment(p, q, &planes(4.0)).unwrap());
        assert_eq!(ab.0, ba.1);
        assert_eq!(ab.1, ba.0);
    }

    #[test]
    fn a_crossing_from_a_huge_vertex_lands_inside_the_guard_band() {
        // Without the two rules the new vertex would be off by ~1e30·2⁻⁵² ≈ 1e14.
        let (a, b) = (v(1e30, -1e30, 0.0, 1.0), v(0.25, 0.5, 0.0, 1.0));
        let (p, q) = clip_segment(a, b, &planes(2.0)).unwrap();
        assert_eq!(q, b);
        assert!(all_inside(&[p], 2.0), "{p:?}");
        // On the segment: from b towards a, so x and y move by the same amount.
        assert!((p.clip.x - 0.25 + (p.clip.y - 0.5)).abs() < 1e-12, "{p:?}");
    }
}
