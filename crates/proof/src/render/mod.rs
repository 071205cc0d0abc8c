//! The renderer: schedules the stages over the frame in tiles, on all cores.
//!
//! In: a [`Scene`] (or a [`FrameSetup`] from the geometry processor). Out: the
//! [`FrameBuffer`] and [`FrameStats`]. This module only schedules; every piece of math is a
//! stage function ([`crate::opp`], [`crate::shade`], [`crate::filter`]).
//!
//! Objects are binned to 40×40-pixel tiles by their bounding boxes; each tile builds its
//! pixels' lists object by object (stepping the edge distances incrementally along each
//! scanline, the four of a pixel side by side in vector lanes, or for a box at most 16
//! pixels wide a row's pixels eight to a register, [`crate::opp::lanes`]; a
//! list holds what the rule reads, [`crate::opp::comparator::Candidate`]s), then runs the
//! filter stage's visibility pass (which emits the whole entry of each entry it walks), the
//! shading stage on the entries that are still visible, and the filter, writing its pixels
//! straight into the frame buffer. A tile no object meets goes straight to the filter; under
//! the tent filter every pixel of it gathers background pixels only, so it is filled with
//! the value of nine (its pixels along the image's edges with that of the ones inside the
//! image) and its grid is left empty. The tent filter reaches one pixel into the
//! neighbours: each tile keeps its tent grid and gathers the pixels whose neighbours are
//! all its own, and the pixels along its borders are gathered from the grids around them
//! in parts (rows, columns, corners), each by the last of the tiles it reads to finish,
//! the threads taking the tiles in row-major order (`borders`: the same gather,
//! neighbours in the same order). Where the budget cannot keep the grids ([`budget`]), a
//! tile instead resolves a one-pixel apron around itself and gathers all its pixels; then,
//! and under the other filters, the
//! threads take the busiest tiles first, one tile per task. Every pixel's list, colour and
//! statistics are functions of that pixel alone (lists are built by an order-independent
//! rule, sums run in a fixed order), so the frame is bit-identical for any thread count,
//! tile size and either way of filtering.
//!
//! Beyond the paper's list rule, the renderer stops walking a list once opaque entries in
//! front cover all 64 subpixels: what lies behind cannot change the pixel, and is neither
//! shaded nor filtered (counted as `entries_hidden`).
//!
//! Memory is bounded by a budget ([`budget`]): it sets how many entries a pixel's list may
//! keep and, if the tiles' bins would not fit at once, bins and renders the tiles in several
//! passes. A frame within the budget is exact; beyond it the farthest entries of the
//! longest lists are dropped, and counted (`budget.entries_dropped`).

mod bins;
mod borders;
pub mod budget;

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use crate::filter::{
    box_filter, gather_across, needs_neighbours, shown_background, tent_flat_value,
    visible_entries, Fragment, Resolver, TentGrid,
};
use crate::frame::FrameBuffer;
use crate::geometry::{geometry_processor_into, FrameSetup, GeometryBuffers};
use crate::opp::comparator::{apply_list_rule, Candidate, Listed, Offer, PixelList, MAX_OBJECTS};
use crate::opp::coverage::{classify, exact, refined_box};
use crate::opp::fixed::{HALF_PIXEL, PIXEL};
use crate::opp::lanes::{BoxRows, Lanes, NarrowBox};
use crate::opp::{
    depth_row, distances_at, down_step, entry_depth, entry_depth_on, object_processor,
    pixel_centre, right_step, Coverage, Entry, ObjectId, PixelRect, ShadingEntry, SubpixelMask,
};
use crate::opp::{ObjectSetup, MAX_EDGES};
use crate::scene::{ClassifierKind, Scene};
use crate::shade::{shade_pixels, shade_visible};
use crate::stats::{BudgetStats, FrameStats};
use bins::Bins;
use budget::Plan;

/// Tile side in pixels. On two threads, `scripts/ab.sh` against 32 (6 alternating rounds,
/// quiet machine, after / before, median and least frame): 40 gave fine teapot 0.970 and
/// 0.975, bunny 1.000 and 0.989; 48 gave 0.968, 0.970 and 0.999, 1.020; 62 (the widest a
/// row's bits allow, with the apron) 0.987, 1.003 and 1.039, 1.062. Larger tiles have fewer
/// pixels on their borders to gather across tiles (about 4/side of them) and set up the
/// objects they share fewer times; smaller ones balance the two threads better, and keep a
/// tile's lists and grids in the core's cache. On one thread the bunny did not change from
/// 32 to 40. Earlier, with the apron, 32 beat 64 by 5–9 % (finer work for stealing; the
/// apron cost 13 % more pixels instead of 6 %); with 40, the apron is no faster than the
/// kept grids (docs/performance.md, the eighth round).
pub const TILE: i32 = 40;

/// A renderer with its own thread pool.
pub struct Renderer {
    pool: rayon::ThreadPool,
    threads: usize,
    /// Memory budget in bytes (see [`budget`]).
    budget: u64,
    /// For tests: the tent apron on or off whatever the plan says (off only in one pass).
    force_apron: Option<bool>,
    /// The buffers the last frame was set up in, for the next frame to overwrite
    /// ([`geometry_processor_into`]).
    recycled: std::sync::Mutex<GeometryBuffers>,
    /// The tent grids made so far (at most one per tile of the last frame), for the next
    /// frame's tiles to refill: without the apron a tile's grid is kept until the border
    /// parts that read it (its own and its neighbours') are gathered, so a thread's scratch
    /// cannot lend them ([`borders`]; the budget counts a kept grid per tile, at most what
    /// is kept, and only without the apron).
    grids: std::sync::Mutex<Vec<TentGrid>>,
    /// A frame buffer handed back ([`Renderer::recycle`]) for the next frame to draw into.
    spare_frame: std::sync::Mutex<Option<FrameBuffer>>,
    /// The last frame's bins, for the next frame to refill.
    bins: std::sync::Mutex<Bins>,
    /// The last frame's border parts, for the next frame of the same tiles ([`borders`]).
    parts: std::sync::Mutex<borders::Parts>,
}

/// A rendered frame.
pub struct Rendered {
    pub frame: FrameBuffer,
    pub stats: FrameStats,
}

impl Renderer {
    /// `threads = 0` uses every core.
    pub fn new(threads: usize) -> Renderer {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool can be built");
        let threads = pool.current_num_threads();
        Renderer {
            pool,
            threads,
            budget: budget::DEFAULT_BUDGET_MIB << 20,
            force_apron: None,
            recycled: std::sync::Mutex::default(),
            grids: std::sync::Mutex::default(),
            spare_frame: std::sync::Mutex::default(),
            bins: std::sync::Mutex::default(),
            parts: std::sync::Mutex::default(),
        }
    }

