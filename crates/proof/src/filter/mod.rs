//! The filter stage (§6): from a pixel's shaded list to the pixel's colour.
//!
//! In: a pixel's list entries front to back, with their subpixel masks ([`mask`]), shaded
//! colours and opacities. Out: the pixel colour.
//!
//! Visibility is resolved per subpixel: each subpixel goes to the first opaque object that
//! covers it; transparent objects in front of it are composited front to back
//! (`C += T·α·c`, `T *= 1 − α`) and the background shows through what remains. The result
//! is a partition of the 64 subpixels into [`Fragment`]s of one colour each, which the filter
//! then weights: `box` (equal weights over the pixel), `tent` (bilinear weights over a 2×2
//! pixel footprint centred on the pixel, so each pixel's subpixels also reach its eight
//! neighbours) or `center` (the pixel centre alone). Tent weights are small integers, so a
//! pixel's weights sum exactly; at the image border the filter is renormalised over the
//! subpixels that exist.

pub mod mask;

use glam::Vec3;

use crate::geometry::FrameSetup;
use crate::opp::{Coverage, Entry, PixelRect, SubpixelMask};
use crate::scene::FilterKind;
use mask::{centre_inside, object_mask};

/// The filter stage's visibility pass over one pixel's list: appends the entries that can
/// still be seen (some subpixel of theirs not yet hidden by opaque entries in front) with
/// their masks, and returns how many entries it walked before the pixel was fully covered.
pub fn visible_entries(
    setup: &FrameSetup,
    list: &[Entry],
    out: &mut Vec<(Entry, SubpixelMask)>,
) -> usize {
    if setup.intersection_aa {
        // Any entry may be in front at some subpixel: all that cover one are visible.
        out.extend(
            list.iter()
                .map(|e| (*e, entry_mask(setup, e)))
                .filter(|(_, m)| !m.is_empty()),
        );
        return list.len();
    }
    let mut open = SubpixelMask::FULL;
    for (walked, entry) in list.iter().enumerate() {
        let mask = entry_mask(setup, entry);
        if !(mask & open).is_empty() {
            out.push((*entry, mask));
            if setup.luts.is_opaque(entry.object) {
                open = open & !mask;
            }
        }
        if open.is_empty() {
            return walked + 1;
        }
    }
    list.len()
}

/// The subpixels an entry covers, as the filter stage sees them.
#[inline]
pub fn entry_mask(setup: &FrameSetup, entry: &Entry) -> SubpixelMask {
    if setup.filter == FilterKind::Center {
        return if centre_inside(&entry.distances) {
            SubpixelMask::FULL
        } else {
            SubpixelMask::EMPTY
        };
    }
    if entry.coverage == Coverage::Full {
        return SubpixelMask::FULL;
    }
    object_mask(&setup.objects[entry.object.0 as usize], &entry.distances)
}

/// Subpixels of one pixel that all show the same colour.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Fragment {
    pub mask: SubpixelMask,
    pub colour: Vec3,
}

/// A still-open region of subpixels: what has been composited so far, and how much of what
/// lies behind still shows (`transmittance`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
struct Open {
    mask: SubpixelMask,
    colour: Vec3,
    transmittance: f32,
}

/// Front-to-back subpixel visibility for one pixel. Feed it the list in order with
/// [`Resolver::add`]; it tells which entries are still visible, so the shading stage can
/// skip the rest.
#[derive(Clone, Debug, Default)]
pub struct Resolver {
    open: Vec<Open>,
    done: Vec<Fragment>,
}

impl Resolver {
    pub fn new() -> Resolver {
        Resolver::default()
    }

    /// Starts a pixel: all 64 subpixels open, nothing in front.
    pub fn reset(&mut self) {
        self.open.clear();
        self.done.clear();
        self.open.push(Open {
            mask: SubpixelMask::FULL,
            colour: Vec3::ZERO,
            transmittance: 1.0,
        });
    }

    /// Subpixels through which something behind can still be seen.
    pub fn open_mask(&self) -> SubpixelMask {
        self.open
            .iter()
            .fold(SubpixelMask::EMPTY, |m, o| m | o.mask)
    }

    /// Composites the next entry (front to back) covering `mask` with `colour` and `opacity`.
    pub fn add(&mut self, mask: SubpixelMask, colour: Vec3, opacity: f32) {
        let count = self.open.len();
        for k in 0..count {
            let o = self.open[k];
            let hit = o.mask & mask;
            if hit.is_empty() {
                continue;
            }
            self.open[k].mask = o.mask & !mask;
            if opacity >= 1.0 {
                self.done.push(Fragment {
                    mask: hit,
                    colour: o.colour + colour * o.transmittance,
                });
            } else {
                self.open.push(Open {
                    mask: hit,
                    colour: o.colour + colour * (opacity * o.transmittance),
                    transmittance: o.transmittance * (1.0 - opacity),
                });
            }
        }
        self.open.retain(|o| !o.mask.is_empty());
    }

