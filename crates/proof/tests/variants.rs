//! The variants the paper weighs (issue 3), each checked against what it must do:
//!
//! * vectors (§4.4) cover `width × length` of the screen;
//! * transparency (§6) composites two 50 % layers over a background to the analytic value,
//!   whatever the order of the objects in the scene;
//! * fast Phong (§5.1) matches Phong on a smooth sphere within a stated tolerance, and its
//!   incremental scan equals its direct evaluation bit for bit;
//! * Gouraud equals Phong for the diffuse term on a flat triangle — and, with unnormalised
//!   normals, on any triangle (Duff's observation, which the appendix qualifies: not for the
//!   specular term);
//! * every classifier is good-natured on vectors too (triangles: `coverage.rs`), and the
//!   classifier statistics agree with the renderer's own counts.

mod common;

use common::{assert_good_natured_at, Lcg};

use std::path::Path;

use glam::Vec3;
use proof::frame::FrameBuffer;
use proof::geometry::geometry_processor;
use proof::opp::classifier_stats::classifier_stats;
use proof::render::{frame_from_lists, pixel_list, Renderer};
use proof::scene::{parse_scene, ClassifierKind, Scene, ShadingModel};

fn scene(text: &str) -> Scene {
    parse_scene(text, Path::new("variants.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn render(scene: &Scene) -> FrameBuffer {
    Renderer::new(2).render(scene).frame
}

// --- vectors ---------------------------------------------------------------------------------

/// An unlit white segment of width `w` on black, in pixel coordinates, box-filtered.
fn line_scene(size: u32, a: [f64; 2], b: [f64; 2], w: f64) -> Scene {
    scene(&format!(
        "[image]\nwidth = {size}\nheight = {size}\n[camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n[filter]\nkind = \"box\"\n[[objects]]\nlines = [[[{}, {}, 0.5], [{}, {}, 0.5]]]\nwidth_px = {w}\nmaterial = {{ kd = [1.0, 1.0, 1.0] }}\n",
        a[0], a[1], b[0], b[1]
    ))
}

#[test]
fn a_vector_of_width_w_covers_w_times_its_length() {
    let mut rng = Lcg(3);
    let mut worst = 0.0_f64;
    for k in 0..24 {
        let w = [0.5, 1.0, 2.5, 4.0][k % 4];
        let angle = rng.next() * std::f64::consts::TAU;
        let length = 10.0 + rng.next() * 30.0;
        let c = [32.0 + rng.next() * 4.0, 32.0 + rng.next() * 4.0];
        let (dx, dy) = (angle.cos() * length * 0.5, angle.sin() * length * 0.5);
        let s = line_scene(72, [c[0] - dx, c[1] - dy], [c[0] + dx, c[1] + dy], w);
        let frame = render(&s);
        let area: f64 = frame.pixels.iter().map(|p| p.x as f64).sum();
        let expected = w * length;
        // Point sampling at 64 subpixel centres per pixel: the error is a fraction of a
        // subpixel row along the outline: within 1 % of the area plus 0.1 px² (measured: 0.4 %).
        let err = (area - expected).abs();
        assert!(
            err <= 0.01 * expected + 0.1,
            "width {w}, length {length:.2}, angle {angle:.3}: area {area:.3}, expected {expected:.3}"
        );
        worst = worst.max(err / expected);
        // Unlit white: every pixel is the covered fraction, never more than 1.
        assert!(frame.pixels.iter().all(|p| p.x <= 1.0 && p.x >= 0.0));
    }
    eprintln!("vector area: worst relative error {:.4}", worst);
}

#[test]
fn an_axis_aligned_vector_on_the_subpixel_grid_covers_exactly() {
    // 20 px long, 2 px wide, edges on subpixel boundaries: exactly 40 px².
    let frame = render(&line_scene(32, [6.0, 10.0], [26.0, 10.0], 2.0));
    let area: f64 = frame.pixels.iter().map(|p| p.x as f64).sum();
    assert_eq!(area, 40.0);
    assert_eq!(frame.get(10, 9).x, 1.0);
    assert_eq!(frame.get(10, 11).x, 0.0);
}

// --- transparency ----------------------------------------------------------------------------

/// A triangle covering the whole 16×16 screen at `depth`.
fn layer(depth: f64, kd: [f64; 3], opacity: f64) -> String {
    format!(
        "[[objects]]\ntriangles = [[[-50.0, -50.0, {depth}], [100.0, -50.0, {depth}], [-50.0, 100.0, {depth}]]]\nmaterial = {{ kd = [{}, {}, {}], opacity = {opacity} }}\n",
        kd[0], kd[1], kd[2]
    )
}

fn layers_scene(filter: &str, layers: &[String]) -> Scene {
    scene(&format!(
        "[image]\nwidth = 16\nheight = 16\nbackground = [0.0, 0.0, 1.0]\n[camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n[filter]\nkind = \"{filter}\"\n{}",
        layers.concat()
    ))
}

#[test]
fn two_half_transparent_layers_composite_analytically_in_either_order() {
    let red = layer(0.3, [1.0, 0.0, 0.0], 0.5);
    let green = layer(0.6, [0.0, 1.0, 0.0], 0.5);
    // Front to back: ½·red + ½·(½·green + ½·blue).
    let expected = Vec3::new(0.5, 0.25, 0.25);
    for filter in ["box", "tent", "center"] {
        for order in [[&red, &green], [&green, &red]] {
            let frame = render(&layers_scene(filter, &[order[0].clone(), order[1].clone()]));
            for p in &frame.pixels {
                assert!(
                    (*p - expected).abs().max_element() < 1e-6,
                    "{filter}: {p} instead of {expected}"
                );
            }
        }
    }
}

#[test]
fn a_half_transparent_layer_over_an_opaque_one_in_either_order() {
    let red = layer(0.3, [1.0, 0.0, 0.0], 0.5);
    let green = layer(0.6, [0.0, 1.0, 0.0], 1.0);
    let expected = Vec3::new(0.5, 0.5, 0.0);
    for order in [[&red, &green], [&green, &red]] {
        let frame = render(&layers_scene("box", &[order[0].clone(), order[1].clone()]));
        assert!(frame
            .pixels
            .iter()
            .all(|p| (*p - expected).abs().max_element() < 1e-6));
    }
}

// --- fast Phong ------------------------------------------------------------------------------

/// A smooth sphere (`rings` rings), perspective, a directional key light and a point fill.
fn sphere_scene(model: &str, rings: u32, extra_shading: &str) -> Scene {
    scene(&format!(
        "[image]\nwidth = 256\nheight = 256\n[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\n[shading]\nmodel = \"{model}\"\n{extra_shading}\n[filter]\nkind = \"box\"\n[[lights]]\nkind = \"directional\"\nto_light = [-0.5, 0.6, 1.0]\nintensity = [1.0, 1.0, 1.0]\n[[lights]]\nkind = \"point\"\nposition = [3.0, -2.0, 3.0]\nintensity = [0.3, 0.3, 0.3]\n[[objects]]\nmesh = \"builtin:sphere\"\nsubdivisions = {rings}\nmaterial = {{ kd = [0.7, 0.4, 0.2], ks = 0.6, m = 40.0 }}\n"
    ))
}

/// Differences in 8-bit levels between two renders of an object on black, over the pixels
/// where either shows the object: the mean and largest over all of them, and the largest over
/// the interior (pixels whose 3×3 neighbourhood is all object, so not on the silhouette).
struct LevelDifference {
    pixels: usize,
    mean: f64,
    max: u8,
    interior_max: u8,
}

fn level_difference(a: &FrameBuffer, b: &FrameBuffer) -> LevelDifference {
    let enc = proof::scene::Encoding::Linear;
    let (ra, rb) = (a.to_rgb8(enc), b.to_rgb8(enc));
    let (w, h) = (a.width as i64, a.height as i64);
    let lit = |x: i64, y: i64| {
        let k = 3 * (y * w + x) as usize;
        x >= 0
            && y >= 0
            && x < w
            && y < h
            && ra[k..k + 3].iter().chain(&rb[k..k + 3]).any(|&c| c > 0)
    };
    let mut d = LevelDifference {
        pixels: 0,
        mean: 0.0,
        max: 0,
        interior_max: 0,
    };
    let mut sum = 0u64;
    for y in 0..h {
        for x in 0..w {
            if !lit(x, y) {
                continue;
            }
            let k = 3 * (y * w + x) as usize;
            let worst = (0..3)
                .map(|c| ra[k + c].abs_diff(rb[k + c]))
                .max()
                .unwrap_or(0);
            sum += (0..3)
                .map(|c| ra[k + c].abs_diff(rb[k + c]) as u64)
                .sum::<u64>();
            d.max = d.max.max(worst);
            let interior = (-1..=1).all(|dy| (-1..=1).all(|dx| lit(x + dx, y + dy)));
            if interior {
                d.interior_max = d.interior_max.max(worst);
            }
            d.pixels += 1;
        }
    }
    d.mean = sum as f64 / (3 * d.pixels.max(1)) as f64;
    d
}

// --- back-face culling ----------------------------------------------------------------------

/// Culling a closed sphere's back faces drops about half its triangles and leaves its
/// interior bit for bit: there the front faces cover every subpixel and sort first, so the
/// filter never reached the far side. Only the silhouette may change, where the paper's
/// per-pixel order lets a back face show through a partly covered pixel.
#[test]
fn culling_a_closed_spheres_back_faces_changes_only_its_silhouette() {
    let plain = sphere_scene("phong", 24, "");
    let mut culled = plain.clone();
    culled
        .models
        .iter_mut()
        .for_each(|m| m.cull_back_faces = true);
    let geometry = |s: &Scene| geometry_processor(s).stats;
    let (all, front) = (geometry(&plain), geometry(&culled));
    assert_eq!(all.back_facing, 0);
    assert_eq!(front.objects + front.back_facing, all.objects);
    let share = front.back_facing as f64 / all.objects as f64;
    assert!(
        (0.4..0.6).contains(&share),
        "{share} of the triangles culled"
    );
    let d = level_difference(&render(&plain), &render(&culled));
    eprintln!(
        "culled sphere: {} pixels, mean {:.4}, max {}, interior max {}",
        d.pixels, d.mean, d.max, d.interior_max
    );
    assert_eq!(d.interior_max, 0);
    assert!(d.mean < 0.5, "mean difference {} levels", d.mean);
}

#[test]
fn fast_phong_matches_phong_on_a_smooth_sphere() {
    // Tolerances in 8-bit levels, over the sphere's pixels (measured values in the comments;
    // `--nocapture` prints them). With the viewer at infinity the only approximation is the
    // Taylor series: inside the silhouette at most 1 level. With a perspective viewer, V (and
    // the point light's L) are held at each triangle's centroid, and the highlight's power
    // m = 40 amplifies that: up to 4 levels at 32 rings, 2 at 64. On the silhouette the
    // triangles are slivers across which the interpolated normal turns by a large angle
    // within a pixel or two, where a second-order series about the centroid is poor (and
    // a partial entry's pixel centre may lie outside the sliver, where it extrapolates):
    // up to 7 levels in a few pixels, partly covered ones, with either shading position.
    let cases = [
        // rings, shading option, mean, interior max, max
        (32, "", 0.2, 4, 8),                          // 0.149, 4, 7
        (32, "viewer_at_infinity = true", 0.1, 1, 8), // 0.051, 1, 7
        (64, "", 0.1, 2, 8),                          // 0.059, 2, 2
        (32, "position = \"centroid\"", 0.2, 4, 8),   // 0.147, 4, 7
    ];
    let measured: Vec<_> = cases
        .iter()
        .map(|&(rings, extra, ..)| {
            let phong = render(&sphere_scene("phong", rings, extra));
            let fast = render(&sphere_scene("fast-phong", rings, extra));
            let d = level_difference(&phong, &fast);
            eprintln!(
                "fast phong vs phong, {rings} rings {extra}: mean |d| {:.4} levels, max {} (interior {}), over {} pixels",
                d.mean, d.max, d.interior_max, d.pixels
            );
            d
        })
        .collect();
    for (&(rings, extra, mean, interior, max), d) in cases.iter().zip(&measured) {
        assert!(d.pixels > 20_000, "the sphere fills the view");
        assert!(d.mean < mean, "{rings} rings {extra}: mean {}", d.mean);
        assert!(
            d.interior_max <= interior,
            "{rings} rings {extra}: interior max {}",
            d.interior_max
        );
        assert!(d.max <= max, "{rings} rings {extra}: max {}", d.max);
    }
}

#[test]
fn fast_phong_without_normalisation_is_exact_for_directional_lights() {
    // Unnormalised, `B·N` is linear: the series is exact, and with the viewer at infinity
    // and only directional lights nothing else is approximated.
    let text = |model: &str| {
        format!(
            "[image]\nwidth = 96\nheight = 96\n[camera]\nprojection = \"orthographic\"\nheight = 2.4\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[shading]\nmodel = \"{model}\"\nnormalize = false\n[[lights]]\nkind = \"directional\"\nto_light = [-0.5, 0.6, 1.0]\nintensity = [1.0, 1.0, 1.0]\n[[objects]]\nmesh = \"builtin:sphere\"\nsubdivisions = 10\nmaterial = {{ kd = [0.7, 0.4, 0.2], ks = 0.6, m = 20.0 }}\n"
        )
    };
    let phong = render(&scene(&text("phong")));
    let fast = render(&scene(&text("fast-phong")));
    let worst = phong
        .pixels
        .iter()
        .zip(&fast.pixels)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max);
    assert!(worst < 2e-4, "largest difference {worst}");
}

#[test]
fn fast_phong_scan_equals_direct_evaluation_bit_for_bit() {
    let s = sphere_scene("fast-phong", 16, "");
    let setup = geometry_processor(&s);
    let mut checked = 0;
    for (id, object) in setup.objects.iter().enumerate().step_by(7) {
        let f = setup
            .fast_phong(proof::opp::ObjectId(id as u32))
            .expect("fast-phong objects carry their quadratics");
        let r = object.pixels;
        for j in r.y0..r.y1 {
            // Start the scan anywhere (a tile border), compare every pixel after it.
            for start in [r.x0, (r.x0 + r.x1) / 2] {
                let row = f.scan_row(start, r.x1, j);
                for (i, c) in (start..r.x1).zip(&row) {
                    let direct = f.colour_at_pixel(i, j);
                    assert_eq!(c.map(f32::to_bits), direct.map(f32::to_bits));
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1000);
}

#[test]
fn fast_phong_frame_is_the_same_tiled_untiled_and_on_any_thread_count() {
    let mut s = sphere_scene("fast-phong", 12, "");
    s.image.width = 80;
    s.image.height = 72;
    let setup = geometry_processor(&s);
    let lists: Vec<_> = (0..72)
        .flat_map(|j| (0..80).map(move |i| (i, j)))
        .map(|(i, j)| pixel_list(&setup, i, j))
        .collect();
    let (reference, _) = frame_from_lists(&setup, &lists);
    for threads in [1, 2, 3] {
        let frame = Renderer::new(threads).render(&s).frame;
        assert_eq!(frame.bits(), reference.bits(), "{threads} threads");
    }
}

// --- Gouraud and Phong -----------------------------------------------------------------------

/// One triangle in the `z = 0` plane under an orthographic camera (so `V` is constant), one
/// directional light; vertex normals as given (`None`: the face normal).
fn triangle_scene(model: &str, normalize: bool, ks: f64, normals: Option<[Vec3; 3]>) -> Scene {
    let mut s = scene(&format!(
        "[image]\nwidth = 64\nheight = 64\n[camera]\nprojection = \"orthographic\"\nheight = 4.0\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[shading]\nmodel = \"{model}\"\nnormalize = {normalize}\nambient = [0.1, 0.1, 0.1]\n[filter]\nkind = \"box\"\n[[lights]]\nkind = \"directional\"\nto_light = [0.3, 0.2, 1.0]\nintensity = [0.9, 0.9, 0.9]\n[[objects]]\ntriangles = [[[-1.5, -1.0, 0.0], [1.5, -1.2, 0.0], [0.2, 1.4, 0.0]]]\nmaterial = {{ kd = [0.8, 0.6, 0.4], ks = {ks}, m = 20.0 }}\n"
    ));
    if let Some(n) = normals {
        s.models[0].mesh.normals = Some(n.to_vec());
    }
    s
}

fn largest_difference(a: &FrameBuffer, b: &FrameBuffer) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| (*x - *y).abs().max_element())
        .fold(0.0, f32::max)
}

#[test]
fn gouraud_equals_phong_for_the_diffuse_term_on_a_flat_triangle() {
    for normalize in [true, false] {
        let g = render(&triangle_scene("gouraud", normalize, 0.0, None));
        let p = render(&triangle_scene("phong", normalize, 0.0, None));
        let worst = largest_difference(&g, &p);
        assert!(worst < 1e-5, "normalize {normalize}: {worst}");
        assert!(p.get(32, 32).x > 0.3, "the triangle is lit");
    }
}

#[test]
fn unnormalised_phong_is_gouraud_for_diffuse_light_but_not_for_highlights() {
    // Duff (1979): with the interpolated normal left unnormalised, N·L is linear across the
    // triangle, just as Gouraud's interpolated vertex colours are. The appendix: "this is
    // only true for the diffuse components, but not for the specular component".
    let normals = [
        Vec3::new(0.35, -0.1, 1.0),
        Vec3::new(-0.3, 0.25, 1.0),
        Vec3::new(0.05, -0.4, 1.0),
    ];
    let g = render(&triangle_scene("gouraud", false, 0.0, Some(normals)));
    let p = render(&triangle_scene("phong", false, 0.0, Some(normals)));
    let worst = largest_difference(&g, &p);
    assert!(worst < 1e-5, "diffuse: {worst}");
    let pn = render(&triangle_scene("phong", true, 0.0, Some(normals)));
    assert!(
        largest_difference(&g, &pn) > 1e-3,
        "normalising makes it differ"
    );

    let g = render(&triangle_scene("gouraud", false, 0.7, Some(normals)));
    let p = render(&triangle_scene("phong", false, 0.7, Some(normals)));
    assert!(
        largest_difference(&g, &p) > 0.01,
        "the specular term is not linear"
    );
}

// --- classifiers -----------------------------------------------------------------------------

#[test]
fn every_classifier_is_good_natured_on_random_vectors() {
    let mut rng = Lcg(11);
    let mut lines = Vec::new();
    for _ in 0..150 {
        let w = [0.2, 0.9, 1.0, 2.7, 6.0][(rng.next() * 5.0) as usize];
        let p = [0, 1].map(|_| [4.0 + rng.next() * 56.0, 4.0 + rng.next() * 56.0]);
        lines.push(format!(
            "[[objects]]\nlines = [[[{}, {}, 0.5], [{}, {}, 0.5]]]\nwidth_px = {w}\n",
            p[0][0], p[0][1], p[1][0], p[1][1]
        ));
    }
    let s = scene(&format!(
        "[image]\nwidth = 64\nheight = 64\n[camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n{}",
        lines.concat()
    ));
    let setup = geometry_processor(&s);
    assert!(setup.objects.len() > 140);
    let mut pixels = 0;
    for object in &setup.objects {
        let r = object.pixels;
        for j in r.y0..r.y1 {
            for i in r.x0..r.x1 {
                assert_good_natured_at(object, i, j);
                pixels += 1;
            }
        }
    }
    assert!(pixels > 5_000);
}

#[test]
fn classifier_statistics_agree_with_the_renderer_and_order_the_classifiers() {
    let s = scene("[image]\nwidth = 96\nheight = 80\n[camera]\neye = [6.3, -13.0, 8.6]\ntarget = [0.45, 0.0, 1.4]\nup = [0.0, 0.0, 1.0]\nfov_y_deg = 30.0\n[[objects]]\nmesh = \"builtin:teapot\"\nsubdivisions = 4\n[[objects]]\nmesh = \"builtin:sphere\"\nsubdivisions = 8\ntransform = { translate = [0.0, -2.5, 2.0], scale = 0.8 }\nmaterial = { opacity = 0.5 }\n");
    for intersection_aa in [true, false] {
        let mut s = s.clone();
        s.intersection_aa = intersection_aa;
        let stats = classifier_stats(&geometry_processor(&s));
        assert_eq!(stats.len(), ClassifierKind::ALL.len());
        for (kind, cs) in ClassifierKind::ALL.iter().zip(&stats) {
            let mut k = s.clone();
            k.classifier = *kind;
            let r = Renderer::new(2).render(&k).stats;
            let what = format!("{kind:?}, intersection AA {intersection_aa}");
            assert_eq!(cs.classifier, kind.name());
            assert_eq!(cs.coverage, r.coverage, "{what}");
            assert_eq!(cs.list_entries, r.list_entries, "{what}");
            assert_eq!(cs.mean_list_length, r.mean_list_length, "{what}");
        }
    }
    let stats = classifier_stats(&geometry_processor(&s));
    let [grown, refined, exact] = [&stats[0], &stats[1], &stats[2]];
    assert_eq!(exact.false_partial, 0);
    assert!(grown.false_partial >= refined.false_partial && refined.false_partial > 0);
    assert!(grown.list_entries >= refined.list_entries);
    assert!(refined.list_entries >= exact.list_entries);
    assert!(grown.false_partial_rate > 0.0 && grown.false_partial_rate < 1.0);
}

#[test]
fn the_scene_file_names_every_shading_model() {
    for model in ShadingModel::ALL {
        let s = scene(&format!(
            "[shading]\nmodel = \"{}\"\n[[objects]]\nmesh = \"builtin:cube\"\n",
            model.name()
        ));
        assert_eq!(s.shading.model, model);
    }
}