    /// The same renderer with a memory budget of `bytes` (default
    /// [`budget::DEFAULT_BUDGET_MIB`] MiB).
    pub fn with_memory_budget(mut self, bytes: u64) -> Renderer {
        self.budget = bytes;
        self
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn memory_budget(&self) -> u64 {
        self.budget
    }

    /// Whether the scene's meshes and setup alone (an upper estimate, before any work) fit
    /// in the memory budget; if not, how many bytes they need.
    pub fn check_budget(&self, scene: &Scene) -> Result<(), u64> {
        let need = budget::scene_bytes(scene);
        if need > self.budget {
            Err(need)
        } else {
            Ok(())
        }
    }

    /// Geometry processor, then the pixel stages.
    pub fn render(&self, scene: &Scene) -> Rendered {
        let (rendered, setup) = self.render_with_setup(scene);
        self.recycle_setup(setup);
        rendered
    }

    /// Hands back a frame's setup the caller is done with ([`Renderer::render_with_setup`]),
    /// for the next frame's geometry processor to set its objects up in (as
    /// [`Renderer::render`] does by itself).
    pub fn recycle_setup(&self, setup: FrameSetup) {
        self.recycled
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .recycle(setup);
    }

    /// [`Renderer::render`], also handing back the frame's setup (for picking, statistics);
    /// hand it back with [`Renderer::recycle_setup`] when done.
    pub fn render_with_setup(&self, scene: &Scene) -> (Rendered, FrameSetup) {
        let start = Instant::now();
        let mut buffers =
            std::mem::take(&mut *self.recycled.lock().unwrap_or_else(|e| e.into_inner()));
        // The whole frame is one task on the pool: each `install` from outside it hands
        // the work to a worker and waits to be woken, where the pool's own tasks start at
        // once (binning the fine teapot, one thread: 0.14 ms a frame as its own `install`,
        // 0.10 ms inside the frame's).
        let (setup, geometry_ms, mut out) = self.pool.install(|| {
            let setup = geometry_processor_into(scene, &mut buffers);
            let geometry_ms = ms(start);
            let out = self.pixel_stages(&setup);
            (setup, geometry_ms, out)
        });
        // Its vertex buffer, until the setup comes back with the rest.
        *self.recycled.lock().unwrap_or_else(|e| e.into_inner()) = buffers;
        out.stats.time_ms.geometry = geometry_ms;
        out.stats.time_ms.total = ms(start);
        (out, setup)
    }

    /// Hands back a frame buffer the caller is done with, for the next frame of the same
    /// size to be drawn into: every pixel of a frame is written by its tile, so a recycled
    /// buffer needs neither allocating nor filling (0.2–0.3 ms at 512×512 on two threads).
    pub fn recycle(&self, frame: FrameBuffer) {
        *self.spare_frame.lock().unwrap_or_else(|e| e.into_inner()) = Some(frame);
    }

    /// The pixel stages for a frame the geometry processor has set up.
    pub fn render_setup(&self, setup: &FrameSetup) -> Rendered {
        self.pool.install(|| self.pixel_stages(setup))
    }

    /// [`Renderer::render_setup`], on a thread of the renderer's pool.
    fn pixel_stages(&self, setup: &FrameSetup) -> Rendered {
        debug_assert!(
            self.pool.current_thread_index().is_some(),
            "the pixel stages run on the renderer's pool"
        );
        let start = Instant::now();
        // No memory holds this many (`check_budget` refuses them long before).
        assert!(
            setup.objects.len() <= MAX_OBJECTS,
            "a frame holds at most 2^31 objects"
        );
        let tiles = tiles(setup);
        let mut bins = std::mem::take(&mut *self.bins.lock().unwrap_or_else(|e| e.into_inner()));
        let entries = bins.count(setup, apron(setup));
        let mut plan = budget::plan(self.budget, setup, self.threads, entries);
        if let (Some(apron), true) = (self.force_apron, needs_neighbours(setup.filter)) {
            assert!(
                apron || plan.passes == 1,
                "tiles keep their grids only in one pass"
            );
            plan.apron = apron;
        }
        let spare = self
            .spare_frame
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        let mut frame = match spare {
            Some(f) if (f.width, f.height) == (setup.width, setup.height) => f,
            _ => FrameBuffer::new_parallel(setup.width, setup.height, setup.background),
        };
        let mut stats = FrameStats {
            width: setup.width,
            height: setup.height,
            threads: self.threads,
            geometry: setup.stats.clone(),
            ..FrameStats::default()
        };
        // The renderer's kept buffers are taken out for the frame and put back after it,
        // never locked across the pool's work: a worker waiting inside this frame may take
        // up another caller's frame, which would then wait for the lock on its own stack.
        let mut grids = std::mem::take(&mut *self.grids.lock().unwrap_or_else(|e| e.into_inner()));
        let mut parts = std::mem::take(&mut *self.parts.lock().unwrap_or_else(|e| e.into_inner()));
        if needs_neighbours(setup.filter) && !plan.apron {
            // One pass holds every tile (the plan keeps grids only then).
            // The frame's rows are split up (on one thread) while the bins are laid out.
            let (_, rows) = rayon::join(
                || bins.fill(0..tiles.len()),
                || tile_rows(&mut frame, &tiles, 0..tiles.len()),
            );
            let counts = borders::render_tiles(
                setup,
                plan,
                &tiles,
                tile_grid(setup),
                &bins,
                rows,
                &mut grids,
                &mut parts,
                self.threads,
            );
            stats.add_counts(&counts);
            // At most a grid per tile is kept for the next frame (a bigger frame's, or one
            // on more threads, may have made more).
            grids.truncate(tiles.len());
        } else {
            let per_pass = tiles.len().div_ceil(plan.passes).max(1);
            for first in (0..tiles.len()).step_by(per_pass) {
                let pass = first..(first + per_pass).min(tiles.len());
                bins.fill(pass.clone());
                let bins = &bins;
                // Busiest tiles first (by objects binned), so that the last tiles the threads
                // take are light ones and none is left alone with a heavy one.
                let mut order: Vec<usize> = (0..pass.len()).collect();
                order.sort_by_key(|&k| std::cmp::Reverse(bins.len(pass.start + k)));
                let mut rows: Vec<Option<TileRows>> = tile_rows(&mut frame, &tiles, pass.clone())
                    .into_iter()
                    .map(Some)
                    .collect();
                let jobs: Vec<(usize, TileRows)> = order
                    .iter()
                    .map(|&k| (k, rows[k].take().expect("each tile once")))
                    .collect();
                let counts: Vec<FrameStats> = jobs
                    .into_par_iter()
                    .with_max_len(1)
                    .map(|(k, mut out)| {
                        let t = pass.start + k;
                        // Every pixel is filtered in the tile: the grid is the thread's own
                        // (with the apron) or none is needed, and this one stays empty.
                        let grid = TentGrid::default();
                        render_binned_tile(setup, plan, bins, t, tiles[t], grid, &mut out).stats
                    })
                    .collect();
                counts.iter().for_each(|c| stats.add_counts(c));
            }
        }
        *self.grids.lock().unwrap_or_else(|e| e.into_inner()) = grids;
        *self.parts.lock().unwrap_or_else(|e| e.into_inner()) = parts;
        *self.bins.lock().unwrap_or_else(|e| e.into_inner()) = bins;
        stats.budget = BudgetStats {
            budget_mib: budget::mib(self.budget),
            list_cap: plan.list_cap,
            passes: plan.passes,
            over_budget: plan.over_budget,
            ..stats.budget
        };
        stats.finish();
        stats.time_ms.total = ms(start);
        Rendered { frame, stats }
    }
}

fn ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// Renders with every core: the library's one-call entry point.
pub fn render(scene: &Scene) -> Rendered {
    Renderer::new(0).render(scene)
}

fn tiles(setup: &FrameSetup) -> Vec<PixelRect> {
    tiles_of_size(setup.width as i32, setup.height as i32)
}

/// The tiles of a frame of `w × h` pixels, row-major.
fn tiles_of_size(w: i32, h: i32) -> Vec<PixelRect> {
    let mut out = Vec::new();
    for y0 in (0..h).step_by(TILE as usize) {
        for x0 in (0..w).step_by(TILE as usize) {
            out.push(PixelRect {
                x0,
                y0,
                x1: (x0 + TILE).min(w),
                y1: (y0 + TILE).min(h),
            });
        }
    }
    out
}

fn apron(setup: &FrameSetup) -> i32 {
    i32::from(needs_neighbours(setup.filter))
}

/// Tiles across and down.
fn tile_grid(setup: &FrameSetup) -> (i32, i32) {
    tile_grid_of_size(setup.width as i32, setup.height as i32)
}

/// Tiles across and down of a frame of `w × h` pixels.
fn tile_grid_of_size(w: i32, h: i32) -> (i32, i32) {
    ((w + TILE - 1) / TILE, (h + TILE - 1) / TILE)
}

/// A tile's rows of the frame buffer, top to bottom.
type TileRows<'a> = Vec<&'a mut [Vec3]>;

/// The rows of each of the tiles `pass` (indices in row-major order) in the frame's pixels,
/// so that tiles can be written side by side.
fn tile_rows<'a>(
    frame: &'a mut FrameBuffer,
    tiles: &[PixelRect],
    pass: std::ops::Range<usize>,
) -> Vec<TileRows<'a>> {
    let mut out: Vec<TileRows> = tiles[pass.clone()]
        .iter()
        .map(|t| Vec::with_capacity((t.y1 - t.y0) as usize))
        .collect();
    let width = frame.width as usize;
    let columns = width.div_ceil(TILE as usize);
    for (y, row) in frame.pixels.chunks_mut(width).enumerate() {
        let first = (y / TILE as usize) * columns;
        let mut rest = row;
        for t in first..first + columns {
            let w = (tiles[t].x1 - tiles[t].x0) as usize;
            let (this, tail) = std::mem::take(&mut rest).split_at_mut(w);
            rest = tail;
            if pass.contains(&t) {
                out[t - pass.start].push(this);
            }
        }
    }
    out
}

/// What [`render_tile`] hands back for a tile (its pixels are in the frame).
struct TileOut {
    stats: FrameStats,
    /// The tile's tent grid (filled as `tent` says).
    grid: TentGrid,
    tent: TentLeft,
}

/// What is left of a tile's tent filter when [`render_tile`] is done.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TentLeft {
    /// Nothing: every pixel is filtered (with the apron, or another filter).
    Nothing,
    /// The pixels along the tile's borders: its grid holds its pixels, and
    /// [`borders`] gathers them from it and its neighbours' grids.
    Borders,
    /// Nothing, and the grid is not filled: no object meets the tile or the pixels around
    /// it, so each of its pixels shows the flat colour, and so does its neighbourhood.
    Flat,
}

/// The object processor pipeline's scan over one tile: gathers in `s.lists` (row-major over
/// `ext`, the tile and its apron, if any) each pixel's list entries under the comparator's
/// early cut, at most `cap` kept, marks in `s.offered` the pixels offered any, and counts the
/// tile's own pixels' coverage classes into `stats`. The list rule's last step, each list's
/// sort and cut ([`PixelList::finish`], with its counts in [`ListCounts`]), is left to the
/// caller.
fn scan_lists(
    setup: &FrameSetup,
    cap: usize,
    tile: PixelRect,
    ext: PixelRect,
    bin: &[u32],
    s: &mut TileScratch,
    stats: &mut FrameStats,
) {
    let n = ext.area() as usize;
    if s.lists.len() < n {
        s.lists.resize_with(n, PixelList::default);
    }
    let lists = &mut s.lists[..n];
    lists.iter_mut().for_each(PixelList::clear);
    s.offered.clear();
    s.offered.resize((ext.y1 - ext.y0) as usize, 0);
    let offered = &mut s.offered[..];
    // One copy of the scan loop per classifier and list rule, so the pixel loop does not
    // dispatch.
    let mut scan = Scan {
        setup,
        cap,
        tile,
        ext,
        bin,
        lists: &mut *lists,
        offered: &mut *offered,
        stats: &mut *stats,
    };
    if setup.intersection_aa {
        scan.by_classifier::<true>();
    } else {
        scan.by_classifier::<false>();
    }
}

