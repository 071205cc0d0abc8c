//! The simulation report: every unit's named statistics (gem5 style), from the counts the
//! unit models keep.
//!
//! In: a [`Simulation`] and its [`FrameSetup`]. Out: a [`StatGroup`] with groups `machine`,
//! `opp`, `shading`, `filter`; ratios are formulas over the counters, so a reader can check
//! them. What `proof simulate --report FILE.json` writes.

use proof::geometry::FrameSetup;

use crate::config::OppConfig;
use crate::opp::OppRun;
use crate::stats::{Formula, StatGroup};
use crate::Simulation;

/// Chain segments the stall histogram groups OPs into.
const STALL_SEGMENTS: usize = 16;

pub fn stats(sim: &Simulation, setup: &FrameSetup) -> StatGroup {
    let mut all = StatGroup::new();
    all.merge("machine", machine(sim));
    all.merge("opp", opp(&sim.opp, setup, &sim.config.opp));
    all.merge("shading", shading(sim));
    all.merge("filter", filter(sim));
    all
}

fn machine(sim: &Simulation) -> StatGroup {
    let c = &sim.config;
    let mut g = StatGroup::new();
    g.real("clock_hz", c.clock_hz(), "Hz", "clock of every unit");
    g.real(
        "target_fps",
        c.target_fps,
        "frame/s",
        "frame rate the processor counts are for",
    );
    g.scalar(
        "cycles",
        sim.cycles,
        "cycle",
        "slots until the last pixel is written to the frame buffer",
    );
    g.ratio(
        "fps",
        "clock_hz",
        "cycles",
        "frame/s",
        "frames per second at the clock",
    );
    g.formula(
        "clock_for_target_mhz",
        Formula::Product(1e-6, "cycles".into(), "target_fps".into()),
        "MHz",
        "clock at which the whole machine makes the target frame rate",
    );
    g
}

fn opp(run: &OppRun, setup: &FrameSetup, cfg: &OppConfig) -> StatGroup {
    let depth = cfg.fifo_depth;
    let a = &run.assignment;
    let mut g = StatGroup::new();
    let pixels = setup.width as u64 * setup.height as u64;
    let pass_cycles: u64 = run.passes.iter().map(|p| p.cycles).sum();
    let sum = |f: fn(&crate::opp::PassCounts) -> u64| run.passes.iter().map(f).sum::<u64>();
    g.scalar(
        "objects",
        a.objects() as u64,
        "object",
        "objects (primitives) in the frame",
    );
    g.scalar("ops", a.ops as u64, "OP", "object processors in the chain");
    g.scalar(
        "ops_needed",
        a.ops_needed as u64,
        "OP",
        "OPs one pass would need",
    );
    g.scalar(
        "passes",
        a.passes as u64,
        "pass",
        "passes over the frame (feedback, §4.2)",
    );
    g.ratio(
        "reuse_factor",
        "objects",
        "ops_needed",
        "object/OP",
        "objects per OP in a pass",
    );
    g.scalar("pixels", pixels, "pixel", "pixels pushed per pass");
    g.scalar(
        "cycles",
        run.cycles,
        "cycle",
        "slots for the frame: passes and load stalls",
    );
    g.scalar("pass_cycles", pass_cycles, "cycle", "slots the passes took");
    g.scalar(
        "load_stall_cycles",
        sum(|p| p.load_stall),
        "cycle",
        "slots passes waited for the load bus",
    );
    g.scalar(
        "load_bus_cycles",
        sum(|p| p.load_cycles),
        "cycle",
        "load bus slots before passes",
    );
    g.scalar(
        "fill_cycles",
        (a.ops * a.passes * cfg.op_latency) as u64,
        "cycle",
        "fill latency over all passes (op_latency per OP)",
    );
    g.scalar(
        "words_in",
        sum(|p| p.words_in),
        "word",
        "headers and entries into the chain",
    );
    g.scalar(
        "words_out",
        sum(|p| p.words_out),
        "word",
        "headers and entries out of the chain",
    );
    g.scalar(
        "bubbles_out",
        sum(|p| p.bubbles_out),
        "cycle",
        "idle output slots: holes nothing filled",
    );
    g.scalar(
        "bubbles_filled",
        sum(|p| p.bubbles_filled),
        "cycle",
        "holes filled from FIFO backlog",
    );
    g.scalar(
        "input_stall_cycles",
        sum(|p| p.input_stalls),
        "cycle",
        "slots the input waited: every FIFO upstream of a jam full",
    );
    g.scalar(
        "input_gap_cycles",
        sum(|p| p.input_gaps),
        "cycle",
        "slots the input idled waiting for the load bus (reuse)",
    );
    g.scalar(
        "max_backlog",
        run.passes.iter().map(|p| p.max_backlog).max().unwrap_or(0),
        "word",
        "most words held in FIFOs at once",
    );
    g.ratio(
        "output_utilisation",
        "words_out",
        "pass_cycles",
        "ratio",
        "share of output slots carrying a word",
    );
    g.ratio(
        "pixels_per_cycle",
        "pixels",
        "cycles",
        "pixel/cycle",
        "pixel rate of the OPP",
    );
    entries(&mut g, run);
    ops(&mut g, run, pixels);
    g.histogram(
        "fifo_occupancy",
        run.fifo_occupancy.clone(),
        "sample",
        format!("FIFO words (0..={depth}), sampled per OP as each pixel enters"),
    );
    g.histogram(
        "list_length",
        run.list_lengths.clone(),
        "pixel",
        "entries per list leaving the OPP",
    );
    g.histogram(
        "stations",
        run.stations.clone(),
        "pixel",
        "OPs emitting an entry per pixel and pass",
    );
    g.histogram(
        "stalls_by_position",
        stall_segments(run),
        "cycle",
        format!("stall slots by chain position, in {STALL_SEGMENTS} equal segments from the input"),
    );
    g
}

