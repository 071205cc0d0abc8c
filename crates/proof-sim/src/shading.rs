//! The shading stage (§5.2.1): `P` parallel pipelines of light-source processors behind a
//! round-robin distributor, and a round-robin collector that restores the order.
//!
//! In: the OPP's output stream (each pixel's header at its exit slot, then its entries one
//! per slot), the LUTs (which entries carry a normal to shade), the number of lights, a
//! [`ShadingConfig`]. Out: a [`ShadingRun`] — per pixel, the slot its shaded list has left
//! the collector — and counts.
//!
//! # Hardware mapping
//!
//! | unit | width | latency | initiation interval |
//! |---|---|---|---|
//! | distributor | 1 word per slot, round robin over the pipelines | 1 | 1 |
//! | pipeline | `1 + 2·L` light-source processors: ambient, then per light diffuse and specular (Figure 3) | `(1 + 2L)·latency` | `initiation_interval` |
//! | collector | 1 word per slot, in arrival order | 1 | 1 |
//!
//! Entries whose attribute is already a colour (Gouraud, flat, unlit, vectors) and pixel
//! headers need no light-source processor: they pass the stage in one slot, in order. A
//! shaded entry waits at the distributor until its pipeline (the next in round-robin order)
//! can take one; the distributor stalls meanwhile (round robin keeps the order simple and the
//! collector a plain counter). The queue between the OPP and the distributor is unbounded:
//! the stage does not push back on the OPP; [`pipelines_needed`] finds how many pipelines
//! keep it from falling behind.
//!
//! *What* each processor computes is [`proof::shade::light_source_processor`]; the frame
//! buffer itself is made by [`proof::render::frame_from_lists`].

use proof::geometry::lut::AttrKind;
use proof::geometry::FrameSetup;
use proof::opp::Entry;

use crate::config::ShadingConfig;

/// What the stage did for one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadingRun {
    pub pipelines: u32,
    /// Light-source processors per pipeline: `1 + 2·lights`.
    pub stages: u32,
    /// Per pixel, the slot its last word has left the collector.
    pub ready: Vec<u64>,
    /// Entries that went through a pipeline.
    pub shaded: u64,
    /// Headers and colour entries that passed through.
    pub passed: u64,
    /// Slots the distributor waited for a busy pipeline.
    pub distributor_stalls: u64,
    /// Longest wait of an entry between leaving the OPP and entering a pipeline.
    pub max_wait: u64,
    /// Slot the last word left the collector.
    pub cycles: u64,
    /// Per pipeline, entries it took.
    pub per_pipeline: Vec<u64>,
}

/// The stage's input: what arrives from the OPP, and which entries need shading.
pub struct ShadingInput<'a> {
    pub lists: &'a [Vec<Entry>],
    pub exit_slot: &'a [u64],
    pub needs_shading: Vec<Vec<bool>>,
    pub lights: u32,
}

impl<'a> ShadingInput<'a> {
    pub fn new(setup: &FrameSetup, lists: &'a [Vec<Entry>], exit_slot: &'a [u64]) -> Self {
        let needs_shading = lists
            .iter()
            .map(|l| {
                l.iter()
                    .map(|e| setup.luts.objects[e.object.0 as usize].attr == AttrKind::Normal)
                    .collect()
            })
            .collect();
        ShadingInput {
            lists,
            exit_slot,
            needs_shading,
            lights: setup.shading.lights.len() as u32,
        }
    }

    /// Entries that go through a pipeline.
    pub fn shaded_entries(&self) -> u64 {
        self.needs_shading
            .iter()
            .map(|v| v.iter().filter(|&&b| b).count() as u64)
            .sum()
    }
}

/// Runs the stage with `pipelines` pipelines.
pub fn run(input: &ShadingInput, cfg: &ShadingConfig, pipelines: u32) -> ShadingRun {
    let stages = 1 + 2 * input.lights;
    let through = stages as u64 * cfg.latency as u64;
    let ii = cfg.initiation_interval as u64;
    let mut out = ShadingRun {
        pipelines,
        stages,
        ready: Vec::with_capacity(input.lists.len()),
        per_pipeline: vec![0; pipelines as usize],
        ..ShadingRun::default()
    };
    let mut pipe_free = vec![0u64; pipelines as usize];
    let mut next_pipe = 0usize;
    let (mut dist_free, mut coll_free) = (0u64, 0u64);
    for (p, shade) in input.needs_shading.iter().enumerate() {
        let header = input.exit_slot[p];
        // The header, then the entries, one per slot as the OPP delivered them.
        let mut issue = header.max(dist_free);
        dist_free = issue + 1;
        coll_free = coll_free.max(issue + 1) + 1;
        out.passed += 1;
        for (k, &needs) in shade.iter().enumerate() {
            let arrival = header + 1 + k as u64;
            issue = arrival.max(dist_free);
            let done = if needs {
                let start = issue.max(pipe_free[next_pipe]);
                out.distributor_stalls += start - issue;
                out.max_wait = out.max_wait.max(start - arrival);
                pipe_free[next_pipe] = start + ii;
                out.per_pipeline[next_pipe] += 1;
                next_pipe = (next_pipe + 1) % pipelines as usize;
                out.shaded += 1;
                issue = start;
                start + through
            } else {
                out.passed += 1;
                issue + 1
            };
            dist_free = issue + 1;
            coll_free = coll_free.max(done) + 1;
        }
        out.ready.push(coll_free);
    }
    out.cycles = coll_free;
    out
}

/// The smallest count in `1..=limit` for which `keeps_up` holds, assuming more never hurts
/// (doubling, then bisection); `limit` if none does.
pub fn smallest(limit: u32, mut keeps_up: impl FnMut(u32) -> bool) -> u32 {
    let mut hi = 1u32;
    while hi < limit && !keeps_up(hi) {
        hi = (hi * 2).min(limit);
    }
    let mut lo = hi / 2 + 1;
    if hi == 1 {
        return 1;
    }
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if keeps_up(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    hi
}

/// How late a stage may finish after its input's last word and still be said to keep up:
/// its own latency plus 1 % of the frame.
pub fn slack(input_cycles: u64, latency: u64) -> u64 {
    latency + input_cycles.div_ceil(100)
}

/// The fewest pipelines with which the stage's last word leaves no later than the OPP's
/// last word plus the stage's latency and 1 % of the frame.
pub fn pipelines_needed(input: &ShadingInput, cfg: &ShadingConfig, opp_cycles: u64) -> u32 {
    let latency = (1 + 2 * input.lights as u64) * cfg.latency as u64 + 2;
    let deadline = opp_cycles + slack(opp_cycles, latency);
    smallest(1 << 16, |p| run(input, cfg, p).cycles <= deadline)
}

/// Pipelines the stage needs to shade `shaded` entries in `cycles` slots, on average.
pub fn pipelines_for_rate(shaded: u64, cfg: &ShadingConfig, cycles: f64) -> u64 {
    ((shaded as f64 * cfg.initiation_interval as f64) / cycles).ceil() as u64
}
