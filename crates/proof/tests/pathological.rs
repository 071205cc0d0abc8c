//! Pathological geometry through the real geometry processor and renderer (hardening,
//! docs/hardening-geometry.md): degenerate, sliver, coincident, huge (~1e30 and `f32::MAX`),
//! tiny (1e-30), near-plane-crossing, behind-the-eye, off-screen and NaN/infinite triangles.
//!
//! Properties: nothing panics; the frame is finite; every object handed on is representable
//! on the fixed-point grid (the bounds the edge arithmetic relies on hold) and its planes are
//! finite; classification stays good-natured; the tiled renderer's incremental lists equal the
//! lists built pixel by pixel; meshes with huge and near/far-crossing coordinates stay
//! watertight after clipping; and a bad triangle changes no pixel it does not cover.

mod common;

use std::path::Path;

use common::{assert_good_natured_at, cover_counts, Lcg};
use glam::{DMat4, DVec4, Mat4, Vec3};
use proof::filter::mask::object_mask;
use proof::geometry::{camera, geometry_processor, FrameSetup, GeometryStats};
use proof::opp::fixed::{MAX_COORD, PIXEL};
use proof::opp::{distances_at, ObjectSetup, PrimitiveKind};
use proof::render::{opp_lists, pixel_list, Renderer};
use proof::scene::{
    parse_scene, ClassifierKind, FilterKind, Light, Material, Mesh, Model, Scene, ShadingModel,
};
use proptest::prelude::*;

/// A perspective scene with two lights and no models: the eye at `(0, 0, 5)` looking at the
/// origin, near 0.5, far 50.
fn base_scene(width: u32, height: u32) -> Scene {
    let text = format!(
        "[image]\nwidth = {width}\nheight = {height}\nbackground = [0.1, 0.2, 0.3]\n\
         [camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\n\
         near = 0.5\nfar = 50.0\n\
         [[lights]]\nkind = \"directional\"\nto_light = [1.0, 1.0, 1.0]\nintensity = [0.7, 0.7, 0.7]\n\
         [[lights]]\nkind = \"point\"\nposition = [2.0, 3.0, 4.0]\nintensity = [0.4, 0.4, 0.4]\n\
         {PLACEHOLDER}"
    );
    let mut scene = parse_scene(&text, Path::new("pathological.toml")).expect("valid base scene");
    scene.models.clear();
    scene
}

/// A scene file must draw something; the tests replace this model with their own.
const PLACEHOLDER: &str =
    "[[objects]]\ntriangles = [[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]\n";

/// A model of unconnected triangles (three vertices each), so every one keeps its own
/// corners, with smooth normals derived by the mesh (degenerate ones get `+z`).
fn soup(triangles: &[[Vec3; 3]], kd: Vec3, opacity: f32) -> Model {
    let positions: Vec<Vec3> = triangles.iter().flatten().copied().collect();
    let tris = (0..triangles.len() as u32)
        .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
        .collect();
    Model {
        name: "soup".into(),
        mesh: Mesh {
            positions,
            normals: None,
            triangles: tris,
            lines: Vec::new(),
        },
        transform: Mat4::IDENTITY,
        material: Material {
            kd,
            ks: 0.5,
            m: 20.0,
            opacity,
        },
        width_px: 1.0,
        cull_back_faces: false,
    }
}

/// The invariants the object processors' integer arithmetic relies on (fixed.rs): snapped
/// vertices within ±`MAX_COORD` (a vector's box reaches half its width, at most 512 pixels in
/// these tests, beyond), so edge coefficients within ±2·`MAX_COORD`; and finite planes.
fn check_representable(object: &ObjectSetup) {
    let reach = match object.kind {
        PrimitiveKind::Triangle => 0,
        PrimitiveKind::Vector => 512 * PIXEL + 1,
    };
    let (lo, hi) = object.bounds();
    for v in [lo.x, lo.y, hi.x, hi.y] {
        assert!(
            v.abs() <= MAX_COORD + reach,
            "bound {v} beyond the grid: {object:?}"
        );
    }
    for e in &object.edges.all() {
        assert!(
            e.a.abs() <= 2 * MAX_COORD && e.b.abs() <= 2 * MAX_COORD,
            "{e:?}"
        );
        assert!(e.c.abs() <= 8 * MAX_COORD * MAX_COORD + 1, "{e:?}");
    }
    for p in std::iter::once(object.depth()).chain(object.attr.planes()) {
        assert!(
            [p.x0, p.y0, p.v0, p.dx, p.dy].iter().all(|v| v.is_finite()),
            "a non-finite plane {p:?}"
        );
    }
}