fn entries(g: &mut StatGroup, run: &OppRun) {
    let total = |f: fn(&crate::opp::OpCounts) -> u64| run.total(f);
    g.scalar(
        "entries_produced",
        total(|o| o.produced),
        "entry",
        "entries the primitive processors emitted",
    );
    g.scalar(
        "entries_inserted",
        total(|o| o.inserted),
        "entry",
        "entries the comparators put into lists",
    );
    g.scalar(
        "entries_discarded",
        total(|o| o.discarded),
        "entry",
        "own entries discarded behind an opaque Full entry",
    );
    g.scalar(
        "entries_dropped",
        total(|o| o.dropped),
        "entry",
        "list-tail entries discarded by a cutting entry",
    );
    g.scalar(
        "entries_out",
        run.entries_out(),
        "entry",
        "entries in the lists leaving the OPP",
    );
    let carried: u64 = run.passes.iter().skip(1).map(|p| p.entries_in).sum();
    g.scalar(
        "entries_fed_back",
        carried,
        "entry",
        "entries carried from one pass to the next",
    );
    g.scalar(
        "jams",
        total(|o| o.jams),
        "event",
        "insertions that lengthened a list (§4.3)",
    );
    g.scalar(
        "holes",
        total(|o| o.holes),
        "slot",
        "slots freed by discarded list tails (§4.3)",
    );
    g.ratio(
        "mean_list_length",
        "entries_out",
        "pixels",
        "entry/pixel",
        "entries per pixel leaving the OPP",
    );
}

fn ops(g: &mut StatGroup, run: &OppRun, pixels: u64) {
    let total = |f: fn(&crate::opp::OpCounts) -> u64| run.total(f);
    let op_cycles: u64 = run.passes.iter().map(|p| p.cycles).sum::<u64>() * run.ops.len() as u64;
    g.scalar(
        "op.cycles",
        op_cycles,
        "cycle",
        "OP slots over all passes (OPs × pass cycles)",
    );
    g.scalar(
        "op.busy_cycles",
        total(|o| o.busy),
        "cycle",
        "OP slots sending a word",
    );
    g.scalar(
        "op.stall_cycles",
        total(|o| o.stalled),
        "cycle",
        "OP slots blocked by a full FIFO downstream",
    );
    g.scalar(
        "op.idle_cycles",
        total(|o| o.idle),
        "cycle",
        "OP slots with nothing to send (fill, bubbles, drain)",
    );
    g.ratio(
        "op.busy_ratio",
        "op.busy_cycles",
        "op.cycles",
        "ratio",
        "busy share of OP slots",
    );
    g.ratio(
        "op.stall_ratio",
        "op.stall_cycles",
        "op.cycles",
        "ratio",
        "stalled share of OP slots",
    );
    let slots = pixels * run.ops.len() as u64 * run.passes.len() as u64;
    g.scalar("op.pixel_slots", slots, "pixel", "pixels × OPs × passes");
    g.scalar(
        "op.active",
        total(|o| o.produced),
        "pixel",
        "pixels at which an OP's object emitted an entry",
    );
    g.ratio(
        "op.utilisation",
        "op.active",
        "op.pixel_slots",
        "ratio",
        "share of (OP, pixel) pairs in which the primitive processor contributes",
    );
    let mut deciles = vec![0u64; 11];
    for o in &run.ops {
        let u = o.produced as f64 / (pixels * run.passes.len() as u64).max(1) as f64;
        deciles[((u * 10.0).floor() as usize).min(10)] += 1;
    }
    g.histogram(
        "op.utilisation_deciles",
        deciles,
        "OP",
        "OPs by utilisation, in tenths (bucket 10 = 100 %)",
    );
}

