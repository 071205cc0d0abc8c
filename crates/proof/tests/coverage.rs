//! Coverage properties of the object processors and the filter stage's masks (§4.5, §6.1):
//! watertight tiling under the fill rule, and good-natured classification.

mod common;

use common::{assert_good_natured_at, cover_counts, Lcg};

use std::path::Path;

use proof::filter::mask::object_mask;
use proof::geometry::{geometry_processor, FrameSetup};
use proof::opp::coverage::{against_margins, refined, refined_box};
use proof::opp::{distances_at, Coverage, PixelRect};
use proof::scene::{parse_scene, ClassifierKind};
use proptest::prelude::*;

/// A `pixels`-projection scene of the given triangles, unlit.
fn pixel_scene(width: u32, height: u32, triangles: &[[[f64; 3]; 3]]) -> FrameSetup {
    let tris: Vec<String> = triangles
        .iter()
        .map(|t| {
            format!(
                "[{}]",
                t.iter()
                    .map(|p| format!("[{}, {}, {}]", p[0], p[1], p[2]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    let text = format!(
        "[image]\nwidth = {width}\nheight = {height}\n[camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n[filter]\nkind = \"box\"\n[[objects]]\ntriangles = [{}]\n",
        tris.join(", ")
    );
    let scene = parse_scene(&text, Path::new("test.toml")).expect("valid test scene");
    geometry_processor(&scene)
}

/// A grid of `n × n` cells over `[x0, x0 + n·cell]²`, each split into two triangles, with the
/// interior vertices jittered by up to ±0.2 cell (enough to put vertices anywhere on the
/// subpixel grid, small enough to keep every cell convex, so the mesh tiles the region).
fn jittered_grid(n: usize, cell: f64, x0: f64, seed: u64) -> Vec<[[f64; 3]; 3]> {
    let mut rng = Lcg(seed);
    let mut v = vec![[0.0; 3]; (n + 1) * (n + 1)];
    for j in 0..=n {
        for i in 0..=n {
            let interior = i > 0 && j > 0 && i < n && j < n;
            let (jx, jy) = if interior {
                ((rng.next() - 0.5) * 0.4, (rng.next() - 0.5) * 0.4)
            } else {
                (0.0, 0.0)
            };
            v[j * (n + 1) + i] = [
                x0 + (i as f64 + jx) * cell,
                x0 + (j as f64 + jy) * cell,
                0.5 + 0.1 * rng.next(),
            ];
        }
    }
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = v[j * (n + 1) + i];
            let b = v[j * (n + 1) + i + 1];
            let c = v[(j + 1) * (n + 1) + i];
            let d = v[(j + 1) * (n + 1) + i + 1];
            // Alternate the diagonal so both orientations of shared edges occur.
            if (i + j) % 2 == 0 {
                tris.push([a, b, d]);
                tris.push([a, d, c]);
            } else {
                tris.push([a, b, c]);
                tris.push([b, d, c]);
            }
        }
    }
    tris
}

#[test]
fn jittered_grid_covers_every_subpixel_centre_exactly_once() {
    for seed in 1..=6 {
        // Cells of 1.7 px so vertices land everywhere relative to pixels and subpixels.
        let n = 12;
        let cell = 1.7 + seed as f64 * 0.31;
        let setup = pixel_scene(48, 48, &jittered_grid(n, cell, 2.0, seed));
        assert_eq!(setup.objects.len(), 2 * n * n, "no triangle may be lost");
        let counts = cover_counts(&setup);
        let extent = 2.0 + n as f64 * cell;
        for j in 0..48 {
            for i in 0..48 {
                for b in 0..8 {
                    for a in 0..8 {
                        let x = i as f64 + (a as f64 + 0.5) / 8.0;
                        let y = j as f64 + (b as f64 + 0.5) / 8.0;
                        // Strictly inside the region (its border belongs to the fill rule).
                        let inside = x > 2.0 && x < extent && y > 2.0 && y < extent;
                        let c = counts[j * 48 + i][b * 8 + a];
                        if inside {
                            assert_eq!(c, 1, "seed {seed}: pixel ({i}, {j}) subpixel ({a}, {b}) covered {c} times");
                        } else if !(x >= 2.0 && x <= extent && y >= 2.0 && y <= extent) {
                            assert_eq!(
                                c, 0,
                                "seed {seed}: pixel ({i}, {j}) subpixel ({a}, {b}) outside covered"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_fan_around_a_vertex_on_a_subpixel_centre_claims_it_once() {
    // The centre (10 + 4.5/8, 10 + 4.5/8) is shared by eight triangles around it.
    let c = [10.0 + 4.5 / 8.0, 10.0 + 4.5 / 8.0, 0.5];
    let ring: Vec<[f64; 3]> = (0..8)
        .map(|k| {
            let t = k as f64 * std::f64::consts::TAU / 8.0;
            [c[0] + 5.0 * t.cos(), c[1] + 5.0 * t.sin(), 0.5]
        })
        .collect();
    let tris: Vec<_> = (0..8).map(|k| [c, ring[k], ring[(k + 1) % 8]]).collect();
    let setup = pixel_scene(24, 24, &tris);
    let counts = cover_counts(&setup);
    assert_eq!(
        counts[10 * 24 + 10][4 * 8 + 4],
        1,
        "the shared vertex is claimed exactly once"
    );
}

fn check_good_natured(setup: &FrameSetup) -> (u64, u64) {
    let (mut false_partials, mut pixels) = (0, 0);
    for object in &setup.objects {
        let r = object.pixels;
        for j in r.y0 - 1..r.y1 + 1 {
            for i in r.x0 - 1..r.x1 + 1 {
                let (exact, classes) = assert_good_natured_at(object, i, j);
                // Outside the bounding box the OPs are never asked; classifiers that
                // ignore the box may say Partial there, but never miss coverage.
                for (kind, class) in ClassifierKind::ALL.into_iter().zip(classes) {
                    if kind == ClassifierKind::Exact {
                        assert_eq!(class, exact);
                    }
                    if kind == ClassifierKind::Grown
                        && class == Coverage::Partial
                        && exact != Coverage::Partial
                    {
                        false_partials += 1;
                    }
                }
                pixels += 1;
            }
        }
    }
    (false_partials, pixels)
}

#[test]
fn classification_is_good_natured_on_random_triangles() {
    let mut rng = Lcg(42);
    let mut tris = Vec::new();
    for _ in 0..400 {
        // Mostly small triangles, with slivers and large ones mixed in.
        let scale = [0.3, 2.0, 6.0, 20.0][(rng.next() * 4.0) as usize];
        let (cx, cy) = (4.0 + rng.next() * 56.0, 4.0 + rng.next() * 56.0);
        let t = [0, 1, 2].map(|_| {
            [
                cx + (rng.next() - 0.5) * scale,
                cy + (rng.next() - 0.5) * scale,
                0.5,
            ]
        });
        tris.push(t);
    }
    let setup = pixel_scene(64, 64, &tris);
    assert!(setup.objects.len() > 350);
    let (false_partials, pixels) = check_good_natured(&setup);
    assert!(pixels > 10_000);
    assert!(
        false_partials > 0,
        "the grown triangle is known to over-include; the test must see it"
    );
}

/// `refined_box` keeps exactly the pixels (of a rectangle around each object) where the
/// refined classifier gets past its bounding-box test: outside it `refined` says `None`,
/// and inside it `refined` is the edge test alone.
#[test]
fn the_refined_box_is_where_refined_tests_the_edges() {
    let mut rng = Lcg(7);
    let tris: Vec<[[f64; 3]; 3]> = (0..300)
        .map(|_| {
            let scale = [0.2, 1.0, 4.0, 15.0][(rng.next() * 4.0) as usize];
            let (cx, cy) = (2.0 + rng.next() * 28.0, 2.0 + rng.next() * 28.0);
            [0, 1, 2].map(|_| {
                [
                    cx + (rng.next() - 0.5) * scale,
                    cy + (rng.next() - 0.5) * scale,
                    0.5,
                ]
            })
        })
        .collect();
    let setup = pixel_scene(32, 32, &tris);
    let (mut inside, mut trimmed) = (0, 0);
    for o in &setup.objects {
        let around = PixelRect {
            x0: o.pixels.x0 - 2,
            y0: o.pixels.y0 - 2,
            x1: o.pixels.x1 + 2,
            y1: o.pixels.y1 + 2,
        };
        let kept = refined_box(o, around);
        for j in around.y0..around.y1 {
            for i in around.x0..around.x1 {
                let d = distances_at(o, i, j);
                let class = refined(o, i, j, &d);
                if kept.contains(i, j) {
                    inside += 1;
                    assert_eq!(class, against_margins(&d, &o.reach), "({i}, {j})");
                } else {
                    trimmed += 1;
                    assert_eq!(class, Coverage::None, "({i}, {j})");
                }
            }
        }
    }
    assert!(inside > 1000 && trimmed > 1000, "{inside} {trimmed}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn classification_is_good_natured(coords in prop::array::uniform6(0.0f64..24.0)) {
        let t = [[coords[0], coords[1], 0.5], [coords[2], coords[3], 0.5], [coords[4], coords[5], 0.5]];
        let setup = pixel_scene(24, 24, &[t]);
        check_good_natured(&setup);
    }

    #[test]
    fn mask_is_the_point_in_triangle_test(coords in prop::array::uniform6(0.0f64..8.0)) {
        // Away from the edges (where the fill rule decides), the mask must agree with the
        // plain half-plane test at every subpixel centre.
        let t = [[coords[0], coords[1], 0.5], [coords[2], coords[3], 0.5], [coords[4], coords[5], 0.5]];
        let setup = pixel_scene(8, 8, &[t]);
        let Some(object) = setup.objects.first() else { return Ok(()) };
        let snap = |v: f64| (v * 256.0).round() / 256.0;
        let p: Vec<(f64, f64)> = t.iter().map(|v| (snap(v[0]), snap(v[1]))).collect();
        let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[1].1 - p[0].1) * (p[2].0 - p[0].0);
        for j in 0..8 {
            for i in 0..8 {
                let mask = object_mask(object, &distances_at(object, i, j));
                for b in 0..8 {
                    for a in 0..8 {
                        let (x, y) = (i as f64 + (a as f64 + 0.5) / 8.0, j as f64 + (b as f64 + 0.5) / 8.0);
                        // Signed distances from the edges, in pixels. The geometry
                        // processor snaps through the camera transform, so at a rounding
                        // tie a vertex may land one grid step from `snap`'s: only points
                        // farther than that from every edge are decided here.
                        let e: Vec<f64> = (0..3).map(|k| {
                            let (p0, p1) = (p[k], p[(k + 1) % 3]);
                            let length = (p1.0 - p0.0).hypot(p1.1 - p0.1).max(1e-12);
                            ((p1.0 - p0.0) * (y - p0.1) - (p1.1 - p0.1) * (x - p0.0)) * area.signum() / length
                        }).collect();
                        let margin = 1.5 / 256.0;
                        if e.iter().all(|&v| v > margin) {
                            prop_assert!(mask.contains(a, b));
                        } else if e.iter().any(|&v| v < -margin) {
                            prop_assert!(!mask.contains(a, b));
                        }
                    }
                }
            }
        }
    }
}
