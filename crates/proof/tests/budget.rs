//! The memory budget (`render::budget`): within it the frame is exact; beyond it each list
//! keeps its closest entries — exactly "the list rule, then the closest `cap`" under the
//! paper's rule — the tiles are binned in several passes, the frame is still the same for
//! every thread count, and what was dropped is counted.

mod common;

use std::path::Path;

use common::Lcg;
use proof::geometry::geometry_processor;
use proof::render::{frame_from_lists, pixel_list, pixel_list_capped, Renderer};
use proof::scene::{parse_scene, Scene};
use proptest::prelude::*;

/// `layers` big overlapping triangles in pixel coordinates, a third of them opaque, at
/// random depths (some equal, so ties by id matter).
fn deep_scene(layers: usize, size: u32, seed: u64, intersection_aa: bool) -> Scene {
    let mut rng = Lcg(seed);
    let s = size as f64;
    let mut text = format!(
        "[image]\nwidth = {size}\nheight = {size}\nbackground = [0.1, 0.2, 0.3]\n\
         [camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n\
         [filter]\nkind = \"tent\"\nintersection_aa = {intersection_aa}\n"
    );
    for k in 0..layers {
        let mut corner = || {
            let z = (rng.next() * 8.0).floor() / 8.0 + rng.next() * 0.01;
            format!(
                "[{:.3}, {:.3}, {:.4}]",
                rng.next() * 1.6 * s - 0.3 * s,
                rng.next() * 1.6 * s - 0.3 * s,
                0.05 + 0.9 * z
            )
        };
        let tri = format!("[{}, {}, {}]", corner(), corner(), corner());
        let opacity = if k % 3 == 0 { 1.0 } else { 0.3 };
        let kd = [rng.next(), rng.next(), rng.next()];
        text += &format!(
            "[[objects]]\ntriangles = [{tri}]\nmaterial = {{ kd = [{:.3}, {:.3}, {:.3}], opacity = {opacity} }}\n",
            kd[0], kd[1], kd[2]
        );
    }
    parse_scene(&text, Path::new("deep.toml")).unwrap_or_else(|e| panic!("{e}"))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Under the paper's rule, the capped list of every pixel is the exact list cut to its
    /// first `cap` entries, however often it was cut while it was gathered.
    #[test]
    fn a_capped_list_is_the_exact_list_cut_short(seed in any::<u64>(), cap in 0usize..6) {
        let setup = geometry_processor(&deep_scene(40, 12, seed, false));
        for j in 0..12 {
            for i in 0..12 {
                let exact = pixel_list(&setup, i, j);
                let (capped, dropped) = pixel_list_capped(&setup, i, j, cap);
                prop_assert_eq!(&capped[..], &exact[..exact.len().min(cap)], "pixel ({}, {})", i, j);
                prop_assert!(dropped >= exact.len().saturating_sub(cap) as u64);
                // Entries dropped early may be ones the list rule would have cut later, so
                // a count above zero does not mean the pixel changed; a list longer than
                // the cap always has some.
                prop_assert!(exact.len() <= cap || dropped > 0);
            }
        }
    }
}

/// The renderer under a budget that forces a small cap and several binning passes makes
/// the frame the capped lists make, for any thread count, and counts what it dropped.
fn check_capped_frame(intersection_aa: bool) {
    let scene = deep_scene(300, 72, 7, intersection_aa);
    let setup = geometry_processor(&scene);
    // Far below what 300 layers need: the minimum cap, and bins split over passes.
    let budget = 64 << 10;
    let rendered = Renderer::new(2)
        .with_memory_budget(budget)
        .render_setup(&setup);
    let b = &rendered.stats.budget;
    assert_eq!(b.list_cap, proof::render::budget::MIN_LIST_CAP);
    assert!(b.passes > 1, "{b:?}");
    assert!(b.entries_dropped > 0 && b.pixels_truncated > 0, "{b:?}");

    let mut dropped = 0;
    let mut truncated = 0;
    let lists: Vec<_> = (0..72)
        .flat_map(|j| (0..72).map(move |i| (i, j)))
        .map(|(i, j)| {
            let (list, d) = pixel_list_capped(&setup, i, j, b.list_cap);
            dropped += d;
            truncated += u64::from(d > 0);
            list
        })
        .collect();
    let (reference, _) = frame_from_lists(&setup, &lists);
    assert!(
        rendered.frame == reference,
        "the capped frame differs from its lists' frame"
    );
    assert_eq!(
        (b.entries_dropped, b.pixels_truncated),
        (dropped, truncated)
    );

    for threads in [1, 3] {
        let again = Renderer::new(threads)
            .with_memory_budget(budget)
            .render_setup(&setup);
        assert!(again.frame == rendered.frame, "{threads} threads");
        assert_eq!(again.stats.budget, rendered.stats.budget);
    }
}

#[test]
fn over_budget_lists_keep_their_closest_entries() {
    check_capped_frame(false);
}

#[test]
fn over_budget_lists_with_intersection_antialiasing_are_deterministic() {
    check_capped_frame(true);
}

/// Within the budget nothing is dropped and the frame is the exact one; the budget only
/// changes how much memory the renderer may take, not the picture.
#[test]
fn within_the_budget_the_frame_is_exact() {
    let scene = deep_scene(150, 48, 3, false);
    let setup = geometry_processor(&scene);
    let lists: Vec<_> = (0..48)
        .flat_map(|j| (0..48).map(move |i| (i, j)))
        .map(|(i, j)| pixel_list(&setup, i, j))
        .collect();
    let longest = lists.iter().map(Vec::len).max().unwrap();
    assert!(longest > 16, "the scene should be deep ({longest})");
    let (exact, _) = frame_from_lists(&setup, &lists);
    for budget_mib in [64, 1024] {
        let rendered = Renderer::new(2)
            .with_memory_budget(budget_mib << 20)
            .render_setup(&setup);
        assert!(rendered.stats.budget.list_cap >= longest);
        assert_eq!(rendered.stats.budget.entries_dropped, 0);
        assert!(rendered.frame == exact, "budget {budget_mib} MiB");
    }
}

/// A scene whose meshes and set-up alone exceed the budget is refused before any work.
#[test]
fn a_scene_too_big_for_the_budget_is_refused() {
    let scene = deep_scene(50, 16, 1, false);
    let renderer = Renderer::new(1).with_memory_budget(1 << 10);
    let need = renderer.check_budget(&scene).unwrap_err();
    assert!(need > 1 << 10);
    assert!(Renderer::new(1).check_budget(&scene).is_ok());
}
