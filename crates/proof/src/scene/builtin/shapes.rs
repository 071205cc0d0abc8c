//! Simple built-in shapes: a UV sphere, a cube and a square.
//!
//! In: the sphere's ring count. Out: [`Mesh`]es with normals, counter-clockwise seen from
//! outside (the side the normals point to). What they are for: scenes and tests that need a
//! known closed surface, flat faces, or a single quad without a mesh file.

use std::f32::consts::PI;

use glam::Vec3;

use crate::scene::Mesh;

/// A unit sphere centred at the origin: `rings` bands of latitude (at least 2; fewer cannot
/// enclose anything), `2 * rings` segments around, one vertex per pole and no seam, so the
/// mesh is closed. Normals are analytic (equal to the positions). Triangles:
/// `2 · segments · (rings - 1)` — the pole bands are fans of one triangle per segment.
pub fn sphere(rings: u32) -> Mesh {
    let rings = rings.max(2);
    let segments = 2 * rings;
    let mut positions = vec![Vec3::Z];
    for ring in 1..rings {
        let theta = PI * ring as f32 / rings as f32;
        for seg in 0..segments {
            let phi = 2.0 * PI * seg as f32 / segments as f32;
            positions.push(
                Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                )
                .normalize(),
            );
        }
    }
    positions.push(-Vec3::Z);
    let triangles = sphere_triangles(rings, segments);
    Mesh {
        normals: Some(positions.clone()),
        positions,
        triangles,
        lines: Vec::new(),
    }
}

/// Triangles over [`sphere`]'s vertex order: north pole, rings `1..rings` of `segments`
/// vertices each (west to east), south pole.
fn sphere_triangles(rings: u32, segments: u32) -> Vec<[u32; 3]> {
    let south = 1 + (rings - 1) * segments;
    let at = |ring: u32, seg: u32| 1 + (ring - 1) * segments + seg % segments;
    let mut triangles = Vec::new();
    for seg in 0..segments {
        let next = seg + 1;
        triangles.push([0, at(1, seg), at(1, next)]);
        for ring in 1..rings - 1 {
            // Seen from outside: upper-left, lower-left, lower-right, upper-right is CCW.
            let (ul, ll) = (at(ring, seg), at(ring + 1, seg));
            let (lr, ur) = (at(ring + 1, next), at(ring, next));
            triangles.extend([[ul, ll, lr], [ul, lr, ur]]);
        }
        triangles.push([at(rings - 1, seg), south, at(rings - 1, next)]);
    }
    triangles
}

/// The cube `[-1, 1]³`: 6 faces of 4 own vertices (24, so each face keeps its flat normal),
/// 12 triangles.
pub fn cube() -> Mesh {
    let mut mesh = Mesh::default();
    let mut normals = Vec::new();
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let n = Vec3::AXES[axis] * sign;
            // t1 × t2 = n, so corners in (t1, t2) order (-,-) (+,-) (+,+) (-,+) are CCW about n.
            let t1 = Vec3::AXES[(axis + 1) % 3];
            let t2 = Vec3::AXES[(axis + 2) % 3] * sign;
            let base = mesh.positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                mesh.positions.push(n + t1 * a + t2 * b);
                normals.push(n);
            }
            mesh.triangles
                .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
        }
    }
    mesh.normals = Some(normals);
    mesh
}

/// The square `[-1, 1]²` in the plane z = 0, facing +z: 4 vertices, 2 triangles.
pub fn plane() -> Mesh {
    let positions = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    Mesh {
        normals: Some(vec![Vec3::Z; 4]),
        positions,
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        lines: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::checks::{
        area, assert_closed_and_oriented, assert_normals_consistent, bounding_box,
    };
    use super::*;

    #[test]
    fn sphere_is_a_closed_unit_sphere() {
        for rings in [2, 3, 8, 32] {
            let mesh = sphere(rings);
            assert!(mesh.validate().is_ok());
            for p in &mesh.positions {
                assert!((p.length() - 1.0).abs() < 1e-6, "|{p}| != 1");
            }
            assert_eq!(mesh.normals.as_ref(), Some(&mesh.positions));
            let segments = 2 * rings;
            assert_eq!(
                mesh.triangles.len() as u32,
                2 * segments * (rings - 1),
                "rings = {rings}"
            );
            assert_eq!(mesh.positions.len() as u32, 2 + segments * (rings - 1));
            assert_normals_consistent(&mesh);
            assert_closed_and_oriented(&mesh);
        }
    }

    #[test]
    fn sphere_area_approaches_four_pi() {
        let a = area(&sphere(64));
        assert!(a < 4.0 * PI && a > 0.99 * 4.0 * PI, "area {a}");
    }

    #[test]
    fn sphere_with_fewer_than_two_rings_is_the_two_ring_sphere() {
        assert_eq!(sphere(0), sphere(2));
        assert_eq!(sphere(1), sphere(2));
    }

    #[test]
    fn cube_has_flat_faces_and_closes() {
        let mesh = cube();
        assert!(mesh.validate().is_ok());
        assert_eq!(mesh.triangles.len(), 12);
        assert_eq!(mesh.positions.len(), 24);
        assert!((area(&mesh) - 24.0).abs() < 1e-5);
        assert_eq!(
            bounding_box(&mesh.positions),
            (Vec3::splat(-1.0), Vec3::ONE)
        );
        assert_normals_consistent(&mesh);
        assert_closed_and_oriented(&mesh);
        // Flat: each triangle's three normals are the same face normal.
        let normals = mesh.normals.as_ref().unwrap();
        for tri in &mesh.triangles {
            let [a, b, c] = tri.map(|i| normals[i as usize]);
            assert!(a == b && b == c, "{tri:?}");
        }
    }

    #[test]
    fn plane_is_the_unit_square_facing_up() {
        let mesh = plane();
        assert!(mesh.validate().is_ok());
        assert_eq!(mesh.triangles.len(), 2);
        assert!((area(&mesh) - 4.0).abs() < 1e-6);
        assert!(mesh.positions.iter().all(|p| p.z == 0.0));
        assert_eq!(
            bounding_box(&mesh.positions),
            (Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 0.0))
        );
        assert_normals_consistent(&mesh);
        assert!(mesh.normals.as_ref().unwrap().iter().all(|&n| n == Vec3::Z));
    }
}
