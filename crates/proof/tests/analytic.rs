//! Scenes with answers known in closed form: coverage fractions under each filter, the
//! illumination model on a plane, and clipping of geometry that reaches behind the eye.

use std::path::Path;

use glam::DVec3;
use proof::render::Renderer;
use proof::scene::parse_scene;

fn render(text: &str) -> proof::frame::FrameBuffer {
    let scene = parse_scene(text, Path::new("analytic.toml")).unwrap_or_else(|e| panic!("{e}"));
    Renderer::new(2).render(&scene).frame
}

/// An unlit white triangle whose right edge is the vertical line `x = 4.5`, on black.
fn half_plane_scene(filter: &str) -> String {
    format!(
        "[image]\nwidth = 9\nheight = 9\n[camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n[filter]\nkind = \"{filter}\"\n[[objects]]\ntriangles = [[[-20.0, -20.0, 0.5], [4.5, -20.0, 0.5], [4.5, 40.0, 0.5]]]\nmaterial = {{ kd = [1.0, 1.0, 1.0] }}\n"
    )
}

#[test]
fn a_pixel_half_covered_is_half_bright_under_box() {
    let frame = render(&half_plane_scene("box"));
    assert_eq!(frame.get(4, 4).x, 0.5, "32 of 64 subpixels");
    assert_eq!(frame.get(3, 4).x, 1.0);
    assert_eq!(frame.get(5, 4).x, 0.0);
}

#[test]
fn tent_weights_are_the_bilinear_integral() {
    // Edge through the pixel centre: the tent is symmetric about it.
    let frame = render(&half_plane_scene("tent"));
    assert_eq!(frame.get(4, 4).x, 0.5);
    assert_eq!(frame.get(3, 4).x, 1.0);
    assert_eq!(
        frame.get(5, 4).x,
        0.0,
        "pixel 5's footprint ends where the edge is"
    );

    // Edge on the pixel border x = 5: ∫ (1 − |t|) over t ∈ [−1, ½] = 7/8 and over
    // t ∈ [−1, −½] = 1/8, which the 8×8 grid reproduces exactly.
    let frame = render(&half_plane_scene("tent").replace("4.5", "5.0"));
    assert_eq!(frame.get(4, 4).x, 0.875);
    assert_eq!(frame.get(5, 4).x, 0.125);
    assert_eq!(frame.get(6, 4).x, 0.0);
}

#[test]
fn center_filter_samples_the_pixel_centre_only() {
    let frame = render(&half_plane_scene("center"));
    // The centre lies on the edge; a vertical right edge is not a top-left edge.
    assert_eq!(frame.get(4, 4).x, 0.0);
    assert_eq!(frame.get(3, 4).x, 1.0);
}

#[test]
fn full_screen_plane_under_a_directional_light_follows_the_formula() {
    plane_under_a_directional_light_follows_the_formula(false);
}

/// With the viewer at infinity `V` points from the target to the eye everywhere, and the
/// shading stage forms `H` once per light, without world positions (§5.2.2).
#[test]
fn with_the_viewer_at_infinity_the_plane_follows_the_formula_with_one_view_direction() {
    plane_under_a_directional_light_follows_the_formula(true);
}

fn plane_under_a_directional_light_follows_the_formula(viewer_at_infinity: bool) {
    let (kd, ks, m, ia, il) = (DVec3::new(0.5, 0.4, 0.3), 0.6, 10.0, 0.1, 0.8);
    let to_light = DVec3::new(0.3, 0.4, 1.0);
    let eye = DVec3::new(0.0, 0.0, 5.0);
    let text = format!(
        "[image]\nwidth = 32\nheight = 24\n[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nnear = 1.0\nfar = 10.0\n[shading]\nambient = [{ia}, {ia}, {ia}]\ntwo_sided = false\nviewer_at_infinity = {viewer_at_infinity}\n[filter]\nkind = \"box\"\n[[lights]]\nkind = \"directional\"\nto_light = [0.3, 0.4, 1.0]\nintensity = [{il}, {il}, {il}]\n[[objects]]\nmesh = \"builtin:plane\"\ntransform = {{ scale = 100.0 }}\nmaterial = {{ kd = [0.5, 0.4, 0.3], ks = {ks}, m = {m} }}\n"
    );
    let frame = render(&text);
    let (w, h) = (32.0, 24.0);
    let tan = (40.0_f64.to_radians() / 2.0).tan();
    let mut worst = 0.0_f64;
    for j in 0..24 {
        for i in 0..32 {
            // The pixel centre's ray, and where it meets z = 0.
            let ndc_x = (i as f64 + 0.5) / w * 2.0 - 1.0;
            let ndc_y = 1.0 - (j as f64 + 0.5) / h * 2.0;
            let dir = DVec3::new(ndc_x * tan * w / h, ndc_y * tan, -1.0);
            let p = eye + dir * (eye.z / -dir.z);
            let n = DVec3::Z;
            let l = to_light.normalize();
            let v = if viewer_at_infinity {
                eye.normalize()
            } else {
                (eye - p).normalize()
            };
            let hv = (l + v).normalize();
            let expected = kd * ia
                + kd * il * n.dot(l).max(0.0)
                + DVec3::splat(ks * il * n.dot(hv).max(0.0).powf(m));
            let got = frame.get(i, j).as_dvec3();
            worst = worst.max(
                (got - expected.clamp(DVec3::ZERO, DVec3::ONE))
                    .abs()
                    .max_element(),
            );
        }
    }
    assert!(worst < 2e-5, "largest difference from the formula: {worst}");
}

