//! Test helpers shared by the built-in mesh tests (compiled only for tests).
//!
//! In: a [`Mesh`]. Out: panics naming the offending element when a property fails, or
//! measurements (area, bounding box). For: checking real geometric properties — unit normals
//! that agree with the winding, closed consistently oriented surfaces — rather than counts.

use std::collections::HashMap;

use glam::Vec3;

use crate::scene::Mesh;

/// Every normal is finite and unit length, and every non-degenerate triangle's geometric
/// normal `(b - a) × (c - a)` points the same way as the sum of its vertex normals.
pub(super) fn assert_normals_consistent(mesh: &Mesh) {
    let normals = mesh.normals.as_ref().expect("mesh has normals");
    assert_eq!(normals.len(), mesh.positions.len());
    for (i, n) in normals.iter().enumerate() {
        assert!(
            n.is_finite() && (n.length() - 1.0).abs() < 1e-5,
            "normal {i} = {n}"
        );
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
        let geometric = (b - a).cross(c - a);
        if geometric.length_squared() == 0.0 {
            continue;
        }
        let vertex_sum: Vec3 = tri.iter().map(|&i| normals[i as usize]).sum();
        assert!(
            geometric.dot(vertex_sum) > 0.0,
            "triangle {t} {tri:?} winds against its normals"
        );
    }
}

/// Total triangle area.
pub(super) fn area(mesh: &Mesh) -> f32 {
    (mesh.triangles.iter())
        .map(|tri| {
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            (b - a).cross(c - a).length() / 2.0
        })
        .sum()
}

/// Component-wise minimum and maximum.
pub(super) fn bounding_box(points: &[Vec3]) -> (Vec3, Vec3) {
    let init = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    points
        .iter()
        .fold(init, |(lo, hi), &p| (lo.min(p), hi.max(p)))
}

/// The surface is closed and consistently oriented: welding vertices by position, every
/// directed edge occurs exactly once and its reverse exactly once (each edge joins two
/// triangles that traverse it in opposite directions).
pub(super) fn assert_closed_and_oriented(mesh: &Mesh) {
    // Weld by position (rounded), since e.g. the cube keeps separate vertices per face.
    let key = |i: u32| {
        (mesh.positions[i as usize] * 1e5)
            .round()
            .to_array()
            .map(|x| x as i64)
    };
    let mut directed: HashMap<_, u32> = HashMap::new();
    for tri in &mesh.triangles {
        for k in 0..3 {
            *directed
                .entry((key(tri[k]), key(tri[(k + 1) % 3])))
                .or_default() += 1;
        }
    }
    for (&(a, b), &count) in &directed {
        assert_eq!(count, 1, "edge {a:?} -> {b:?} used {count} times");
        assert_eq!(
            directed.get(&(b, a)),
            Some(&1),
            "edge {a:?} -> {b:?} has no twin"
        );
    }
}
