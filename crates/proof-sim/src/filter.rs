//! The filter stage (§6.1, §6.2): processors that each build one subscanline (8 subpixels)
//! of a pixel's subpixel mask and accumulate its colours, distributed round robin.
//!
//! In: each pixel's list, the slot its shaded list has left the shading stage, a
//! [`FilterConfig`]. Out: a [`FilterRun`] — the slot the last pixel is written to the frame
//! buffer — and counts.
//!
//! # Hardware mapping
//!
//! | unit | width | latency |
//! |---|---|---|
//! | distributor | a pixel's list broadcast to its 8 subscanline jobs, round robin over `F` processors | 0 |
//! | filter processor | one subscanline: walks the list front to back until opaque entries cover its 8 subpixels | `setup_cycles + entry_cycles · entries walked` |
//! | collector | one pixel per slot, in order, to the frame buffer | 1 |
//!
//! The entries a subscanline processor walks are counted from the subpixel masks the filter
//! stage itself uses ([`proof::filter::entry_mask`]), so a row that the front entry covers
//! costs one entry and a row seen through transparent or partial entries costs more. The
//! tent filter's weighting across neighbours is done by the collector as the pixel is
//! written and costs it nothing extra.

use proof::filter::entry_mask;
use proof::geometry::FrameSetup;
use proof::opp::Entry;

use crate::config::FilterConfig;
use crate::shading::{slack, smallest};

/// Subscanlines per pixel.
pub const SUBSCANLINES: usize = 8;

/// Per pixel and subscanline, the entries its processor walks.
pub struct FilterInput {
    /// `walked[8·p + b]`.
    pub walked: Vec<u32>,
}

impl FilterInput {
    pub fn new(setup: &FrameSetup, lists: &[Vec<Entry>]) -> FilterInput {
        let mut walked = Vec::with_capacity(lists.len() * SUBSCANLINES);
        let mut masks = Vec::new();
        for list in lists {
            masks.clear();
            masks.extend(
                list.iter()
                    .map(|e| (entry_mask(setup, e).0, setup.luts.is_opaque(e.object))),
            );
            for b in 0..SUBSCANLINES {
                walked.push(walk(&masks, b));
            }
        }
        FilterInput { walked }
    }

    /// Entry walks over all subscanline jobs.
    pub fn entry_walks(&self) -> u64 {
        self.walked.iter().map(|&w| w as u64).sum()
    }
}

/// Entries a processor for subscanline `b` walks: until opaque entries cover its 8 bits.
fn walk(masks: &[(u64, bool)], b: usize) -> u32 {
    let mut open = 0xffu64;
    for (k, &(mask, opaque)) in masks.iter().enumerate() {
        if opaque {
            open &= !(mask >> (8 * b) & 0xff);
        }
        if open == 0 {
            return k as u32 + 1;
        }
    }
    masks.len() as u32
}

/// What the stage did for one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FilterRun {
    pub processors: u32,
    pub jobs: u64,
    pub entry_walks: u64,
    /// Slots the processors spent on jobs.
    pub busy: u64,
    /// Slots jobs waited for their processor.
    pub waits: u64,
    /// Slot the last pixel was written.
    pub cycles: u64,
}

/// Runs the stage with `processors` processors; `ready[p]` is when pixel `p`'s list arrives.
pub fn run(input: &FilterInput, cfg: &FilterConfig, ready: &[u64], processors: u32) -> FilterRun {
    let mut free = vec![0u64; processors as usize];
    let mut out = FilterRun {
        processors,
        jobs: input.walked.len() as u64,
        entry_walks: input.entry_walks(),
        ..FilterRun::default()
    };
    let mut written = 0u64;
    let mut next = 0usize;
    for (p, &arrival) in ready.iter().enumerate() {
        let mut done = arrival;
        for &w in &input.walked[p * SUBSCANLINES..(p + 1) * SUBSCANLINES] {
            let cost = cfg.setup_cycles as u64 + cfg.entry_cycles as u64 * w as u64;
            let start = arrival.max(free[next]);
            out.waits += start - arrival;
            out.busy += cost;
            free[next] = start + cost;
            done = done.max(start + cost);
            next = (next + 1) % processors as usize;
        }
        written = done.max(written) + 1;
    }
    out.cycles = written;
    out
}

/// The fewest processors with which the last pixel is written no later than the shading
/// stage's last word plus the longest job and 1 % of the frame.
pub fn processors_needed(
    input: &FilterInput,
    cfg: &FilterConfig,
    ready: &[u64],
    input_cycles: u64,
) -> u32 {
    let longest = input.walked.iter().copied().max().unwrap_or(0) as u64;
    let latency = cfg.setup_cycles as u64 + cfg.entry_cycles as u64 * longest + 1;
    let deadline = input_cycles + slack(input_cycles, latency);
    smallest(1 << 20, |f| run(input, cfg, ready, f).cycles <= deadline)
}

/// Processors the stage needs to do its work in `cycles` slots, on average.
pub fn processors_for_rate(input: &FilterInput, cfg: &FilterConfig, cycles: f64) -> u64 {
    let work = input.walked.len() as f64 * cfg.setup_cycles as f64
        + input.entry_walks() as f64 * cfg.entry_cycles as f64;
    (work / cycles).ceil() as u64
}
