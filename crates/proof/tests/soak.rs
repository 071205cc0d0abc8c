//! Soak: the same small scene rendered 10 000 times in one process must not grow its
//! memory (hardening, docs/hardening-geometry.md).
//!
//! One test in its own file, so nothing else runs in this process while it reads its own
//! resident set size (`VmRSS` in `/proc/self/status`; on systems without `/proc` it says so
//! and checks only that every frame is the same). The warm-up lets the allocator, the thread
//! pool and the renderer's per-thread scratch reach their steady size first.

use std::path::Path;
use std::time::Instant;

use proof::render::Renderer;
use proof::scene::parse_scene;

const RENDERS: usize = 10_000;
const WARM_UP: usize = 200;
/// Growth allowed between the end of the warm-up and the last render.
const SLACK_KIB: u64 = 2 * 1024;

/// The resident set size in KiB, if the system reports it.
fn vm_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn ten_thousand_renders_do_not_grow_memory() {
    let text = "[image]\nwidth = 24\nheight = 24\n\
                [camera]\neye = [0.0, 2.0, 7.0]\ntarget = [0.0, 1.2, 0.0]\nfov_y_deg = 35.0\n\
                [shading]\nmodel = \"phong\"\n[filter]\nkind = \"tent\"\n\
                [[lights]]\nkind = \"directional\"\nto_light = [1.0, 1.0, 1.0]\nintensity = [0.8, 0.8, 0.8]\n\
                [[objects]]\nmesh = \"builtin:teapot\"\nsubdivisions = 2\n\
                material = { kd = [0.8, 0.5, 0.3], ks = 0.5, m = 30.0 }\n\
                [[objects]]\nmesh = \"builtin:plane\"\ntransform = { scale = 4.0 }\n\
                material = { kd = [0.3, 0.6, 0.3], opacity = 0.5 }\n";
    let scene = parse_scene(text, Path::new("soak.toml")).expect("valid soak scene");
    let renderer = Renderer::new(2);
    let first = renderer.render(&scene);
    assert!(
        first.stats.geometry.objects > 100,
        "the scene must have work in it: {:?}",
        first.stats.geometry
    );
    let reference = first.frame.bits();

    let start = Instant::now();
    let mut warm = None;
    for k in 1..RENDERS {
        let rendered = renderer.render(&scene);
        // Every frame is the same frame: nothing accumulates into the output either.
        assert!(
            rendered.frame.bits() == reference,
            "render {k} differs from the first"
        );
        if k == WARM_UP {
            warm = vm_rss_kib();
        }
        if k % 2000 == 0 {
            eprintln!("soak: after {k} renders: VmRSS {:?} KiB", vm_rss_kib());
        }
    }
    let elapsed = start.elapsed();
    let end = vm_rss_kib();
    eprintln!(
        "soak: {RENDERS} renders of {} objects at 24x24 in {:.1} s ({:.2} ms each); \
         VmRSS after {WARM_UP}: {warm:?} KiB, after {RENDERS}: {end:?} KiB",
        first.stats.geometry.objects,
        elapsed.as_secs_f64(),
        elapsed.as_secs_f64() * 1e3 / (RENDERS - 1) as f64,
    );
    match (warm, end) {
        (Some(warm), Some(end)) => assert!(
            end <= warm + SLACK_KIB,
            "VmRSS grew from {warm} KiB to {end} KiB over {} renders",
            RENDERS - WARM_UP
        ),
        _ => eprintln!("soak: no /proc/self/status here: memory not checked"),
    }
}
