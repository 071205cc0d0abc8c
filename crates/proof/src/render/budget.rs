//! The renderer's memory budget (beyond the paper: its hardware bounds a list by the number
//! of OPs; a CPU renderer must bound it by memory instead).
//!
//! In: a budget in bytes, the frame's setup and the thread count. Out: a [`Plan`] — how many
//! entries a pixel's list may keep (`list_cap`), in how many passes the tiles are binned
//! (`passes`) and whether the tiles resolve the tent filter's one-pixel apron (`apron`) —
//! such that the pixel stages' buffers fit in what the setup leaves over.
//!
//! The tent filter reaches one pixel into the neighbouring tiles. Without an apron each tile
//! keeps its tent grid until the parts of its border and its neighbours' that read it are
//! gathered, the pixels along the tiles' borders from the grids around them; with one, each tile
//! also resolves the pixels around it (10 % more pixels at 40×40) and keeps nothing. The
//! plan keeps the grids only when they fit beside the rest in one pass without lowering the
//! list cap the apron's plan would give, so the choice never changes a frame.
//!
//! Depth complexity is unbounded in real scenes (thousands of transparent layers, slivers
//! that are partial everywhere), and the renderer keeps a tile's lists in memory at once. So
//! each list is capped: while it is gathered, a list that reaches `2·list_cap` entries has the
//! list rule applied and is cut to its `list_cap` closest entries (by depth, then id); what
//! is cut is counted as `entries_dropped`. Under the paper's list rule the result is exactly
//! "the list rule, then the `list_cap` closest entries", whatever the order of the objects;
//! under the per-subpixel rule of intersection anti-aliasing it is the same procedure on
//! entries in object-id order (deterministic, but an entry cut early is not reconsidered).
//! A frame whose lists all fit is exact: the cap changes nothing.

use std::mem::size_of;
use std::sync::OnceLock;

use glam::{Vec3, Vec3A};

use super::bins::SPAN_BYTES;
use super::TILE;
use crate::filter::{needs_neighbours, TentGrid};
use crate::geometry::lut::ObjectLut;
use crate::geometry::FrameSetup;
use crate::opp::comparator::{Candidate, PixelList};
use crate::opp::{ObjectSetup, ShadingEntry, SubpixelMask};
use crate::scene::{Scene, ShadingModel};
use crate::shade::fast_phong::FastPhongSetup;

/// The default budget: 1 GiB.
pub const DEFAULT_BUDGET_MIB: u64 = 1024;

/// A list never keeps fewer entries than this, whatever the budget: below it the renderer
/// would degrade ordinary scenes rather than pathological ones.
pub const MIN_LIST_CAP: usize = 16;

/// Nor more than this (a power of two, as every cap is, so a list's `Vec` grows to exactly
/// `2·cap` by doubling).
pub const MAX_LIST_CAP: usize = 1 << 16;

/// How the pixel stages use the memory the setup leaves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// Entries a pixel's list keeps at most.
    pub list_cap: usize,
    /// Binning passes over the tiles: more than one when one pass's bins would not fit.
    pub passes: usize,
    /// Whether the budget was too small even for the minimum cap and one tile per pass:
    /// the renderer goes on with those, over budget (the caller should warn).
    pub over_budget: bool,
    /// Whether each tile resolves a one-pixel apron around itself for the tent filter
    /// (else each tile's tent grid is kept until the border parts that read it are
    /// gathered, the tiles' border pixels gathered across the grids). Always `false` for the
    /// other filters.
    pub apron: bool,
}

/// Bytes of one pixel's buffers per unit of list cap: a list fills to `2·cap` candidates
/// before it is cut, and up to `cap` entries reach the filter stage's visibility buffer
/// (entry, mask), the shading stage's colours and its marks (one per visible entry, see
/// [`crate::shade::shade_pixels`]).
const BYTES_PER_CAP: usize = 2 * size_of::<Candidate>()
    + size_of::<(ShadingEntry, SubpixelMask)>()
    + size_of::<Vec3>()
    + size_of::<u32>();

/// Bytes of one pixel's buffers whatever the cap: the gathered list (its header, the early
/// cut, the count of dropped entries), the visibility index, the tent grid's cell and mixed
/// fragments, the tile's output.
const BYTES_PER_PIXEL: usize = size_of::<PixelList>()
    + size_of::<usize>()
    + size_of::<Vec3A>()
    + size_of::<u32>()
    + size_of::<[Vec3A; 9]>()
    + size_of::<Vec3>();

/// Bytes per frame-buffer pixel: the frame, the tiles' results before they are copied into
/// it, and the 8-bit image the PNG encoder writes.
const FRAME_BYTES_PER_PIXEL: u64 = (2 * size_of::<Vec3>() + 3) as u64;

/// Pixels of a tile with its one-pixel apron.
const APRON_TILE_PIXELS: usize = ((TILE + 2) * (TILE + 2)) as usize;

/// Pixels of a tile alone.
const TILE_PIXELS: usize = (TILE * TILE) as usize;

/// Bytes per frame pixel of the tent grids kept when there is no apron, at most: a colour
/// and an index per pixel, a bit, and every pixel mixed (nine sums), in a `Vec` that grew
/// by doubling (twice that). Counted for every tile of the frame, though a tile's grid is
/// kept only until the border parts that read it are gathered (`borders`: about two rows
/// of tiles' grids are in use at once).
const KEPT_GRID_BYTES_PER_PIXEL: u64 =
    (size_of::<Vec3A>() + size_of::<u32>() + 1 + 2 * size_of::<[Vec3A; 9]>()) as u64;

