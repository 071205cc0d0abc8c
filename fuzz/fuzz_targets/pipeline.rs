//! The whole pipeline on random geometry: a 32×32 frame of triangles and line segments whose
//! coordinates come from the fuzz bytes (raw `f32` bit patterns — NaN, infinities, huge,
//! tiny, subnormal — or values spread over the view), with random materials (opacity,
//! `k_s`, `m`), normals, shading model, filter, classifier, projection and lights. The
//! scene is built the way the scene loader would accept it (finite camera and lights,
//! opacity in [0, 1]); the geometry may be anything. It must render without a panic, and
//! every pixel of the frame must be finite.
#![no_main]

use std::sync::OnceLock;

use glam::{Mat4, Vec3};
use libfuzzer_sys::fuzz_target;
use proof::render::Renderer;
use proof::scene::*;

/// Reads the fuzz bytes front to back; zeros once they run out.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }

    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }

    fn pick<T: Copy>(&mut self, options: &[T]) -> T {
        options[self.u8() as usize % options.len()]
    }

    fn unit(&mut self) -> f32 {
        self.u8() as f32 / 255.0
    }

    /// A coordinate: usually spread over `lo..hi`, sometimes a raw bit pattern or an
    /// extreme value.
    fn coordinate(&mut self, lo: f32, hi: f32) -> f32 {
        match self.u8() % 8 {
            0 => f32::from_bits(self.u32()),
            1 => self.pick(&[
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::MAX,
                -f32::MAX,
                1e30,
                -1e30,
                1e-30,
                f32::MIN_POSITIVE,
                1e-45,
                0.0,
                -0.0,
            ]),
            _ => lo + self.unit() * (hi - lo),
        }
    }

    fn vec3(&mut self, lo: Vec3, hi: Vec3) -> Vec3 {
        Vec3::new(
            self.coordinate(lo.x, hi.x),
            self.coordinate(lo.y, hi.y),
            self.coordinate(lo.z, hi.z),
        )
    }
}

const SIZE: u32 = 32;

fn renderer() -> &'static Renderer {
    static RENDERER: OnceLock<Renderer> = OnceLock::new();
    RENDERER.get_or_init(|| Renderer::new(1))
}

fn scene(b: &mut Bytes) -> Scene {
    let (camera, lo, hi) = match b.u8() % 3 {
        0 => (
            Camera {
                projection: Projection::Pixels,
                eye: Vec3::ZERO,
                target: Vec3::Z,
                up: Vec3::NEG_Y,
                near: 0.0,
                far: 1.0,
            },
            Vec3::new(-8.0, -8.0, -0.25),
            Vec3::new(40.0, 40.0, 1.25),
        ),
        k => (
            Camera {
                projection: if k == 1 {
                    Projection::Perspective {
                        fov_y_deg: 1.0 + b.unit() * 170.0,
                    }
                } else {
                    Projection::Orthographic {
                        height: 0.5 + b.unit() * 8.0,
                    }
                },
                eye: Vec3::new(0.0, 0.0, 5.0),
                target: Vec3::ZERO,
                up: Vec3::Y,
                near: b.pick(&[1e-3, 0.1, 1.0, 4.9]),
                far: b.pick(&[5.1, 10.0, 100.0, 1e6]),
            },
            Vec3::splat(-3.0),
            Vec3::splat(3.0),
        ),
    };
    let shading = ShadingSettings {
        model: b.pick(&ShadingModel::ALL),
        normalize: b.u8() & 1 == 1,
        ambient: Vec3::splat(b.unit()),
        two_sided: b.u8() & 1 == 1,
        viewer_at_infinity: b.u8() & 1 == 1,
        power: match b.u8() % 3 {
            0 => PowerMode::Table(2 + b.u8() as u32 * 16),
            _ => PowerMode::Exact,
        },
        position: b.pick(&[ShadingPosition::Centre, ShadingPosition::Centroid]),
    };
    let filter = b.pick(&FilterKind::ALL);
    let classifier = b.pick(&ClassifierKind::ALL);
    let intersection_aa = b.u8() & 1 == 1;
    let lights = (0..b.u8() % 3)
        .map(|_| {
            let intensity = Vec3::new(b.unit(), b.unit(), b.unit()) * 2.0;
            // Finite and, for directional lights, non-zero, as the scene loader demands.
            let v = Vec3::new(b.unit(), b.unit(), b.unit()) * 10.0 - 5.0;
            if b.u8() & 1 == 0 {
                Light::Directional {
                    to_light: if v == Vec3::ZERO { Vec3::Z } else { v },
                    intensity,
                }
            } else {
                Light::Point {
                    position: v,
                    intensity,
                }
            }
        })
        .collect();
    let mut models = Vec::new();
    for _ in 0..1 + b.u8() % 3 {
        let some_opacity = b.unit();
        let material = Material {
            kd: Vec3::new(b.unit(), b.unit(), b.unit()),
            ks: b.pick(&[0.0, 0.5, 1.0, 100.0]),
            m: b.pick(&[0.0, 0.5, 1.0, 30.0, 1000.0, 1e6]),
            opacity: b.pick(&[1.0, 1.0, 0.0, 0.5, some_opacity]),
        };
        let mut mesh = Mesh::default();
        for _ in 0..b.u8() % 8 {
            let base = mesh.positions.len() as u32;
            for _ in 0..3 {
                mesh.positions.push(b.vec3(lo, hi));
            }
            mesh.triangles.push([base, base + 1, base + 2]);
        }
        for _ in 0..b.u8() % 3 {
            let base = mesh.positions.len() as u32;
            mesh.positions.push(b.vec3(lo, hi));
            mesh.positions.push(b.vec3(lo, hi));
            mesh.lines.push([base, base + 1]);
        }
        // Shared vertices too: a fan over the first vertex.
        if mesh.positions.len() >= 4 && b.u8() & 1 == 1 {
            let n = mesh.positions.len() as u32;
            mesh.triangles.push([0, n - 1, n - 2]);
        }
        mesh.normals = match b.u8() % 3 {
            0 => None,
            1 => Some(mesh.smooth_normals()),
            _ => Some(
                (0..mesh.positions.len())
                    .map(|_| b.vec3(Vec3::NEG_ONE, Vec3::ONE))
                    .collect(),
            ),
        };
        let transform = match b.u8() % 4 {
            0 => Mat4::from_rotation_y(b.unit() * 6.3),
            1 => Mat4::from_scale(Vec3::new(1.0, -1.0, b.pick(&[1.0, 1e-20, 1e20]))),
            _ => Mat4::IDENTITY,
        };
        let width_px = b.pick(&[1.0, 1e-3, 0.5, 3.0, 1024.0]);
        models.push(Model {
            name: format!("fuzz {}", models.len()),
            mesh,
            transform,
            material,
            width_px,
            cull_back_faces: b.u8() % 2 == 1,
        });
    }
    Scene {
        image: ImageSettings {
            width: SIZE,
            height: SIZE,
            background: Vec3::new(b.unit(), b.unit(), b.unit()),
            encoding: Encoding::Linear,
        },
        camera,
        shading,
        filter,
        intersection_aa,
        classifier,
        lights,
        models,
    }
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Bytes(data);
    let scene = scene(&mut bytes);
    let rendered = renderer().render(&scene);
    let frame = &rendered.frame;
    assert_eq!((frame.width, frame.height), (SIZE, SIZE));
    for (i, p) in frame.pixels.iter().enumerate() {
        assert!(
            p.is_finite(),
            "pixel ({}, {}) is {p} (scene: {:?})",
            i as u32 % SIZE,
            i as u32 / SIZE,
            scene
        );
    }
});
