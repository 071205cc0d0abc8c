//! The tiles of a frame under the tent filter with kept grids, and their borders.
//!
//! In: the frame's tiles, their bins and their rows of the frame buffer. Out: every pixel
//! filtered, and the tiles' counts. The tent filter (the filter stage's 2×2-pixel filter,
//! §3.4) reaches one pixel into the neighbouring tiles: each tile gathers the pixels whose
//! neighbours are all its own ([`super::render_tile`]) and keeps its grid; the pixels along
//! its borders are gathered from its grid and its neighbours' in parts (the top and bottom
//! rows, the left and right columns, the corners), each as soon as the tiles whose pixels
//! it reads are done, by whichever of them finishes last. The threads take the tiles in
//! row-major order, so that a part's tiles are done soon after one another and their
//! grids are still in the cache, and a grid goes back to the pool (for the next tile) as
//! soon as every part that reads it is gathered: the grids in use are about two rows of
//! tiles', which the core's cache holds, where one grid per tile kept to the frame's end
//! would be written to memory last touched a frame before. The same gather on the same
//! cells as one grid of the whole frame holding them all, so the same bits.

use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard, OnceLock, RwLock, RwLockReadGuard};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use super::bins::Bins;
use super::budget::Plan;
use super::{ms, render_binned_tile, TentLeft, TileRows, TILE};
use crate::filter::{
    gather_across, gather_column_across, gather_row_across, shown_background, GridRow, TentGrid,
};
use crate::geometry::FrameSetup;
use crate::opp::PixelRect;
use crate::stats::FrameStats;

/// Where a border gather finds the pixels of one of the tiles around a pixel: pixel
/// `(x, y)` is cell `origin + x·dx + y·dy` of `grid`. A [`TentLeft::Flat`] tile's pixels
/// are all the one flat pixel of a grid of one pixel.
#[derive(Clone, Copy)]
struct Cells<'a> {
    grid: &'a TentGrid,
    origin: isize,
    dx: isize,
    dy: isize,
}

impl<'a> Cells<'a> {
    /// The cells of `tile`'s own grid (a rectangle of just the tile).
    fn of_tile(grid: &'a TentGrid, tile: &PixelRect) -> Cells<'a> {
        let dy = (tile.x1 - tile.x0) as isize;
        Cells {
            grid,
            origin: grid.cell(tile.x0, tile.y0) as isize - tile.x0 as isize - tile.y0 as isize * dy,
            dx: 1,
            dy,
        }
    }

    /// Every pixel the one pixel of `grid`.
    fn all_one(grid: &'a TentGrid) -> Cells<'a> {
        Cells {
            grid,
            origin: 0,
            dx: 0,
            dy: 0,
        }
    }

    #[inline]
    fn at(&self, x: i32, y: i32) -> (&'a TentGrid, usize) {
        let cell = self.origin + x as isize * self.dx + y as isize * self.dy;
        (self.grid, cell as usize)
    }

    /// The tile's pixels from `(x, y)` on, `step` cells apart, as its grid holds them.
    #[inline]
    fn line_from(&self, x: i32, y: i32, step: isize) -> GridRow<'a> {
        GridRow {
            grid: self.grid,
            first: self.at(x, y).1,
            step: step as usize,
        }
    }

    /// Row `y` of the tile's pixels from `x`, as its grid holds them.
    #[inline]
    fn row_from(&self, x: i32, y: i32) -> GridRow<'a> {
        self.line_from(x, y, self.dx)
    }

    /// Column `x` of the tile's pixels from `y` down, as its grid holds them.
    #[inline]
    fn column_from(&self, x: i32, y: i32) -> GridRow<'a> {
        self.line_from(x, y, self.dy)
    }
}

/// The three rows of neighbours of row `j` of a tile from column `x0` on, when each lies in
/// one tile's cells (`rows`, for rows `j − 1`, `j` and `j + 1`).
fn grid_rows(rows: [Cells; 3], j: i32, x0: i32) -> [GridRow; 3] {
    std::array::from_fn(|d| rows[d].row_from(x0, j + d as i32 - 1))
}

/// The three columns of neighbours of column `i` of a tile from row `y0` down, when each
/// lies in one tile's cells (`columns`, for columns `i − 1`, `i` and `i + 1`).
fn grid_columns(columns: [Cells; 3], i: i32, y0: i32) -> [GridRow; 3] {
    std::array::from_fn(|d| columns[d].column_from(i + d as i32 - 1, y0))
}

const _: () = assert!(TILE <= 64, "a tile's row fits a flat-bit window");