    /// A whole pixel: its visible entries (front to back, with their masks) and their
    /// colours in, its fragments out — per pixel as the paper does, or per subpixel with
    /// intersection anti-aliasing.
    pub fn resolve(
        &mut self,
        setup: &FrameSetup,
        i: i32,
        j: i32,
        visible: &[(Entry, SubpixelMask)],
        colours: &[Vec3],
    ) -> &[Fragment] {
        if setup.intersection_aa && !visible.is_empty() {
            return self.resolve_per_subpixel(setup, i, j, visible, colours);
        }
        self.reset();
        for ((entry, mask), colour) in visible.iter().zip(colours) {
            self.add(*mask, *colour, setup.luts.opacity(entry.object));
        }
        self.finish(setup.background)
    }

    /// Visibility per subpixel from the entries' depth planes (intersection
    /// anti-aliasing): at each subpixel centre the entries covering it are ordered by their
    /// depth there (ties by object id) and composited front to back until opaque.
    pub fn resolve_per_subpixel(
        &mut self,
        setup: &FrameSetup,
        i: i32,
        j: i32,
        visible: &[(Entry, SubpixelMask)],
        colours: &[Vec3],
    ) -> &[Fragment] {
        self.open.clear();
        self.done.clear();
        let mut layers: Vec<(f32, u32, usize)> = Vec::with_capacity(visible.len());
        for bit in 0..64u32 {
            let x = i as f32 + ((bit % 8) as f32 + 0.5) / 8.0;
            let y = j as f32 + ((bit / 8) as f32 + 0.5) / 8.0;
            layers.clear();
            for (k, (entry, mask)) in visible.iter().enumerate() {
                if mask.0 >> bit & 1 == 1 {
                    let depth = setup.objects[entry.object.0 as usize].depth.eval(x, y);
                    layers.push((depth, entry.object.0, k));
                }
            }
            layers.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let (mut colour, mut transmittance) = (Vec3::ZERO, 1.0f32);
            for &(_, _, k) in &layers {
                let opacity = setup.luts.opacity(visible[k].0.object).min(1.0);
                colour += colours[k] * (opacity * transmittance);
                transmittance *= 1.0 - opacity;
                if transmittance <= 0.0 {
                    break;
                }
            }
            colour += setup.background * transmittance;
            self.done.push(Fragment {
                mask: SubpixelMask(1 << bit),
                colour,
            });
        }
        &self.done
    }

    /// Closes the pixel: what is still open shows the background.
    pub fn finish(&mut self, background: Vec3) -> &[Fragment] {
        for o in self.open.drain(..) {
            self.done.push(Fragment {
                mask: o.mask,
                colour: o.colour + background * o.transmittance,
            });
        }
        &self.done
    }
}

/// `box`: the mean over the pixel's 64 subpixels (also `center`, whose masks are all or
/// nothing).
pub fn box_filter(fragments: &[Fragment]) -> Vec3 {
    let sum = fragments
        .iter()
        .fold(Vec3::ZERO, |s, f| s + f.colour * f.mask.count() as f32);
    sum * (1.0 / 64.0)
}

/// Tent weights per subpixel column (and row), in 1/16: towards the left neighbour, the
/// pixel itself, the right neighbour. The weight is `1 − |distance to that pixel's centre|`.
const TENT_WEIGHTS: [[u32; 8]; 3] = [
    [7, 5, 3, 1, 0, 0, 0, 0],
    [9, 11, 13, 15, 15, 13, 11, 9],
    [0, 0, 0, 0, 1, 3, 5, 7],
];

/// Per neighbour offset, the sum of the tent weights of the bits of a byte (one subscanline).
const fn row_weight_table() -> [[u32; 256]; 3] {
    let mut t = [[0u32; 256]; 3];
    let mut side = 0;
    while side < 3 {
        let mut byte = 0;
        while byte < 256 {
            let mut a = 0;
            let mut s = 0;
            while a < 8 {
                if byte >> a & 1 == 1 {
                    s += TENT_WEIGHTS[side][a];
                }
                a += 1;
            }
            t[side][byte] = s;
            byte += 1;
        }
        side += 1;
    }
    t
}

static ROW_WEIGHTS: [[u32; 256]; 3] = row_weight_table();

