//! Tile binning: which objects each tile scans.
//!
//! In: the frame's object setups and the tile grid. Out: per tile, the ids of the objects
//! whose bounding boxes (grown by the tent filter's one-pixel apron, if the tiles resolve
//! one) meet it, in id order. The objects are split into runs; each run finds its objects'
//! tiles and counts them per tile ([`Bins::count`], which also gives the total the memory
//! budget plans by), then, for the tiles of a pass, lays its ids out tile by tile by those
//! counts ([`Bins::fill`]). A tile's bin is its runs' pieces in run order ([`Bins::bin`]).
//! The runs' buffers are kept from frame to frame, so a frame allocates nothing here once
//! they have grown.

use std::ops::Range;

use rayon::prelude::*;

use super::TILE;
use crate::geometry::FrameSetup;
use crate::opp::ObjectSetup;

/// A frame's bins, in runs of objects.
#[derive(Default)]
pub(super) struct Bins {
    runs: Vec<Run>,
    /// Tiles across.
    columns: i32,
    /// The tiles [`Bins::fill`] laid out last.
    pass: Range<usize>,
}

/// One run of consecutive objects and its pieces of the tiles' bins.
#[derive(Default)]
struct Run {
    /// The run's first object.
    first: usize,
    /// Per object of the run, the tiles `[tx0, ty0, tx1, ty1]` (exclusive ends) it meets.
    spans: Vec<[i32; 4]>,
    /// Per tile of the frame (row-major), how many of the run's objects it holds.
    counts: Vec<u32>,
    /// Per tile of the pass, where its ids begin in `ids`; one more for the end.
    start: Vec<u32>,
    ids: Vec<u32>,
    /// While filling, per tile of the pass, where its next id goes.
    next: Vec<u32>,
}

/// A run holds at least this many objects (fewer only if the frame has fewer)...
const MIN_RUN: usize = 4096;

/// ...and a frame has at most this many runs, so that the counts stay small (16 per tile).
const MAX_RUNS: usize = 16;

/// Bytes per object of the spans the runs keep from frame to frame (the memory budget
/// counts them with the setup).
pub(super) const SPAN_BYTES: u64 = std::mem::size_of::<[i32; 4]>() as u64;

/// How many objects ahead the spans ask for an object's box: the walk over the setups
/// otherwise misses the cache at every object (bunny, 1 thread, with the 272-byte setups of
/// the time: 2.5–2.8 ms a frame without, 1.5–1.7 ms with).
const SPANS_AHEAD: usize = 16;

impl Bins {
    /// Finds every object's tiles with the apron `a` and counts them per tile, a run per
    /// task on the pool it runs in. Returns how many ids all the tiles' bins hold.
    pub(super) fn count(&mut self, setup: &FrameSetup, a: i32) -> u64 {
        let (columns, rows) = super::tile_grid(setup);
        self.columns = columns;
        self.pass = 0..0;
        let tiles = (columns * rows) as usize;
        let objects = &setup.objects;
        let size = MIN_RUN.max(objects.len().div_ceil(MAX_RUNS));
        let runs = objects.len().div_ceil(size);
        self.runs.resize_with(runs, Run::default);
        self.runs
            .par_iter_mut()
            .enumerate()
            .map(|(k, run)| {
                run.first = k * size;
                let ids = run.first..(run.first + size).min(objects.len());
                run.count(objects, ids, a, (columns, rows), tiles)
            })
            .sum()
    }

    /// Lays out the bins of the tiles `pass` (indices in row-major order), a run per task
    /// on the pool it runs in.
    pub(super) fn fill(&mut self, pass: Range<usize>) {
        let columns = self.columns;
        self.runs
            .par_iter_mut()
            .for_each(|run| run.fill(pass.clone(), columns));
        self.pass = pass;
    }

    /// How many objects tile `t` holds.
    pub(super) fn len(&self, t: usize) -> usize {
        self.runs.iter().map(|r| r.counts[t] as usize).sum()
    }

