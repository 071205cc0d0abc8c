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
//! `proof figures` call it. The lists follow the frame's rule — the paper's, or the wider
//! one of intersection anti-aliasing ([`super::comparator::build_list_subpixel`]) — and the
//! counts equal the renderer's own `coverage` and `list_entries` for the same classifier
//! (tested), so the two can be read side by side.

use serde::Serialize;

use super::comparator::{behind_everywhere, depth_reach};
use super::coverage::{classify, Coverage};
use super::{distances_at, pixel_centre, step_right, ObjectId};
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
    /// The list rule counted: `paper`, or `subpixel` (intersection anti-aliasing).
    pub list_rule: String,
    /// Entries in all the frame's lists under that rule.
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

/// One OP output as the list rule needs it: pixel (row-major), depth (and how far it can
/// move within the pixel, for the subpixel rule), object id, and whether it cuts the list
/// (opaque and `Full`).
#[derive(Clone, Copy)]
struct Candidate {
    pixel: u32,
    depth: f32,
    reach: f32,
    object: u32,
    cuts: bool,
}

/// The statistics of the given classifiers on this frame.
pub fn classifier_stats_for(setup: &FrameSetup, kinds: &[ClassifierKind]) -> Vec<ClassifierStats> {
    let mut stats: Vec<ClassifierStats> = kinds
        .iter()
        .map(|k| ClassifierStats {
            classifier: k.name().to_string(),
            list_rule: if setup.intersection_aa {
                "subpixel"
            } else {
                "paper"
            }
            .to_string(),
            ..ClassifierStats::default()
        })
        .collect();
    // The outputs are counted as they are produced; the lists need a second pass.
    classify_all(setup, kinds, |k, class, exact, _| {
        stats[k].count_output(class, exact)
    });
    let pixels = setup.width as u64 * setup.height as u64;
    for (k, s) in stats.iter_mut().enumerate() {
        s.count(&list_lengths(setup, kinds[k]));
        s.finish(pixels);
    }
    stats
}

/// The length of every pixel's list (row-major) under one classifier, by the frame's list
/// rule. Two passes over the OP outputs — the cut of each pixel, then what lies before it
/// — so memory is two words per pixel, however deep the scene.
pub fn list_lengths(setup: &FrameSetup, kind: ClassifierKind) -> Vec<u32> {
    let pixels = setup.width as usize * setup.height as usize;
    let mut length = vec![0u32; pixels];
    if setup.intersection_aa {
        // Per pixel, the nearest opaque `Full` entry's farthest depth over the pixel; an
        // entry counts unless it is behind that plane at every subpixel.
        let mut far = vec![f32::INFINITY; pixels];
        list_candidates(setup, kind, &mut |c| {
            if c.cuts {
                let slot = &mut far[c.pixel as usize];
                *slot = slot.min(c.depth + c.reach);
            }
        });
        list_candidates(setup, kind, &mut |c| {
            if !behind_everywhere(c.depth, c.reach, far[c.pixel as usize]) {
                length[c.pixel as usize] += 1;
            }
        });
    } else {
        // The paper's rule: the entries up to and including the closest (by depth, then
        // object id, as the comparator orders) opaque `Full` one.
        let mut cut = vec![(f32::INFINITY, u32::MAX); pixels];
        list_candidates(setup, kind, &mut |c| {
            let slot = &mut cut[c.pixel as usize];
            if c.cuts && before_or_at((c.depth, c.object), *slot) {
                *slot = (c.depth, c.object);
            }
        });
        list_candidates(setup, kind, &mut |c| {
            if before_or_at((c.depth, c.object), cut[c.pixel as usize]) {
                length[c.pixel as usize] += 1;
            }
        });
    }
    length
}

/// The OP outputs of one classifier that go on a list (those not `None`).
fn list_candidates(setup: &FrameSetup, kind: ClassifierKind, f: &mut dyn FnMut(&Candidate)) {
    classify_all(setup, &[kind], |_, class, _, c| {
        if class != Coverage::None {
            f(c)
        }
    });
}

/// Asks every object about every pixel of its bounding box, under every classifier:
/// `visit(k, class, exact, candidate)` for each output of classifier `kinds[k]`, `None`
/// ones included (their candidate is on no list).
fn classify_all(
    setup: &FrameSetup,
    kinds: &[ClassifierKind],
    mut visit: impl FnMut(usize, Coverage, Coverage, &Candidate),
) {
    let screen = setup.screen();
    for (id, object) in setup.objects.iter().enumerate() {
        let opaque = setup.luts.is_opaque(ObjectId(id as u32));
        let reach = if setup.intersection_aa {
            depth_reach(object)
        } else {
            0.0
        };
        let r = object.pixels.intersect(&screen);
        if r.is_empty() {
            continue;
        }
        for j in r.y0..r.y1 {
            let mut d = distances_at(object, r.x0, j);
            for i in r.x0..r.x1 {
                let exact = Coverage::of_mask(object_mask(object, &d));
                let mut candidate = Candidate {
                    pixel: (j as u32) * setup.width + i as u32,
                    depth: object.depth().eval(pixel_centre(i), pixel_centre(j)),
                    reach,
                    object: id as u32,
                    cuts: false,
                };
                for (k, &kind) in kinds.iter().enumerate() {
                    let class = match kind {
                        ClassifierKind::Exact => exact,
                        _ => classify(kind, object, i, j, &d),
                    };
                    candidate.cuts = opaque && class == Coverage::Full;
                    visit(k, class, exact, &candidate);
                }
                step_right(object, &mut d);
            }
        }
    }
}

impl ClassifierStats {
    fn count_output(&mut self, class: Coverage, exact: Coverage) {
        match class {
            Coverage::None => self.coverage.none += 1,
            Coverage::Partial => {
                self.coverage.partial += 1;
                match exact {
                    Coverage::None => self.false_partial_empty += 1,
                    Coverage::Full => self.false_partial_full += 1,
                    Coverage::Partial => {}
                }
            }
            Coverage::Full => self.coverage.full += 1,
        }
    }

    fn count(&mut self, lengths: &[u32]) {
        self.list_entries = lengths.iter().map(|&n| n as u64).sum();
        self.covered_pixels = lengths.iter().filter(|&&n| n > 0).count() as u64;
    }
}

#[inline]
fn before_or_at(key: (f32, u32), cut: (f32, u32)) -> bool {
    key.0.total_cmp(&cut.0).then(key.1.cmp(&cut.1)).is_le()
}