/// What a tile's finished lists add to the statistics, summed in locals: the histogram's
/// stores would otherwise make the compiler keep these in memory, a store-to-load chain
/// through every pixel. Short lists (nearly all) are counted by length here too, and added
/// to the histogram once a tile: each count into it tested its length and summed the
/// entries in memory (0.2 % of a fine teapot frame's instructions).
#[derive(Default)]
struct ListCounts {
    listed: u64,
    dropped: u64,
    truncated: u64,
    short: [u64; 16],
}

impl ListCounts {
    /// Finishes a gathered list ([`PixelList::finish`]) and counts it if it is one of the
    /// tile's `own` pixels (a long one straight into `stats`).
    #[inline(always)]
    fn finish(
        &mut self,
        setup: &FrameSetup,
        cap: usize,
        list: &mut PixelList,
        own: bool,
        stats: &mut FrameStats,
    ) {
        list.finish(setup, cap);
        if own {
            let len = list.entries.len();
            match self.short.get_mut(len) {
                Some(n) => *n += 1,
                None => stats.count_list(len),
            }
            self.listed += u64::from(len > 0);
            self.dropped += list.dropped;
            self.truncated += u64::from(list.dropped > 0);
        }
    }

    /// Into `stats`, with the tile's other pixels counted as empty lists.
    fn into_stats(self, tile: PixelRect, stats: &mut FrameStats) {
        for (len, &n) in self.short.iter().enumerate().skip(1) {
            if n > 0 {
                stats.count_lists(len, n);
            }
        }
        stats.count_lists(0, tile.area() - self.listed);
        stats.budget.entries_dropped += self.dropped;
        stats.budget.pixels_truncated += self.truncated;
    }
}

/// Rows of an object's bounding box at most this wide are classified whole rather than
/// over their span ([`row_span`]): with the classes computed in vector lanes a pixel
/// outside the span costs about a dozen instructions. Tile lists' instructions on the fine
/// teapot for 4, 8, 12, 16 and 24: 51.2, 48.2, 47.2, 47.1 and 47.1 M.
const NARROW_ROW: i32 = 16;

/// How many objects ahead of the one it scans a tile asks for an object's registers. With
/// 272-byte objects (now 192), bunny, one thread, 3 alternating rounds: the object processor
/// pipeline 11.9–12.8 ms a frame with 2, 9.9–10.3 with 4, 9.7–10.6 with 8 (earlier, with
/// 304-byte objects, 2, 4 and 8 had been alike within the noise). Once most objects were
/// scanned as one small box ([`SmallBox`]), each takes less time, and on the Zen 5 the
/// bunny's pipeline took 4.67–5.27 ms with 8 against 5.05–6.07 ms with 4 (6 alternating
/// rounds; the fine teapot's alike; 16 no better).
const PREFETCH_AHEAD: usize = 8;

/// What [`scan_lists`] scans objects over.
struct Scan<'a> {
    setup: &'a FrameSetup,
    cap: usize,
    tile: PixelRect,
    ext: PixelRect,
    /// The tile's objects.
    bin: &'a [u32],
    /// The lists of `ext`'s pixels, row-major.
    lists: &'a mut [PixelList],
    /// Per row of `ext`, a bit per pixel offered an entry.
    offered: &'a mut [u64],
    stats: &'a mut FrameStats,
}

/// What the scan asks of a classifier, as functions the compiler sees, so that each
/// classifier's copy of the scan holds only its own code (the refined one none of the
/// growth's square roots). The margins come back as lanes: handed back as an array, they
/// cost the scan a store-forwarding stall.
struct ScanClassifier<M, S> {
    /// Per edge, how far outside the line a pixel centre may be and still not be `None`.
    margin: M,
    /// What of a rectangle of an object's pixels may hold covered ones.
    scanned: S,
    /// How a pixel of what `scanned` keeps is classed.
    class: PixelClass,
}

/// How the scan classes a pixel from its edge distances.
#[derive(Clone, Copy, PartialEq, Eq)]
enum PixelClass {
    /// Against the margins ([`Lanes::against`], the grown and refined classifiers): a narrow
    /// box's rows are then classified whole ([`BoxRows`]).
    AgainstMargins,
    /// By the subpixel mask ([`exact`]).
    OfMask,
}

impl Scan<'_> {
    /// [`Scan::objects`] with the frame's classifier; `PER_SUBPIXEL` is whether its lists
    /// follow the per-subpixel rule (intersection anti-aliasing).
    #[inline(always)]
    fn by_classifier<const PER_SUBPIXEL: bool>(&mut self) {
        // The grown and refined classes are the edge distances against per-edge margins
        // (`against_margins`, here in vector lanes): the grown triangle's growth, or the
        // subpixel-centre reach. Refined also needs the pixel's subpixel centres inside the
        // bounding box, which holds exactly on `refined_box`. The exact class needs none,
        // but the span of a row ([`row_span`]) is the reach's.
        let reach = |o: &ObjectSetup| Lanes::new(o.reach);
        match self.setup.classifier {
            ClassifierKind::Grown => self.objects::<PER_SUBPIXEL>(ScanClassifier {
                margin: |o: &ObjectSetup| Lanes::new(o.grow()),
                scanned: |_: &ObjectSetup, r| r,
                class: PixelClass::AgainstMargins,
            }),
            ClassifierKind::Refined => self.objects::<PER_SUBPIXEL>(ScanClassifier {
                margin: reach,
                scanned: refined_box,
                class: PixelClass::AgainstMargins,
            }),
            ClassifierKind::Exact => self.objects::<PER_SUBPIXEL>(ScanClassifier {
                margin: reach,
                scanned: |_: &ObjectSetup, r| r,
                class: PixelClass::OfMask,
            }),
        }
    }

    /// Each object of `bin` over its pixels in `ext` that `scanned` keeps of a rectangle, row
    /// by row, stepping the edge distances incrementally (a box of at most eight by eight
    /// pixels all its rows at once, [`SmallBox`]); every pixel that `class` (of the
    /// distances and the object's margins) says is covered offers its entry to that pixel's
    /// list, under the per-subpixel list rule if `PER_SUBPIXEL` (intersection
    /// anti-aliasing), else the paper's ([`Offer::gather_under_rule`]). Pixels outside what
    /// `scanned` keeps must be `None`. Inlined into each arm of [`Scan::by_classifier`],
    /// whose `class` and rule are constants there: each copy holds one way of classing and
    /// one rule, and the pixel loop does not dispatch.
    #[inline(always)]
    fn objects<const PER_SUBPIXEL: bool>(
        &mut self,
        classifier: ScanClassifier<
            impl Fn(&ObjectSetup) -> Lanes,
            impl Fn(&ObjectSetup, PixelRect) -> PixelRect,
        >,
    ) {
        let ScanClassifier {
            margin: margin_of,
            scanned,
            class,
        } = classifier;
        let classify = |object: &ObjectSetup, d: Lanes, margin: Lanes| match class {
            PixelClass::AgainstMargins => d.against(margin),
            PixelClass::OfMask => exact(object, &d.to_array()),
        };
        let (setup, tile, ext, bin) = (self.setup, self.tile, self.ext, self.bin);
        let (lists, offered) = (&mut *self.lists, &mut *self.offered);
        let ew = (ext.x1 - ext.x0) as usize;
        // Whether the tile's pixels are scanned with an apron around them: without one
        // every scanned pixel is the tile's own.
        let apron = ext != tile;
        // Pixels of the tile in the objects' bounding boxes, and those covered: the rest
        // are the objects' `None` pixels.
        let (mut boxed, mut full, mut covered) = (0u64, 0u64, 0u64);
        // Each object's margins are formed while the one before it is scanned: the grown
        // triangle's are square roots, which the scan would otherwise wait for (bunny, one
        // thread, `--classifier grown`: the object processor pipeline 11.2–11.4 ms a frame
        // formed in turn, 10.2–10.6 one ahead, 9.9–10.1 when they were kept in the objects;
        // the refined scan's time and instructions unchanged).
        let margin_of_object =
            |k: usize| bin.get(k).map(|&id| margin_of(&setup.objects[id as usize]));
        let mut next_margin = margin_of_object(0);
        for (k, &id) in bin.iter().enumerate() {
            let margin = next_margin;
            next_margin = margin_of_object(k + 1);
            if let Some(&ahead) = bin.get(k + PREFETCH_AHEAD) {
                // A tile's objects are in id order but, at 192 bytes each (13 MB for the
                // bunny's), rarely still cached. With 272-byte objects, the first loads of
                // each object's registers were 45 % of the scan's cycles on the bunny
                // without it (perf); with it the object processor pipeline took 28 % less
                // time there on one thread, and frames on two threads were 2–11 % faster
                // on both peer scenes.
                setup.objects[ahead as usize].prefetch();
            }
            let object = &setup.objects[id as usize];
            let in_tile = object.pixels.intersect(&tile);
            boxed += in_tile.area();
            let r = scanned(
                object,
                if apron {
                    object.pixels.intersect(&ext)
                } else {
                    in_tile
                },
            );
            if r.is_empty() {
                continue;
            }
            let margin_lanes = margin.expect("every object of the bin has its margins");
            let step = Lanes::new(right_step(object));
            let down = Lanes::new(down_step(object));
            // The distances at each row's first pixel, stepped down from the box's corner.
            let mut row_start = Lanes::distances(&object.edges, r.x0, r.y0);
            // The tile's own columns of the box, bit `b` for column `r.x0 + b` (the rows of
            // the apron have none).
            let own_columns = bit_span(tile.x0 - r.x0, tile.x1 - r.x0, (r.x1 - r.x0) as usize);
            let offer = Offer::new(setup, self.cap, id, object);
            // Most objects of a fine mesh are a few pixels wide: their rows are classified
            // whole, eight pixels a register, where the distances allow (up to 16 wide).
            let mut box_rows = if class == PixelClass::AgainstMargins {
                BoxRows::new(&NarrowBox {
                    first: row_start,
                    step,
                    down,
                    margin: margin_lanes,
                    width: r.x1 - r.x0,
                    height: r.y1 - r.y0,
                })
            } else {
                None
            };
            if let Some(BoxRows::One(rows)) = &mut box_rows {
                if r.y1 - r.y0 <= SMALL_BOX {
                    let small = SmallBox {
                        r,
                        classes: rows.all_rows(r.y1 - r.y0),
                        own_columns,
                        apron,
                    };
                    let counts =
                        small.offer::<PER_SUBPIXEL>(setup, (tile, ext), lists, offered, &offer);
                    covered += counts.0;
                    full += counts.1;
                    continue;
                }
            }
            for j in r.y0..r.y1 {
                // The row's covered pixels in `lo..hi`, as bits (a row is at most `ext`'s
                // width, which fits a word), and which of them are `Full`.
                let (lo, hi, hit, whole) = if let Some(rows) = &mut box_rows {
                    let (hit, whole) = rows.next_row();
                    (r.x0, r.x1, hit, whole)
                } else {
                    let at_x0 = row_start;
                    row_start = row_start + down;
                    // A narrow row is classified whole: finding its span costs a 64-bit
                    // division per edge, more than classifying the few pixels it would skip.
                    let (lo, hi) = if r.x1 - r.x0 <= NARROW_ROW {
                        (r.x0, r.x1)
                    } else {
                        row_span(object, &margin_lanes.to_array(), j, r.x0, r.x1)
                    };
                    if lo >= hi {
                        continue;
                    }
                    // First the row's classes, then the offers of its covered pixels: two
                    // loops, so that the classifying one keeps its few values in registers.
                    let RowClasses { covered, full } = classify_row(
                        if lo == r.x0 {
                            at_x0
                        } else {
                            Lanes::distances(&object.edges, lo, j)
                        },
                        step,
                        (hi - lo) as usize,
                        |d| classify(object, d, margin_lanes),
                    );
                    (lo, hi, covered, full)
                };
                let start = (j - ext.y0) as usize * ew + (lo - ext.x0) as usize;
                let row = &mut lists[start..start + (hi - lo) as usize];
                // `lo - r.x0` is below the box's width, which fits a word.
                let own = if j >= tile.y0 && j < tile.y1 {
                    own_columns >> (lo - r.x0)
                } else {
                    0
                };
                offered[(j - ext.y0) as usize] |= hit << (lo - ext.x0);
                covered += u64::from((hit & own).count_ones());
                full += u64::from((whole & own).count_ones());
                let depths = depth_row(object, j);
                let mut rest = hit;
                while rest != 0 {
                    let k = rest.trailing_zeros() as usize;
                    rest &= rest - 1;
                    let depth = entry_depth_on(&depths, lo + k as i32);
                    offer.gather_under_rule::<PER_SUBPIXEL>(
                        setup,
                        &mut row[k],
                        class_of(whole, k),
                        depth,
                    );
                }
            }
        }
        self.stats.coverage.full += full;
        self.stats.coverage.partial += covered - full;
        self.stats.coverage.none += boxed - covered;
    }
}