/// One tile's place in the frame while the tiles are rendered.
struct Slot<'a> {
    /// The tile's rows of the frame: taken by the tile, then lent to each of its border
    /// parts' gathers in turn.
    rows: Mutex<Option<TileRows<'a>>>,
    /// What is left of the tile's filter, once it is done.
    left: OnceLock<TentLeft>,
    /// Its grid, from when it is done until every border part that reads it is gathered.
    grid: RwLock<Option<TentGrid>>,
    /// Border parts that read its grid still to be gathered: the last one hands the grid
    /// back to the pool.
    readers: AtomicU32,
}

/// The parts of a tile's border that are gathered apart, each as soon as the tiles whose
/// pixels it reads are done (`Corner(k)`: top left, top right, bottom left, bottom right):
/// a tile's left column reads only the tile to its left besides itself, so it is gathered
/// when the two are done, while both are still in the core's cache, not when all eight
/// tiles around are (gathered that late, two thirds of the borders' time was waiting for
/// the cache: a fine teapot frame's borders took 0.41 ms on one thread, and 0.14 ms when
/// gathered a second time right after).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Top,
    Bottom,
    Left,
    Right,
    Corner(u8),
}

const PARTS: [Part; 8] = [
    Part::Top,
    Part::Bottom,
    Part::Left,
    Part::Right,
    Part::Corner(0),
    Part::Corner(1),
    Part::Corner(2),
    Part::Corner(3),
];

/// The pixels of `part` of `tile`'s border, if it has any: the top and bottom rows without
/// their corners, the left and right columns without theirs, the corners; together the
/// pixels along the tile's sides, each once (a tile one or two pixels wide or tall has
/// fewer parts).
fn part_pixels(tile: PixelRect, part: Part) -> Option<PixelRect> {
    let (x0, x1, y0, y1) = (tile.x0, tile.x1, tile.y0, tile.y1);
    let (w, h) = (x1 - x0, y1 - y0);
    let rect = |x0, y0, x1, y1| PixelRect { x0, y0, x1, y1 };
    let pixels = match part {
        Part::Top => rect(x0 + 1, y0, x1 - 1, y0 + 1),
        Part::Bottom if h > 1 => rect(x0 + 1, y1 - 1, x1 - 1, y1),
        Part::Left => rect(x0, y0 + 1, x0 + 1, y1 - 1),
        Part::Right if w > 1 => rect(x1 - 1, y0 + 1, x1, y1 - 1),
        Part::Corner(k) if (k & 1 == 0 || w > 1) && (k < 2 || h > 1) => {
            let (i, j) = (
                if k & 1 == 0 { x0 } else { x1 - 1 },
                if k < 2 { y0 } else { y1 - 1 },
            );
            rect(i, j, i + 1, j + 1)
        }
        _ => return None,
    };
    (!pixels.is_empty()).then_some(pixels)
}

/// Of the tiles around tile `(tx, ty)` (bit `(dy + 1)·3 + (dx + 1)`, itself bit 4), those
/// whose pixels the gather of `pixels` (of that tile) reads: the tiles of the frame of
/// `columns × rows` that the pixels' neighbours inside `screen` lie in.
fn tiles_read(
    pixels: PixelRect,
    (tx, ty): (i32, i32),
    (columns, rows): (i32, i32),
    screen: PixelRect,
) -> u16 {
    let around = PixelRect {
        x0: pixels.x0 - 1,
        y0: pixels.y0 - 1,
        x1: pixels.x1 + 1,
        y1: pixels.y1 + 1,
    }
    .intersect(&screen);
    let mut read = 0u16;
    for ty_read in around.y0 / TILE..=(around.y1 - 1) / TILE {
        for tx_read in around.x0 / TILE..=(around.x1 - 1) / TILE {
            let (dx, dy) = (tx_read - tx, ty_read - ty);
            debug_assert!(
                dx.abs() <= 1 && dy.abs() <= 1,
                "a border reads only the tiles around"
            );
            debug_assert!(tx_read < columns && ty_read < rows);
            read |= 1 << ((dy + 1) * 3 + dx + 1);
        }
    }
    read
}

/// Every tile's border parts, and for each tile the parts that read its pixels. A
/// renderer keeps them from frame to frame ([`Parts::for_frame`]): they depend only on the
/// frame's screen (its tiles and tiles across and down follow from it), and making them was
/// 0.07–0.15 ms of every frame, on one thread while the other waited.
#[derive(Default)]
pub(super) struct Parts {
    /// The screen of the frame they are the parts of.
    screen: PixelRect,
    /// Per tile and part (`8·t + k` for `PARTS[k]`): the tiles it reads ([`tiles_read`]),
    /// none if the tile has no such part.
    reads: Vec<u16>,
    /// Per part, how many of the tiles it reads are not done yet.
    waiting: Vec<AtomicU32>,
    /// The parts reading tile `t`: `readers[start[t]..start[t + 1]]`.
    start: Vec<usize>,
    readers: Vec<u32>,
}

