//! proof-sim: a cycle-level architectural simulator of the PROOF hardware (Schneider &
//! Claussen), answering the paper's open design questions — what clock, how many processors,
//! how deep a FIFO — with measured numbers.
//!
//! The simulator reuses the library's stage functions for *what* happens (the primitive
//! processor's [`proof::opp::object_processor`], the comparator's
//! [`proof::opp::comparator::precedes`] and [`proof::opp::comparator::cuts_list`], the filter
//! stage's masks, [`proof::render::frame_from_lists`] for the frame buffer) and adds only
//! *when*: latency, back-pressure, arbitration, and statistics. Its lists are the list
//! rule's, so its frame buffer is bit-identical to the renderer's.
//!
//! # Timing model
//!
//! One **time slot** is one clock cycle of the clock distributed along the pipeline (§3.3);
//! every unit runs at it. A link carries one word per slot: a pixel header or one list entry.
//!
//! | unit (module) | paper | latency | throughput |
//! |---|---|---|---|
//! | object processor ([`chain`], [`opp`]) | §4.3 | `op_latency` (default 1) | 1 word/slot; a jam costs the input one slot, a hole frees one output slot |
//! | FIFO per OP ([`chain`]) | §4.3 | — | `fifo_depth` words (default 1) |
//! | more objects than OPs ([`assign`], [`opp`]) | §4.2 | a pass per `N` objects (feedback), or OPs reused over disjoint y-ranges | load bus: `load_cycles` per object, overlapped |
//! | light-source processor ([`shading`]) | §5.2.1 | `latency` (default 16) | one entry per `initiation_interval` (default 16) |
//! | filter processor ([`filter`]) | §6.2 | `setup_cycles + entry_cycles · entries walked` per subscanline | one job at a time |
//! | image-space processor ([`image_space`]) | §2 | `object_cycles` per object + `pixel_cycles` per own pixel | — |
//!
//! The stages are decoupled by queues: the OPP runs at the rate its jams, holes and FIFOs
//! allow, the shading stage takes its output as it comes, the filter stage the shading
//! stage's; the frame is done when the last pixel has been written. [`chain`] states the
//! OPP's model and its one approximation exactly.
//!
//! # Statistics
//!
//! Every unit reports named counters with units and descriptions ([`stats::StatGroup`]);
//! ratios (utilisation, frames per second) are formulas over counters. The counts balance:
//! entries produced = entries out + entries discarded, and for every OP
//! cycles = busy + stalled + idle.

pub mod assign;
pub mod chain;
pub mod config;
pub mod filter;
pub mod image_space;
pub mod opp;
pub mod plot;
pub mod report;
pub mod shading;
pub mod stats;
pub mod sweep;

use proof::frame::FrameBuffer;
use proof::geometry::FrameSetup;
use proof::render::frame_from_lists;
use proof::stats::FrameStats;

pub use assign::Assignment;
pub use config::{ChainOrder, FilterConfig, OppConfig, Remedy, ShadingConfig, SimConfig};

/// One simulated frame.
pub struct Simulation {
    pub config: SimConfig,
    pub opp: opp::OppRun,
    pub shading: shading::ShadingRun,
    /// Pipelines that keep up with the OPP.
    pub shading_needed: u32,
    pub filter: filter::FilterRun,
    /// Filter processors that keep up with the shading stage.
    pub filter_needed: u32,
    /// Entry walks and jobs of the filter stage (for the rate-based figures).
    pub filter_work: u64,
    /// Slot the last pixel was written to the frame buffer.
    pub cycles: u64,
}

impl Simulation {
    /// The frame buffer made from the simulated lists by the shading and filter stages.
    pub fn frame(&self, setup: &FrameSetup) -> (FrameBuffer, FrameStats) {
        frame_from_lists(setup, &self.opp.lists)
    }

    /// The full report: every unit's statistics.
    pub fn stats(&self, setup: &FrameSetup) -> stats::StatGroup {
        report::stats(self, setup)
    }
}

/// How the frame's objects are laid out on the OPP for `cfg`.
pub fn plan(setup: &FrameSetup, cfg: &SimConfig) -> Assignment {
    Assignment::new(setup, cfg.opp.ops, cfg.opp.remedy, cfg.opp.order)
}

/// Progress steps [`simulate`] reports: one per scanline per pass.
pub fn progress_steps(setup: &FrameSetup, assignment: &Assignment) -> u64 {
    setup.height as u64 * assignment.passes as u64
}

/// Simulates one frame. `progress(steps)` is called as scanlines are done.
pub fn simulate(
    setup: &FrameSetup,
    cfg: &SimConfig,
    assignment: Assignment,
    progress: &mut dyn FnMut(u64),
) -> Simulation {
    let opp = opp::run(setup, assignment, &cfg.opp, progress);
    let shading_input = shading::ShadingInput::new(setup, &opp.lists, &opp.exit_slot);
    let shading_needed = shading::pipelines_needed(&shading_input, &cfg.shading, opp.cycles);
    let pipelines = cfg.shading.pipelines.unwrap_or(shading_needed);
    let shading = shading::run(&shading_input, &cfg.shading, pipelines);
    let filter_input = filter::FilterInput::new(setup, &opp.lists);
    let filter_needed =
        filter::processors_needed(&filter_input, &cfg.filter, &shading.ready, shading.cycles);
    let processors = cfg.filter.processors.unwrap_or(filter_needed);
    let filter = filter::run(&filter_input, &cfg.filter, &shading.ready, processors);
    let filter_work = filter_input.walked.len() as u64 * cfg.filter.setup_cycles as u64
        + filter_input.entry_walks() * cfg.filter.entry_cycles as u64;
    let cycles = filter.cycles.max(shading.cycles).max(opp.cycles);
    Simulation {
        config: cfg.clone(),
        opp,
        shading,
        shading_needed,
        filter,
        filter_needed,
        filter_work,
        cycles,
    }
}