/// Good-natured classification by every classifier at every on-screen pixel of the object
/// (and a ring of one pixel around its box, clipped to the screen).
fn check_good_natured(setup: &FrameSetup, object: &ObjectSetup) {
    let r = object.pixels;
    let s = setup.screen();
    for j in (r.y0 - 1).max(s.y0)..(r.y1 + 1).min(s.y1) {
        for i in (r.x0 - 1).max(s.x0)..(r.x1 + 1).min(s.x1) {
            assert_good_natured_at(object, i, j);
        }
    }
}

/// Everything the hardening asks of one scene; returns the geometry statistics.
fn check_scene(scene: &Scene) -> GeometryStats {
    let setup = geometry_processor(scene);
    let stats = setup.stats.clone();
    assert_eq!(stats.objects, setup.objects.len() as u64);
    let skipped = stats.non_finite
        + stats.degenerate
        + stats.culled
        + stats.back_facing
        + stats.unrepresentable;
    assert!(skipped <= stats.primitives, "{stats:?}");
    // Every primitive not skipped gives at least one object (a clipped one several).
    assert!(stats.objects >= stats.primitives - skipped, "{stats:?}");
    for object in &setup.objects {
        check_representable(object);
        check_good_natured(&setup, object);
    }
    // The renderer's incremental scan gives the lists built pixel by pixel.
    let lists = opp_lists(&setup);
    for j in 0..setup.height as i32 {
        for i in 0..setup.width as i32 {
            assert_eq!(
                lists[(j * setup.width as i32 + i) as usize],
                pixel_list(&setup, i, j),
                "the list at ({i}, {j})"
            );
        }
    }
    let rendered = Renderer::new(2).render_setup(&setup);
    for (k, p) in rendered.frame.pixels.iter().enumerate() {
        assert!(
            p.is_finite(),
            "pixel ({}, {}) is {p:?}",
            k as u32 % scene.image.width,
            k as u32 / scene.image.width
        );
    }
    stats
}

/// One coordinate: mostly ordinary, sometimes pathological.
fn coordinate() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => -3.0f32..3.0,
        1 => Just(0.0f32),
        1 => prop_oneof![Just(1e30f32), Just(-1e30f32), Just(f32::MAX), Just(-f32::MAX)],
        1 => prop_oneof![Just(1e-30f32), Just(-1e-30f32), Just(f32::MIN_POSITIVE)],
        1 => prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY)],
        // Around the near plane (eye-space z = −0.5 is world z = 4.5) and behind the eye.
        1 => 4.3f32..4.7,
        1 => 5.0f32..40.0,
        // Far off screen, inside and beyond the guard band.
        1 => prop_oneof![Just(60.0f32), Just(-600.0f32), Just(1e6f32)],
    ]
}

