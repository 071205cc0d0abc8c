//! The comparator's list rule and the renderer's determinism (§3.2, §4.3; DESIGN.md §2):
//! lists do not depend on insertion order, the tiled renderer agrees with an untiled
//! reference built pixel by pixel, and the frame buffer is bit-identical for any thread
//! count and any classifier.

use std::path::Path;

use proof::geometry::geometry_processor;
use proof::opp::comparator::{build_list, insert};
use proof::opp::{Coverage, Entry, ObjectId};
use proof::render::{frame_from_lists, pixel_list, Renderer};
use proof::scene::{parse_scene, ClassifierKind, FilterKind, Scene, ShadingPosition};
use proptest::prelude::*;

fn entry(id: u32, depth: f32, coverage: Coverage) -> Entry {
    Entry {
        object: ObjectId(id),
        coverage,
        depth,
        attr: [0.0; 3],
        distances: [0; 4],
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    #[test]
    fn list_rule_is_independent_of_insertion_order(
        items in prop::collection::vec((0u8..6, 0u8..3, any::<bool>()), 0..24),
        seed in any::<u64>(),
    ) {
        // Few distinct depths, so ties (broken by id) are common.
        let entries: Vec<Entry> = items
            .iter()
            .enumerate()
            .map(|(id, &(d, c, _))| entry(id as u32, d as f32 * 0.125, [Coverage::None, Coverage::Partial, Coverage::Full][c as usize]))
            .collect();
        let opaque: Vec<bool> = items.iter().map(|&(_, _, o)| o).collect();
        let is_opaque = |o: ObjectId| opaque[o.0 as usize];

        let mut reference = entries.clone();
        build_list(&mut reference, is_opaque);

        // Insert in a shuffled order, one comparator at a time.
        let mut order: Vec<usize> = (0..entries.len()).collect();
        let mut s = seed | 1;
        for k in (1..order.len()).rev() {
            s ^= s << 13; s ^= s >> 7; s ^= s << 17;
            order.swap(k, (s % (k as u64 + 1)) as usize);
        }
        let mut list = Vec::new();
        for &k in &order {
            insert(&mut list, entries[k], is_opaque);
        }
        prop_assert_eq!(&list, &reference);

        // The rule itself: sorted, no None, at most one cut at the end.
        prop_assert!(list.windows(2).all(|w| (w[0].depth, w[0].object) < (w[1].depth, w[1].object)));
        prop_assert!(list.iter().all(|e| e.coverage != Coverage::None));
        let cuts = list.iter().position(|e| e.coverage == Coverage::Full && is_opaque(e.object));
        if let Some(c) = cuts { prop_assert_eq!(c, list.len() - 1); }
    }
}

/// Scenes small enough to check every pixel against the reference.
fn scenes() -> Vec<(&'static str, Scene)> {
    let teapot = "[image]\nwidth = 64\nheight = 48\n[camera]\neye = [6.3, -13.0, 8.6]\ntarget = [0.45, 0.0, 1.4]\nup = [0.0, 0.0, 1.0]\nfov_y_deg = 30.0\n[[objects]]\nmesh = \"builtin:teapot\"\nsubdivisions = 3\nmaterial = { kd = [0.8, 0.5, 0.3], ks = 0.5, m = 30.0 }\n";
    let overlap = "[image]\nwidth = 40\nheight = 40\nbackground = [0.1, 0.2, 0.3]\n[camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"unlit\"\n[[objects]]\ntriangles = [[[2.0, 3.0, 0.2], [37.5, 10.25, 0.8], [9.0, 38.0, 0.5]], [[30.0, 2.0, 0.5], [35.0, 36.0, 0.5], [4.0, 20.0, 0.3]]]\nmaterial = { kd = [1.0, 0.5, 0.25] }\n[[objects]]\ntriangles = [[[0.0, 0.0, 0.4], [40.0, 0.0, 0.4], [0.0, 40.0, 0.6]]]\nmaterial = { kd = [0.2, 0.9, 0.4], opacity = 0.5 }\n[[objects]]\nlines = [[[3.0, 35.0, 0.1], [36.0, 4.0, 0.1]]]\nwidth_px = 2.5\nmaterial = { kd = [1.0, 1.0, 1.0] }\n";
    let spheres = "[image]\nwidth = 48\nheight = 48\n[camera]\neye = [0.0, 0.5, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[[objects]]\nmesh = \"builtin:sphere\"\nsubdivisions = 12\nmaterial = { kd = [0.3, 0.6, 0.9], ks = 0.4, m = 20.0 }\n[[objects]]\nmesh = \"builtin:cube\"\ntransform = { translate = [0.8, 0.2, 0.5], rotate_deg = [20.0, 30.0, 0.0], scale = 0.6 }\nmaterial = { kd = [0.9, 0.9, 0.2], opacity = 0.6 }\n[[lights]]\nkind = \"point\"\nposition = [3.0, 4.0, 5.0]\nintensity = [0.9, 0.9, 0.9]\n";
    [
        ("teapot", teapot),
        ("overlap", overlap),
        ("spheres", spheres),
    ]
    .into_iter()
    .map(|(name, text)| {
        (
            name,
            parse_scene(text, Path::new(name)).unwrap_or_else(|e| panic!("{e}")),
        )
    })
    .collect()
}

fn variants(scene: &Scene) -> Vec<Scene> {
    let mut out = Vec::new();
    for filter in FilterKind::ALL {
        for classifier in ClassifierKind::ALL {
            for intersection_aa in [false, true] {
                for position in [ShadingPosition::Centre, ShadingPosition::Centroid] {
                    let mut s = scene.clone();
                    s.filter = filter;
                    s.classifier = classifier;
                    s.intersection_aa = intersection_aa;
                    s.shading.position = position;
                    out.push(s);
                }
            }
        }
    }
    out
}

#[test]
fn tiled_renderer_equals_the_untiled_reference() {
    for (name, scene) in scenes() {
        for s in variants(&scene) {
            let setup = geometry_processor(&s);
            let lists: Vec<Vec<Entry>> = (0..s.image.height as i32)
                .flat_map(|j| (0..s.image.width as i32).map(move |i| (i, j)))
                .map(|(i, j)| pixel_list(&setup, i, j))
                .collect();
            let (reference, reference_stats) = frame_from_lists(&setup, &lists);
            let rendered = Renderer::new(2).render_setup(&setup);
            assert_eq!(
                rendered.frame.bits(),
                reference.bits(),
                "{name} {:?} {:?}",
                s.filter,
                s.classifier
            );
            assert_eq!(
                rendered.stats.list_length_histogram, reference_stats.list_length_histogram,
                "{name}"
            );
            assert_eq!(
                rendered.stats.entries_shaded, reference_stats.entries_shaded,
                "{name}"
            );
        }
    }
}

#[test]
fn frame_buffer_is_bit_identical_for_any_thread_count() {
    for (name, scene) in scenes() {
        let one = Renderer::new(1).render(&scene);
        for threads in [2, 3, 8] {
            let many = Renderer::new(threads).render(&scene);
            assert_eq!(
                one.frame.bits(),
                many.frame.bits(),
                "{name}, {threads} threads"
            );
            let (a, b) = (&one.stats, &many.stats);
            assert_eq!(
                (
                    &a.coverage,
                    &a.list_length_histogram,
                    a.entries_shaded,
                    a.entries_hidden
                ),
                (
                    &b.coverage,
                    &b.list_length_histogram,
                    b.entries_shaded,
                    b.entries_hidden
                ),
                "{name}"
            );
        }
    }
}

#[test]
fn classifier_changes_lists_but_not_the_frame() {
    for (name, scene) in scenes() {
        let frames: Vec<_> = ClassifierKind::ALL
            .iter()
            .map(|&c| {
                let mut s = scene.clone();
                s.classifier = c;
                Renderer::new(2).render(&s)
            })
            .collect();
        for f in &frames[1..] {
            assert_eq!(
                f.frame.bits(),
                frames[0].frame.bits(),
                "{name}: a good-natured classifier never changes the image"
            );
        }
        // Exact ≤ refined ≤ grown in list length.
        let entries: Vec<u64> = frames.iter().map(|f| f.stats.list_entries).collect();
        assert!(
            entries[2] <= entries[1] && entries[1] <= entries[0],
            "{name}: list entries grown/refined/exact = {entries:?}"
        );
    }
}

#[test]
fn opp_lists_are_the_paper_lists() {
    for (name, scene) in scenes() {
        let setup = geometry_processor(&scene);
        let lists = proof::render::opp_lists(&setup);
        let w = scene.image.width as i32;
        for (p, list) in lists.iter().enumerate() {
            let (i, j) = (p as i32 % w, p as i32 / w);
            assert_eq!(list, &pixel_list(&setup, i, j), "{name}: pixel ({i}, {j})");
        }
    }
}