/// The tent weight (in 1/256) that the subpixels in `mask` carry towards the neighbour at
/// offset `(dx, dy)`, both in `-1..=1`.
#[inline]
pub fn tent_weight(mask: SubpixelMask, dx: i32, dy: i32) -> u32 {
    let column = &ROW_WEIGHTS[(dx + 1) as usize];
    let rows = &TENT_WEIGHTS[(dy + 1) as usize];
    (0..8)
        .map(|b| rows[b] * column[(mask.0 >> (8 * b) & 0xff) as usize])
        .sum()
}

/// What one pixel's fragments contribute to itself and its eight neighbours under the
/// tent filter, indexed `(dy + 1)·3 + (dx + 1)`, as colour × weight (weights in 1/256).
pub fn tent_contributions(fragments: &[Fragment]) -> [Vec3; 9] {
    let mut out = [Vec3::ZERO; 9];
    for f in fragments {
        let weights = tent_weights(f.mask);
        for (slot, &w) in out.iter_mut().zip(&weights) {
            if w != 0 {
                *slot += f.colour * w as f32;
            }
        }
    }
    out
}

/// All nine of [`tent_weight`] at once: the subscanline sums once per side, then the rows.
#[inline]
pub fn tent_weights(mask: SubpixelMask) -> [u32; 9] {
    if mask.is_full() {
        return TENT_FULL_WEIGHTS;
    }
    let bytes: [usize; 8] = std::array::from_fn(|b| (mask.0 >> (8 * b) & 0xff) as usize);
    let mut out = [0u32; 9];
    for (side, table) in ROW_WEIGHTS.iter().enumerate() {
        let column: [u32; 8] = std::array::from_fn(|b| table[bytes[b]]);
        let dot = |rows: &[u32; 8], range: std::ops::Range<usize>| {
            range.map(|b| rows[b] * column[b]).sum::<u32>()
        };
        // The rows above reach only the upper half of the pixel, those below the lower.
        out[side] = dot(&TENT_WEIGHTS[0], 0..4);
        out[3 + side] = dot(&TENT_WEIGHTS[1], 0..8);
        out[6 + side] = dot(&TENT_WEIGHTS[2], 4..8);
    }
    out
}

/// The nine weights of a whole pixel (sides 96·16, corners 16·16, centre 96·96).
const TENT_FULL_WEIGHTS: [u32; 9] = [256, 1536, 256, 1536, 9216, 1536, 256, 1536, 256];

/// The tent filter's total weight from a whole pixel towards offset `k` (as in
/// [`tent_contributions`]).
pub fn tent_full_weight(k: usize) -> u32 {
    TENT_FULL_WEIGHTS[k]
}

/// The tent filter over a rectangle of pixels: push each pixel's fragments in row-major
/// order, then gather any pixel whose neighbours inside the image are all in the rectangle.
///
/// Most pixels show one colour everywhere (background, or the inside of an object); for
/// those only the colour is kept, and its contribution `c·w` is formed when gathered —
/// the same product [`tent_contributions`] would store.
#[derive(Clone, Debug, Default)]
pub struct TentGrid {
    rect: PixelRect,
    /// Per pixel: its colour if uniform (index `UNIFORM`), else an index into `mixed`.
    cells: Vec<(Vec3, u32)>,
    mixed: Vec<[Vec3; 9]>,
    /// The colour of flat regions (the background), and per row a bit per pixel that
    /// shows exactly it.
    flat: Vec3,
    flat_bits: Vec<u64>,
    words_per_row: usize,
    /// Column and row (within the rectangle) of the next pixel pushed.
    next: (usize, usize),
}

const UNIFORM: u32 = u32::MAX;

impl TentGrid {
    /// Starts a rectangle; `flat` is the colour expected to fill large regions.
    pub fn reset(&mut self, rect: PixelRect, flat: Vec3) {
        self.rect = rect;
        self.cells.clear();
        self.mixed.clear();
        self.flat = flat;
        self.next = (0, 0);
        self.words_per_row = ((rect.x1 - rect.x0).max(0) as usize).div_ceil(64) + 1;
        self.flat_bits.clear();
        self.flat_bits
            .resize(self.words_per_row * (rect.y1 - rect.y0).max(0) as usize, 0);
    }

    /// The next pixel's fragments.
    #[inline]
    pub fn push(&mut self, fragments: &[Fragment]) {
        match fragments {
            [f] if f.mask.is_full() => {
                if f.colour.to_array().map(f32::to_bits) == self.flat.to_array().map(f32::to_bits) {
                    let (x, y) = self.next;
                    self.flat_bits[y * self.words_per_row + x / 64] |= 1 << (x % 64);
                }
                self.cells.push((f.colour, UNIFORM));
            }
            _ => {
                self.cells.push((Vec3::ZERO, self.mixed.len() as u32));
                self.mixed.push(tent_contributions(fragments));
            }
        }
        // Keep the next pixel's column and row without dividing per pixel.
        self.next.0 += 1;
        if self.next.0 == (self.rect.x1 - self.rect.x0) as usize {
            self.next = (0, self.next.1 + 1);
        }
    }