fn point() -> impl Strategy<Value = Vec3> {
    (coordinate(), coordinate(), coordinate()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// How a triangle is made from three random points.
#[derive(Clone, Copy, Debug)]
enum Shape {
    Plain,
    RepeatedVertex,
    Collinear,
    Sliver,
    Tiny,
    /// Identical to the previous triangle (many coincident triangles).
    Coincident,
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        4 => Just(Shape::Plain),
        1 => Just(Shape::RepeatedVertex),
        1 => Just(Shape::Collinear),
        1 => Just(Shape::Sliver),
        1 => Just(Shape::Tiny),
        2 => Just(Shape::Coincident),
    ]
}

fn make_triangles(raw: &[(Shape, [Vec3; 3], f32)]) -> Vec<[Vec3; 3]> {
    let mut out: Vec<[Vec3; 3]> = Vec::new();
    for &(shape, [a, b, c], t) in raw {
        let tri = match shape {
            Shape::Plain => [a, b, c],
            Shape::RepeatedVertex => [a, b, a],
            Shape::Collinear => [a, b, a + (b - a) * t],
            Shape::Sliver => [a, b, a + (b - a) * t + Vec3::new(0.0, 1e-4, 0.0)],
            Shape::Tiny => [
                a,
                a + Vec3::new(1e-30, 0.0, 0.0),
                a + Vec3::new(0.0, 1e-30, 0.0),
            ],
            Shape::Coincident => *out.last().unwrap_or(&[a, b, c]),
        };
        out.push(tri);
    }
    out
}

/// Shading algorithm, filter, classifier (indices into their `ALL`), intersection
/// anti-aliasing, and the camera: 0 perspective, 1 orthographic, 2 perspective with the most
/// extreme clip range the scene format accepts (near 1e-30, far 1e30).
type Settings = (usize, usize, usize, bool, usize);

fn settings() -> impl Strategy<Value = Settings> {
    (0..5usize, 0..3usize, 0..3usize, any::<bool>(), 0..3usize)
}

fn apply_settings(scene: &mut Scene, (model, filter, classifier, iaa, camera): Settings) {
    scene.shading.model = ShadingModel::ALL[model];
    scene.filter = FilterKind::ALL[filter];
    scene.classifier = ClassifierKind::ALL[classifier];
    scene.intersection_aa = iaa;
    match camera {
        0 => {}
        1 => scene.camera.projection = proof::scene::Projection::Orthographic { height: 4.0 },
        _ => (scene.camera.near, scene.camera.far) = (1e-30, 1e30),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Random soups of pathological triangles, in every shading algorithm, filter and
    /// classifier, perspective and orthographic.
    #[test]
    fn pathological_scenes_render_finite_and_representable(
        raw in prop::collection::vec((shape(), [point(), point(), point()], 0.0f32..1.0), 1..24),
        lines in prop::collection::vec([point(), point()], 0..6),
        width_px in prop_oneof![Just(0.5f32), Just(2.5f32), Just(1024.0f32)],
        opacity in prop_oneof![Just(1.0f32), Just(0.5f32)],
        // The scene format accepts any finite scale: world positions beyond `f32`.
        scale in prop_oneof![4 => Just(1.0f32), 1 => Just(1e30f32), 1 => Just(1e-30f32)],
        s in settings(),
    ) {
        let mut scene = base_scene(24, 20);
        apply_settings(&mut scene, s);
        let mut model = soup(&make_triangles(&raw), Vec3::new(0.8, 0.5, 0.3), opacity);
        let base = model.mesh.positions.len() as u32;
        for (k, ends) in lines.iter().enumerate() {
            model.mesh.positions.extend(ends);
            model.mesh.lines.push([base + 2 * k as u32, base + 2 * k as u32 + 1]);
        }
        model.width_px = width_px;
        model.transform = Mat4::from_scale(Vec3::splat(scale));
        scene.models.push(model);
        let stats = check_scene(&scene);
        prop_assert_eq!(stats.primitives, (raw.len() + lines.len()) as u64);
        // Within the sizes the scene format accepts, the guard band makes every primitive
        // representable (geometry/mod.rs, `guard_band`).
        prop_assert_eq!(stats.unrepresentable, 0);
    }
}

/// A grid of `(n + 1)²` vertices over the given coordinates per axis, each cell two
/// triangles (alternating diagonals), interior vertices jittered by up to ±0.2 of the
/// neighbouring spacing (so every cell stays convex and the mesh tiles its region).
fn grid_mesh(xs: &[f64], ys: &[f64], seed: u64, vertex: impl Fn(f64, f64) -> Vec3) -> Mesh {
    let mut rng = Lcg(seed);
    let (nx, ny) = (xs.len(), ys.len());
    let mut positions = Vec::with_capacity(nx * ny);
    for (j, &y) in ys.iter().enumerate() {
        for (i, &x) in xs.iter().enumerate() {
            let interior = i > 0 && j > 0 && i + 1 < nx && j + 1 < ny;
            let (mut px, mut py) = (x, y);
            if interior {
                let sx = (xs[i + 1] - xs[i]).min(xs[i] - xs[i - 1]);
                let sy = (ys[j + 1] - ys[j]).min(ys[j] - ys[j - 1]);
                px += (rng.next() - 0.5) * 0.4 * sx;
                py += (rng.next() - 0.5) * 0.4 * sy;
            }
            positions.push(vertex(px, py));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let v = |i: usize, j: usize| (j * nx + i) as u32;
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i, j + 1), v(i + 1, j + 1));
            if (i + j) % 2 == 0 {
                triangles.extend([[a, b, d], [a, d, c]]);
            } else {
                triangles.extend([[a, b, c], [b, d, c]]);
            }
        }
    }
    Mesh {
        positions,
        normals: None,
        triangles,
        lines: Vec::new(),
    }
}