/// The class of covered pixel `k` of a row or box whose covered-whole pixels are the bits
/// of `whole`.
#[inline(always)]
fn class_of(whole: u64, k: usize) -> Coverage {
    if whole >> k & 1 == 1 {
        Coverage::Full
    } else {
        Coverage::Partial
    }
}

/// The tallest box (at most eight pixels wide) whose rows [`SmallBox`] takes whole.
const SMALL_BOX: i32 = 8;

/// A box of an object's pixels at most eight wide and [`SMALL_BOX`] tall (most objects of
/// a fine mesh), its rows classified at once: its offers and its bookkeeping go over the
/// whole box, not row by row. The same offers in the same order as the row-by-row scan,
/// with the same depths (each row's [`depth_row`]).
struct SmallBox {
    r: PixelRect,
    /// The rows' classes, eight bits a row ([`crate::opp::lanes::RowLanes::all_rows`]).
    classes: (u64, u64),
    /// The tile's own columns of the box, bit `b` for column `r.x0 + b`.
    own_columns: u64,
    /// Whether the tile is scanned with an apron (else all of the box is the tile's own).
    apron: bool,
}

impl SmallBox {
    /// Offers the box's covered pixels' entries (under the per-subpixel list rule if
    /// `PER_SUBPIXEL`, as [`Scan::objects`]), marks them offered, and returns how many of
    /// the tile's own pixels are covered, and covered whole.
    #[inline(always)]
    fn offer<const PER_SUBPIXEL: bool>(
        &self,
        setup: &FrameSetup,
        (tile, ext): (PixelRect, PixelRect),
        lists: &mut [PixelList],
        offered: &mut [u64],
        offer: &Offer,
    ) -> (u64, u64) {
        let SmallBox {
            r,
            classes: (hit, whole),
            own_columns,
            apron,
        } = *self;
        let ew = (ext.x1 - ext.x0) as usize;
        let height = (r.y1 - r.y0) as usize;
        let (row0, column0) = ((r.y0 - ext.y0) as usize, (r.x0 - ext.x0) as usize);
        // A pixel's depth is its column's term plus its row's (`PlaneRow::eval`), the
        // columns' shared by the box's rows: formed once per column and row, not per pixel.
        let first_row = depth_row(offer.object, r.y0);
        let columns: [f32; 8] =
            std::array::from_fn(|x| first_row.column_term(pixel_centre(r.x0 + x as i32)));
        let mut rows = [0.0f32; SMALL_BOX as usize];
        for (y, row) in rows.iter_mut().enumerate().take(height) {
            offered[row0 + y] |= (hit >> (8 * y) & 0xff) << column0;
            *row = depth_row(offer.object, r.y0 + y as i32).y_term();
        }
        let own = if apron {
            let own_rows = bit_span(tile.y0 - r.y0, tile.y1 - r.y0, height);
            (0..height).fold(0u64, |own, y| {
                // The row's own columns if the row is the tile's own, else none.
                let own_row = (own_columns & 0xff) * (own_rows >> y & 1);
                own | own_row << (8 * y)
            })
        } else {
            u64::MAX
        };
        let mut rest = hit;
        while rest != 0 {
            let b = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            let (x, y) = (b % 8, b / 8);
            let depth = columns[x] + rows[y];
            let list = &mut lists[(row0 + y) * ew + column0 + x];
            offer.gather_under_rule::<PER_SUBPIXEL>(setup, list, class_of(whole, b), depth);
        }
        (
            u64::from((hit & own).count_ones()),
            u64::from((whole & own).count_ones()),
        )
    }
}

/// A row's classes as bits, bit `k` for its `k`th pixel: the pixels that are covered at
/// all, and those covered whole.
struct RowClasses {
    covered: u64,
    full: u64,
}

// A scanned row lies within a tile and its apron, so its classes fit a word.
const _: () = assert!(TILE + 2 <= 64);

/// The classes of `n` pixels (at most 64) of a row, the first at distances `d`, each the next
/// one `step` to the right.
#[inline(always)]
fn classify_row(
    mut d: Lanes,
    step: Lanes,
    n: usize,
    classify: impl Fn(Lanes) -> Coverage,
) -> RowClasses {
    let (mut covered, mut full) = (0u64, 0u64);
    for k in 0..n {
        let coverage = classify(d);
        covered |= u64::from(coverage != Coverage::None) << k;
        full |= u64::from(coverage == Coverage::Full) << k;
        d = d + step;
    }
    RowClasses { covered, full }
}

/// The tile's own columns of a row of `ext` (the tile and its apron), bit `k` for column
/// `ext.x0 + k`.
fn own_columns(tile: PixelRect, ext: PixelRect) -> u64 {
    bit_span(
        tile.x0 - ext.x0,
        tile.x1 - ext.x0,
        (ext.x1 - ext.x0) as usize,
    )
}

/// The bits `lo..hi` of a row of `n` (at most 64) pixels, each end clamped to the row.
#[inline]
fn bit_span(lo: i32, hi: i32, n: usize) -> u64 {
    let below = |k: i32| -> u64 {
        match k.clamp(0, n as i32) {
            64 => u64::MAX,
            k => (1 << k) - 1,
        }
    };
    below(hi) & !below(lo)
}

