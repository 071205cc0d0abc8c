//! Stress scenes for the memory budget: `stress:layers[:N]` and `stress:slivers[:N]`, which
//! every subcommand that takes a scene accepts in place of a file.
//!
//! In: the name and an optional count. Out: a [`Scene`] in the `pixels` projection at the
//! size of the built-in scene (`--size` changes it; the geometry follows the image size).
//! * `layers` — N full-screen transparent squares (two triangles each, opacity 0.02) at
//!   distinct depths: depth complexity N everywhere, every layer visible through the rest.
//!   Default N = 10 000.
//! * `slivers` — N opaque triangles 8 to 200 pixels long and 1/50 pixel wide, scattered
//!   over the screen at random angles: partial in every pixel they touch. Default N = 1M.

use anyhow::{bail, Context, Result};
use glam::{Mat4, Vec3};
use proof::scene::{self, FilterKind, Material, Mesh, Model, Projection, Scene, ShadingModel};

/// The prefix that marks a stress scene's name.
pub const PREFIX: &str = "stress:";

/// The stress scene `name` (without [`PREFIX`]) at `width × height`.
pub fn scene(name: &str, width: u32, height: u32) -> Result<Scene> {
    let (kind, count) = match name.split_once(':') {
        Some((kind, n)) => (
            kind,
            Some(n.parse::<u32>().ok().filter(|&n| n > 0).with_context(|| {
                format!("{PREFIX}{name}: the count must be a positive integer")
            })?),
        ),
        None => (name, None),
    };
    let mut scene = base(width, height);
    match kind {
        "layers" => scene.models = layers(count.unwrap_or(10_000), width, height),
        "slivers" => scene.models = vec![slivers(count.unwrap_or(1_000_000), width, height)],
        _ => bail!("{PREFIX}{name}: unknown stress scene (there are `layers` and `slivers`)"),
    }
    Ok(scene)
}

/// The built-in scene's settings with pixel coordinates, unlit, box-filtered.
fn base(width: u32, height: u32) -> Scene {
    let mut scene = scene::default_scene();
    scene.image.width = width;
    scene.image.height = height;
    scene.camera.projection = Projection::Pixels;
    scene.shading.model = ShadingModel::Unlit;
    scene.filter = FilterKind::Box;
    scene.lights.clear();
    scene
}

fn model(name: String, mesh: Mesh, material: Material) -> Model {
    Model {
        name,
        mesh,
        transform: Mat4::IDENTITY,
        material,
        width_px: 1.0,
        cull_back_faces: false,
    }
}

/// `n` full-screen squares, nearest first, in a cycle of colours.
fn layers(n: u32, width: u32, height: u32) -> Vec<Model> {
    let (w, h) = (width as f32, height as f32);
    (0..n)
        .map(|k| {
            let z = (k as f32 + 0.5) / n as f32;
            let mesh = Mesh {
                positions: vec![
                    Vec3::new(0.0, 0.0, z),
                    Vec3::new(w, 0.0, z),
                    Vec3::new(w, h, z),
                    Vec3::new(0.0, h, z),
                ],
                normals: None,
                triangles: vec![[0, 1, 2], [0, 2, 3]],
                lines: Vec::new(),
            };
            let hue = (k % 3) as usize;
            let mut kd = Vec3::splat(0.2);
            kd[hue] = 1.0;
            let material = Material {
                kd,
                opacity: 0.02,
                ..Material::default()
            };
            model(format!("layer {k}"), mesh, material)
        })
        .collect()
}

/// `n` slivers in one mesh, placed by a fixed pseudo-random sequence.
fn slivers(n: u32, width: u32, height: u32) -> Model {
    let mut rng = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        // xorshift64*: enough to scatter slivers, and the same scene every time.
        rng ^= rng >> 12;
        rng ^= rng << 25;
        rng ^= rng >> 27;
        (rng.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut positions = Vec::with_capacity(3 * n as usize);
    let mut triangles = Vec::with_capacity(n as usize);
    for k in 0..n {
        let at = Vec3::new(next() * width as f32, next() * height as f32, next());
        let angle = next() * std::f32::consts::TAU;
        let length = 8.0 + 192.0 * next();
        let along = Vec3::new(angle.cos(), angle.sin(), 0.0);
        let across = Vec3::new(-along.y, along.x, 0.0) * 0.02;
        positions.extend([at, at + along * length, at + along * length + across]);
        triangles.push([3 * k, 3 * k + 1, 3 * k + 2]);
    }
    let mesh = Mesh {
        positions,
        normals: None,
        triangles,
        lines: Vec::new(),
    };
    model("slivers".to_string(), mesh, Material::default())
}