/// Coordinates `−huge, −span, …, span, huge` along one axis (`n` steps between ±span).
fn axis(span: f64, n: usize, huge: f64) -> Vec<f64> {
    let mut v = vec![-huge];
    v.extend((0..=n).map(|k| -span + 2.0 * span * k as f64 / n as f64));
    v.push(huge);
    v
}

/// Subpixel centres `(x, y)` in pixels, with their pixel and bit.
fn subpixel_centres(w: u32, h: u32) -> impl Iterator<Item = (usize, usize, f64, f64)> {
    (0..h as usize).flat_map(move |j| {
        (0..w as usize).flat_map(move |i| {
            (0..64usize).map(move |bit| {
                let (a, b) = (bit % 8, bit / 8);
                let x = i as f64 + (a as f64 + 0.5) / 8.0;
                let y = j as f64 + (b as f64 + 0.5) / 8.0;
                (j * w as usize + i, bit, x, y)
            })
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// A ground plane `y = 0` whose outer ring of vertices is at ±1e30 (or `f32::MAX`), seen
    /// from a low eye: triangles cross the near plane, the far plane and the guard band, and
    /// reach huge coordinates. Where the subpixel centre's ray meets the plane well inside
    /// the near and far planes it must be claimed exactly once; where it meets it nowhere
    /// between them, never; near the clipping lines at most once.
    #[test]
    fn a_huge_ground_plane_crossing_near_and_far_stays_watertight(
        height in 0.02f64..1.0,
        pitch in -0.45f64..0.1,
        huge in prop_oneof![Just(1e30f64), Just(f32::MAX as f64), Just(1e8f64)],
        seed in 1u64..1000,
    ) {
        let (w, h) = (40u32, 32u32);
        let mut scene = base_scene(w, h);
        scene.camera.eye = Vec3::new(0.1, height as f32, 0.0);
        scene.camera.target = Vec3::new(0.0, height as f32 + pitch as f32, -1.0);
        scene.camera.near = 0.1;
        scene.camera.far = 30.0;
        let xs = axis(6.0, 10, huge);
        let mesh = grid_mesh(&xs, &xs, seed, |x, z| Vec3::new(x as f32, 0.0, z as f32));
        let mut model = soup(&[], Vec3::ONE, 1.0);
        model.mesh = mesh;
        scene.models.push(model);
        let setup = geometry_processor(&scene);
        prop_assert_eq!(setup.stats.unrepresentable, 0);
        prop_assert_eq!(setup.stats.non_finite, 0);
        for object in &setup.objects {
            check_representable(object);
            check_good_natured(&setup, object);
        }
        let counts = cover_counts(&setup);
        // The ray through each subpixel centre, from the near to the far plane, in world space.
        let m: DMat4 = (camera::viewport(w, h) * camera::world_to_clip(&scene.camera, w, h)).inverse();
        let (near, far) = (scene.camera.near as f64, scene.camera.far as f64);
        let mut checked = 0;
        for (p, bit, x, y) in subpixel_centres(w, h) {
            let at = |z: f64| {
                let v = m * DVec4::new(x, y, z, 1.0);
                v.truncate() / v.w
            };
            let (p0, p1) = (at(0.0), at(1.0));
            let c = counts[p][bit];
            prop_assert!(c <= 1, "subpixel {bit} of pixel {p} claimed {c} times");
            // Where the ray meets y = 0, as a view distance: linear from near to far.
            let t = p0.y / (p0.y - p1.y);
            let dist = if t.is_finite() { near + t * (far - near) } else { f64::NAN };
            let lateral_ok = {
                let q = p0 + (p1 - p0) * t;
                q.x.abs() < 0.9 * huge && q.z.abs() < 0.9 * huge
            };
            if dist > 1.05 * near && dist < 0.95 * far && lateral_ok {
                prop_assert_eq!(c, 1, "subpixel {} of pixel {} (distance {})", bit, p, dist);
                checked += 1;
            } else if !(dist > 0.95 * near && dist < 1.05 * far) {
                prop_assert_eq!(c, 0, "subpixel {} of pixel {} (distance {})", bit, p, dist);
            }
        }
        // From any of these eyes over a tenth of the view is ground between the margins (the
        // worst: eye at 0.02 looking 24° down, where only rays less than 10.8° below the
        // horizon meet it beyond 1.05·near: 6.6° of the 40°).
        let all = (w * h * 64) as usize;
        prop_assert!(checked * 10 > all, "only {} of {} subpixels on the ground", checked, all);
        // And through the renderer: finite, with the lists built pixel by pixel.
        check_scene(&scene);
    }

    /// The `pixels` projection: a tilted plane of depth over a mesh reaching ±1e30 pixels, so
    /// the guard band clips it everywhere off screen and its depth crosses 0 and 1 (the near
    /// and far planes) on screen along straight lines.
    #[test]
    fn a_huge_pixel_mesh_crossing_near_and_far_stays_watertight(
        slope in prop::array::uniform2(-0.06f64..0.06),
        offset in -0.5f64..1.5,
        huge in prop_oneof![Just(1e30f64), Just(1e12f64), Just(1e5f64)],
        seed in 1u64..1000,
    ) {
        let (w, h) = (40u32, 32u32);
        let text = format!(
            "[image]\nwidth = {w}\nheight = {h}\n[camera]\nprojection = \"pixels\"\n\
             [shading]\nmodel = \"unlit\"\n{PLACEHOLDER}"
        );
        let mut scene = parse_scene(&text, Path::new("pixels.toml")).expect("valid");
        scene.models.clear();
        let depth = |x: f64, y: f64| offset + slope[0] * (x - 20.0) + slope[1] * (y - 16.0);
        let xs = axis(30.0, 9, huge);
        let mesh = grid_mesh(&xs, &xs, seed, |x, y| {
            Vec3::new(x as f32 + 20.0, y as f32 + 16.0, depth(x + 20.0, y + 16.0) as f32)
        });
        let mut model = soup(&[], Vec3::ONE, 1.0);
        model.mesh = mesh;
        scene.models.push(model);
        let setup = geometry_processor(&scene);
        prop_assert_eq!(setup.stats.unrepresentable, 0);
        for object in &setup.objects {
            check_representable(object);
            check_good_natured(&setup, object);
        }
        let counts = cover_counts(&setup);
        // Depth is a plane only up to the f32 vertex positions: keep clear of 0 and 1.
        let margin = 0.02;
        for (p, bit, x, y) in subpixel_centres(w, h) {
            let c = counts[p][bit];
            prop_assert!(c <= 1, "subpixel {bit} of pixel {p} claimed {c} times");
            let z = depth(x, y);
            if z > margin && z < 1.0 - margin {
                prop_assert_eq!(c, 1, "subpixel {} of pixel {} (depth {})", bit, p, z);
            } else if z < -margin || z > 1.0 + margin {
                prop_assert_eq!(c, 0, "subpixel {} of pixel {} (depth {})", bit, p, z);
            }
        }
        check_scene(&scene);
    }
}

/// Found by the property test above: with the near plane at 1e-30, the near-plane crossing
/// of an edge from a vertex of size 1 to one behind the eye came out of the clipper at
/// `w = 0` (the crossing's `w` is below the rounding of the endpoints' coordinates), and the
/// triangle could not be projected. The clipper now puts the near plane's exact `w` on it.
#[test]
fn a_near_plane_of_1e_minus_30_still_projects_its_crossings() {
    let mut scene = base_scene(24, 20);
    (scene.camera.near, scene.camera.far) = (1e-30, 1e30);
    scene.shading.model = ShadingModel::Unlit;
    scene.models.push(soup(
        &[[
            Vec3::new(1.403989, 0.0, 1e30),
            Vec3::new(0.0, f32::MAX, 0.0),
            Vec3::new(1e-30, -1.4331765, 1.5475123),
        ]],
        Vec3::ONE,
        1.0,
    ));
    let stats = check_scene(&scene);
    assert_eq!((stats.clipped, stats.unrepresentable), (1, 0), "{stats:?}");
    assert!(stats.objects > 0, "{stats:?}");
}

/// A row of the widest image the scene format allows: the incremental scan along 16 384
/// pixels of huge, guard-band-clipped triangles gives the lists built pixel by pixel.
#[test]
fn the_widest_row_scans_like_pixel_by_pixel_evaluation() {
    let mut scene = base_scene(16384, 2);
    scene.shading.model = ShadingModel::Unlit;
    let big = 1e30f32;
    scene.models.push(soup(
        &[
            [
                Vec3::new(-big, -0.01, 0.0),
                Vec3::new(big, -0.02, 0.0),
                Vec3::new(0.0, 0.03, -1.0),
            ],
            [
                Vec3::new(-3.0, -1.0, 0.5),
                Vec3::new(2.9, 1.0, 0.4),
                Vec3::new(3.0, 1.1, 0.3),
            ],
            [
                Vec3::new(-f32::MAX, 0.0, 1.0),
                Vec3::new(0.0, f32::MAX, 1.0),
                Vec3::new(0.5, -1.0, 1.0),
            ],
        ],
        Vec3::new(0.5, 0.6, 0.7),
        1.0,
    ));
    check_scene(&scene);
}

/// What the grid cannot hold is rejected and counted, never wrapped: an image wider than the
/// scene format allows (a library caller's), a vector wider than the grid, and a Gouraud
/// colour so bright that its plane overflows `f32`.
#[test]
fn what_the_grid_cannot_represent_is_counted() {
    // 40 000 pixels wide: the guard band is clamped to 1, and the triangle reaches x = 38 000
    // pixels, beyond the grid's 32 768.
    let mut wide = base_scene(24, 4);
    wide.image.width = 40_000;
    wide.camera.projection = proof::scene::Projection::Orthographic { height: 0.01 };
    let across = [
        Vec3::new(-45.0, -0.004, 0.0),
        Vec3::new(45.0, -0.004, 0.0),
        Vec3::new(0.0, 0.004, 0.0),
    ];
    wide.models.push(soup(&[across], Vec3::ONE, 1.0));
    let setup = geometry_processor(&wide);
    assert_eq!(setup.stats.unrepresentable, 1, "{:?}", setup.stats);
    assert!(setup.objects.is_empty());

    // A vector as wide as `f32::MAX` (the scene format stops at 1024 pixels).
    let mut scene = base_scene(24, 24);
    let mut model = soup(&[], Vec3::ONE, 1.0);
    model.mesh.positions = vec![Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 0.2, 0.0)];
    model.mesh.lines = vec![[0, 1]];
    model.width_px = f32::MAX;
    scene.models.push(model);
    let setup = geometry_processor(&scene);
    assert_eq!(setup.stats.unrepresentable, 1, "{:?}", setup.stats);
    assert!(setup.objects.is_empty());

    // Lights of 1e36: Gouraud colours are finite, but differ by ~1e36 over a fraction of a
    // pixel, so the colour plane's slope is beyond `f32`.
    let mut scene = base_scene(24, 24);
    scene.shading.model = ShadingModel::Gouraud;
    for light in &mut scene.lights {
        match light {
            Light::Directional { intensity, .. } | Light::Point { intensity, .. } => {
                *intensity = Vec3::splat(1e36)
            }
        }
    }
    let small = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.001, 0.0, 0.0),
        Vec3::new(0.0, 0.001, 0.0),
    ];
    let mut model = soup(&[small], Vec3::ONE, 1.0);
    model.mesh.normals = Some(vec![Vec3::Z, Vec3::X, Vec3::Y]);
    scene.models.push(model);
    let setup = geometry_processor(&scene);
    assert_eq!(setup.stats.unrepresentable, 1, "{:?}", setup.stats);
    assert!(setup.objects.is_empty());
    let rendered = Renderer::new(1).render_setup(&setup);
    assert!(rendered.frame.pixels.iter().all(|p| p.is_finite()));

    // Brighter still (`f32::MAX` from each of two lights), the colours themselves overflow `f32`:
    // not finite, skipped as such.
    for light in &mut scene.lights {
        match light {
            Light::Directional { intensity, .. } | Light::Point { intensity, .. } => {
                *intensity = Vec3::splat(f32::MAX)
            }
        }
    }
    let setup = geometry_processor(&scene);
    assert_eq!(setup.stats.non_finite, 1, "{:?}", setup.stats);
    assert!(setup.objects.is_empty());

    // A scale of 1e30 (the scene format takes any finite one) puts a vertex at 1e30 times
    // `f32::MAX`: finite in the geometry processor's `f64`, infinitely far when lit in `f32`
    // (its light and view vectors are zero, so its Gouraud colour is the ambient term). The
    // triangle crosses the screen, clipped, representable, and the frame stays finite.
    let mut scene = base_scene(24, 24);
    scene.shading.model = ShadingModel::Gouraud;
    let mut model = soup(
        &[[
            Vec3::new(-1e-30, -1e-30, 0.0),
            Vec3::new(1e-30, -1e-30, 0.0),
            Vec3::new(0.0, f32::MAX, -f32::MAX),
        ]],
        Vec3::ONE,
        1.0,
    );
    model.transform = Mat4::from_scale(Vec3::splat(1e30));
    scene.models.push(model);
    let setup = geometry_processor(&scene);
    let stats = &setup.stats;
    assert_eq!(
        (stats.clipped, stats.non_finite, stats.unrepresentable),
        (1, 0, 0),
        "{stats:?}"
    );
    assert!(!setup.objects.is_empty());
    let rendered = Renderer::new(1).render_setup(&setup);
    assert!(rendered.frame.pixels.iter().all(|p| p.is_finite()));
}

/// A small scene of ordinary triangles that several bad ones are added to.
fn ordinary_scene() -> Scene {
    let mut scene = base_scene(32, 32);
    scene.shading.model = ShadingModel::Phong;
    scene.filter = FilterKind::Tent;
    let mut rng = Lcg(7);
    let mut r = || rng.next() as f32 * 2.0 - 1.0;
    let tris: Vec<[Vec3; 3]> = (0..40)
        .map(|_| {
            let c = Vec3::new(r() * 1.5, r() * 1.5, r());
            [0, 1, 2].map(|_| c + Vec3::new(r(), r(), r()) * 0.6)
        })
        .collect();
    scene
        .models
        .push(soup(&tris, Vec3::new(0.7, 0.6, 0.4), 1.0));
    scene
}

/// Pixels whose colour may depend on the objects `from..` of `setup`: every pixel where one
/// of them covers a subpixel, and (the tent filter reaches one pixel) their neighbours.
fn touched_pixels(setup: &FrameSetup, from: usize) -> Vec<bool> {
    let (w, h) = (setup.width as i32, setup.height as i32);
    let mut touched = vec![false; (w * h) as usize];
    for object in &setup.objects[from..] {
        let r = object.pixels.intersect(&setup.screen());
        for j in r.y0..r.y1 {
            for i in r.x0..r.x1 {
                if !object_mask(object, &distances_at(object, i, j)).is_empty() {
                    for (dj, di) in (-1..=1).flat_map(|dj| (-1..=1).map(move |di| (dj, di))) {
                        let (x, y) = (i + di, j + dj);
                        if x >= 0 && y >= 0 && x < w && y < h {
                            touched[(y * w + x) as usize] = true;
                        }
                    }
                }
            }
        }
    }
    touched
}

#[test]
fn a_bad_triangle_changes_no_other_pixel() {
    let base = ordinary_scene();
    let renderer = Renderer::new(2);
    let reference = renderer.render(&base);
    let nan = f32::NAN;
    let big = 1e30f32;
    // (what, whether it is drawn, the triangle)
    let bad: [(&str, bool, [Vec3; 3]); 6] = [
        (
            "NaN",
            false,
            [
                Vec3::new(nan, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
        ),
        (
            "infinite",
            false,
            [
                Vec3::new(0.0, f32::INFINITY, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::ZERO,
            ],
        ),
        (
            "1e30 off screen",
            false,
            [
                Vec3::new(big, big, 0.0),
                Vec3::new(big, 2.0 * big, 0.0),
                Vec3::new(2.0 * big, big, 0.0),
            ],
        ),
        (
            "1e30 across the screen",
            true,
            [
                Vec3::new(-big, -0.3, 1.0),
                Vec3::new(big, -0.4, 1.0),
                Vec3::new(0.0, -0.2, -big),
            ],
        ),
        (
            "f32::MAX across the screen",
            true,
            [
                Vec3::new(-f32::MAX, 0.2, 0.0),
                Vec3::new(0.5, f32::MAX, 0.0),
                Vec3::new(0.4, 0.1, 2.0),
            ],
        ),
        (
            "tiny",
            false,
            [
                Vec3::new(0.1, 0.1, 0.0),
                Vec3::new(0.1 + 1e-30, 0.1, 0.0),
                Vec3::new(0.1, 0.1 + 1e-30, 0.0),
            ],
        ),
    ];
    for (name, drawn, tri) in bad {
        let mut scene = base.clone();
        scene
            .models
            .push(soup(&[tri], Vec3::new(0.0, 1.0, 0.0), 1.0));
        let setup = geometry_processor(&scene);
        let before = reference.frame.pixels.len();
        // The bad model is the last: its objects follow the base scene's.
        let first_bad = geometry_processor(&base).objects.len();
        assert_eq!(
            setup.objects.len() > first_bad,
            drawn,
            "{name}: {:?}",
            setup.stats
        );
        let touched = touched_pixels(&setup, first_bad);
        let got = renderer.render_setup(&setup);
        assert_eq!(got.frame.pixels.len(), before);
        let mut untouched = 0;
        for (k, (a, b)) in got
            .frame
            .pixels
            .iter()
            .zip(&reference.frame.pixels)
            .enumerate()
        {
            assert!(a.is_finite(), "{name}: pixel {k} is {a:?}");
            if !touched[k] {
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits),
                    "{name}: pixel {k} changed"
                );
                untouched += 1;
            }
        }
        assert!(
            untouched > 0,
            "{name}: the bad triangle covers the whole frame"
        );
        if setup.objects.len() == first_bad {
            assert_eq!(
                got.frame.bits(),
                reference.frame.bits(),
                "{name}: dropped, yet the frame changed"
            );
        }
    }
}