fn stall_segments(run: &OppRun) -> Vec<u64> {
    let n = run.ops.len().max(1);
    let mut out = vec![0u64; STALL_SEGMENTS.min(n)];
    let segments = out.len();
    for (k, o) in run.ops.iter().enumerate() {
        out[k * segments / n] += o.stalled;
    }
    out
}

fn shading(sim: &Simulation) -> StatGroup {
    let s = &sim.shading;
    let c = &sim.config.shading;
    let mut g = StatGroup::new();
    g.scalar(
        "pipelines",
        s.pipelines as u64,
        "pipeline",
        "parallel pipelines",
    );
    g.scalar(
        "stages",
        s.stages as u64,
        "processor",
        "light-source processors per pipeline (1 + 2·lights)",
    );
    g.scalar(
        "processors",
        (s.pipelines * s.stages) as u64,
        "processor",
        "light-source processors",
    );
    g.scalar(
        "latency",
        c.latency as u64,
        "cycle",
        "per light-source processor",
    );
    g.scalar(
        "initiation_interval",
        c.initiation_interval as u64,
        "cycle",
        "per light-source processor",
    );
    g.scalar(
        "entries_shaded",
        s.shaded,
        "entry",
        "entries through a pipeline",
    );
    g.scalar(
        "words_passed",
        s.passed,
        "word",
        "headers and colour entries passed through",
    );
    g.scalar(
        "distributor_stall_cycles",
        s.distributor_stalls,
        "cycle",
        "slots the distributor waited for a pipeline",
    );
    g.scalar(
        "max_wait",
        s.max_wait,
        "cycle",
        "longest wait from the OPP's output to a pipeline",
    );
    g.scalar(
        "cycles",
        s.cycles,
        "cycle",
        "slot the last word left the collector",
    );
    g.scalar(
        "busy_cycles",
        s.shaded * c.initiation_interval as u64,
        "cycle",
        "pipeline input slots taken",
    );
    g.formula(
        "pipeline_cycles",
        Formula::Product(1.0, "pipelines".into(), "cycles".into()),
        "cycle",
        "pipelines × cycles",
    );
    g.ratio(
        "utilisation",
        "busy_cycles",
        "pipeline_cycles",
        "ratio",
        "share of pipeline input slots taken",
    );
    g.scalar(
        "pipelines_needed",
        sim.shading_needed as u64,
        "pipeline",
        "fewest pipelines that keep up with the OPP",
    );
    g.scalar(
        "processors_needed",
        (sim.shading_needed * s.stages) as u64,
        "processor",
        "light-source processors that keep up with the OPP",
    );
    let available = sim.config.clock_hz() / sim.config.target_fps;
    g.scalar(
        "pipelines_for_target",
        crate::shading::pipelines_for_rate(s.shaded, c, available),
        "pipeline",
        "pipelines for the target frame rate at the clock (average load)",
    );
    g
}

fn filter(sim: &Simulation) -> StatGroup {
    let f = &sim.filter;
    let mut g = StatGroup::new();
    g.scalar(
        "processors",
        f.processors as u64,
        "processor",
        "subscanline filter processors",
    );
    g.scalar("jobs", f.jobs, "job", "subscanline jobs (8 per pixel)");
    g.scalar(
        "entry_walks",
        f.entry_walks,
        "entry",
        "entries walked over all jobs",
    );
    g.ratio(
        "entries_per_job",
        "entry_walks",
        "jobs",
        "entry/job",
        "mean entries a job walks",
    );
    g.scalar(
        "busy_cycles",
        f.busy,
        "cycle",
        "processor slots spent on jobs",
    );
    g.scalar(
        "wait_cycles",
        f.waits,
        "cycle",
        "slots jobs waited for their processor",
    );
    g.scalar(
        "cycles",
        f.cycles,
        "cycle",
        "slot the last pixel was written",
    );
    g.formula(
        "processor_cycles",
        Formula::Product(1.0, "processors".into(), "cycles".into()),
        "cycle",
        "processors × cycles",
    );
    g.ratio(
        "utilisation",
        "busy_cycles",
        "processor_cycles",
        "ratio",
        "share of processor slots busy",
    );
    g.scalar(
        "processors_needed",
        sim.filter_needed as u64,
        "processor",
        "fewest processors that keep up with the shading stage",
    );
    let available = sim.config.clock_hz() / sim.config.target_fps;
    g.scalar(
        "processors_for_target",
        (sim.filter_work as f64 / available).ceil() as u64,
        "processor",
        "processors for the target frame rate at the clock (average load)",
    );
    g
}
