//! The simulator's timing and statistics: counts balance, deeper FIFOs are never slower,
//! the remedies for more objects than OPs cost what they should, the shading and filter
//! stages keep up with the processors they say they need.

use proof::geometry::{geometry_processor, FrameSetup};
use proof_sim::assign::rows;
use proof_sim::image_space::{self, ImageSpaceConfig};
use proof_sim::sweep::{opp_run, teapot_scene};
use proof_sim::{plan, simulate, ChainOrder, OppConfig, Remedy, SimConfig};

fn teapot(subdivisions: u32, size: u32) -> FrameSetup {
    let mut s = teapot_scene(subdivisions).unwrap();
    s.image.width = size;
    s.image.height = size;
    geometry_processor(&s)
}

fn opp(ops: Option<u32>, remedy: Remedy, depth: u32, order: ChainOrder) -> OppConfig {
    OppConfig {
        ops,
        remedy,
        fifo_depth: depth,
        order,
        ..OppConfig::default()
    }
}

#[test]
fn statistics_balance() {
    let setup = teapot(4, 96);
    for (ops, remedy) in [
        (None, Remedy::Feedback),
        (Some(300), Remedy::Feedback),
        (Some(100), Remedy::Reuse),
    ] {
        for depth in [0, 1, 3] {
            let cfg = SimConfig {
                opp: opp(ops, remedy, depth, ChainOrder::Geometry),
                ..SimConfig::default()
            };
            let sim = simulate(&setup, &cfg, plan(&setup, &cfg), &mut |_| {});
            let s = sim.stats(&setup);
            let what = format!("{ops:?} {} depth {depth}", remedy.name());
            // Entries in = entries out + discarded.
            assert_eq!(
                s.get("opp.entries_produced"),
                s.get("opp.entries_out")
                    + s.get("opp.entries_dropped")
                    + s.get("opp.entries_discarded"),
                "{what}"
            );
            assert_eq!(
                s.get("opp.entries_produced"),
                s.get("opp.entries_inserted") + s.get("opp.entries_discarded"),
                "{what}"
            );
            // Per pass: words out = words in + jams − holes; entries likewise.
            let r = &sim.opp;
            let jams = r.total(|o| o.jams);
            let holes = r.total(|o| o.holes);
            let words_in: u64 = r.passes.iter().map(|p| p.words_in).sum();
            let words_out: u64 = r.passes.iter().map(|p| p.words_out).sum();
            assert_eq!(words_out + holes, words_in + jams, "{what}");
            for p in &r.passes {
                assert!(p.balanced, "{what}: per-OP cycle balance fails: {p:?}");
                assert_eq!(
                    p.cycles,
                    r.assignment.ops as u64 + p.words_out + p.bubbles_out
                );
            }
            // Per OP: cycles = busy + stalled + idle.
            let pass_cycles: u64 = r.passes.iter().map(|p| p.cycles).sum();
            for (k, o) in r.ops.iter().enumerate() {
                assert_eq!(o.busy + o.stalled + o.idle, pass_cycles, "{what}: OP {k}");
            }
            assert_eq!(
                s.get("opp.op.busy_cycles")
                    + s.get("opp.op.stall_cycles")
                    + s.get("opp.op.idle_cycles"),
                s.get("opp.op.cycles")
            );
            // Holes are filled or reach the output.
            let list_hist: u64 = s.histogram_of("opp.list_length").iter().sum();
            assert_eq!(list_hist, 96 * 96);
            assert!(s.get("opp.cycles") >= s.get("opp.pixels") + s.get("opp.entries_out"));
        }
    }
}

#[test]
fn a_pass_is_its_fill_latency_words_and_bubbles() {
    let setup = teapot(2, 48);
    let r = opp_run(
        &setup,
        &opp(None, Remedy::Feedback, 1, ChainOrder::Geometry),
    );
    let p = &r.passes[0];
    assert_eq!(p.words_in, 48 * 48);
    assert_eq!(
        p.cycles,
        setup.objects.len() as u64 + p.words_out + p.bubbles_out
    );
    assert_eq!(p.words_out, 48 * 48 + r.entries_out());
}

#[test]
fn deeper_fifos_are_never_slower() {
    for setup in [teapot(3, 64), teapot(8, 80)] {
        for order in ChainOrder::ALL {
            let mut last = u64::MAX;
            for depth in [0, 1, 2, 4, 8] {
                let r = opp_run(&setup, &opp(None, Remedy::Feedback, depth, order));
                assert!(
                    r.cycles <= last,
                    "{}: depth {depth} took {} cycles, more than {last}",
                    order.name(),
                    r.cycles
                );
                last = r.cycles;
            }
        }
    }
}

#[test]
fn feedback_takes_a_pass_per_batch_of_objects() {
    let setup = teapot(3, 64);
    let objects = setup.objects.len() as u32;
    let one = opp_run(
        &setup,
        &opp(None, Remedy::Feedback, 1, ChainOrder::Geometry),
    );
    let n = objects / 3 + 1;
    let fed = opp_run(
        &setup,
        &opp(Some(n), Remedy::Feedback, 1, ChainOrder::Geometry),
    );
    assert_eq!(fed.assignment.passes, 3);
    assert_eq!(fed.passes.len(), 3);
    assert_eq!(fed.lists, one.lists);
    // Each pass streams the whole frame: at least a frame's headers each time.
    assert!(fed.cycles >= 3 * 64 * 64 + one.entries_out());
    assert!(
        fed.cycles > 2 * one.cycles,
        "{} vs {}",
        fed.cycles,
        one.cycles
    );
}