/// And per tile: the grid itself, its shared zero sums (twice, as above), two spare words
/// of bits.
const KEPT_GRID_BYTES_PER_TILE: u64 =
    (size_of::<TentGrid>() + 2 * size_of::<[Vec3A; 9]>() + 2 * size_of::<u64>()) as u64;

/// What the frame's setup occupies (objects, LUT entries, fast Phong coefficients).
pub fn setup_bytes(setup: &FrameSetup) -> u64 {
    // Fast Phong's slots, as if every one were set up (its lights' coefficients, on the
    // heap, are not counted).
    (setup.objects.capacity() * size_of::<ObjectSetup>()
        + setup.luts.objects.capacity() * size_of::<ObjectLut>()
        + setup.fast_phong.len() * size_of::<OnceLock<FastPhongSetup>>()) as u64
}

/// An upper estimate, before the geometry processor runs, of what the scene's meshes and
/// its setup will occupy at the geometry processor's peak (its parallel chunks are collected
/// before they are joined, so the objects exist twice for a moment). Clipping can cut one
/// primitive into several objects; that is rare and not counted.
pub fn scene_bytes(scene: &Scene) -> u64 {
    let per_object = 2
        * (size_of::<ObjectSetup>() + size_of::<ObjectLut>() + size_of::<u32>()) as u64
        + SPAN_BYTES;
    let fast_phong = if scene.shading.model == ShadingModel::FastPhong {
        size_of::<OnceLock<FastPhongSetup>>() as u64
    } else {
        0
    };
    scene
        .models
        .iter()
        .map(|m| {
            let mesh = &m.mesh;
            let primitives = (mesh.triangles.len() + mesh.lines.len()) as u64;
            // Positions, normals (given or derived), and per-vertex work of the geometry
            // processor (transformed position, normal, colour: about four `Vec3`s more).
            let vertex_bytes = mesh.positions.len() as u64 * 6 * size_of::<Vec3>() as u64;
            let index_bytes = (mesh.triangles.len() * 12 + mesh.lines.len() * 8) as u64;
            vertex_bytes + index_bytes + primitives * (per_object + fast_phong)
        })
        .sum::<u64>()
        + scene.image.width as u64 * scene.image.height as u64 * FRAME_BYTES_PER_PIXEL
}

/// The plan for a frame: the largest power-of-two list cap whose buffers, for `workers`
/// tiles at once, fit in the budget beside the setup, the frame and the bins; for the tent
/// filter, without an apron if the kept grids fit too (see the module's doc).
pub fn plan(budget: u64, setup: &FrameSetup, workers: usize, bin_entries: u64) -> Plan {
    let tent = needs_neighbours(setup.filter);
    let fixed = setup_bytes(setup) + setup.objects.len() as u64 * SPAN_BYTES;
    let with_apron = plan_tiles(
        budget,
        setup,
        workers,
        bin_entries,
        fixed,
        APRON_TILE_PIXELS,
    );
    if !tent {
        return with_apron;
    }
    let (columns, rows) = super::tile_grid(setup);
    let pixels = setup.width as u64 * setup.height as u64;
    let kept =
        pixels * KEPT_GRID_BYTES_PER_PIXEL + (columns * rows) as u64 * KEPT_GRID_BYTES_PER_TILE;
    let without = plan_tiles(
        budget,
        setup,
        workers,
        bin_entries,
        fixed + kept,
        TILE_PIXELS,
    );
    let fits = |p: &Plan| p.passes == 1 && !p.over_budget;
    if fits(&with_apron) && fits(&without) && without.list_cap == with_apron.list_cap {
        without
    } else {
        Plan {
            apron: true,
            ..with_apron
        }
    }
}

/// [`plan`] with `kept` bytes kept for the whole frame (the setup's among them) and tiles of
/// `tile_pixels` pixels.
fn plan_tiles(
    budget: u64,
    setup: &FrameSetup,
    workers: usize,
    bin_entries: u64,
    kept: u64,
    tile_pixels: usize,
) -> Plan {
    let pixels = setup.width as u64 * setup.height as u64;
    let fixed = pixels * FRAME_BYTES_PER_PIXEL + kept;
    let left = budget.saturating_sub(fixed);
    // A quarter of what is left for the bins, the rest for the tiles' buffers.
    let bin_budget = (left / 4).max(1);
    let bin_bytes = bin_entries * size_of::<u32>() as u64;
    let (columns, rows) = super::tile_grid(setup);
    let tile_count = (columns * rows) as u64;
    let passes = bin_bytes.div_ceil(bin_budget).clamp(1, tile_count.max(1));
    let tiles_budget = left - left / 4;
    let per_worker = tiles_budget / workers.max(1) as u64;
    let per_pixel = per_worker / tile_pixels as u64;
    let cap = per_pixel.saturating_sub(BYTES_PER_PIXEL as u64) / BYTES_PER_CAP as u64;
    let over_budget = cap < MIN_LIST_CAP as u64 || bin_bytes.div_ceil(passes) > bin_budget;
    let cap = (cap as usize).clamp(MIN_LIST_CAP, MAX_LIST_CAP);
    Plan {
        list_cap: 1 << cap.ilog2(),
        passes: passes as usize,
        over_budget,
        apron: false,
    }
}

/// Mebibytes, for messages.
pub fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}
