//! What each coverage classifier costs (§4.5): the paper wants good-natured classifiers
//! with "only little erroneous behaviour", and an estimate of the performance lost to the
//! errors. An error here is a *false partial* — an OP output `Partial` where the exact
//! subpixel mask is empty or full — and its cost is list length: every entry is one more
//! time slot through the comparators, the shading stage and the filter stage.
//!
//! In: a frame as the geometry processor set it up. Out: per classifier, the OP outputs by
//! class, the false partials (split by what the pixel really is), and the mean length of
//! the lists the paper's rule builds from those outputs. A pure function of the setup, run
//! apart from the renderer (it asks every object about every pixel of its bounding box once
//! per classifier, which is more than a frame costs): `proof render --stats` and
//! `proof figures` call it. The counts equal the renderer's own `coverage` and
//! `list_entries` for the same classifier (tested), so the two can be read side by side.

use serde::Serialize;

use super::coverage::{classify, Coverage};
use super::{distances_at, step_right, ObjectId};
use crate::filter::mask::object_mask;
use crate::geometry::FrameSetup;
use crate::scene::ClassifierKind;
use crate::stats::CoverageCounts;

/// One classifier's statistics over one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ClassifierStats {
    pub classifier: String,
    /// OP outputs by class, over every object's bounding box (clipped to the screen).
    pub coverage: CoverageCounts,
    /// Outputs `Partial` whose exact mask is empty: the object is not there at all.
    pub false_partial_empty: u64,
    /// Outputs `Partial` whose exact mask is full: the object could have cut the list.
    pub false_partial_full: u64,
    /// `false_partial_empty + false_partial_full`.
    pub false_partial: u64,
    /// `false_partial / coverage.partial`: the share of partial outputs that are wrong.
    pub false_partial_rate: f64,
    /// Entries in all the frame's lists under the paper's rule.
    pub list_entries: u64,
    /// `list_entries / (width · height)`, as the renderer's `mean_list_length`.
    pub mean_list_length: f64,
    /// Pixels whose list is not empty.
    pub covered_pixels: u64,
    /// `list_entries / covered_pixels`.
    pub mean_list_length_covered: f64,
}

impl ClassifierStats {
    fn finish(&mut self, pixels: u64) {
        self.false_partial = self.false_partial_empty + self.false_partial_full;
        self.false_partial_rate = ratio(self.false_partial, self.coverage.partial);
        self.mean_list_length = ratio(self.list_entries, pixels);
        self.mean_list_length_covered = ratio(self.list_entries, self.covered_pixels);
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

/// The statistics of every classifier in [`ClassifierKind::ALL`] on this frame.
pub fn classifier_stats(setup: &FrameSetup) -> Vec<ClassifierStats> {
    classifier_stats_for(setup, &ClassifierKind::ALL)
}

/// A list entry reduced to what the list rule needs: pixel, depth, object id, and whether
/// it cuts the list (opaque and `Full`).
#[derive(Clone, Copy)]
struct Candidate {
    pixel: u32,
    depth: f32,
    object: u32,
    cuts: bool,
}

/// The statistics of the given classifiers on this frame.
pub fn classifier_stats_for(setup: &FrameSetup, kinds: &[ClassifierKind]) -> Vec<ClassifierStats> {
    let mut stats: Vec<ClassifierStats> = kinds
        .iter()
        .map(|k| ClassifierStats {
            classifier: k.name().to_string(),
            ..ClassifierStats::default()
        })
        .collect();
    let mut candidates: Vec<Vec<Candidate>> = vec![Vec::new(); kinds.len()];
    classify_all(setup, kinds, &mut stats, &mut candidates);
    let pixels = setup.width as u64 * setup.height as u64;
    for (s, c) in stats.iter_mut().zip(&candidates) {
        count_lists(c, pixels as usize, s);
        s.finish(pixels);
    }
    stats
}

/// Asks every object about every pixel of its bounding box, under every classifier, and
/// keeps the outputs that are not `None`.
fn classify_all(
    setup: &FrameSetup,
    kinds: &[ClassifierKind],
    stats: &mut [ClassifierStats],
    candidates: &mut [Vec<Candidate>],
) {
    let screen = setup.screen();
    for (id, object) in setup.objects.iter().enumerate() {
        let opaque = setup.luts.is_opaque(ObjectId(id as u32));
        let r = object.pixels.intersect(&screen);
        if r.is_empty() {
            continue;
        }
        for j in r.y0..r.y1 {
            let mut d = distances_at(object, r.x0, j);
            for i in r.x0..r.x1 {
                let exact = Coverage::of_mask(object_mask(object, &d));
                let depth = object.depth.eval(i as f32 + 0.5, j as f32 + 0.5);
                let pixel = (j as u32) * setup.width + i as u32;
                for (k, &kind) in kinds.iter().enumerate() {
                    let class = match kind {
                        ClassifierKind::Exact => exact,
                        _ => classify(kind, object, i, j, &d),
                    };
                    let s = &mut stats[k];
                    match class {
                        Coverage::None => s.coverage.none += 1,
                        Coverage::Partial => {
                            s.coverage.partial += 1;
                            match exact {
                                Coverage::None => s.false_partial_empty += 1,
                                Coverage::Full => s.false_partial_full += 1,
                                Coverage::Partial => {}
                            }
                        }
                        Coverage::Full => s.coverage.full += 1,
                    }
                    if class != Coverage::None {
                        candidates[k].push(Candidate {
                            pixel,
                            depth,
                            object: id as u32,
                            cuts: opaque && class == Coverage::Full,
                        });
                    }
                }
                step_right(object, &mut d);
            }
        }
    }
}

/// The paper's list rule, counted: per pixel, the entries up to and including the closest
/// (by depth, then object id, as the comparator orders) opaque `Full` one.
fn count_lists(candidates: &[Candidate], pixels: usize, s: &mut ClassifierStats) {
    let mut cut = vec![(f32::INFINITY, u32::MAX); pixels];
    for c in candidates.iter().filter(|c| c.cuts) {
        let slot = &mut cut[c.pixel as usize];
        if before_or_at((c.depth, c.object), *slot) {
            *slot = (c.depth, c.object);
        }
    }
    let mut length = vec![0u32; pixels];
    for c in candidates {
        if before_or_at((c.depth, c.object), cut[c.pixel as usize]) {
            length[c.pixel as usize] += 1;
        }
    }
    s.list_entries = length.iter().map(|&n| n as u64).sum();
    s.covered_pixels = length.iter().filter(|&&n| n > 0).count() as u64;
}

#[inline]
fn before_or_at(key: (f32, u32), cut: (f32, u32)) -> bool {
    key.0.total_cmp(&cut.0).then(key.1.cmp(&cut.1)).is_le()
}
