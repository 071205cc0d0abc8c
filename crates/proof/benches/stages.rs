//! Criterion benchmarks: one group per stage, plus a whole frame, on the fine teapot
//! (subdivisions 16) at 512×512 with the tent filter — the scene of the llvmpipe comparison.
//! See `benches/README.md` for the command and the figures.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use proof::filter::{shown_background, visible_entries, Fragment, Resolver, TentGrid};
use proof::geometry::geometry_processor;
use proof::render::{opp_candidate_lists, opp_scan, Renderer};
use proof::scene::{builtin, default_scene, Scene};
use proof::shade::{shade_pixels, shade_visible};

fn fine_teapot() -> Scene {
    let mut scene = default_scene();
    scene.models[0].mesh = builtin::builtin_mesh("teapot", Some(16)).expect("built-in teapot");
    scene
}

fn stages(c: &mut Criterion) {
    let scene = fine_teapot();
    let setup = geometry_processor(&scene);
    // The lists as the renderer's visibility pass meets them (keys, each entry emitted from
    // its object as the pass walks it).
    let lists = opp_candidate_lists(&setup);
    let w = setup.width as i32;
    // The filter stage's visibility pass and the shading stage's inputs, computed once.
    let mut visible: Vec<Vec<_>> = Vec::with_capacity(lists.len());
    for (p, list) in lists.iter().enumerate() {
        let mut v = Vec::new();
        visible_entries(&setup, list, p as i32 % w, p as i32 / w, &mut v);
        visible.push(v);
    }
    let colours: Vec<Vec<_>> = visible
        .iter()
        .enumerate()
        .map(|(p, v)| {
            v.iter()
                .map(|(e, m)| shade_visible(&setup, e, *m, p as i32 % w, p as i32 / w))
                .collect()
        })
        .collect();

    c.bench_function("geometry_processor", |b| {
        b.iter(|| geometry_processor(black_box(&scene)))
    });
    // As a frame runs it: the tiles' bins and scans, the lists left in the threads' buffers.
    c.bench_function("object_processor_pipeline", |b| {
        b.iter(|| opp_scan(black_box(&setup)))
    });
    // The shading stage as the renderer runs it: every visible entry, in batches.
    let flat: Vec<_> = visible.iter().flatten().copied().collect();
    let mut start = vec![0];
    start.extend(visible.iter().scan(0, |n, v| {
        *n += v.len();
        Some(*n)
    }));
    c.bench_function("shading_stage", |b| {
        let mut colours = Vec::new();
        b.iter(|| {
            shade_pixels(
                &setup,
                setup.screen(),
                black_box(&flat),
                &start,
                &mut colours,
            );
            colours.len()
        })
    });
    c.bench_function("filter_stage_visibility", |b| {
        b.iter(|| {
            let mut out = Vec::new();
            let mut n = 0;
            for (p, list) in lists.iter().enumerate() {
                out.clear();
                n += visible_entries(
                    &setup,
                    black_box(list),
                    p as i32 % w,
                    p as i32 / w,
                    &mut out,
                );
            }
            n
        })
    });
    c.bench_function("filter_stage_resolve_box", |b| {
        let mut resolver = Resolver::new();
        b.iter(|| {
            let mut sum = 0.0f32;
            for (p, (v, c)) in visible.iter().zip(&colours).enumerate() {
                let fragments = resolver.resolve(&setup, p as i32 % w, p as i32 / w, v, c);
                sum += proof::filter::box_filter(fragments).x;
            }
            sum
        })
    });
    // The tent filter over the whole frame as one rectangle (the renderer's tiles push and
    // gather the same cells): every pixel's fragments, resolved once outside the loop, into
    // the grid, then every row gathered. The result is the renderer's frame, bit for bit.
    let fragments: Vec<Vec<Fragment>> = {
        let mut resolver = Resolver::new();
        visible
            .iter()
            .zip(&colours)
            .enumerate()
            .map(|(p, (v, c))| {
                resolver
                    .resolve(&setup, p as i32 % w, p as i32 / w, v, c)
                    .to_vec()
            })
            .collect()
    };
    let tent_frame = |grid: &mut TentGrid, frame: &mut [glam::Vec3]| {
        grid.reset(setup.screen(), shown_background(&setup));
        fragments.iter().for_each(|f| grid.push(f));
        for (j, row) in frame.chunks_exact_mut(w as usize).enumerate() {
            grid.gather_row(j as i32, 0, w, row);
        }
    };
    let renderer = Renderer::new(0);
    let (mut grid, mut filtered) = (TentGrid::default(), vec![glam::Vec3::ZERO; fragments.len()]);
    tent_frame(&mut grid, &mut filtered);
    let bits = |pixels: &[glam::Vec3]| -> Vec<[u32; 3]> {
        pixels
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect()
    };
    assert!(
        bits(&filtered) == bits(&renderer.render(&scene).frame.pixels),
        "the tent group filters the renderer's frame, bit for bit"
    );
    c.bench_function("filter_stage_tent", |b| {
        b.iter(|| {
            tent_frame(&mut grid, &mut filtered);
            black_box(&filtered);
        })
    });
    // As `proof bench` and the viewer draw frames: each into the last one's buffer.
    c.bench_function("frame", |b| {
        b.iter(|| {
            let rendered = renderer.render(black_box(&scene));
            renderer.recycle(black_box(rendered).frame);
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = stages
}
criterion_main!(benches);