impl Parts {
    fn new(tiles: &[PixelRect], (columns, rows): (i32, i32), screen: PixelRect) -> Parts {
        let reads: Vec<u16> = tiles
            .iter()
            .enumerate()
            .flat_map(|(t, &tile)| {
                let at = (t as i32 % columns, t as i32 / columns);
                PARTS.map(|part| {
                    part_pixels(tile, part)
                        .map_or(0, |pixels| tiles_read(pixels, at, (columns, rows), screen))
                })
            })
            .collect();
        let waiting = reads
            .iter()
            .map(|r| AtomicU32::new(r.count_ones()))
            .collect();
        let mut by_tile: Vec<Vec<u32>> = vec![Vec::new(); tiles.len()];
        for (p, &read) in reads.iter().enumerate() {
            for q in read_tiles(p / 8, read, columns) {
                by_tile[q].push(p as u32);
            }
        }
        let mut start = vec![0];
        start.extend(by_tile.iter().scan(0, |end, r| {
            *end += r.len();
            Some(*end)
        }));
        Parts {
            screen,
            reads,
            waiting,
            start,
            readers: by_tile.concat(),
        }
    }

    /// These parts made ready for a frame of `tiles` (as [`Parts::new`] makes them): made
    /// anew for another screen, else only their counts of tiles to wait for start afresh.
    fn for_frame(&mut self, tiles: &[PixelRect], grid: (i32, i32), screen: PixelRect) {
        if self.screen != screen {
            *self = Parts::new(tiles, grid, screen);
            return;
        }
        debug_assert_eq!(self.reads.len(), 8 * tiles.len(), "the screen's tiles");
        for (waiting, read) in self.waiting.iter_mut().zip(&self.reads) {
            *waiting.get_mut() = read.count_ones();
        }
    }

    /// The parts that read tile `t`.
    fn reading(&self, t: usize) -> &[u32] {
        &self.readers[self.start[t]..self.start[t + 1]]
    }
}

/// The tiles of `read` (bits as [`tiles_read`]'s) around tile `t` of a frame `columns`
/// tiles wide.
fn read_tiles(t: usize, read: u16, columns: i32) -> impl Iterator<Item = usize> {
    (0..9)
        .filter(move |n| read >> n & 1 == 1)
        .map(move |n| tile_at(t, n, columns))
}

/// The tile at `n` (`(dy + 1)·3 + (dx + 1)`) around tile `t` of a frame `columns` tiles wide,
/// which must be in the frame.
fn tile_at(t: usize, n: usize, columns: i32) -> usize {
    let (dx, dy) = (n as i32 % 3 - 1, n as i32 / 3 - 1);
    (t as i32 + dy * columns + dx) as usize
}

