//! Golden images: the default teapot (and a few variants) must render exactly as when the
//! goldens were made — the 8-bit PNG and a hash of every bit of the `f32` frame buffer.
//! Optimisations may not change a single bit. After an intended change, regenerate with
//! `PROOF_BLESS=1 cargo test -p proof --test golden` and look at the new images.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use proof::frame::read_png_rgb8;
use proof::render::Renderer;
use proof::scene::{default_scene, FilterKind, Scene, ShadingModel};

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn check(name: &str, scene: &Scene) {
    let rendered = Renderer::new(0).render(scene);
    let png = golden_dir().join(format!("{name}.png"));
    let hash_file = golden_dir().join(format!("{name}.bits.txt"));
    let hash = format!("{:016x}\n", rendered.frame.bits_hash());
    if std::env::var_os("PROOF_BLESS").is_some() {
        rendered
            .frame
            .write_png(&png, scene.image.encoding)
            .unwrap();
        std::fs::write(&hash_file, &hash).unwrap();
        return;
    }
    let (w, h, expected) =
        read_png_rgb8(&png).unwrap_or_else(|e| panic!("{e} (bless with PROOF_BLESS=1)"));
    assert_eq!((w, h), (scene.image.width, scene.image.height));
    let got = rendered.frame.to_rgb8(scene.image.encoding);
    let differing = got.iter().zip(&expected).filter(|(a, b)| a != b).count();
    assert_eq!(
        differing,
        0,
        "{name}: {differing} channel values differ from {}",
        png.display()
    );
    let expected_hash = std::fs::read_to_string(&hash_file).unwrap();
    assert_eq!(
        hash, expected_hash,
        "{name}: the f32 frame buffer changed (PNG identical)"
    );
}

#[test]
fn default_teapot() {
    check("teapot", &default_scene());
}

#[test]
fn teapot_box_and_center_filters() {
    for filter in [FilterKind::Box, FilterKind::Center] {
        let mut scene = default_scene();
        scene.filter = filter;
        scene.image.width = 256;
        scene.image.height = 256;
        check(&format!("teapot-256-{}", filter.name()), &scene);
    }
}

/// Fast Phong (§5.1), whose coefficients each triangle sets up when first asked for, on two
/// models of different materials: a smaller teapot before the first.
#[test]
fn teapots_fast_phong_two_materials() {
    let mut scene = default_scene();
    scene.image.width = 256;
    scene.image.height = 256;
    scene.shading.model = ShadingModel::FastPhong;
    let mut front = scene.models[0].clone();
    front.transform = Mat4::from_translation(Vec3::new(1.2, -0.6, 2.2))
        * Mat4::from_scale(Vec3::splat(0.5))
        * front.transform;
    front.material.kd = Vec3::new(0.2, 0.5, 0.8);
    front.material.ks = 0.8;
    front.material.m = 8.0;
    scene.models.push(front);
    check("teapots-256-fast-phong", &scene);
}