/// The object processor pipeline alone, over the whole frame on all threads of the pool it
/// runs in: every pixel's list (row-major), as the renderer builds it, without a cap (the
/// whole frame's lists are in memory at once). For benchmarks and tools that study the lists.
pub fn opp_lists(setup: &FrameSetup) -> Vec<Vec<Entry>> {
    finished_lists(setup, |(i, j), list| {
        list.iter().map(|c| c.emit(setup, i, j)).collect()
    })
}

/// [`opp_lists`] as the renderer's visibility pass meets them: each list's [`Candidate`]s,
/// the keys from which the pass emits each entry it walks. For benchmarks of the pass.
pub fn opp_candidate_lists(setup: &FrameSetup) -> Vec<Vec<Candidate>> {
    finished_lists(setup, |_, list| list.to_vec())
}

/// Every pixel's finished list (row-major), each made by `make` of its pixel and its
/// candidates, on all threads of the pool: [`opp_lists`]' and [`opp_candidate_lists`]'.
fn finished_lists<T: Send + Default>(
    setup: &FrameSetup,
    make: impl Fn((i32, i32), &[Candidate]) -> T + Sync,
) -> Vec<T> {
    let tiles = tiles(setup);
    // A tile no object meets hands back no lists: its pixels keep the empty default.
    let per_tile: Vec<Vec<T>> = scan_each_tile(setup, &tiles, |tile, lists| {
        let tw = (tile.x1 - tile.x0) as usize;
        lists
            .iter_mut()
            .enumerate()
            .map(|(k, l)| {
                l.finish(setup, usize::MAX);
                let (i, j) = (tile.x0 + (k % tw) as i32, tile.y0 + (k / tw) as i32);
                make((i, j), &l.entries)
            })
            .collect()
    });
    let w = setup.width as usize;
    let mut lists: Vec<T> = (0..w * setup.height as usize)
        .map(|_| T::default())
        .collect();
    for (tile, tile_lists) in tiles.iter().zip(per_tile) {
        let tw = (tile.x1 - tile.x0) as usize;
        for (k, list) in tile_lists.into_iter().enumerate() {
            let (x, y) = (tile.x0 as usize + k % tw, tile.y0 as usize + k / tw);
            lists[y * w + x] = list;
        }
    }
    lists
}

/// The object processor pipeline as a frame runs it, over the whole frame on all threads of
/// the pool it runs in: the tiles' bins, then the scan of each tile some object meets into
/// its thread's lists (`scan_lists`), nothing copied out. The list rule's last step, each
/// list's sort and cut, is left out, as a frame leaves it to the visibility pass. Returns
/// how many entries the scan gathered, so that a benchmark's work is not optimised away.
/// For benchmarks.
pub fn opp_scan(setup: &FrameSetup) -> usize {
    let tiles = tiles(setup);
    scan_each_tile(setup, &tiles, |_, lists| {
        lists.iter().map(|l| l.entries.len()).sum::<usize>()
    })
    .into_iter()
    .sum()
}

thread_local! {
    /// The bins of [`scan_each_tile`]'s last frame on this thread, kept as a renderer keeps
    /// its own, so that a benchmark of the scan allocates them once.
    static KEPT_BINS: std::cell::Cell<Bins> = std::cell::Cell::default();
}

/// The frame's objects binned to `tiles` as a frame bins them, then each tile scanned on its
/// thread's scratch, without a cap, and handed with its lists (row-major over the tile) to
/// `per_tile`; a tile no object meets is not scanned, as a frame does not scan it, and is
/// handed no lists. What [`opp_scan`] and [`finished_lists`] share.
fn scan_each_tile<T: Send>(
    setup: &FrameSetup,
    tiles: &[PixelRect],
    per_tile: impl Fn(PixelRect, &mut [PixelList]) -> T + Sync,
) -> Vec<T> {
    let mut bins = KEPT_BINS.take();
    bins.count(setup, apron(setup));
    bins.fill(0..tiles.len());
    let out = tiles
        .par_iter()
        .enumerate()
        .map(|(t, &tile)| {
            on_tile_scratch(&bins, t, |bin, s| {
                if bin.is_empty() {
                    return per_tile(tile, &mut []);
                }
                scan_lists(
                    setup,
                    usize::MAX,
                    tile,
                    tile,
                    bin,
                    s,
                    &mut FrameStats::default(),
                );
                per_tile(tile, &mut s.lists[..tile.area() as usize])
            })
        })
        .collect();
    KEPT_BINS.set(bins);
    out
}

thread_local! {
    /// Each worker thread's buffers, kept from tile to tile and frame to frame: a pixel's
    /// list reuses the allocation of the list before it, so pixels allocate nothing once the
    /// lists have grown (a rayon `map_init` would start afresh for every split of the work).
    /// A tile's work never re-enters the pool, so the borrow is never nested.
    static SCRATCH: std::cell::RefCell<TileScratch> = std::cell::RefCell::default();
}

/// Per-thread buffers for [`render_tile`].
#[derive(Default)]
struct TileScratch {
    lists: Vec<PixelList>,
    /// The entries the filter can see, flat, with their masks; `visible_start[p]` is where
    /// pixel `p`'s begin.
    visible: Vec<(ShadingEntry, SubpixelMask)>,
    visible_start: Vec<usize>,
    /// A tile's bin when it is gathered from several runs ([`Bins::bin`]).
    bin: Vec<u32>,
    /// Per row of the tile and its apron, a bit per pixel that was offered an entry (the
    /// others' lists are empty).
    offered: Vec<u64>,
    colours: Vec<Vec3>,
    /// The tent grid of the tile being filtered: the thread's own with the apron, else the
    /// tile's (see [`Renderer`]'s `grids`).
    tent: TentGrid,
    /// A grid of one background pixel, for the image's edges in tiles no object meets.
    flat: TentGrid,
    resolver: Resolver,
}

/// [`render_tile`] of tile `t` (`tile`) with its bin of `bins`, on this thread's scratch.
fn render_binned_tile(
    setup: &FrameSetup,
    plan: Plan,
    bins: &Bins,
    t: usize,
    tile: PixelRect,
    grid: TentGrid,
    out: &mut [&mut [Vec3]],
) -> TileOut {
    on_tile_scratch(bins, t, |bin, s| {
        render_tile(setup, plan, tile, bin, s, grid, out)
    })
}

/// `f` of tile `t`'s bin of `bins` and this thread's scratch: a bin that comes in several
/// runs ([`Bins::bin`]) is gathered into the scratch's own buffer, kept from tile to tile.
fn on_tile_scratch<R>(bins: &Bins, t: usize, f: impl FnOnce(&[u32], &mut TileScratch) -> R) -> R {
    SCRATCH.with_borrow_mut(|s| {
        let mut gathered = std::mem::take(&mut s.bin);
        let result = f(bins.bin(t, &mut gathered), s);
        s.bin = gathered;
        result
    })
}

/// One tile, start to end: its lists, what is visible, shading and the filter, with `grid`
/// for the tent filter's grid.
fn render_tile(
    setup: &FrameSetup,
    plan: Plan,
    tile: PixelRect,
    bin: &[u32],
    s: &mut TileScratch,
    mut grid: TentGrid,
    out: &mut [&mut [Vec3]],
) -> TileOut {
    let mut stats = FrameStats::default();
    if bin.is_empty() && needs_neighbours(setup.filter) {
        // No object meets the tile or the pixels around it (the bins reach one pixel out
        // for the tent): every pixel's neighbourhood (its pixels inside the image) is
        // background, and the filtered value of nine such is `tent_flat_value`'s.
        stats.count_lists(0, tile.area());
        let value = tent_flat_value(shown_background(setup));
        out.iter_mut().for_each(|row| row.fill(value));
        if !inside_the_image(setup, tile) {
            image_edges_of_flat_tile(setup, tile, &mut s.flat, out);
        }
        return TileOut {
            stats,
            grid,
            tent: TentLeft::Flat,
        };
    }
    let a = i32::from(plan.apron);
    let ext = PixelRect {
        x0: tile.x0 - a,
        y0: tile.y0 - a,
        x1: tile.x1 + a,
        y1: tile.y1 + a,
    }
    .intersect(&setup.screen());
    let n = ext.area() as usize;
    if bin.is_empty() {
        // No object meets the tile (or its apron): every list is empty and nothing is
        // visible; only the filter has work (the background).
        stats.count_lists(0, tile.area());
        s.visible.clear();
        s.visible_start.clear();
        s.visible_start.resize(n + 1, 0);
    } else {
        tile_entries(setup, plan, tile, ext, bin, s, &mut stats);
    }
    // A tile whose borders are gathered later keeps its grid until then; with the apron
    // (what the budget picks when the grids would not fit) the thread's own grid serves
    // tile after tile, and the tile's is handed back untouched.
    let keeps_grid = needs_neighbours(setup.filter) && !plan.apron;
    if keeps_grid {
        std::mem::swap(&mut s.tent, &mut grid);
    }
    let tent = filter_tile(setup, plan, tile, ext, s, &mut stats, out);
    if keeps_grid {
        std::mem::swap(&mut s.tent, &mut grid);
    }
    TileOut { stats, grid, tent }
}