    /// Tile `t`'s bin (of the last [`Bins::fill`]): the one run's piece that holds
    /// anything, else the pieces in run order, gathered into `gathered`.
    pub(super) fn bin<'a>(&'a self, t: usize, gathered: &'a mut Vec<u32>) -> &'a [u32] {
        let k = t - self.pass.start;
        let piece = |run: &'a Run| &run.ids[run.start[k] as usize..run.start[k + 1] as usize];
        let mut holding = self.runs.iter().filter(|r| r.counts[t] > 0);
        match (holding.next(), holding.next()) {
            (None, _) => &[],
            (Some(run), None) => piece(run),
            _ => {
                gathered.clear();
                for run in &self.runs {
                    gathered.extend_from_slice(piece(run));
                }
                gathered
            }
        }
    }
}

impl Run {
    /// The spans of `objects[ids]` and their counts per tile (of `tiles`); returns how
    /// many ids their tiles' bins hold.
    fn count(
        &mut self,
        objects: &[ObjectSetup],
        ids: Range<usize>,
        a: i32,
        grid: (i32, i32),
        tiles: usize,
    ) -> u64 {
        self.spans.clear();
        self.counts.clear();
        self.counts.resize(tiles, 0);
        let mut total = 0u64;
        for id in ids {
            if let Some(ahead) = objects.get(id + SPANS_AHEAD) {
                ahead.prefetch_pixels();
            }
            let span = match object_tiles(&objects[id], a, grid) {
                [tx0, ty0, tx1, ty1] if tx0 < tx1 && ty0 < ty1 => [tx0, ty0, tx1, ty1],
                _ => [0; 4],
            };
            let [tx0, ty0, tx1, ty1] = span;
            if tx1 - tx0 == 1 && ty1 - ty0 == 1 {
                // One tile (most objects): what the loops below do for it, without them.
                self.counts[(ty0 * grid.0 + tx0) as usize] += 1;
            } else {
                for ty in ty0..ty1 {
                    let row = (ty * grid.0) as usize;
                    for count in &mut self.counts[row + tx0 as usize..row + tx1 as usize] {
                        *count += 1;
                    }
                }
            }
            total += ((tx1 - tx0) * (ty1 - ty0)) as u64;
            self.spans.push(span);
        }
        total
    }

    /// The run's ids for the tiles `pass`, tile by tile, each tile's in id order.
    fn fill(&mut self, pass: Range<usize>, columns: i32) {
        self.start.clear();
        let mut end = 0u32;
        self.start.push(0);
        for t in pass.clone() {
            end += self.counts[t];
            self.start.push(end);
        }
        self.ids.clear();
        self.ids.resize(end as usize, 0);
        self.next.clear();
        self.next.extend_from_slice(&self.start[..pass.len()]);
        let (first, last) = (pass.start as i32, pass.end as i32);
        let (ids, next) = (&mut self.ids, &mut self.next);
        let mut place = |t: i32, id: u32| {
            let slot = &mut next[(t - first) as usize];
            ids[*slot as usize] = id;
            *slot += 1;
        };
        for (k, &[tx0, ty0, tx1, ty1]) in self.spans.iter().enumerate() {
            let id = (self.first + k) as u32;
            if tx1 - tx0 == 1 && ty1 - ty0 == 1 {
                // One tile (most objects), if it is in the pass: as the loops below.
                let t = ty0 * columns + tx0;
                if t >= first && t < last {
                    place(t, id);
                }
                continue;
            }
            for ty in ty0..ty1 {
                // The pass may start and end part-way along a row of tiles.
                let lo = (ty * columns + tx0).max(first);
                let hi = (ty * columns + tx1).min(last);
                for t in lo..hi {
                    place(t, id);
                }
            }
        }
    }
}

