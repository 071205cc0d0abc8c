//! Per-frame statistics: what each stage did, counted where it happens.
//!
//! In: counters from the geometry processor and the renderer's tiles. Out: a JSON-able
//! [`FrameStats`] (`proof render --stats`). Counts are exact and independent of the thread
//! count; times are wall-clock per stage summed over threads (CPU time), plus the frame's
//! wall time.

use serde::Serialize;

use crate::geometry::GeometryStats;

/// OP outputs by coverage class, over the pixels of the objects' bounding boxes.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CoverageCounts {
    pub none: u64,
    pub partial: u64,
    pub full: u64,
}

/// Time per stage, milliseconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StageTimes {
    pub geometry: f64,
    /// Object processor pipeline: scan conversion, classification, comparator (CPU time).
    /// Without the comparator's last step, each list's sort and cut, which the renderer
    /// does as the filter stage's visibility pass reaches the list, and times with it.
    pub opp: f64,
    /// Shading stage (CPU time).
    pub shading: f64,
    /// Filter stage: the lists' sort and cut (see `opp`), masks, visibility, filter (CPU
    /// time).
    pub filter: f64,
    /// The whole frame, wall clock.
    pub total: f64,
}

/// What the memory budget did to the frame (see `render::budget`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BudgetStats {
    pub budget_mib: f64,
    /// Entries a pixel's list could keep at most.
    pub list_cap: usize,
    /// Binning passes over the tiles.
    pub passes: usize,
    /// The budget was too small for the minimum cap and bins; the frame went over it.
    pub over_budget: bool,
    /// Entries left off lists for the cap: the farthest of lists longer than it (some of
    /// them the list rule might have cut later anyway).
    pub entries_dropped: u64,
    /// Pixels whose list lost entries for the cap: the only pixels that may differ from
    /// an exact frame (not all of them do).
    pub pixels_truncated: u64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FrameStats {
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    pub geometry: GeometryStats,
    pub coverage: CoverageCounts,
    /// `list_length_histogram[n]`: pixels whose list (the paper's rule) has `n` entries.
    pub list_length_histogram: Vec<u64>,
    /// Entries in all lists (the paper's rule).
    pub list_entries: u64,
    pub mean_list_length: f64,
    /// Entries the shading stage shaded: those the filter stage can still see.
    pub entries_shaded: u64,
    /// Entries cut from the paper's lists because opaque entries in front already cover all
    /// 64 subpixels (they cannot change the pixel).
    pub entries_hidden: u64,
    pub budget: BudgetStats,
    pub time_ms: StageTimes,
}

impl FrameStats {
    /// Adds a tile's counts (not times or sizes).
    pub fn add_counts(&mut self, o: &FrameStats) {
        self.coverage.none += o.coverage.none;
        self.coverage.partial += o.coverage.partial;
        self.coverage.full += o.coverage.full;
        if self.list_length_histogram.len() < o.list_length_histogram.len() {
            self.list_length_histogram
                .resize(o.list_length_histogram.len(), 0);
        }
        for (a, b) in self
            .list_length_histogram
            .iter_mut()
            .zip(&o.list_length_histogram)
        {
            *a += b;
        }
        self.list_entries += o.list_entries;
        self.entries_shaded += o.entries_shaded;
        self.entries_hidden += o.entries_hidden;
        self.budget.entries_dropped += o.budget.entries_dropped;
        self.budget.pixels_truncated += o.budget.pixels_truncated;
        self.time_ms.opp += o.time_ms.opp;
        self.time_ms.shading += o.time_ms.shading;
        self.time_ms.filter += o.time_ms.filter;
    }

    pub fn count_list(&mut self, length: usize) {
        self.count_lists(length, 1);
    }

    /// Counts `pixels` lists of `length` entries each.
    pub fn count_lists(&mut self, length: usize, pixels: u64) {
        if self.list_length_histogram.len() <= length {
            self.list_length_histogram.resize(length + 1, 0);
        }
        self.list_length_histogram[length] += pixels;
        self.list_entries += length as u64 * pixels;
    }

    pub fn finish(&mut self) {
        let pixels: u64 = self.list_length_histogram.iter().sum();
        self.mean_list_length = if pixels > 0 {
            self.list_entries as f64 / pixels as f64
        } else {
            0.0
        };
    }
}