/// The pixels of a tile no object meets (nor the pixels around it) that lie along the
/// image's edges, into its rows: each gathers only its neighbours inside the image, all of
/// them background, as [`gather_across`] gathers them from the tiles' grids (`flat` is
/// made a grid of one such pixel), so the same bits as filtering the tile.
fn image_edges_of_flat_tile(
    setup: &FrameSetup,
    tile: PixelRect,
    flat: &mut TentGrid,
    out: &mut [&mut [Vec3]],
) {
    flat.reset_to_one_flat_pixel(shown_background(setup));
    let screen = setup.screen();
    let flat = &*flat;
    let cell = |x: i32, y: i32| screen.contains(x, y).then_some((flat, 0));
    let (w, h) = (setup.width as i32, setup.height as i32);
    // Which of a pixel's neighbours lie in the image depends only on whether it is in the
    // image's first or last column and first or last row, and every one of them is the
    // same background cell: so each such kind of pixel gathers the same sums in the same
    // order, and is gathered once (a frame's edges were 0.5 % of a fine teapot frame's
    // instructions, gathered pixel by pixel).
    let mut by_kind: [Option<Vec3>; 16] = [None; 16];
    let mut value = |i: i32, j: i32| {
        let kind = usize::from(i == 0)
            | usize::from(i == w - 1) << 1
            | usize::from(j == 0) << 2
            | usize::from(j == h - 1) << 3;
        *by_kind[kind].get_or_insert_with(|| gather_across(i, j, cell))
    };
    for j in tile.y0..tile.y1 {
        let row = &mut out[(j - tile.y0) as usize];
        let mut put = |i: i32| row[(i - tile.x0) as usize] = value(i, j);
        if j == 0 || j == h - 1 {
            (tile.x0..tile.x1).for_each(&mut put);
        } else {
            [0, w - 1]
                .into_iter()
                .filter(|i| (tile.x0..tile.x1).contains(i))
                .for_each(put);
        }
    }
}

/// Whether the image has pixels beyond each side of `tile`.
fn inside_the_image(setup: &FrameSetup, tile: PixelRect) -> bool {
    tile.x0 > 0 && tile.y0 > 0 && tile.x1 < setup.width as i32 && tile.y1 < setup.height as i32
}

/// The object processor pipeline and the visibility pass over one tile with objects:
/// `s.visible` and `s.visible_start` for `ext`.
fn tile_entries(
    setup: &FrameSetup,
    plan: Plan,
    tile: PixelRect,
    ext: PixelRect,
    bin: &[u32],
    s: &mut TileScratch,
    stats: &mut FrameStats,
) {
    let ew = (ext.x1 - ext.x0) as usize;
    let n = ext.area() as usize;
    // Object processor pipeline: each object's pixels; the list rule per pixel is applied
    // as the visibility pass reaches it, so that each list is read while it is still in the
    // cache (finished first, then walked), and is timed with the pass.
    let t = Instant::now();
    scan_lists(setup, plan.list_cap, tile, ext, bin, s, stats);
    stats.time_ms.opp = ms(t);

    // Filter stage, visibility pass: which entries can still be seen, with their masks.
    let t = Instant::now();
    let mut counts = ListCounts::default();
    s.visible.clear();
    s.visible_start.clear();
    s.visible_start.reserve(n + 1);
    let mut hidden = 0;
    let own = own_columns(tile, ext);
    let rows = s.lists[..n].chunks_exact_mut(ew.max(1)).zip(ext.y0..);
    for ((row, j), &offered) in rows.zip(&s.offered) {
        let own = if j >= tile.y0 && j < tile.y1 { own } else { 0 };
        // Pixels never offered an entry have empty lists: nothing to walk.
        let mut next = 0;
        let mut rest = offered;
        while rest != 0 {
            let k = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            let len = s.visible.len();
            s.visible_start
                .extend(std::iter::repeat_n(len, k + 1 - next));
            next = k + 1;
            let is_own = own >> k & 1 == 1;
            counts.finish(setup, plan.list_cap, &mut row[k], is_own, stats);
            let list = &row[k].entries;
            let walked = visible_entries(setup, list, ext.x0 + k as i32, j, &mut s.visible);
            if is_own {
                hidden += (list.len() - walked) as u64;
            }
        }
        let len = s.visible.len();
        s.visible_start.extend(std::iter::repeat_n(len, ew - next));
    }
    stats.entries_hidden += hidden;
    counts.into_stats(tile, stats);
    s.visible_start.push(s.visible.len());
    stats.time_ms.filter = ms(t);
}

/// The shading stage and the filter over one tile whose visible entries are in `s`,
/// writing its pixels (all of them, or without the tent apron the ones whose neighbours
/// are all in the tile) to its rows `out`.
fn filter_tile(
    setup: &FrameSetup,
    plan: Plan,
    tile: PixelRect,
    ext: PixelRect,
    s: &mut TileScratch,
    stats: &mut FrameStats,
    out: &mut [&mut [Vec3]],
) -> TentLeft {
    let ew = (ext.x1 - ext.x0) as usize;
    // Shading stage: the visible entries.
    let t = Instant::now();
    shade_pixels(setup, ext, &s.visible, &s.visible_start, &mut s.colours);
    // Counted for the tile's own pixels (the apron's belong to its neighbours): a row of
    // them is one run of `visible`.
    for j in tile.y0..tile.y1 {
        let p0 = (j - ext.y0) as usize * ew + (tile.x0 - ext.x0) as usize;
        let p1 = p0 + (tile.x1 - tile.x0) as usize;
        stats.entries_shaded += (s.visible_start[p1] - s.visible_start[p0]) as u64;
    }
    stats.time_ms.shading = ms(t);

    // Filter stage: subpixel visibility and the filter.
    let t = Instant::now();
    let tw = (tile.x1 - tile.x0) as usize;
    let tent = needs_neighbours(setup.filter);
    if tent {
        s.tent.reset(ext, shown_background(setup));
    }
    let n = s.visible_start.len() - 1;
    let mut p = 0;
    while p < n {
        let range = s.visible_start[p]..s.visible_start[p + 1];
        if range.is_empty() {
            // A run of pixels with nothing visible (`visible_start` does not decrease).
            let run = s.visible_start[p..].partition_point(|&v| v == range.start) - 1;
            empty_run(setup, &mut s.tent, tile, ext, p, run, out);
            p += run;
            continue;
        }
        let single;
        let fragments: &[Fragment] =
            match uniform_pixel(setup, &s.visible[range.clone()], &s.colours[range.clone()]) {
                Some(f) => {
                    single = [f];
                    &single
                }
                None => {
                    let (i, j) = (ext.x0 + (p % ew) as i32, ext.y0 + (p / ew) as i32);
                    s.resolver
                        .resolve(setup, i, j, &s.visible[range.clone()], &s.colours[range])
                }
            };
        if tent {
            s.tent.push(fragments);
        } else {
            let (i, j) = (ext.x0 + (p % ew) as i32, ext.y0 + (p / ew) as i32);
            out[(j - tile.y0) as usize][(i - tile.x0) as usize] = box_filter(fragments);
        }
        p += 1;
    }
    let left = if tent && plan.apron {
        for (j, row) in (tile.y0..tile.y1).zip(out.iter_mut()) {
            s.tent.gather_row(j, tile.x0, tile.x1, row);
        }
        TentLeft::Nothing
    } else if tent {
        // The pixels whose neighbours are all in the tile; [`borders`] does the rest,
        // each part of the border once the tiles it reads are done, from their grids.
        if tw > 2 {
            for (j, row) in (tile.y0 + 1..tile.y1 - 1).zip(out.iter_mut().skip(1)) {
                s.tent
                    .gather_row(j, tile.x0 + 1, tile.x1 - 1, &mut row[1..tw - 1]);
            }
        }
        TentLeft::Borders
    } else {
        TentLeft::Nothing
    };
    stats.time_ms.filter += ms(t);
    left
}

/// The filter for the `run` pixels from `p` on (row-major over `ext`) that show nothing:
/// the background, composited as [`uniform_pixel`] does (the colour the tent grid was reset
/// with). The box filter's value is the same for each of them, so it is computed once.
fn empty_run(
    setup: &FrameSetup,
    tent: &mut TentGrid,
    tile: PixelRect,
    ext: PixelRect,
    p: usize,
    run: usize,
    out: &mut [&mut [Vec3]],
) {
    if needs_neighbours(setup.filter) {
        tent.push_flat_run(run);
        return;
    }
    let background = uniform_pixel(setup, &[], &[]).expect("the background is uniform");
    let colour = box_filter(&[background]);
    let ew = (ext.x1 - ext.x0) as usize;
    for q in p..p + run {
        let (i, j) = (ext.x0 + (q % ew) as i32, ext.y0 + (q / ew) as i32);
        out[(j - tile.y0) as usize][(i - tile.x0) as usize] = colour;
    }
}

/// The one fragment of a pixel that shows a single colour everywhere — nothing (the
/// background) or one opaque entry covering all of it — computed exactly as the
/// [`Resolver`] would, without its bookkeeping; `None` for any other pixel.
#[inline]
fn uniform_pixel(
    setup: &FrameSetup,
    visible: &[(ShadingEntry, SubpixelMask)],
    colours: &[Vec3],
) -> Option<Fragment> {
    let colour = match visible {
        [] => setup.background,
        [(entry, mask)]
            if mask.is_full() && setup.luts.is_opaque(entry.object) && !setup.intersection_aa =>
        {
            colours[0]
        }
        _ => return None,
    };
    // Composited onto nothing with full transmittance: `0 + c·1`, as the resolver computes.
    Some(Fragment {
        mask: SubpixelMask::FULL,
        colour: Vec3::ZERO + colour * 1.0,
    })
}