/// The tiles `(tx0, ty0, tx1, ty1)` (exclusive ends) that an object's bounding box, grown by
/// the apron `a`, meets.
fn object_tiles(object: &ObjectSetup, a: i32, (columns, rows): (i32, i32)) -> [i32; 4] {
    let r = object.pixels;
    [
        ((r.x0 - a).max(0) / TILE).min(columns),
        ((r.y0 - a).max(0) / TILE).min(rows),
        ((r.x1 + a - 1).max(0) / TILE + 1).min(columns),
        ((r.y1 + a - 1).max(0) / TILE + 1).min(rows),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::opp::PixelRect;
    use crate::test_rng::XorShift;
    use crate::test_scene::pixel_setup;

    /// Every tile's bin is the objects whose box, grown by the apron, meets the tile, in id
    /// order, and [`Bins::count`] their total: over several runs of objects, for the whole
    /// frame and for passes that start and end part-way along a row of tiles, with buffers
    /// refilled from the frame before.
    #[test]
    fn bins_are_the_objects_meeting_each_tile_in_id_order() {
        let (width, height) = (300u32, 200u32);
        let mut rng = XorShift(0x9e37_79b9_7f4a_7c15);
        let mut coordinate = |range: f64| (rng.next_u64() % 10_000) as f64 / 10_000.0 * range;
        // Mostly small triangles, some spanning several tiles, some reaching past the edges.
        let mut triangles = Vec::new();
        for k in 0..3 * MIN_RUN + 500 {
            let size = if k % 97 == 0 { 90.0 } else { 3.0 };
            let (x, y) = (coordinate(340.0) - 20.0, coordinate(240.0) - 20.0);
            let corners: Vec<String> = (0..3)
                .map(|_| {
                    format!(
                        "[{:.3}, {:.3}, 0.5]",
                        x + coordinate(size),
                        y + coordinate(size)
                    )
                })
                .collect();
            triangles.push(format!("[{}]", corners.join(", ")));
        }
        let objects = format!(
            "[[objects]]\ntriangles = [{}]\nmaterial = {{ kd = [0.5, 0.5, 0.5] }}\n",
            triangles.join(",\n")
        );
        let setup = pixel_setup(width, height, [0.0; 3], "tent", &objects);
        assert!(
            setup.objects.len() > 2 * MIN_RUN,
            "{} objects",
            setup.objects.len()
        );
        let (columns, rows) = (width.div_ceil(TILE as u32), height.div_ceil(TILE as u32));
        let tiles = (columns * rows) as usize;
        let tile_rect = |t: usize| {
            let (tx, ty) = ((t % columns as usize) as i32, (t / columns as usize) as i32);
            PixelRect {
                x0: tx * TILE,
                y0: ty * TILE,
                x1: ((tx + 1) * TILE).min(width as i32),
                y1: ((ty + 1) * TILE).min(height as i32),
            }
        };
        let mut bins = Bins::default();
        for a in [1, 0] {
            let meets = |o: &ObjectSetup, t: usize| {
                let r = o.pixels;
                let grown = PixelRect {
                    x0: r.x0 - a,
                    y0: r.y0 - a,
                    x1: r.x1 + a,
                    y1: r.y1 + a,
                };
                !r.is_empty() && !grown.intersect(&tile_rect(t)).is_empty()
            };
            let expected: Vec<Vec<u32>> = (0..tiles)
                .map(|t| {
                    let ids = setup.objects.iter().enumerate();
                    ids.filter(|(_, o)| meets(o, t))
                        .map(|(id, _)| id as u32)
                        .collect()
                })
                .collect();
            let total: usize = expected.iter().map(Vec::len).sum();
            assert_eq!(bins.count(&setup, a), total as u64, "apron {a}");
            for pass in [0..tiles, 3..tiles - 4, 11..12] {
                bins.fill(pass.clone());
                let mut gathered = Vec::new();
                for t in pass {
                    assert_eq!(
                        bins.bin(t, &mut gathered),
                        expected[t],
                        "apron {a}, tile {t}"
                    );
                    assert_eq!(bins.len(t), expected[t].len());
                }
            }
        }
    }
}