#[test]
fn reuse_puts_only_objects_with_disjoint_rows_on_one_op() {
    let setup = teapot(6, 96);
    let r = opp_run(
        &setup,
        &opp(Some(4096), Remedy::Reuse, 1, ChainOrder::Geometry),
    );
    let a = &r.assignment;
    assert_eq!(a.passes, 1);
    assert!(a.reuse_factor() > 1.5, "reuse factor {}", a.reuse_factor());
    let mut by_op: Vec<(u32, u32, i32, i32)> = (0..setup.objects.len())
        .map(|o| {
            let (y0, y1) = rows(&setup, o);
            (a.placement[o].pass, a.placement[o].op, y0, y1)
        })
        .collect();
    by_op.sort_unstable();
    for w in by_op.windows(2) {
        if (w[0].0, w[0].1) == (w[1].0, w[1].1) {
            assert!(w[0].3 <= w[1].2, "overlapping rows on one OP: {w:?}");
        }
    }
    // The fewest OPs possible: the most objects sharing one row.
    let most = (0..96)
        .map(|j| by_op.iter().filter(|o| o.2 <= j && j < o.3).count())
        .max()
        .unwrap();
    assert_eq!(a.ops_needed as usize, most);
    // Too few OPs: reuse needs fewer passes than feedback.
    let n = a.ops_needed / 2 + 1;
    let reuse = opp_run(
        &setup,
        &opp(Some(n), Remedy::Reuse, 1, ChainOrder::Geometry),
    );
    let fed = opp_run(
        &setup,
        &opp(Some(n), Remedy::Feedback, 1, ChainOrder::Geometry),
    );
    assert_eq!(reuse.assignment.passes, 2);
    assert!(reuse.assignment.passes < fed.assignment.passes);
    assert!(reuse.cycles < fed.cycles);
    assert_eq!(reuse.lists, fed.lists);
}

#[test]
fn a_slow_load_bus_stalls_the_reuse_pass() {
    let setup = teapot(6, 64);
    let fast = opp_run(
        &setup,
        &OppConfig {
            load_cycles: 1,
            ..opp(Some(2048), Remedy::Reuse, 1, ChainOrder::Geometry)
        },
    );
    let slow = opp_run(
        &setup,
        &OppConfig {
            load_cycles: 400,
            ..opp(Some(2048), Remedy::Reuse, 1, ChainOrder::Geometry)
        },
    );
    assert_eq!(fast.passes[0].input_gaps, 0);
    assert!(slow.passes[0].input_gaps > 0);
    assert!(slow.cycles > fast.cycles);
}

#[test]
fn the_shading_and_filter_stages_keep_up_with_what_they_need() {
    let setup = teapot(4, 96);
    let cfg = SimConfig::default();
    let sim = simulate(&setup, &cfg, plan(&setup, &cfg), &mut |_| {});
    let p = sim.shading_needed;
    assert_eq!(sim.shading.pipelines, p);
    // Fewer pipelines fall behind the OPP by more than the allowance; more never hurt.
    let input = proof_sim::shading::ShadingInput::new(&setup, &sim.opp.lists, &sim.opp.exit_slot);
    let mut last = u64::MAX;
    for pipes in [1, 2, 4, 8, 16, 32, 64] {
        let r = proof_sim::shading::run(&input, &cfg.shading, pipes);
        assert!(r.cycles <= last, "{pipes} pipelines slower than fewer");
        last = r.cycles;
        assert_eq!(r.shaded, input.shaded_entries());
    }
    if p > 1 {
        let fewer = proof_sim::shading::run(&input, &cfg.shading, p - 1);
        assert!(fewer.cycles > sim.shading.cycles);
    }
    // A fully pipelined processor needs a single pipeline: the OPP emits < 1 entry a slot.
    let pipelined = proof_sim::ShadingConfig {
        initiation_interval: 1,
        ..cfg.shading.clone()
    };
    assert_eq!(
        proof_sim::shading::pipelines_needed(&input, &pipelined, sim.opp.cycles),
        1
    );
    assert!(sim.filter.cycles >= sim.shading.cycles);
    assert!(sim.filter_needed >= 1);
    let s = sim.stats(&setup);
    assert!(s.value("shading.utilisation") <= 1.0);
    assert!(s.value("filter.utilisation") <= 1.0);
}

#[test]
fn image_space_time_grows_with_objects_and_object_space_with_pixels() {
    let cfg = ImageSpaceConfig::default();
    let (small, big) = (teapot(2, 128), teapot(8, 128));
    let (a, b) = (image_space::run(&small, &cfg), image_space::run(&big, &cfg));
    assert!(b.cycles > 3 * a.cycles, "{} vs {}", b.cycles, a.cycles);
    let (lo, hi) = (teapot(4, 64), teapot(4, 256));
    let o = OppConfig::default();
    // Beyond the fill latency (one slot per OP), the OPP's time is per pixel and per entry:
    // 16 times the pixels, more than 8 times the cycles (lists get shorter per pixel as the
    // triangles get bigger in pixels).
    let beyond_fill = |s: &FrameSetup| opp_run(s, &o).cycles - s.objects.len() as u64;
    let (h, l) = (beyond_fill(&hi), beyond_fill(&lo));
    assert!(h > 8 * l, "{h} vs {l}");
}