/// The pixels `lo..hi` of row `j` (within `x0..x1`) whose centre distances satisfy
/// `d + margin ≥ 0` for every edge. Every classifier says `None` when an edge fails that
/// test, so scanning only the span changes no entry; it only skips the bounding box's
/// empty corners, which for thin or slanted triangles are most of it.
fn row_span(
    object: &ObjectSetup,
    margin: &[i64; MAX_EDGES],
    j: i32,
    x0: i32,
    x1: i32,
) -> (i32, i32) {
    let (mut lo, mut hi) = (x0 as i64, x1 as i64);
    let yc = j as i64 * PIXEL + HALF_PIXEL;
    for (e, m) in object.edges.all().iter().zip(margin) {
        // d(i) + m = (PIXEL·a)·i + k.
        let k = e.b * yc + e.c + HALF_PIXEL * e.a + m;
        let step = PIXEL * e.a;
        match step.cmp(&0) {
            std::cmp::Ordering::Greater => lo = lo.max(-(k.div_euclid(step))),
            std::cmp::Ordering::Less => hi = hi.min(k.div_euclid(-step) + 1),
            std::cmp::Ordering::Equal if k < 0 => return (0, 0),
            std::cmp::Ordering::Equal => {}
        }
        if lo >= hi {
            return (0, 0);
        }
    }
    (lo as i32, hi as i32)
}

/// Shading and filter stages for a whole frame whose lists are given (`lists[j·W + i]`), on
/// one thread and without tiles: what the cycle-level simulator and the reference tests use.
/// The same stage functions as the tiled renderer, in the same order per pixel, so the frame
/// buffer is bit-identical to it when the lists are the same.
pub fn frame_from_lists(setup: &FrameSetup, lists: &[Vec<Entry>]) -> (FrameBuffer, FrameStats) {
    let (w, h) = (setup.width as i32, setup.height as i32);
    let mut stats = FrameStats {
        width: setup.width,
        height: setup.height,
        threads: 1,
        geometry: setup.stats.clone(),
        ..FrameStats::default()
    };
    let mut frame = FrameBuffer::new(setup.width, setup.height, setup.background);
    let mut resolver = Resolver::new();
    let mut visible = Vec::new();
    let mut colours = Vec::new();
    let tent = needs_neighbours(setup.filter);
    let mut grid = TentGrid::default();
    grid.reset(setup.screen(), shown_background(setup));
    for j in 0..h {
        for i in 0..w {
            let list = &lists[(j * w + i) as usize];
            stats.count_list(list.len());
            visible.clear();
            stats.entries_hidden +=
                (list.len() - visible_entries(setup, list, i, j, &mut visible)) as u64;
            stats.entries_shaded += visible.len() as u64;
            colours.clear();
            colours.extend(
                visible
                    .iter()
                    .map(|(entry, mask)| shade_visible(setup, entry, *mask, i, j)),
            );
            let fragments = resolver.resolve(setup, i, j, &visible, &colours);
            if tent {
                grid.push(fragments);
            } else {
                frame.pixels[(j * w + i) as usize] = box_filter(fragments);
            }
        }
    }
    if tent {
        for j in 0..h {
            for i in 0..w {
                frame.pixels[(j * w + i) as usize] = grid.gather(i, j);
            }
        }
    }
    stats.finish();
    (frame, stats)
}

/// The paper's list for one pixel, built by asking every object directly (no tiles, no
/// incremental stepping): the reference the tiled renderer and the simulator are tested
/// against, and what `--pixel` prints.
pub fn pixel_list(setup: &FrameSetup, i: i32, j: i32) -> Vec<Entry> {
    let mut list: Vec<Entry> = setup
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.pixels.contains(i, j))
        .filter_map(|(id, o)| {
            object_processor(setup, ObjectId(id as u32), i, j, &distances_at(o, i, j))
        })
        .collect();
    apply_list_rule(setup, &mut list);
    list
}

/// [`pixel_list`] with the list cut to at most `cap` entries as the renderer cuts it under
/// a memory budget (objects offered in id order, one at a time), and the count of entries
/// the cap dropped.
pub fn pixel_list_capped(setup: &FrameSetup, i: i32, j: i32, cap: usize) -> (Vec<Entry>, u64) {
    let mut list = gathered_list(setup, i, j, cap);
    list.finish(setup, cap);
    let entries = list.entries.iter().map(|c| c.emit(setup, i, j)).collect();
    (entries, list.dropped)
}