    /// The filtered colour of pixel `(i, j)`. Neighbours are visited in a fixed order and
    /// the weights are exact integers, so the result does not depend on the rectangle.
    #[inline]
    pub fn gather(&self, i: i32, j: i32) -> Vec3 {
        let r = &self.rect;
        let mut sum = Vec3::ZERO;
        let mut weight = 0u32;
        for n in 0..9 {
            let (x, y) = (i + n % 3 - 1, j + n / 3 - 1);
            if x < r.x0 || x >= r.x1 || y < r.y0 || y >= r.y1 {
                continue;
            }
            let k = (8 - n) as usize;
            sum += self.contribution(self.cell(x, y), k);
            weight += TENT_FULL_WEIGHTS[k];
        }
        sum / weight as f32
    }

    /// [`TentGrid::gather`] for pixels `x0..x1` of row `j`, into `out`. Pixels whose whole
    /// neighbourhood is inside the rectangle take a straight path, and one whose nine
    /// pixels all show the flat colour gets that neighbourhood's result, computed once:
    /// the same inputs through the same operations give the same bits.
    pub fn gather_row(&self, j: i32, x0: i32, x1: i32, out: &mut [Vec3]) {
        let r = self.rect;
        let width = (r.x1 - r.x0) as usize;
        let inner_rows = j > r.y0 && j + 1 < r.y1;
        let mut flat_value = None;
        let words = self.words_per_row;
        // Bit `x` of `flat_word(w)` (for `x` in word `w`): the 3×3 pixels around `x` all
        // show the flat colour. Rows are ANDed, then each bit with its two neighbours.
        let column = |w: usize| -> u64 {
            let y = (j - r.y0) as usize;
            if w >= words {
                return 0;
            }
            (0..3).fold(!0, |acc, dy| acc & self.flat_bits[(y + dy - 1) * words + w])
        };
        let flat_word = |w: usize| -> u64 {
            let (left, here, right) = (
                if w > 0 { column(w - 1) } else { 0 },
                column(w),
                column(w + 1),
            );
            here & (here << 1 | left >> 63) & (here >> 1 | right << 63)
        };
        let mut word = (usize::MAX, 0);
        for (i, slot) in (x0..x1).zip(out.iter_mut()) {
            if !(inner_rows && i > r.x0 && i + 1 < r.x1) {
                *slot = self.gather(i, j);
                continue;
            }
            let x = (i - r.x0) as usize;
            if word.0 != x / 64 {
                word = (x / 64, flat_word(x / 64));
            }
            let flat = word.1 >> (x % 64) & 1 == 1;
            if flat {
                if let Some(v) = flat_value {
                    *slot = v;
                    continue;
                }
            }
            let centre = (j - r.y0) as usize * width + x;
            let cells = [
                centre - width - 1,
                centre - width,
                centre - width + 1,
                centre - 1,
                centre,
                centre + 1,
                centre + width - 1,
                centre + width,
                centre + width + 1,
            ];
            let mut sum = Vec3::ZERO;
            for (n, &c) in cells.iter().enumerate() {
                sum += self.contribution(c as u32, 8 - n);
            }
            let v = sum / FULL_PIXEL_WEIGHT as f32;
            if flat {
                flat_value = Some(v);
            }
            *slot = v;
        }
    }

    #[inline]
    fn cell(&self, x: i32, y: i32) -> u32 {
        ((y - self.rect.y0) * (self.rect.x1 - self.rect.x0) + (x - self.rect.x0)) as u32
    }

    /// What the pixel in `cell` contributes to its neighbour in direction `k`.
    #[inline]
    fn contribution(&self, cell: u32, k: usize) -> Vec3 {
        let (colour, index) = self.cells[cell as usize];
        if index == UNIFORM {
            Vec3::ZERO + colour * TENT_FULL_WEIGHTS[k] as f32
        } else {
            self.mixed[index as usize][k]
        }
    }
}

/// The tent weight a pixel receives in all from a full neighbourhood (128²).
const FULL_PIXEL_WEIGHT: u32 = 16384;

/// Whether a filter needs the neighbours' fragments.
pub fn needs_neighbours(kind: FilterKind) -> bool {
    kind == FilterKind::Tent
}