/// The frame's tiles and their borders, on the threads of the pool this runs on (`threads`
/// of them), with `pool` the grids to fill (any number, any content; all of them back in
/// it after, with those it had to make) and `parts` the last frame's border parts (any
/// layout, or none): the tiles' counts.
#[allow(clippy::too_many_arguments)]
pub(super) fn render_tiles(
    setup: &FrameSetup,
    plan: Plan,
    tiles: &[PixelRect],
    (columns, rows): (i32, i32),
    bins: &Bins,
    tile_rows: Vec<TileRows>,
    pool: &mut Vec<TentGrid>,
    parts: &mut Parts,
    threads: usize,
) -> FrameStats {
    debug_assert_eq!(tiles.len(), (columns * rows) as usize);
    parts.for_frame(tiles, (columns, rows), setup.screen());
    let parts = &*parts;
    let slots: Vec<Slot> = tile_rows
        .into_iter()
        .enumerate()
        .map(|(t, r)| Slot {
            rows: Mutex::new(Some(r)),
            left: OnceLock::new(),
            grid: RwLock::new(None),
            readers: AtomicU32::new(parts.reading(t).len() as u32),
        })
        .collect();
    let spare = Mutex::new(std::mem::take(pool));
    // What a flat tile's pixels read as: a grid of one flat pixel.
    let mut flat = TentGrid::default();
    flat.reset_to_one_flat_pixel(shown_background(setup));
    let next = AtomicUsize::new(0);
    let totals = Mutex::new(FrameStats::default());
    (0..threads.max(1))
        .into_par_iter()
        .with_max_len(1)
        .for_each(|_| {
            let mut stats = FrameStats::default();
            loop {
                let t = next.fetch_add(1, Ordering::Relaxed);
                if t >= tiles.len() {
                    break;
                }
                let grid = lock(&spare).pop().unwrap_or_default();
                let slot = &slots[t];
                let mut out = lock(&slot.rows).take().expect("each tile once");
                let tile = render_binned_tile(setup, plan, bins, t, tiles[t], grid, &mut out);
                stats.add_counts(&tile.stats);
                *lock(&slot.rows) = Some(out);
                let _ = slot.left.set(tile.tent);
                match tile.tent {
                    // Its pixels read as `flat`'s: the grid was not filled.
                    TentLeft::Flat => lock(&spare).push(tile.grid),
                    _ => *slot.grid.write().unwrap_or_else(|e| e.into_inner()) = Some(tile.grid),
                }
                let start = Instant::now();
                for &p in parts.reading(t) {
                    let p = p as usize;
                    if parts.waiting[p].fetch_sub(1, Ordering::AcqRel) > 1 {
                        continue;
                    }
                    // Every tile the part reads is done: the part, then the grids it read.
                    let (m, read) = (p / 8, parts.reads[p]);
                    gather_part(&slots, m, PARTS[p % 8], read, tiles, columns, &flat);
                    for q in read_tiles(m, read, columns) {
                        if slots[q].readers.fetch_sub(1, Ordering::AcqRel) == 1 {
                            let grid = slots[q].grid.write().unwrap_or_else(|e| e.into_inner());
                            if let Some(grid) = { grid }.take() {
                                lock(&spare).push(grid);
                            }
                        }
                    }
                }
                stats.time_ms.filter += ms(start);
            }
            lock(&totals).add_counts(&stats);
        });
    debug_assert!(
        parts.waiting.iter().all(|w| w.load(Ordering::Relaxed) == 0)
            && slots.iter().all(|s| s.readers.load(Ordering::Relaxed) == 0
                && s.grid.read().is_ok_and(|g| g.is_none())),
        "every border part gathered, every grid back in the pool"
    );
    *pool = spare.into_inner().unwrap_or_else(|e| e.into_inner());
    totals.into_inner().unwrap_or_else(|e| e.into_inner())
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The tent filter for the pixels of `part` of tile `t`'s border, if the tile left them
/// ([`TentLeft::Borders`]), from the grids of the tiles it reads (`read`, as
/// [`tiles_read`] gives them), all of which are done; into the tile's rows.
fn gather_part(
    slots: &[Slot],
    t: usize,
    part: Part,
    read: u16,
    tiles: &[PixelRect],
    columns: i32,
    flat: &TentGrid,
) {
    if slots[t].left.get() != Some(&TentLeft::Borders) {
        return;
    }
    // The grids of the tiles around this one that the part reads, `(dy + 1)·3 + (dx + 1)`:
    // read, not taken (other parts may be gathering from the same grids). The others are
    // left out: they may not be done, and no pixel of the part reads them.
    let guards: [Option<(usize, RwLockReadGuard<Option<TentGrid>>)>; 9] =
        std::array::from_fn(|n| {
            (read >> n & 1 == 1).then(|| {
                let k = tile_at(t, n, columns);
                (k, slots[k].grid.read().unwrap_or_else(|e| e.into_inner()))
            })
        });
    let around: [Option<Cells>; 9] = std::array::from_fn(|n| {
        guards[n]
            .as_ref()
            .map(|(k, grid)| match slots[*k].left.get() {
                Some(TentLeft::Flat) => Cells::all_one(flat),
                _ => Cells::of_tile(
                    grid.as_ref()
                        .expect("a grid is kept until the parts that read it are gathered"),
                    &tiles[*k],
                ),
            })
    });
    let mut rows = lock(&slots[t].rows);
    let out = rows
        .as_mut()
        .expect("a tile's rows are back once it is done");
    let tile = tiles[t];
    // A neighbour outside `read` lies outside the image (`tiles_read` takes every tile a
    // pixel of the part reads): no pixel there.
    let cells_of = |x: i32, y: i32| {
        let dx = i32::from(x >= tile.x1) - i32::from(x < tile.x0);
        let dy = i32::from(y >= tile.y1) - i32::from(y < tile.y0);
        around[((dy + 1) * 3 + dx + 1) as usize]
    };
    let put = |out: &mut TileRows, i: i32, j: i32, c: Vec3| {
        out[(j - tile.y0) as usize][(i - tile.x0) as usize] = c;
    };
    let (x0, x1, y0, y1) = (tile.x0, tile.x1, tile.y0, tile.y1);
    // Along a top or bottom edge, each of the three rows around a pixel lies in one tile's
    // cells, and so does each of the three columns along a left or right edge.
    match part {
        Part::Top | Part::Bottom => {
            let j = if part == Part::Top { y0 } else { y1 - 1 };
            let rows: [Option<Cells>; 3] = std::array::from_fn(|d| cells_of(x0, j + d as i32 - 1));
            if let [Some(above), Some(own), Some(below)] = rows {
                let row = &mut out[(j - tile.y0) as usize];
                gather_row_across(grid_rows([above, own, below], j, x0), row);
                return;
            }
            for i in x0 + 1..x1 - 1 {
                let cell = |x, y: i32| rows[(y - j + 1) as usize].map(|c| c.at(x, y));
                put(out, i, j, gather_across(i, j, cell));
            }
        }
        Part::Left | Part::Right => {
            let i = if part == Part::Left { x0 } else { x1 - 1 };
            let columns: [Option<Cells>; 3] =
                std::array::from_fn(|d| cells_of(i + d as i32 - 1, y0));
            if let [Some(left), Some(own), Some(right)] = columns {
                let column = (i - tile.x0) as usize;
                let neighbours = grid_columns([left, own, right], i, y0);
                gather_column_across(neighbours, (y1 - y0) as usize, |k, c| out[k][column] = c);
                return;
            }
            for j in y0 + 1..y1 - 1 {
                let cell = |x: i32, y| columns[(x - i + 1) as usize].map(|c| c.at(x, y));
                put(out, i, j, gather_across(i, j, cell));
            }
        }
        Part::Corner(k) => {
            let (i, j) = (
                if k & 1 == 0 { x0 } else { x1 - 1 },
                if k < 2 { y0 } else { y1 - 1 },
            );
            let cell = |x: i32, y: i32| cells_of(x, y).map(|c| c.at(x, y));
            put(out, i, j, gather_across(i, j, cell));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::{
        frame_from_lists, opp_lists, tile_grid_of_size, tiles_of_size, Renderer, TILE,
    };
    use crate::test_rng::XorShift;
    use crate::test_scene::pixel_setup;

    /// A frame of `width × height` pixels: its tiles, tiles across and down, and screen.
    fn frame_layout(width: i32, height: i32) -> (Vec<PixelRect>, (i32, i32), PixelRect) {
        let screen = PixelRect {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        };
        (
            tiles_of_size(width, height),
            tile_grid_of_size(width, height),
            screen,
        )
    }

    /// For every frame from 1×1 to 130×130 pixels (tiles down to one pixel wide or tall, at
    /// every place in the frame): a tile's border parts hold the pixels along its sides,
    /// each once; each part reads exactly the tiles its pixels' neighbours inside the image
    /// lie in, itself among them, as the gather finds them; it waits for all of them; and
    /// the parts reading a tile are exactly those.
    #[test]
    fn border_parts_are_the_sides_and_read_the_tiles_around() {
        for (w, h) in (1..=130).flat_map(|w| (1..=130).map(move |h| (w, h))) {
            let (tiles, grid, screen) = frame_layout(w, h);
            let parts = Parts::new(&tiles, grid, screen);
            for (t, &tile) in tiles.iter().enumerate() {
                let (tx, ty) = (t as i32 % grid.0, t as i32 / grid.0);
                let mut seen = std::collections::HashMap::new();
                for (k, part) in PARTS.into_iter().enumerate() {
                    let read = parts.reads[8 * t + k];
                    let Some(pixels) = part_pixels(tile, part) else {
                        assert_eq!(read, 0, "{w}x{h}, tile {t}, {part:?}");
                        continue;
                    };
                    assert_eq!(pixels.intersect(&tile), pixels);
                    let mut expected = 0u16;
                    for (i, j) in (pixels.y0..pixels.y1)
                        .flat_map(|j| (pixels.x0..pixels.x1).map(move |i| (i, j)))
                    {
                        *seen.entry((i, j)).or_insert(0) += 1;
                        for (x, y) in (0..9).map(|n| (i + n % 3 - 1, j + n / 3 - 1)) {
                            if screen.contains(x, y) {
                                // The tile `gather_part`'s `cells_of` finds the pixel in.
                                let dx = i32::from(x >= tile.x1) - i32::from(x < tile.x0);
                                let dy = i32::from(y >= tile.y1) - i32::from(y < tile.y0);
                                assert_eq!((x / TILE - tx, y / TILE - ty), (dx, dy));
                                expected |= 1 << ((dy + 1) * 3 + dx + 1);
                            }
                        }
                    }
                    assert_eq!(read, expected, "{w}x{h}, tile {t}, {part:?}");
                    assert_eq!(read >> 4 & 1, 1, "a part reads its own tile");
                    let waiting = parts.waiting[8 * t + k].load(Ordering::Relaxed);
                    assert_eq!(waiting, read.count_ones());
                }
                let sides: Vec<(i32, i32)> = (tile.y0..tile.y1)
                    .flat_map(|j| (tile.x0..tile.x1).map(move |i| (i, j)))
                    .filter(|&(i, j)| {
                        i == tile.x0 || i == tile.x1 - 1 || j == tile.y0 || j == tile.y1 - 1
                    })
                    .collect();
                assert_eq!(seen.len(), sides.len(), "{w}x{h}, tile {t}");
                assert!(
                    sides.iter().all(|p| seen.get(p) == Some(&1)),
                    "{w}x{h}, tile {t}"
                );
                let reading: Vec<u32> = (0..parts.reads.len() as u32)
                    .filter(|&p| {
                        let p = p as usize;
                        read_tiles(p / 8, parts.reads[p], grid.0).any(|q| q == t)
                    })
                    .collect();
                assert_eq!(parts.reading(t), reading, "{w}x{h}, tile {t}");
            }
        }
    }

    /// Parts kept from a frame, made ready for the next: the same as parts made for it, for
    /// the same layout (whatever the last frame left in its counts) and for another.
    #[test]
    fn kept_parts_are_made_ready_as_new_ones() {
        let mut kept = Parts::default();
        for (w, h) in [
            (130, 97),
            (130, 97),
            (81, 130),
            (81, 130),
            (1, 1),
            (130, 97),
        ] {
            // What a frame leaves: some parts counted down, some not.
            kept.waiting
                .iter_mut()
                .step_by(3)
                .for_each(|c| *c.get_mut() = 0);
            let (tiles, grid, screen) = frame_layout(w, h);
            let same_layout = kept.screen == screen;
            let made = kept.reads.as_ptr();
            kept.for_frame(&tiles, grid, screen);
            // For the same layout the parts are kept, not made anew.
            assert_eq!(same_layout, kept.reads.as_ptr() == made, "{w}x{h}");
            let new = Parts::new(&tiles, grid, screen);
            let counts = |p: &Parts| -> Vec<u32> {
                p.waiting
                    .iter()
                    .map(|c| c.load(Ordering::Relaxed))
                    .collect()
            };
            assert_eq!(kept.screen, new.screen, "{w}x{h}");
            assert_eq!(kept.reads, new.reads, "{w}x{h}");
            assert_eq!(counts(&kept), counts(&new), "{w}x{h}");
            assert_eq!(
                (&kept.start, &kept.readers),
                (&new.start, &new.readers),
                "{w}x{h}"
            );
        }
    }

    /// Frames of random sizes up to 130×130 (many a few pixels past a multiple of the tile,
    /// so that the last column and row of tiles are one to three pixels wide), with small
    /// opaque and transparent triangles and a band mostly left empty (flat tiles beside
    /// others), the grids kept (no apron): on one to four threads, frame after frame, the
    /// whole-frame grid's frame bit for bit.
    #[test]
    fn borders_of_random_frames_are_the_whole_frame() {
        let mut rng = XorShift(0x1234_5678_9abc_def1);
        let renderers: Vec<Renderer> = (1..=4)
            .map(|n| {
                let mut r = Renderer::new(n);
                r.force_apron = Some(false);
                r
            })
            .collect();
        let near_tiles = [
            41u32, 42, 43, 81, 82, 83, 121, 122, 123, 1, 2, 3, 40, 80, 120,
        ];
        for round in 0..60 {
            let side = |rng: &mut XorShift| match rng.next_u64() % 3 {
                0 => near_tiles[(rng.next_u64() % near_tiles.len() as u64) as usize],
                _ => 1 + (rng.next_u64() % 130) as u32,
            };
            let (width, height) = (side(&mut rng), side(&mut rng));
            let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            let empty_band = unit() * width as f64;
            let mut objects = String::new();
            for k in 0..(width * height / 40) as usize + 3 {
                let (x, y) = (unit() * width as f64, unit() * height as f64);
                if (x - empty_band).abs() < 30.0 && k % 2 == 0 {
                    continue;
                }
                let size = 0.3 + 5.0 * unit();
                let (u, v, z) = (size * unit(), size * unit(), [unit(), unit(), unit()]);
                objects += &small_triangle([x, y, u, v, size], z, k);
            }
            let setup = pixel_setup(width, height, [0.1, 0.2, 0.3], "tent", &objects);
            let (reference, _) = frame_from_lists(&setup, &opp_lists(&setup));
            for (threads, renderer) in (1..).zip(&renderers) {
                for frame in 0..2 {
                    let drawn = renderer.render_setup(&setup).frame;
                    assert!(
                        drawn.bits() == reference.bits(),
                        "round {round}: {width}x{height}, {threads} threads, frame {frame}"
                    );
                }
            }
        }
    }

    /// Over a frame of 6×4 tiles (the last column and row narrower), with small triangles,
    /// opaque and transparent, strewn across the tiles' borders and corners, and a band of
    /// tiles and one more tile with tiles above and below it left empty (flat), the borders
    /// gathered as the tiles finish give the whole-frame grid's frame bit for bit on one to
    /// three threads, frame after frame with the grids handed back; and on one thread the
    /// renderer never holds more than two rows of tiles' grids and three more.
    #[test]
    fn borders_gathered_as_tiles_finish_are_the_whole_frame() {
        let (width, height) = (5 * TILE as u32 + 17, 3 * TILE as u32 + 9);
        let mut rng = XorShift(0x05ee_db0d_e0f7_e1e5);
        let mut unit = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let mut objects = String::new();
        for k in 0..300 {
            let (x, y) = (unit() * width as f64, unit() * height as f64);
            let size = 1.0 + 6.0 * unit();
            // Leave the third column of tiles to the background, and the fifth column's
            // second tile, so that tiles above and below it gather a border row from a
            // flat tile (a triangle reaches from `x` to `x + size`, the bins one pixel
            // further).
            let tiles = |from: f64, to: f64| from * TILE as f64 - 2.0..to * TILE as f64 + 2.0;
            let meets =
                |band: std::ops::Range<f64>, at: f64| at + size >= band.start && at < band.end;
            if meets(tiles(2.0, 3.0), x) || (meets(tiles(4.0, 5.0), x) && meets(tiles(1.0, 2.0), y))
            {
                continue;
            }
            let (u, v, z) = (size * unit(), size * unit(), [unit(), unit(), unit()]);
            objects += &small_triangle([x, y, u, v, size], z, k);
        }
        let setup = pixel_setup(width, height, [0.1, 0.2, 0.3], "tent", &objects);
        let (reference, _) = frame_from_lists(&setup, &opp_lists(&setup));
        let flat = (0..4).filter(|&y| bins_of(&setup, 2, y) == 0).count();
        assert_eq!(flat, 4, "the third column's tiles are flat");
        assert_eq!(
            bins_of(&setup, 4, 1),
            0,
            "the fifth column's second tile is flat"
        );
        assert!(bins_of(&setup, 4, 0) > 0 && bins_of(&setup, 4, 2) > 0);
        for threads in 1..=3 {
            let renderer = Renderer::new(threads);
            for frame in 0..2 {
                let drawn = renderer.render_setup(&setup).frame;
                assert!(
                    drawn.bits() == reference.bits(),
                    "{threads} threads, frame {frame}"
                );
                if threads == 1 {
                    let kept = renderer.grids.lock().expect("not poisoned").len();
                    assert!(kept > 0 && kept <= 2 * 6 + 3, "{kept} grids");
                }
            }
        }
    }

    /// A tile's top and bottom border rows, their flat neighbourhoods found from the grids'
    /// flat bits ([`gather_row_across`]), are [`gather_across`] of the same cells bit for
    /// bit, and the flat ones found are exactly those whose nine pixels are flat: over grids
    /// of the tile and those above and below whose pixels are flat, of another colour or
    /// split in two at random (flat runs starting and ending at every offset, mostly flat in
    /// some rounds), tiles 40, 23, 3, 2 and 1 pixels wide, and with a flat tile's one pixel
    /// standing for the tile above in some rounds.
    #[test]
    fn border_rows_are_gather_across_bit_for_bit() {
        use crate::filter::{flat_neighbourhoods_of, TestPixel};
        let flat = Vec3::new(0.1, 0.2, 0.3);
        let mut rng = XorShift(0xb0_4d_e7_5e);
        let mut next = move || rng.next_u64();
        let t = TILE;
        let mut one = TentGrid::default();
        one.reset_to_one_flat_pixel(flat);
        for round in 0..80 {
            // Full tiles, and the narrower ones of an image's last column.
            let width = [t, t - 17, 3, 2, 1][round % 5];
            let rect = |ty: i32| PixelRect {
                x0: t,
                y0: ty * t,
                x1: t + width,
                y1: (ty + 1) * t,
            };
            let grids: [TentGrid; 3] = std::array::from_fn(|ty| {
                let mut grid = TentGrid::default();
                grid.reset(rect(ty as i32), flat);
                for _ in 0..rect(ty as i32).area() {
                    let r = next();
                    let flat_share = if round % 3 == 0 { 15 } else { 12 };
                    let colour = Vec3::new((r % 89) as f32 / 9.0, 0.5, -((r % 7) as f32));
                    let pixel = match r % 16 {
                        k if k < flat_share && r % 5 == 0 => TestPixel::FlatColour,
                        k if k < flat_share => TestPixel::Flat,
                        k if k % 2 == 0 => TestPixel::Uniform(colour),
                        _ => TestPixel::Split(colour, next()),
                    };
                    grid.push_test_pixel(pixel);
                }
                grid
            });
            let above = if round % 4 == 3 {
                Cells::all_one(&one)
            } else {
                Cells::of_tile(&grids[0], &rect(0))
            };
            let (own, below) = (
                Cells::of_tile(&grids[1], &rect(1)),
                Cells::of_tile(&grids[2], &rect(2)),
            );
            let tile = rect(1);
            for (j, rows) in [
                (tile.y0, [above, own, own]),
                (tile.y1 - 1, [own, own, below]),
            ] {
                let mut out = vec![Vec3::NAN; width as usize];
                gather_row_across(grid_rows(rows, j, tile.x0), &mut out);
                let flat_bits = flat_neighbourhoods_of(grid_rows(rows, j, tile.x0));
                for i in tile.x0 + 1..tile.x1 - 1 {
                    let cell = |x, y: i32| Some(rows[(y - j + 1) as usize].at(x, y));
                    let expected = gather_across(i, j, cell).to_array().map(f32::to_bits);
                    let got = out[(i - tile.x0) as usize].to_array().map(f32::to_bits);
                    assert_eq!(got, expected, "round {round}, pixel ({i}, {j})");
                    // And no flat neighbourhood missed (which would only be slower).
                    let nine_flat = (0..9).all(|n| {
                        let (dx, dy) = (n as i32 % 3 - 1, n as i32 / 3 - 1);
                        let (grid, cell) = rows[n / 3].at(i + dx, j + dy);
                        grid.is_flat(cell)
                    });
                    let found = flat_bits >> (i - tile.x0 - 1) & 1 == 1;
                    assert_eq!(found, nine_flat, "round {round}, pixel ({i}, {j})");
                }
            }
        }
    }

    /// A scene file's object: the triangle with a corner at `(x, y)` reaching `size` right
    /// and down (its other corners `u` along the bottom and `v` down the right side), at
    /// depths `z`, half transparent if `k` is a multiple of three, else opaque.
    fn small_triangle([x, y, u, v, size]: [f64; 5], z: [f64; 3], k: usize) -> String {
        let corners = [
            (x, y, z[0]),
            (x + u, y + size, z[1]),
            (x + size, y + v, z[2]),
        ]
        .map(|(x, y, z)| format!("[{x:.3}, {y:.3}, {z:.3}]"));
        format!(
            "[[objects]]\ntriangles = [[{}]]\n\
             material = {{ kd = [0.9, 0.4, 0.2], opacity = {} }}\n",
            corners.join(", "),
            if k.is_multiple_of(3) { 0.5 } else { 1.0 },
        )
    }

    /// How many objects tile `(x, y)` of `setup` holds, with the tent's apron.
    fn bins_of(setup: &FrameSetup, x: i32, y: i32) -> usize {
        let mut bins = Bins::default();
        bins.count(setup, 1);
        let (columns, _) = crate::render::tile_grid(setup);
        bins.len((y * columns + x) as usize)
    }

    /// Frames of one pixel, of a few, of one column or row of tiles, and with tiles one
    /// pixel wide or tall, drawn one after another by the same renderers (their pools of
    /// grids carried from size to size) on one to four threads: each the whole-frame
    /// grid's, bit for bit.
    #[test]
    fn borders_of_frames_of_every_shape_are_the_whole_frame() {
        let objects = r#"
            [[objects]]
            triangles = [[[-3.0, 0.4, 0.5], [300.0, 60.7, 0.5], [0.6, 140.0, 0.5]]]
            material = { kd = [0.9, 0.4, 0.2] }
            [[objects]]
            triangles = [[[0.2, 0.3, 0.3], [2.6, 1.1, 0.3], [1.0, 2.9, 0.3]]]
            material = { kd = [0.2, 0.7, 0.9], opacity = 0.4 }
        "#;
        let t = TILE as u32;
        let sizes = [
            (1, 1),
            (3, 2),
            (1, 3 * t + 1),
            (3 * t + 1, 1),
            (t + 1, t + 2),
            (217, 129),
        ];
        let renderers: Vec<Renderer> = (1..=4).map(Renderer::new).collect();
        for (width, height) in sizes {
            let setup = pixel_setup(width, height, [0.1, 0.2, 0.3], "tent", objects);
            let (reference, _) = frame_from_lists(&setup, &opp_lists(&setup));
            for (threads, renderer) in (1..).zip(&renderers) {
                let drawn = renderer.render_setup(&setup).frame;
                assert!(
                    drawn.bits() == reference.bits(),
                    "{width}x{height}, {threads} threads"
                );
            }
        }
    }
}