/// Pixel `(i, j)`'s list as the comparator gathers it under a cap of `cap`, before the list
/// rule's last step: every object offered in id order, one at a time.
fn gathered_list(setup: &FrameSetup, i: i32, j: i32, cap: usize) -> PixelList {
    let mut list = PixelList::default();
    for (id, object) in setup.objects.iter().enumerate() {
        if !object.pixels.contains(i, j) {
            continue;
        }
        let d = distances_at(object, i, j);
        let coverage = classify(setup.classifier, object, i, j, &d);
        if coverage == Coverage::None {
            continue;
        }
        let offer = Offer::new(setup, cap, id as u32, object);
        offer.gather(setup, &mut list, coverage, entry_depth(object, i, j));
    }
    list
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::opp::classifier_stats::classifier_stats_for;
    use crate::test_scene::pixel_setup;

    /// The scan's statistics are the definition's however a tile scans its objects (a box of
    /// up to eight by eight pixels whole, a wider or taller one row by row) and with or
    /// without the apron: triangles from half a pixel to twenty wide, cut by the tiles'
    /// borders and the image's edges. The coverage classes are every object's over its box
    /// ([`classifier_stats_for`]), the lists' lengths those of [`pixel_list`], pixel by
    /// pixel.
    #[test]
    fn scan_statistics_are_the_definitions_with_and_without_the_apron() {
        let (width, height) = (3 * TILE as u32 + 7, 2 * TILE as u32 + 5);
        let setup = random_triangles(width, height);
        let coverage = classifier_stats_for(&setup, &[setup.classifier])[0]
            .coverage
            .clone();
        let mut lengths = FrameStats::default();
        for j in 0..height as i32 {
            for i in 0..width as i32 {
                lengths.count_list(pixel_list(&setup, i, j).len());
            }
        }
        // Most objects take the small box's path, some the rows'.
        let small = setup
            .objects
            .iter()
            .filter(|o| o.pixels.x1 - o.pixels.x0 <= 8 && o.pixels.y1 - o.pixels.y0 <= 8)
            .count();
        assert!(small > 200 && small < setup.objects.len() - 40, "{small}");
        for threads in [1, 2] {
            for apron in [false, true] {
                let mut renderer = Renderer::new(threads);
                renderer.force_apron = Some(apron);
                let stats = renderer.render_setup(&setup).stats;
                let at = format!("{threads} threads, apron {apron}");
                assert_eq!(stats.coverage, coverage, "{at}");
                assert_eq!(
                    stats.list_length_histogram, lengths.list_length_histogram,
                    "{at}"
                );
                assert_eq!(stats.list_entries, lengths.list_entries, "{at}");
            }
        }
    }

    /// A frame of 400 random opaque triangles from half a pixel to twenty wide, some beyond
    /// the image's edges.
    fn random_triangles(width: u32, height: u32) -> FrameSetup {
        let mut rng = crate::test_rng::XorShift(0x0bad_5eed_1234_5678);
        let mut next = move |range: f64| (rng.next_u64() % 100_000) as f64 / 100_000.0 * range;
        let triangles: Vec<String> = (0..400)
            .map(|k| {
                let size = [0.6, 1.5, 4.0, 9.0, 20.0][k % 5];
                let (x, y) = (
                    next(width as f64 + 4.0) - 2.0,
                    next(height as f64 + 4.0) - 2.0,
                );
                let mut corner = || {
                    let (dx, dy) = (next(size), next(size));
                    format!("[{:.3}, {:.3}, {:.3}]", x + dx, y + dy, next(1.0))
                };
                format!("[{}, {}, {}]", corner(), corner(), corner())
            })
            .collect();
        let objects = format!(
            "[[objects]]\ntriangles = [{}]\nmaterial = {{ kd = [0.9, 0.4, 0.2] }}\n",
            triangles.join(", ")
        );
        pixel_setup(width, height, [0.1, 0.2, 0.3], "tent", &objects)
    }

    /// [`opp_scan`], the benchmarks' object processor pipeline, gathers what the comparator
    /// gathers: as many entries as [`gathered_list`] finds, pixel by pixel, before the list
    /// rule's last step, which cuts some of them here (the objects are opaque and overlap),
    /// on one thread and on two.
    #[test]
    fn the_scan_alone_gathers_every_list() {
        let (width, height) = (3 * TILE as u32 + 7, 2 * TILE as u32 + 5);
        let setup = random_triangles(width, height);
        let pixels = || (0..height as i32).flat_map(|j| (0..width as i32).map(move |i| (i, j)));
        let gathered: usize = pixels()
            .map(|(i, j)| gathered_list(&setup, i, j, usize::MAX).entries.len())
            .sum();
        let listed: usize = pixels().map(|(i, j)| pixel_list(&setup, i, j).len()).sum();
        assert!(listed > 4_000 && gathered > listed, "{gathered} {listed}");
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            assert_eq!(
                pool.install(|| opp_scan(&setup)),
                gathered,
                "{threads} threads"
            );
        }
    }

    /// Tiles that no object meets, inside the image and along its edges, take the flat
    /// shortcut: with objects inside, beside and one pixel off such tiles, the frame is the
    /// whole-frame grid's, bit for bit, with and without the apron, and again when the
    /// renderer's grids are reused for another scene and then for the first.
    #[test]
    fn tiles_no_object_meets_filter_as_the_whole_frame() {
        let scene = |second: &str| {
            let objects = format!(
                r#"
                [[objects]]
                triangles = [[[40.2, 35.0, 0.5], [60.7, 38.1, 0.5], [45.0, 60.3, 0.5]]]
                material = {{ kd = [0.9, 0.4, 0.2] }}
                [[objects]]
                triangles = [{second}]
                material = {{ kd = [0.2, 0.7, 0.9], opacity = 0.5 }}
            "#
            );
            pixel_setup(128, 128, [0.3, 0.1, 0.6], "tent", &objects)
        };
        // Ends a pixel before tile (2, 2) begins (its ring), or well inside tile (2, 2).
        let a = scene("[[70.0, 90.0, 0.3], [95.5, 63.2, 0.3], [90.0, 95.0, 0.3]]");
        let b = scene("[[66.0, 66.0, 0.3], [80.5, 70.2, 0.3], [70.0, 85.0, 0.3]]");
        let reference = |setup: &FrameSetup| frame_from_lists(setup, &opp_lists(setup)).0;
        let (ref_a, ref_b) = (reference(&a), reference(&b));
        for threads in [1, 2] {
            for apron in [false, true] {
                let mut renderer = Renderer::new(threads);
                renderer.force_apron = Some(apron);
                for (setup, expected) in [(&a, &ref_a), (&b, &ref_b), (&a, &ref_a)] {
                    let frame = renderer.render_setup(setup).frame;
                    assert!(
                        frame.bits() == expected.bits(),
                        "{threads} threads, apron {apron}"
                    );
                }
            }
        }
    }

    /// Images whose tiles along the edges meet no object, down to a pixel wide or tall,
    /// filter as the whole frame: the edge pixels of such tiles, gathered once per kind.
    /// (The one-tile images, 1×1 and 2×2, meet the object: they check the rest.)
    #[test]
    fn flat_tiles_along_the_image_edges_filter_as_the_whole_frame() {
        let objects = r#"
            [[objects]]
            triangles = [[[0.2, 0.3, 0.5], [0.9, 0.4, 0.5], [0.4, 0.8, 0.5]]]
            material = { kd = [0.9, 0.4, 0.2] }
        "#;
        let sizes = [
            (1, 1),
            (1, 45),
            (45, 1),
            (1, 130),
            (130, 1),
            (2, 2),
            (83, 41),
            (130, 87),
        ];
        for (width, height) in sizes {
            let setup = pixel_setup(width, height, [0.3, 0.1, 0.6], "tent", objects);
            let expected = frame_from_lists(&setup, &opp_lists(&setup)).0;
            for threads in [1, 2] {
                let frame = Renderer::new(threads).render_setup(&setup).frame;
                assert!(
                    frame.bits() == expected.bits(),
                    "{width}x{height}, {threads} threads"
                );
            }
        }
    }

    /// A recycled frame buffer is written whole: frames drawn into the last frame's buffer
    /// (another scene's), for each filter, with and without the tent apron and in several
    /// binning passes, are the frames drawn into fresh buffers, bit for bit.
    #[test]
    fn frames_drawn_into_recycled_buffers_are_fresh_frames() {
        let scene = |filter: &str, corners: &str| {
            let objects = format!(
                "[[objects]]\ntriangles = [{corners}]\n\
                 material = {{ kd = [0.9, 0.4, 0.2], opacity = 0.7 }}\n"
            );
            pixel_setup(160, 130, [0.3, 0.1, 0.6], filter, &objects)
        };
        // Each leaves tiles inside the image that no object meets where the other has one.
        let corners = [
            "[[-5.0, 3.5, 0.5], [60.0, 10.7, 0.5], [20.3, 55.0, 0.5]]",
            "[[100.0, 90.0, 0.3], [125.5, 94.2, 0.3], [106.0, 118.0, 0.3]]",
        ];
        for filter in ["tent", "box", "center"] {
            let setups = corners.map(|c| scene(filter, c));
            for (apron, budget) in [
                (Some(true), None),
                (Some(false), None),
                (None, Some(1 << 10)),
            ] {
                let new_renderer = || {
                    let mut renderer = Renderer::new(2);
                    renderer.force_apron = apron;
                    match budget {
                        Some(bytes) => renderer.with_memory_budget(bytes),
                        None => renderer,
                    }
                };
                let renderer = new_renderer();
                for setup in [&setups[0], &setups[1], &setups[0]] {
                    let rendered = renderer.render_setup(setup);
                    let expected = new_renderer().render_setup(setup);
                    if budget.is_some() {
                        assert!(rendered.stats.budget.passes > 1);
                    }
                    assert!(
                        rendered.frame.bits() == expected.frame.bits(),
                        "{filter}, apron {apron:?}, budget {budget:?}"
                    );
                    renderer.recycle(rendered.frame);
                }
            }
        }
    }

    /// One renderer drawing from several threads at once (its methods take `&self`): every
    /// frame is the one frame. A worker of the pool waiting inside a frame may take up
    /// another caller's frame on its own stack, so a renderer must hold none of its locks
    /// across the pool's work (a lock on the kept border parts did, and this hung).
    #[test]
    fn frames_drawn_at_once_on_one_renderer_are_the_frame() {
        let mut objects = String::new();
        for k in 0..200 {
            let (x, y) = ((k * 37 % 150) as f64, (k * 53 % 150) as f64);
            objects += &format!(
                "[[objects]]\ntriangles = [[[{x:.1}, {y:.1}, 0.3], [{:.1}, {:.1}, 0.5], \
                 [{:.1}, {:.1}, 0.7]]]\n",
                x + 9.0,
                y + 2.0,
                x + 3.0,
                y + 11.0
            );
        }
        let setup = pixel_setup(160, 160, [0.1, 0.2, 0.3], "tent", &objects);
        let renderer = Renderer::new(4);
        let first = renderer.render_setup(&setup);
        assert_eq!(
            first.stats.budget.passes, 1,
            "the grids kept, as the borders need"
        );
        let expected = first.frame.bits();
        std::thread::scope(|s| {
            for caller in 0..4 {
                let (renderer, setup, expected) = (&renderer, &setup, &expected);
                s.spawn(move || {
                    for frame in 0..100 {
                        let drawn = renderer.render_setup(setup).frame;
                        assert!(drawn.bits() == *expected, "caller {caller}, frame {frame}");
                    }
                });
            }
        });
    }

    /// `bit_span` is the bits of the pixels `lo..hi` that are in the row, for ends before,
    /// inside and past the row, on rows up to a word long.
    #[test]
    fn bit_spans_are_the_pixels_in_the_row() {
        for n in [0usize, 1, 5, 34, 63, 64] {
            for lo in -3..=n as i32 + 3 {
                for hi in -3..=n as i32 + 3 {
                    let expected = (0..n as i32)
                        .filter(|&k| k >= lo && k < hi)
                        .fold(0u64, |bits, k| bits | 1 << k);
                    assert_eq!(bit_span(lo, hi, n), expected, "{lo}..{hi} of {n}");
                }
            }
        }
    }

    /// With and without the apron, for tiles 40, 1 and 2 pixels wide and tall, opaque,
    /// transparent and background pixels on the tiles' borders: the same frame as the
    /// whole-frame grid of `frame_from_lists`, bit for bit, on 1 to 3 threads.
    #[test]
    fn the_tent_filter_across_tiles_is_the_apron_and_the_whole_frame() {
        let objects = r#"
            [[objects]]
            triangles = [[[-3.0, 2.5, 0.5], [70.0, 31.7, 0.5], [20.3, 40.0, 0.5]]]
            material = { kd = [0.9, 0.4, 0.2] }
            [[objects]]
            triangles = [[[31.5, -2.0, 0.3], [64.6, 33.5, 0.3], [28.0, 33.2, 0.3]]]
            material = { kd = [0.2, 0.7, 0.9], opacity = 0.4 }
            [[objects]]
            triangles = [[[0.0, 0.0, 0.7], [65.0, 0.0, 0.7], [0.0, 34.0, 0.7]]]
            material = { kd = [0.5, 0.5, 0.1] }
        "#;
        // Tiles 40 and 1 pixels wide, 40, 40 and 2 tall.
        let setup = pixel_setup(
            TILE as u32 + 1,
            2 * TILE as u32 + 2,
            [0.1, 0.2, 0.3],
            "tent",
            objects,
        );
        let (reference, _) = frame_from_lists(&setup, &opp_lists(&setup));
        for threads in 1..=3 {
            for apron in [false, true] {
                let mut renderer = Renderer::new(threads);
                renderer.force_apron = Some(apron);
                let frame = renderer.render_setup(&setup).frame;
                assert!(
                    frame.bits() == reference.bits(),
                    "{threads} threads, apron {apron}"
                );
            }
        }
    }
}