#[test]
fn a_floor_reaching_behind_the_eye_is_clipped_not_lost() {
    // A floor from far in front to far behind the camera: every triangle crosses the near
    // plane. The lower half of the image must show it, the upper half the sky.
    let text = "[image]\nwidth = 32\nheight = 32\nbackground = [0.0, 0.0, 1.0]\n[camera]\neye = [0.0, 1.0, 0.0]\ntarget = [0.0, 1.0, -1.0]\nfov_y_deg = 60.0\nnear = 0.1\nfar = 1000.0\n[shading]\nmodel = \"unlit\"\n[[objects]]\ntriangles = [[[-500.0, 0.0, 500.0], [500.0, 0.0, 500.0], [500.0, 0.0, -500.0]], [[-500.0, 0.0, 500.0], [500.0, 0.0, -500.0], [-500.0, 0.0, -500.0]]]\nmaterial = { kd = [1.0, 0.0, 0.0] }\n";
    let frame = render(text);
    for i in 0..32 {
        for j in 18..32 {
            assert_eq!(
                frame.get(i, j).to_array(),
                [1.0, 0.0, 0.0],
                "floor at ({i}, {j})"
            );
        }
        for j in 0..15 {
            assert_eq!(
                frame.get(i, j).to_array(),
                [0.0, 0.0, 1.0],
                "sky at ({i}, {j})"
            );
        }
    }
}

/// Two unlit planes that cross at `x = 4.5`: red in front on the left, blue on the right.
fn crossing_planes(intersection_aa: bool) -> String {
    format!(
        "[image]\nwidth = 9\nheight = 3\n[camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n[filter]\nkind = \"box\"\nintersection_aa = {intersection_aa}\n\
         [[objects]]\ntriangles = [[[-20.0, -20.0, 0.055], [30.0, -20.0, 0.555], [-20.0, 40.0, 0.055]]]\nmaterial = {{ kd = [1.0, 0.0, 0.0] }}\n\
         [[objects]]\ntriangles = [[[-20.0, -20.0, 0.545], [30.0, -20.0, 0.045], [-20.0, 40.0, 0.545]]]\nmaterial = {{ kd = [0.0, 0.0, 1.0] }}\n"
    )
}

#[test]
fn intersection_anti_aliasing_splits_a_pixel_where_planes_cross() {
    // Red depth 0.3 + 0.01·(x − 4.5), blue 0.3 − 0.01·(x − 4.5): equal on x = 4.5.
    let aa = render(&crossing_planes(true));
    let centre = aa.get(4, 1);
    assert!(
        (centre.x - 0.5).abs() < 1e-6 && (centre.z - 0.5).abs() < 1e-6,
        "half red, half blue: {centre:?}"
    );
    assert_eq!(aa.get(3, 1).to_array(), [1.0, 0.0, 0.0]);
    assert_eq!(aa.get(5, 1).to_array(), [0.0, 0.0, 1.0]);
    // The paper's per-pixel visibility gives the whole pixel to one of them.
    let paper = render(&crossing_planes(false));
    let c = paper.get(4, 1);
    assert!(
        c.to_array() == [1.0, 0.0, 0.0] || c.to_array() == [0.0, 0.0, 1.0],
        "{c:?}"
    );
}
