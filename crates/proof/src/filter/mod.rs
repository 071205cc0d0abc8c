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
mod per_subpixel;

use glam::{Vec3, Vec3A};

use crate::geometry::FrameSetup;
use crate::opp::comparator::Listed;
use crate::opp::{Coverage, Entry, PixelRect, ShadingEntry, SubpixelMask};
use crate::scene::FilterKind;
use mask::{centre_inside, object_mask};

/// The filter stage's visibility pass over the list of pixel `(i, j)`: appends the entries
/// that can still be seen (some subpixel of theirs not yet hidden by opaque entries in
/// front) with their masks, and returns how many entries it walked before the pixel was
/// fully covered. The entries it walks are emitted as the shading stage needs them
/// ([`Listed::emit_for_shading`]) as it goes.
#[inline]
pub fn visible_entries<L: Listed>(
    setup: &FrameSetup,
    list: &[L],
    i: i32,
    j: i32,
    out: &mut Vec<(ShadingEntry, SubpixelMask)>,
) -> usize {
    if setup.intersection_aa {
        return covering_entries(setup, list, i, j, out);
    }
    if setup.luts.all_opaque() {
        walk_to_cover::<L, true>(setup, list, i, j, out)
    } else {
        walk_to_cover::<L, false>(setup, list, i, j, out)
    }
}

/// [`visible_entries`]' walk front to back until the pixel is covered; `ALL_OPAQUE` says
/// that every object of the frame is opaque (most frames), so that its copy of the walk
/// asks no object's opacity.
#[inline(always)]
fn walk_to_cover<L: Listed, const ALL_OPAQUE: bool>(
    setup: &FrameSetup,
    list: &[L],
    i: i32,
    j: i32,
    out: &mut Vec<(ShadingEntry, SubpixelMask)>,
) -> usize {
    let mut open = SubpixelMask::FULL;
    for (walked, item) in list.iter().enumerate() {
        let entry = item.emit_for_shading(setup, i, j);
        let mask = entry_mask(setup, &entry);
        if !(mask & open).is_empty() {
            out.push((entry.for_shading(), mask));
            if ALL_OPAQUE || setup.luts.is_opaque(entry.object) {
                open = open & !mask;
            }
        }
        if open.is_empty() {
            return walked + 1;
        }
    }
    list.len()
}

/// [`visible_entries`] with intersection anti-aliasing, where any entry may be in front at
/// some subpixel: all that cover one are visible. Out of line, so that the walk of the
/// default path does not carry its code.
#[inline(never)]
fn covering_entries<L: Listed>(
    setup: &FrameSetup,
    list: &[L],
    i: i32,
    j: i32,
    out: &mut Vec<(ShadingEntry, SubpixelMask)>,
) -> usize {
    out.extend(
        list.iter()
            .map(|e| {
                let e = e.emit_for_shading(setup, i, j);
                (e.for_shading(), entry_mask(setup, &e))
            })
            .filter(|(_, m)| !m.is_empty()),
    );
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
    /// Per subpixel ([`per_subpixel`]): the pixel's one depth order, if it has one...
    order: Vec<usize>,
    /// ...else a subpixel's entries: depth there, object id, index.
    layers: Vec<(f32, u32, usize)>,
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
        visible: &[(ShadingEntry, SubpixelMask)],
        colours: &[Vec3],
    ) -> &[Fragment] {
        if setup.intersection_aa && !visible.is_empty() {
            return self.resolve_per_subpixel(setup, i, j, visible, colours);
        }
        if setup.luts.all_opaque() {
            self.resolve_per_pixel::<true>(setup, visible, colours)
        } else {
            self.resolve_per_pixel::<false>(setup, visible, colours)
        }
    }

    /// [`Resolver::resolve`] per pixel, as the paper does; `ALL_OPAQUE` says that every
    /// object of the frame is opaque (most frames), so that its copy asks no entry's
    /// opacity.
    #[inline(always)]
    fn resolve_per_pixel<const ALL_OPAQUE: bool>(
        &mut self,
        setup: &FrameSetup,
        visible: &[(ShadingEntry, SubpixelMask)],
        colours: &[Vec3],
    ) -> &[Fragment] {
        // While the entries are opaque there is one open region, composited onto nothing
        // with full transmittance: each entry's fragment is what it hits of it, coloured
        // `0 + c·1` as `add` colours it. From the first transparent entry on, `add` goes on
        // from that same state.
        self.open.clear();
        self.done.clear();
        let mut open = SubpixelMask::FULL;
        let mut entries = visible.iter().zip(colours);
        for ((entry, mask), colour) in entries.by_ref() {
            // The table's flag is `opacity ≥ 1`, as `add` decides (a NaN opacity is not
            // opaque): one load, where the opacity itself is two in turn.
            if !ALL_OPAQUE && !setup.luts.is_opaque(entry.object) {
                let opacity = setup.luts.opacity(entry.object);
                if !open.is_empty() {
                    self.open.push(Open {
                        mask: open,
                        colour: Vec3::ZERO,
                        transmittance: 1.0,
                    });
                    self.add(*mask, *colour, opacity);
                }
                break;
            }
            let hit = open & *mask;
            if !hit.is_empty() {
                self.done.push(Fragment {
                    mask: hit,
                    colour: Vec3::ZERO + *colour * 1.0,
                });
                open = open & !*mask;
            }
        }
        if self.open.is_empty() {
            if !open.is_empty() {
                self.done.push(Fragment {
                    mask: open,
                    colour: shown_background(setup),
                });
            }
            return &self.done;
        }
        for ((entry, mask), colour) in entries {
            self.add(*mask, *colour, setup.luts.opacity(entry.object));
        }
        self.finish(setup.background)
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

/// The background as the filter stage composites it where nothing covers a subpixel: onto
/// nothing with full transmittance, `0 + b·1`, as [`Resolver`] composites every colour (it
/// turns a `−0` into `+0`). The colour a tent grid of such pixels is reset with.
#[inline]
pub fn shown_background(setup: &FrameSetup) -> Vec3 {
    Vec3::ZERO + setup.background * 1.0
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

/// Per byte (one subscanline), the sums of the tent weights of its bits towards the left
/// neighbour, the pixel itself and the right neighbour, packed in the 16-bit fields 0, 1
/// and 2 of one word. A field never exceeds 96, and a weighted sum of eight rows never
/// exceeds 96·96 = 9216, so sums and small multiples of packed words never carry from one
/// field into the next: one lookup and one multiply-add serve all three sides.
const fn row_weight_table() -> [u64; 256] {
    let mut t = [0u64; 256];
    let mut byte = 0;
    while byte < 256 {
        let mut side = 0;
        while side < 3 {
            let mut a = 0;
            let mut s = 0;
            while a < 8 {
                if byte >> a & 1 == 1 {
                    s += TENT_WEIGHTS[side][a];
                }
                a += 1;
            }
            t[byte] |= (s as u64) << (16 * side);
            side += 1;
        }
        byte += 1;
    }
    t
}

static ROW_WEIGHTS: [u64; 256] = row_weight_table();

/// The tent weight (in 1/256) that the subpixels in `mask` carry towards the neighbour at
/// offset `(dx, dy)`, both in `-1..=1`: the definition, bit by bit (what [`tent_weights`]
/// computes all nine of at once, and is tested against).
pub fn tent_weight(mask: SubpixelMask, dx: i32, dy: i32) -> u32 {
    let (column, row) = (
        &TENT_WEIGHTS[(dx + 1) as usize],
        &TENT_WEIGHTS[(dy + 1) as usize],
    );
    (0..64)
        .filter(|&bit| mask.0 >> bit & 1 == 1)
        .map(|bit| column[bit % 8] * row[bit / 8])
        .sum()
}

/// All nine tent weights of `mask`, indexed `(dy + 1)·3 + (dx + 1)` as in
/// [`tent_contributions`].
pub fn tent_weights(mask: SubpixelMask) -> [u32; 9] {
    let sums = tent_sums(mask);
    std::array::from_fn(|k| (sums[k / 3] >> (16 * (k % 3)) & 0xffff) as u32)
}

/// The tent weights of `mask` packed as [`ROW_WEIGHTS`] packs them: per row of neighbours
/// (above, level, below) one word whose 16-bit fields 0, 1, 2 are the weights towards the
/// left, middle and right neighbour. One packed lookup per subscanline, then the three row
/// sums (rows above reach only the upper half of the pixel, those below the lower).
#[inline]
fn tent_sums(mask: SubpixelMask) -> [u64; 3] {
    let row: [u64; 8] = std::array::from_fn(|b| ROW_WEIGHTS[(mask.0 >> (8 * b) & 0xff) as usize]);
    let dot = |weights: &[u32; 8], range: std::ops::Range<usize>| -> u64 {
        range.map(|b| weights[b] as u64 * row[b]).sum()
    };
    [
        dot(&TENT_WEIGHTS[0], 0..4),
        dot(&TENT_WEIGHTS[1], 0..8),
        dot(&TENT_WEIGHTS[2], 4..8),
    ]
}

/// [`TENT_FULL_WEIGHTS`] packed as [`tent_sums`] packs them.
const TENT_FULL_SUMS: [u64; 3] = [
    256 | 1536 << 16 | 256 << 32,
    1536 | 9216 << 16 | 1536 << 32,
    256 | 1536 << 16 | 256 << 32,
];

/// What one pixel's fragments contribute to itself and its eight neighbours under the
/// tent filter, indexed `(dy + 1)·3 + (dx + 1)`, as colour × weight (weights in 1/256),
/// summed fragment by fragment in order.
///
/// A fragment adds `c·w` to every slot whose weight `w` is not zero, and `+0` to the others
/// (the same as adding nothing: a slot starts at `+0` and a sum that starts at `+0` is never
/// `−0`, and `x + 0 = x` for every other `x`), so all nine slots take the same operations,
/// four lanes wide.
#[inline]
pub fn tent_contributions(fragments: &[Fragment]) -> [Vec3A; 9] {
    let mut out = [Vec3A::ZERO; 9];
    contributions_into(fragments, is_partition(fragments), &mut out);
    out
}

/// [`tent_contributions`] into `out`, of fragments that `partition` the pixel's subpixels
/// or not, as the caller knows (`true` only if they do). The tent grid has its slot
/// written directly: a result handed back through the stack was copied in with wide loads
/// that straddled the narrower stores that had just written it (a failed store forwarding
/// at every mixed pixel, a quarter of `push_mixed`'s time on the bunny, perf).
#[inline(always)]
fn contributions_into(fragments: &[Fragment], partition: bool, out: &mut [Vec3A; 9]) {
    debug_assert!(!partition || is_partition(fragments), "not a partition");
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        avx2::tent_contributions_into(fragments, partition, out)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    {
        *out = tent_contributions_portable(fragments, partition);
    }
}

/// Per fragment, in order, its nine tent weights packed as [`tent_sums`] packs them, and
/// its colour. When the fragments `partition` the pixel (the resolver's always do), the
/// last one's weights are the whole pixel's less the others': exact integers, one
/// [`tent_sums`] saved.
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
#[inline]
fn packed_weights(
    fragments: &[Fragment],
    partition: bool,
) -> impl Iterator<Item = ([u64; 3], Vec3)> + '_ {
    let mut rest = TENT_FULL_SUMS;
    let last = fragments.len().wrapping_sub(1);
    fragments.iter().enumerate().map(move |(n, f)| {
        let packed = if partition && n == last {
            rest
        } else {
            tent_sums(f.mask)
        };
        // No field borrows: the fragments' weights never sum past the whole pixel's.
        for (r, p) in rest.iter_mut().zip(&packed) {
            *r = r.wrapping_sub(*p);
        }
        (packed, f.colour)
    })
}

/// Whether the fragments' masks partition the pixel's 64 subpixels.
#[inline]
fn is_partition(fragments: &[Fragment]) -> bool {
    let (union, overlap) = fragments
        .iter()
        .fold((0u64, 0u64), |(u, o), f| (u | f.mask.0, o | (u & f.mask.0)));
    union == u64::MAX && overlap == 0
}

/// [`tent_contributions`] one slot at a time, for targets without AVX2 (and as the
/// reference the AVX2 path is tested against), of fragments that `partition` the pixel or
/// not.
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
fn tent_contributions_portable(fragments: &[Fragment], partition: bool) -> [Vec3A; 9] {
    let mut out = [Vec3A::ZERO; 9];
    for (packed, colour) in packed_weights(fragments, partition) {
        let colour = Vec3A::from(colour);
        for (k, slot) in out.iter_mut().enumerate() {
            let w = Vec3A::splat((packed[k / 3] >> (16 * (k % 3))) as u16 as f32);
            *slot += Vec3A::select(w.cmpne(Vec3A::ZERO), colour * w, Vec3A::ZERO);
        }
    }
    out
}

/// [`tent_contributions`] with AVX2: a fragment's nine weights are summed as floats from
/// per-subscanline float sums ([`avx2::ROW_WEIGHTS_F32`]), and two slots share each
/// 256-bit sum. The weights are integers below 2^24, so every float product and sum that
/// forms them is exact: the same weights as [`tent_sums`]. Every lane of a slot takes the
/// operations the portable path gives it (`slot + (w ≠ 0 ? c·w : +0)`, as `and` with the
/// compare mask), in the same order, so the sums have the same bits. The mask is left out
/// unless the centre slot's sum is not finite, where the sums are formed again with it: a
/// mask changes a bit only where a colour is not finite (see `contributions`).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod avx2 {
    use super::{row_weight_table, Fragment, TENT_WEIGHTS};
    use glam::{Vec3A, Vec4};
    use std::arch::x86_64::*;

    /// Per byte (one subscanline), [`super::ROW_WEIGHTS`]'s three sums (towards the left
    /// neighbour, the pixel, the right neighbour) as floats, and a zero.
    pub static ROW_WEIGHTS_F32: [Vec4; 256] = {
        let sums = row_weight_table();
        let mut t = [Vec4::ZERO; 256];
        let mut byte = 0;
        while byte < 256 {
            t[byte] = Vec4::new(
                (sums[byte] & 0xffff) as f32,
                (sums[byte] >> 16 & 0xffff) as f32,
                (sums[byte] >> 32 & 0xffff) as f32,
                0.0,
            );
            byte += 1;
        }
        t
    };

    /// `partition`: whether the fragments partition the pixel (`true` only if they do).
    #[inline]
    pub fn tent_contributions_into(fragments: &[Fragment], partition: bool, out: &mut [Vec3A; 9]) {
        // SAFETY: this module is compiled only for targets with AVX2 (its `cfg`), the one
        // thing `contributions` requires; it reads nothing but its arguments and statics,
        // and writes only `out`.
        unsafe { contributions(fragments, partition, out) }
    }

    /// The nine tent weights of `mask`: `(upper, lower)`, `upper` holding the weights
    /// towards the row above in lanes 0, 1, 2 (left, middle, right) and towards the
    /// pixel's own row in lanes 4, 5, 6, `lower` those towards the row below in lanes 4,
    /// 5, 6; the other lanes are zero or, in `lower`'s low half, the row above's again.
    /// As [`super::tent_sums`] does: rows above weigh subscanlines 0..4, those below
    /// 4..8, so subscanlines `b` and `b + 4` share a register.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn weights(mask: u64) -> (__m256, __m256) {
        let row = |b: usize| __m128::from(ROW_WEIGHTS_F32[(mask >> (8 * b) & 0xff) as usize]);
        let tent = |side: usize, b: usize| TENT_WEIGHTS[side][b] as f32;
        let mut above_below = _mm256_setzero_ps();
        let mut level = _mm256_setzero_ps();
        for b in 0..4 {
            let rows = _mm256_set_m128(row(b + 4), row(b));
            let outer = _mm256_setr_m128(_mm_set1_ps(tent(0, b)), _mm_set1_ps(tent(2, b + 4)));
            let inner = _mm256_setr_m128(_mm_set1_ps(tent(1, b)), _mm_set1_ps(tent(1, b + 4)));
            above_below = _mm256_fmadd_ps(rows, outer, above_below);
            level = _mm256_fmadd_ps(rows, inner, level);
        }
        let level = _mm_add_ps(
            _mm256_castps256_ps128(level),
            _mm256_extractf128_ps::<1>(level),
        );
        (_mm256_insertf128_ps::<1>(above_below, level), above_below)
    }

    /// A fragment's nine weights laid out as [`contributions`] adds them: slots 0 and 1,
    /// 2 and 3, 4 and 5, 6 and 7 in the halves of four 256-bit registers, slot 8 in a
    /// 128-bit one.
    #[derive(Clone, Copy)]
    struct Slots {
        pairs: [__m256; 4],
        eighth: __m128,
    }

    /// Which lanes of `weights`' registers each of [`Slots`]' registers takes.
    const SLOT_PAIRS: [[i32; 8]; 5] = [
        [0, 0, 0, 0, 1, 1, 1, 1],
        [2, 2, 2, 2, 4, 4, 4, 4],
        [5, 5, 5, 5, 6, 6, 6, 6],
        [4, 4, 4, 4, 5, 5, 5, 5],
        [6, 6, 6, 6, 6, 6, 6, 6],
    ];

    /// The [`Slots`] of the weights `(upper, lower)` that [`weights`] gives.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn slots(upper: __m256, lower: __m256) -> Slots {
        let [p0, p1, p2, p3, p4] =
            SLOT_PAIRS.map(|[a, b, c, d, e, f, g, h]| _mm256_setr_epi32(a, b, c, d, e, f, g, h));
        Slots {
            pairs: [
                _mm256_permutevar8x32_ps(upper, p0),
                _mm256_permutevar8x32_ps(upper, p1),
                _mm256_permutevar8x32_ps(upper, p2),
                _mm256_permutevar8x32_ps(lower, p3),
            ],
            eighth: _mm256_castps256_ps128(_mm256_permutevar8x32_ps(lower, p4)),
        }
    }

    /// Per subpixel, the [`Slots`] of a fragment of that subpixel alone: what
    /// intersection anti-aliasing's 64 one-subpixel fragments weigh, formed once.
    fn subpixel_slots() -> &'static [Slots; 64] {
        static TABLE: std::sync::OnceLock<[Slots; 64]> = std::sync::OnceLock::new();
        TABLE.get_or_init(|| {
            std::array::from_fn(|bit| {
                // SAFETY: this module is compiled only for targets with AVX2 (its `cfg`),
                // all that `weights` and `slots` require.
                unsafe {
                    let (upper, lower) = weights(1 << bit);
                    slots(upper, lower)
                }
            })
        })
    }

    /// The running sums of [`contributions`]: `sum + (w ≠ 0 ? c·w : +0)` for every slot,
    /// or, unmasked, `sum + c·w`: the same bits unless a colour is infinite or NaN (see
    /// [`contributions`]).
    struct Sums {
        pairs: [__m256; 4],
        eighth: __m128,
    }

    impl Sums {
        #[target_feature(enable = "avx2")]
        #[inline]
        unsafe fn zero() -> Sums {
            Sums {
                pairs: [_mm256_setzero_ps(); 4],
                eighth: _mm_setzero_ps(),
            }
        }

        /// Adds a fragment of `colour` and weights `w`, each term masked to `+0` where its
        /// weight is zero if `MASKED`.
        #[target_feature(enable = "avx2")]
        #[inline]
        unsafe fn add<const MASKED: bool>(&mut self, colour: glam::Vec3, w: &Slots) {
            let zero = _mm256_setzero_ps();
            let c = __m128::from(Vec3A::from(colour));
            let c2 = _mm256_set_m128(c, c);
            // Pair by pair, spelled out: as a loop over the pairs, the unmasked form was
            // left a loop, its sums in memory.
            let add_pair = |sum: __m256, w: __m256| {
                let mut term = _mm256_mul_ps(c2, w);
                if MASKED {
                    term = _mm256_and_ps(_mm256_cmp_ps::<_CMP_NEQ_UQ>(w, zero), term);
                }
                _mm256_add_ps(sum, term)
            };
            let [p0, p1, p2, p3] = self.pairs;
            let [w0, w1, w2, w3] = w.pairs;
            self.pairs = [
                add_pair(p0, w0),
                add_pair(p1, w1),
                add_pair(p2, w2),
                add_pair(p3, w3),
            ];
            let mut term = _mm_mul_ps(c, w.eighth);
            if MASKED {
                term = _mm_and_ps(_mm_cmpneq_ps(w.eighth, _mm_setzero_ps()), term);
            }
            self.eighth = _mm_add_ps(self.eighth, term);
        }

        /// Whether the centre slot's sum (slot 4, the low half of `pairs[2]`) is finite in
        /// each of the three channels.
        #[target_feature(enable = "avx2")]
        #[inline]
        unsafe fn centre_is_finite(&self) -> bool {
            let centre = _mm256_castps256_ps128(self.pairs[2]);
            let magnitude = _mm_andnot_ps(_mm_set1_ps(-0.0), centre);
            let finite = _mm_cmplt_ps(magnitude, _mm_set1_ps(f32::INFINITY));
            _mm_movemask_ps(finite) & 0b111 == 0b111
        }

        /// The nine sums into `out`, indexed as [`contributions`] writes them: each pair
        /// of slots from its register whole.
        #[target_feature(enable = "avx2")]
        #[inline]
        unsafe fn finish(&self, out: &mut [Vec3A; 9]) {
            // `Vec3A` is four `f32`, 16 bytes, so a pair of slots is 32 bytes of `out`.
            const _: () = assert!(std::mem::size_of::<Vec3A>() == 16);
            let slots = out.as_mut_ptr().cast::<f32>();
            for (k, p) in self.pairs.iter().enumerate() {
                // SAFETY: the pointer is the whole of `out`, borrowed mutably, and slots
                // `2k` and `2k + 1` (k < 4) are its bytes `32k..32k + 32`; the function's
                // `target_feature` is the AVX the store needs.
                unsafe { _mm256_storeu_ps(slots.add(8 * k), *p) };
            }
            out[8] = Vec3A::from(self.eighth);
        }
    }

    /// [`contributions`] of one fragment per subpixel, in order: each one's weights
    /// from the table. Out of line, so that the common path stays as it was.
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn subpixel_contributions(fragments: &[Fragment], out: &mut [Vec3A; 9]) {
        let mut sums = Sums::zero();
        for (f, w) in fragments.iter().zip(subpixel_slots()) {
            sums.add::<true>(f.colour, w);
        }
        sums.finish(out)
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn contributions(fragments: &[Fragment], partition: bool, out: &mut [Vec3A; 9]) {
        if fragments.len() == 64 && (0..64).zip(fragments).all(|(bit, f)| f.mask.0 == 1 << bit) {
            return subpixel_contributions(fragments, out);
        }
        // The sums unmasked, then masked only if the centre's says a colour may not be
        // finite. A masked term differs from the plain `c·w` only where `w = 0`: there
        // `c·0` is `±0` for a finite `c`, and adding `±0` changes no bit of a sum that is
        // not `−0` (the sums start at `+0`, and a sum is `−0` only if both its terms are);
        // for an infinite or NaN `c` it is NaN. A fragment with any subpixel weighs more
        // than zero towards the centre (every tent weight there is positive) and an empty
        // one weighs zero everywhere, so a colour channel that is not finite makes that
        // channel of the centre's plain sum infinite or NaN, which no later term makes
        // finite again. A finite centre therefore means the plain sums are the masked
        // ones: always, in a frame whose background is finite and whose opacities lie in
        // `[0, 1]` (as a scene file's must), since shaded colours are clamped. The mask's
        // compare and `and` were 1 % of a fine teapot frame's instructions.
        let sums = sums_of::<false>(fragments, partition);
        if sums.centre_is_finite() {
            sums.finish(out)
        } else {
            masked_contributions(fragments, partition, out)
        }
    }

    /// [`contributions`] with every term masked: for colours that may not be finite. Out of
    /// line, and writing `out` itself, so that the common path's sums stay in registers.
    #[target_feature(enable = "avx2")]
    #[cold]
    #[inline(never)]
    unsafe fn masked_contributions(fragments: &[Fragment], partition: bool, out: &mut [Vec3A; 9]) {
        sums_of::<true>(fragments, partition).finish(out)
    }

    /// The fragments' sums, masked if `MASKED` ([`Sums::add`]); `partition` as in
    /// [`contributions`].
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn sums_of<const MASKED: bool>(fragments: &[Fragment], partition: bool) -> Sums {
        let mut sums = Sums::zero();
        // When the fragments partition the pixel, the last one's weights are the whole
        // pixel's less the others' (exact integers).
        let (mut rest_upper, mut rest_lower) = weights(u64::MAX);
        let last = fragments.len().wrapping_sub(1);
        for (n, f) in fragments.iter().enumerate() {
            let (upper, lower) = if partition && n == last {
                (rest_upper, rest_lower)
            } else {
                weights(f.mask.0)
            };
            rest_upper = _mm256_sub_ps(rest_upper, upper);
            rest_lower = _mm256_sub_ps(rest_lower, lower);
            sums.add::<MASKED>(f.colour, &slots(upper, lower));
        }
        sums
    }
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
/// Each pixel's fragments must partition it ([`TentGrid::push`]), and gathering starts
/// only once every pixel is pushed (both debug-asserted).
///
/// Most pixels show one colour everywhere (background, or the inside of an object); for
/// those only the colour is kept, and its contribution `0 + c·w` is formed when gathered —
/// what [`tent_contributions`] would store.
#[derive(Clone, Debug, Default)]
pub struct TentGrid {
    rect: PixelRect,
    width: usize,
    /// Per pixel (row-major): its colour if uniform, else zero.
    colours: Vec<Vec3A>,
    /// Per pixel: its contributions' index in `mixed` if mixed, else 0 (`mixed[0]` is zero).
    index: Vec<u32>,
    /// How many of the rectangle's pixels have been pushed: the first `pushed` cells of
    /// `colours` and `index` are this rectangle's, the rest, left from a larger one, are
    /// never read (gathering starts once every pixel is pushed), so that a pixel's cells are
    /// written once and not grown into.
    pushed: usize,
    /// The mixed pixels' contributions: `mixed[1..mixed_len]` are this rectangle's, the
    /// rest an earlier rectangle's, kept so that a slot is written once, not zeroed first.
    mixed: Vec<[Vec3A; 9]>,
    mixed_len: usize,
    /// The colour of flat regions (the background), and as bits.
    flat_colour: Vec3A,
    flat: [u32; 3],
    /// What a pixel whose nine pixels all show the flat colour gathers.
    flat_value: Vec3,
    /// A bit per pixel (row-major, as `colours`) that shows exactly the flat colour.
    flat_bits: Vec<u64>,
}

impl TentGrid {
    /// Starts a rectangle; `flat` is the colour expected to fill large regions.
    pub fn reset(&mut self, rect: PixelRect, flat: Vec3) {
        self.rect = rect;
        self.width = (rect.x1 - rect.x0).max(0) as usize;
        let area = rect.area() as usize;
        // Written by index, not pushed: a push tests the capacity at every pixel (0.3 % of a
        // fine teapot frame's instructions).
        if self.colours.len() < area {
            self.colours.resize(area, Vec3A::ZERO);
            self.index.resize(area, 0);
        }
        self.pushed = 0;
        if self.mixed.is_empty() {
            self.mixed.push([Vec3A::ZERO; 9]);
        }
        self.mixed_len = 1;
        self.flat_colour = Vec3A::from(flat);
        self.flat = flat.to_array().map(f32::to_bits);
        self.flat_value = tent_flat_value(flat);
        // One word more than the pixels need, so that any 64-bit window starting at a
        // pixel can be read whole.
        self.flat_bits.clear();
        self.flat_bits.resize(area / 64 + 2, 0);
    }

    /// Makes the grid one pixel that shows `flat` everywhere (what a tile no object meets
    /// reads as from its neighbours and along the image's edges).
    pub fn reset_to_one_flat_pixel(&mut self, flat: Vec3) {
        let one = PixelRect {
            x0: 0,
            y0: 0,
            x1: 1,
            y1: 1,
        };
        self.reset(one, flat);
        self.push_flat();
    }

    /// The next pixel's fragments, which partition its subpixels, as the filter stage's
    /// always do ([`Resolver::resolve`]): a mixed pixel's last fragment then weighs the rest
    /// of the pixel, and the grid does not test for it (the test, and what it kept the
    /// compiler from simplifying, were 1.4 % of a fine teapot frame's instructions). Only a
    /// debug build checks it; fragments that do not partition the pixel get wrong weights.
    #[inline]
    pub fn push(&mut self, fragments: &[Fragment]) {
        let p = self.pushed;
        match fragments {
            [f] if f.mask.is_full() => {
                let c = f.colour.to_array().map(f32::to_bits);
                let flat = (c[0] ^ self.flat[0]) | (c[1] ^ self.flat[1]) | (c[2] ^ self.flat[2]);
                self.flat_bits[p / 64] |= u64::from(flat == 0) << (p % 64);
                self.colours[p] = Vec3A::from(f.colour);
                self.index[p] = 0;
                self.pushed = p + 1;
            }
            _ => self.push_mixed(fragments),
        }
    }

    /// The next pixel, which the caller knows shows exactly the flat colour everywhere:
    /// what [`TentGrid::push`] does with its one fragment, without looking at it.
    #[inline]
    pub fn push_flat(&mut self) {
        let p = self.pushed;
        self.flat_bits[p / 64] |= 1 << (p % 64);
        self.colours[p] = self.flat_colour;
        self.index[p] = 0;
        self.pushed = p + 1;
    }

    /// [`TentGrid::push_flat`] for the next `n` pixels, a word of flat bits at a time.
    pub fn push_flat_run(&mut self, n: usize) {
        let (mut p, end) = (self.pushed, self.pushed + n);
        while p < end {
            let bits = (end - p).min(64 - p % 64);
            self.flat_bits[p / 64] |= (u64::MAX >> (64 - bits)) << (p % 64);
            p += bits;
        }
        self.colours[self.pushed..end].fill(self.flat_colour);
        self.index[self.pushed..end].fill(0);
        self.pushed = end;
    }

    #[inline(never)]
    fn push_mixed(&mut self, fragments: &[Fragment]) {
        let p = self.pushed;
        self.colours[p] = Vec3A::ZERO;
        let k = self.mixed_len;
        self.mixed_len += 1;
        self.index[p] = k as u32;
        self.pushed = p + 1;
        if k == self.mixed.len() {
            self.mixed.push([Vec3A::ZERO; 9]);
        }
        contributions_into(fragments, true, &mut self.mixed[k]);
    }

    /// The filtered colour of pixel `(i, j)`. Neighbours are visited in a fixed order and
    /// the weights are exact integers, so the result does not depend on the rectangle.
    #[inline]
    pub fn gather(&self, i: i32, j: i32) -> Vec3 {
        gather_across(i, j, |x, y| {
            self.rect
                .contains(x, y)
                .then(|| (self, self.cell(x, y) as usize))
        })
    }

    /// [`TentGrid::gather`] for pixels `x0..x1` of row `j`, into `out`. Pixels whose whole
    /// neighbourhood is inside the rectangle take a straight path, and one whose nine
    /// pixels all show the flat colour gets that neighbourhood's result, computed once per
    /// rectangle: the same inputs through the same operations give the same bits.
    pub fn gather_row(&self, j: i32, x0: i32, x1: i32, out: &mut [Vec3]) {
        self.debug_assert_all_pushed();
        let r = self.rect;
        // Pixels `lo..hi` (within `x0..x1`) have all eight neighbours in the rectangle.
        let inner = j > r.y0 && j + 1 < r.y1;
        let lo = if inner { x0.max(r.x0 + 1).min(x1) } else { x1 };
        let hi = if inner { x1.min(r.x1 - 1).max(lo) } else { x1 };
        for i in (x0..lo).chain(hi..x1) {
            out[(i - x0) as usize] = self.gather(i, j);
        }
        let width = self.width;
        let row = (j - r.y0) as usize * width;
        // 62 pixels at a time: bit `b` of a window is pixel `x - 1 + b` of its row, so
        // bit `b` of `flat` covers the 3×3 pixels around pixel `x + b`.
        for start in (lo..hi).step_by(62) {
            let x = (start - r.x0) as usize;
            let n = (hi - start).min(62) as usize;
            // Spelled out, not an array's `map`: that was a call out of line per 62 pixels.
            let windows = |bits: &[u64]| {
                let at = |p: usize| window(bits, p + x - 1);
                [at(row - width), at(row), at(row + width)]
            };
            let flat = flat_neighbourhoods(windows(&self.flat_bits));
            let out = &mut out[(start - x0) as usize..][..n];
            let mut b = 0;
            while b < n {
                // A run of flat neighbourhoods at once.
                let run = ((flat >> b).trailing_ones() as usize).min(n - b);
                if run > 0 {
                    out[b..b + run].fill(self.flat_value);
                    b += run;
                    continue;
                }
                let centre = row + x + b;
                if b + 1 < n {
                    // Two at once; a flat one among them gets the flat value all the same.
                    [out[b], out[b + 1]] = self.gather_two(centre);
                    b += 2;
                } else {
                    out[b] = self.gather_inner(centre);
                    b += 1;
                }
            }
        }
    }

    /// The filtered colour of the pixel in `centre`, whose eight neighbours are all in the
    /// rectangle: [`gather_across`]'s sum, the neighbours in the same order.
    #[inline]
    fn gather_inner(&self, centre: usize) -> Vec3 {
        let width = self.width;
        let mut sum = Vec3A::ZERO;
        for (dy, first) in [centre - width - 1, centre - 1, centre + width - 1]
            .into_iter()
            .enumerate()
        {
            // `contribution` for three pixels of a row, checking bounds once.
            let colours: &[Vec3A; 3] = self.colours[first..first + 3]
                .try_into()
                .expect("three pixels");
            let index: &[u32; 3] = self.index[first..first + 3]
                .try_into()
                .expect("three pixels");
            for dx in 0..3 {
                let k = 8 - 3 * dy - dx;
                sum += (Vec3A::ZERO + colours[dx] * TENT_FULL_WEIGHTS[k] as f32)
                    + self.mixed[index[dx] as usize][k];
            }
        }
        Vec3::from(sum / FULL_PIXEL_WEIGHT as f32)
    }

    /// [`TentGrid::gather_inner`] of the pixels in `centre` and `centre + 1`.
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    #[inline]
    fn gather_two(&self, centre: usize) -> [Vec3; 2] {
        [self.gather_inner(centre), self.gather_inner(centre + 1)]
    }

    /// [`TentGrid::gather_inner`] of the pixels in `centre` and `centre + 1`, one in each
    /// half of 256-bit registers: neighbouring pixels' neighbours are neighbours, so a
    /// row's colours load as pairs. Each half takes the one-pixel path's operations in
    /// its order, so the same bits.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[inline]
    fn gather_two(&self, centre: usize) -> [Vec3; 2] {
        // SAFETY: compiled only for targets with AVX2 (the `cfg`), all that
        // `gather_two_avx2` requires; it reads only through checked indexing.
        unsafe { self.gather_two_avx2(centre) }
    }

    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[target_feature(enable = "avx2")]
    unsafe fn gather_two_avx2(&self, centre: usize) -> [Vec3; 2] {
        use std::arch::x86_64::*;
        let pair = |lo: Vec3A, hi: Vec3A| _mm256_set_m128(hi.into(), lo.into());
        let width = self.width;
        let zero = _mm256_setzero_ps();
        let mut sum = zero;
        for (dy, first) in [centre - width - 1, centre - 1, centre + width - 1]
            .into_iter()
            .enumerate()
        {
            let colours: &[Vec3A; 4] = self.colours[first..first + 4]
                .try_into()
                .expect("four pixels");
            let index: &[u32; 4] = self.index[first..first + 4]
                .try_into()
                .expect("four pixels");
            for dx in 0..3 {
                let k = 8 - 3 * dy - dx;
                let w = _mm256_set1_ps(TENT_FULL_WEIGHTS[k] as f32);
                let mixed = pair(
                    self.mixed[index[dx] as usize][k],
                    self.mixed[index[dx + 1] as usize][k],
                );
                let own = _mm256_mul_ps(pair(colours[dx], colours[dx + 1]), w);
                sum = _mm256_add_ps(sum, _mm256_add_ps(_mm256_add_ps(zero, own), mixed));
            }
        }
        let v = _mm256_div_ps(sum, _mm256_set1_ps(FULL_PIXEL_WEIGHT as f32));
        [
            Vec3::from(Vec3A::from(_mm256_castps256_ps128(v))),
            Vec3::from(Vec3A::from(_mm256_extractf128_ps::<1>(v))),
        ]
    }

    /// Cells are read only once every pixel of the rectangle is pushed: those past
    /// `pushed` may be an earlier rectangle's.
    #[inline]
    fn debug_assert_all_pushed(&self) {
        debug_assert_eq!(
            self.pushed,
            self.rect.area() as usize,
            "a pixel is gathered before all are pushed"
        );
    }

    /// Whether the pixel in `cell` shows exactly the flat colour everywhere.
    #[inline]
    pub(crate) fn is_flat(&self, cell: usize) -> bool {
        self.flat_bits[cell / 64] >> (cell % 64) & 1 == 1
    }

    /// The cell of pixel `(x, y)`, which must be in the rectangle.
    #[inline]
    pub fn cell(&self, x: i32, y: i32) -> u32 {
        ((y - self.rect.y0) * (self.rect.x1 - self.rect.x0) + (x - self.rect.x0)) as u32
    }

    /// What the pixel in `cell` contributes to its neighbour in direction `k`: `0 + c·w`
    /// for a uniform pixel of colour `c`, the stored sum for a mixed one. Both are formed
    /// at once, without a test: a uniform pixel's entry in `mixed` is the shared zero one
    /// and a mixed pixel's colour is zero, and neither `0 + c·w` nor a stored sum (sums
    /// that start at `+0`) is ever `−0`, so adding the other's `+0` changes no bit.
    #[inline]
    fn contribution(&self, cell: usize, k: usize) -> Vec3A {
        self.debug_assert_all_pushed();
        (Vec3A::ZERO + self.colours[cell] * TENT_FULL_WEIGHTS[k] as f32)
            + self.mixed[self.index[cell] as usize][k]
    }
}

/// What the tent filter gathers at a pixel whose nine pixels all show the colour `flat`
/// everywhere: the same operations as [`TentGrid::gather_row`]'s general path on the same
/// inputs, so the same bits.
pub fn tent_flat_value(flat: Vec3) -> Vec3 {
    let mut sum = Vec3A::ZERO;
    for k in (0..9).rev() {
        sum += Vec3A::ZERO + Vec3A::from(flat) * TENT_FULL_WEIGHTS[k] as f32;
    }
    Vec3::from(sum / FULL_PIXEL_WEIGHT as f32)
}

/// [`TentGrid::gather`] for a pixel whose neighbours are spread over several grids (the
/// tiles around it): `cell(x, y)` is a grid holding pixel `(x, y)` and the pixel's cell in
/// it, or `None` where there is no pixel (outside the image). The same neighbours in the
/// same order through the same operations as from one grid holding them all, so the same
/// bits; a pixel whose nine pixels all show the flat colour gets the flat neighbourhood's
/// result, as in [`TentGrid::gather_row`].
#[inline(always)]
pub fn gather_across<'a>(
    i: i32,
    j: i32,
    cell: impl Fn(i32, i32) -> Option<(&'a TentGrid, usize)>,
) -> Vec3 {
    let cells: [Option<(&TentGrid, usize)>; 9] =
        std::array::from_fn(|n| cell(i + n as i32 % 3 - 1, j + n as i32 / 3 - 1));
    if cells.iter().all(Option::is_some) {
        return gather_nine(cells.map(|c| c.expect("every neighbour is present")));
    }
    let mut sum = Vec3A::ZERO;
    let mut weight = 0u32;
    for (n, c) in cells.iter().enumerate() {
        if let Some((g, p)) = *c {
            let k = 8 - n;
            sum += g.contribution(p, k);
            weight += TENT_FULL_WEIGHTS[k];
        }
    }
    Vec3::from(sum / weight as f32)
}

/// [`gather_across`] for a pixel whose nine pixels are all in the image: `cells[n]` is the
/// grid and cell of its neighbour `(n % 3 − 1, n / 3 − 1)`.
#[inline(always)]
fn gather_nine(cells: [(&TentGrid, usize); 9]) -> Vec3 {
    let centre = cells[4].0;
    if cells.iter().all(|&(g, p)| g.is_flat(p)) {
        return centre.flat_value;
    }
    let mut sum = Vec3A::ZERO;
    for (n, &(g, p)) in cells.iter().enumerate() {
        sum += g.contribution(p, 8 - n);
    }
    // The nine weights sum to the full pixel's, as `weight` in `gather_across`.
    Vec3::from(sum / FULL_PIXEL_WEIGHT as f32)
}

/// Where a grid holds a row of pixels: pixel `k` of the row is cell `first + k·step`
/// (`step` 0: a grid of one pixel stands for the whole row).
#[derive(Clone, Copy)]
pub(crate) struct GridRow<'a> {
    pub grid: &'a TentGrid,
    pub first: usize,
    pub step: usize,
}

impl<'a> GridRow<'a> {
    #[inline]
    fn cell(&self, k: usize) -> (&'a TentGrid, usize) {
        (self.grid, self.first + k * self.step)
    }

    /// Bit `k` for whether pixel `k` of the row (of its first 64) shows exactly the flat
    /// colour everywhere; the bits past the row's end say nothing.
    #[inline]
    fn flat_bits(&self) -> u64 {
        if self.step == 0 {
            0u64.wrapping_sub(u64::from(self.grid.is_flat(self.first)))
        } else {
            window(&self.grid.flat_bits, self.first)
        }
    }
}

/// Of three rows' flat bits (bit `b` for pixel `b`), bit `b` for whether the 3×3 pixels
/// around pixel `b + 1` are all flat.
#[inline]
fn flat_neighbourhoods(rows: [u64; 3]) -> u64 {
    let all = rows[0] & rows[1] & rows[2];
    all & all >> 1 & all >> 2
}

/// [`flat_neighbourhoods`] of three rows as grids hold them.
#[inline]
pub(crate) fn flat_neighbourhoods_of(rows: [GridRow; 3]) -> u64 {
    flat_neighbourhoods(rows.map(|r| r.flat_bits()))
}

/// [`gather_across`] for pixels `1..n − 1` of a row of `n ≤ 64` pixels, into `out[1..n −
/// 1]`, whose rows of neighbours (above, its own, below) each lie in one grid: `rows[d]`
/// holds their pixels `0..n`. A pixel whose nine pixels are all flat
/// ([`flat_neighbourhoods_of`]) gets the flat value, as in [`TentGrid::gather_row`]; the
/// others are gathered from their nine cells ([`gather_nine`]).
pub(crate) fn gather_row_across(rows: [GridRow; 3], out: &mut [Vec3]) {
    debug_assert!(out.len() <= 64, "a row fits a flat-bit window");
    let flat = flat_neighbourhoods_of(rows);
    let flat_value = rows[1].grid.flat_value;
    for k in 1..out.len().saturating_sub(1) {
        out[k] = if flat >> (k - 1) & 1 == 1 {
            flat_value
        } else {
            gather_nine(std::array::from_fn(|n| rows[n / 3].cell(k + n % 3 - 1)))
        };
    }
}

/// [`gather_across`] for pixels `1..n − 1` of a column of `n` pixels, pixel `k` into
/// `out(k, colour)`, whose columns of neighbours (left, its own, right) each lie in one grid:
/// `columns[d]` holds their pixels `0..n` (a [`GridRow`] down the column). The neighbours
/// in [`gather_across`]'s order, so the same bits.
pub(crate) fn gather_column_across(
    columns: [GridRow; 3],
    n: usize,
    mut out: impl FnMut(usize, Vec3),
) {
    for k in 1..n.saturating_sub(1) {
        out(
            k,
            gather_nine(std::array::from_fn(|n| columns[n % 3].cell(k + n / 3 - 1))),
        );
    }
}

/// Bits `start..start + 64` of a bit set (bit `p` is bit `p % 64` of word `p / 64`).
#[inline]
fn window(bits: &[u64], start: usize) -> u64 {
    let (w, s) = (start / 64, start % 64);
    if s == 0 {
        bits[w]
    } else {
        bits[w] >> s | bits[w + 1] << (64 - s)
    }
}

/// The tent weight a pixel receives in all from a full neighbourhood (128²).
const FULL_PIXEL_WEIGHT: u32 = 16384;
const _: () = {
    let (mut sum, mut k) = (0, 0);
    while k < 9 {
        sum += TENT_FULL_WEIGHTS[k];
        k += 1;
    }
    assert!(sum == FULL_PIXEL_WEIGHT);
};

/// Whether a filter needs the neighbours' fragments.
pub fn needs_neighbours(kind: FilterKind) -> bool {
    kind == FilterKind::Tent
}

/// A pixel of a tent grid for tests: flat (pushed as such), of the flat colour (pushed as a
/// uniform pixel), uniform of another colour, or a colour's mask and the flat colour's
/// rest.
#[cfg(test)]
pub(crate) enum TestPixel {
    Flat,
    FlatColour,
    Uniform(Vec3),
    Split(Vec3, u64),
}

#[cfg(test)]
impl TentGrid {
    /// Pushes a [`TestPixel`].
    pub(crate) fn push_test_pixel(&mut self, pixel: TestPixel) {
        let flat = Vec3::from(self.flat_colour);
        let full = |colour| Fragment {
            mask: SubpixelMask::FULL,
            colour,
        };
        match pixel {
            TestPixel::Flat => self.push_flat(),
            TestPixel::FlatColour => self.push(&[full(flat)]),
            TestPixel::Uniform(colour) => self.push(&[full(colour)]),
            TestPixel::Split(colour, mask) => self.push(&[
                Fragment {
                    mask: SubpixelMask(mask),
                    colour,
                },
                Fragment {
                    mask: SubpixelMask(!mask),
                    colour: flat,
                },
            ]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The tent filter's nine sums as first written: per fragment the weight towards each
    /// neighbour by definition ([`tent_weight`]), added as `Vec3` only where it is not 0.
    fn contributions_by_definition(fragments: &[Fragment]) -> [Vec3; 9] {
        let mut out = [Vec3::ZERO; 9];
        for f in fragments {
            for (k, slot) in out.iter_mut().enumerate() {
                let w = tent_weight(f.mask, k as i32 % 3 - 1, k as i32 / 3 - 1);
                if w != 0 {
                    *slot += f.colour * w as f32;
                }
            }
        }
        out
    }

    /// A colour channel: mostly finite (some large enough that the sums overflow), now and
    /// then infinite or NaN, which the AVX2 path's unmasked sums must notice.
    fn colour() -> impl Strategy<Value = f32> {
        prop_oneof![
            4 => Just(0.0f32),
            4 => Just(-0.0f32),
            4 => 0.0f32..2.0,
            4 => 0.0f32..1e36,
            4 => -1.0f32..1.0,
            1 => Just(f32::INFINITY),
            1 => Just(f32::NEG_INFINITY),
            1 => Just(f32::NAN),
        ]
    }

    fn fragments() -> impl Strategy<Value = Vec<Fragment>> {
        // A partition of the 64 subpixels into up to six parts (subpixel → part), or any
        // masks at all (overlapping, not covering).
        let partition = (1usize..=6, prop::collection::vec(0usize..6, 64)).prop_map(|(n, part)| {
            let mut masks = vec![0u64; n];
            for (bit, p) in part.iter().enumerate() {
                masks[p % n] |= 1 << bit;
            }
            masks
        });
        let any = prop::collection::vec(any::<u64>(), 1..5);
        // One fragment per subpixel, in order (what intersection anti-aliasing makes).
        let subpixels = Just((0..64).map(|bit| 1u64 << bit).collect::<Vec<_>>());
        (
            prop_oneof![partition, any, subpixels],
            prop::collection::vec((colour(), colour(), colour()), 64),
        )
            .prop_map(|(masks, colours)| {
                masks
                    .into_iter()
                    .filter(|&m| m != 0)
                    .zip(colours)
                    .map(|(m, (r, g, b))| Fragment {
                        mask: SubpixelMask(m),
                        colour: Vec3::new(r, g, b),
                    })
                    .collect()
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn tent_weights_are_the_definition(mask in any::<u64>()) {
            let weights = tent_weights(SubpixelMask(mask));
            for (k, &w) in weights.iter().enumerate() {
                prop_assert_eq!(w, tent_weight(SubpixelMask(mask), k as i32 % 3 - 1, k as i32 / 3 - 1));
            }
        }

        #[test]
        fn tent_contributions_are_the_definition_bit_for_bit(fragments in fragments()) {
            let fast = tent_contributions(&fragments);
            let portable = tent_contributions_portable(&fragments, is_partition(&fragments));
            let reference = contributions_by_definition(&fragments);
            // Bit for bit, but any NaN as any other: Rust leaves a NaN's sign and payload
            // unspecified (an infinite colour's sums can be NaN).
            let bits = |v: Vec3| v.to_array().map(|x| if x.is_nan() { u32::MAX } else { x.to_bits() });
            for ((a, p), b) in fast.iter().zip(&portable).zip(&reference) {
                prop_assert_eq!(bits(Vec3::from(*a)), bits(*b));
                prop_assert_eq!(bits(Vec3::from(*p)), bits(*b));
            }
        }
    }

    /// A run of flat pixels pushed at once leaves the grid as pushing them one by one does,
    /// for runs that start and end anywhere in a word of flat bits.
    #[test]
    fn a_flat_run_is_flat_pixels_one_by_one() {
        let rect = PixelRect {
            x0: 3,
            y0: -2,
            x1: 3 + 37,
            y1: -2 + 9,
        };
        let mixed = [
            Fragment {
                mask: SubpixelMask(0x00ff_00ff_00ff_00ff),
                colour: Vec3::new(0.3, 0.6, 0.9),
            },
            Fragment {
                mask: SubpixelMask(!0x00ff_00ff_00ff_00ff),
                colour: Vec3::new(0.1, 0.2, 0.3),
            },
        ];
        for lead in [0, 1, 5, 63, 64, 65, 100] {
            for run in [0, 1, 2, 62, 63, 64, 65, 128, 200] {
                let (mut one, mut all) = (TentGrid::default(), TentGrid::default());
                for grid in [&mut one, &mut all] {
                    grid.reset(rect, Vec3::new(0.1, 0.2, 0.3));
                    for p in 0..lead {
                        if p % 3 == 0 {
                            grid.push(&mixed);
                        } else {
                            grid.push_flat();
                        }
                    }
                }
                (0..run).for_each(|_| one.push_flat());
                all.push_flat_run(run);
                for grid in [&mut one, &mut all] {
                    grid.push(&mixed);
                }
                assert_eq!(
                    one.colours[..one.pushed],
                    all.colours[..all.pushed],
                    "{lead} {run}"
                );
                assert_eq!(
                    one.index[..one.pushed],
                    all.index[..all.pushed],
                    "{lead} {run}"
                );
                assert_eq!(one.flat_bits, all.flat_bits, "{lead} {run}");
            }
        }
    }

    /// A grid reset for a new rectangle gathers what a new grid does: the slots an earlier,
    /// busier rectangle left behind (written over, never zeroed) play no part.
    #[test]
    fn a_reused_grid_gathers_as_a_new_one() {
        let rect = |w: i32, h: i32| PixelRect {
            x0: -1,
            y0: 2,
            x1: -1 + w,
            y1: 2 + h,
        };
        let fragment = |mask: u64, c: f32| Fragment {
            mask: SubpixelMask(mask),
            colour: Vec3::new(c, 1.0 - c, 0.5 * c),
        };
        let flat = Vec3::new(0.1, 0.2, 0.3);
        let mut reused = TentGrid::default();
        reused.reset(rect(9, 7), flat);
        for p in 0..63 {
            let mask = 0x5a5a_a5a5_5a5a_a5a5u64.rotate_left(p);
            reused.push(&[fragment(mask, 0.9), fragment(!mask, 0.4)]);
        }
        let (small, mut new) = (rect(5, 4), TentGrid::default());
        for grid in [&mut reused, &mut new] {
            grid.reset(small, flat);
            for p in 0..small.area() {
                match p % 3 {
                    0 => grid.push_flat(),
                    1 => grid.push(&[
                        fragment(0x0f0f, 0.25),
                        fragment(0xf0f0_0000, 0.5),
                        fragment(!0xf0f0_0f0f, 0.75),
                    ]),
                    _ => grid.push(&[fragment(0x0f0f, 0.25), fragment(!0x0f0f, 0.75)]),
                }
            }
        }
        for j in small.y0 + 1..small.y1 - 1 {
            for i in small.x0 + 1..small.x1 - 1 {
                let bits = |g: &TentGrid| g.gather(i, j).to_array().map(f32::to_bits);
                assert_eq!(bits(&reused), bits(&new), "pixel ({i}, {j})");
            }
            // And through the row path, which reads the cells two pixels at a time.
            let row = |g: &TentGrid| {
                let mut out = vec![Vec3::ZERO; (small.x1 - small.x0 - 2) as usize];
                g.gather_row(j, small.x0 + 1, small.x1 - 1, &mut out);
                out.iter()
                    .map(|c| c.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(row(&reused), row(&new), "row {j}");
        }
    }

    /// A debug build refuses fragments that do not partition the pixel (their last
    /// fragment's weights would be taken as the rest of the pixel's).
    #[cfg(debug_assertions)]
    #[test]
    #[should_panic(expected = "not a partition")]
    fn a_grid_refuses_fragments_that_do_not_partition_the_pixel() {
        let mut grid = TentGrid::default();
        grid.reset(
            PixelRect {
                x0: 0,
                y0: 0,
                x1: 2,
                y1: 1,
            },
            Vec3::ZERO,
        );
        let colour = Vec3::new(0.5, 0.25, 0.125);
        grid.push(&[Fragment {
            mask: SubpixelMask(0x0f0f),
            colour,
        }]);
    }

    /// A debug build refuses to gather before every pixel of the rectangle is pushed (the
    /// cells past them may be an earlier rectangle's).
    #[cfg(debug_assertions)]
    #[test]
    #[should_panic(expected = "gathered before all are pushed")]
    fn a_grid_refuses_to_gather_before_every_pixel_is_pushed() {
        let mut grid = TentGrid::default();
        grid.reset(
            PixelRect {
                x0: 0,
                y0: 0,
                x1: 3,
                y1: 3,
            },
            Vec3::ZERO,
        );
        (0..8).for_each(|_| grid.push_flat());
        grid.gather(1, 1);
    }

    /// Every pixel of a row gathered by the row path (runs of flat pixels, pixels two at a
    /// time, the border) has the bits of the pixel-by-pixel definition.
    #[test]
    fn gather_row_is_gather_bit_for_bit() {
        let mut rng = crate::test_rng::XorShift(11);
        let mut next = move || rng.next_u64();
        let flat = Vec3::new(0.25, 0.5, 0.75);
        let rect = PixelRect {
            x0: 3,
            y0: -2,
            x1: 3 + 70,
            y1: -2 + 9,
        };
        let mut grid = TentGrid::default();
        for round in 0..20 {
            grid.reset(rect, flat);
            for _ in 0..rect.area() {
                // Flat, uniform or split in two; in some rounds mostly flat, as frames are.
                let r = next();
                let colour = Vec3::new((r % 97) as f32 / 7.0, -((r % 13) as f32), 1e30);
                let flat_share = if round % 4 < 2 { 7 } else { 4 };
                let pixel = match r % 8 {
                    k if k < flat_share && round % 2 == 0 => TestPixel::Flat,
                    k if k < flat_share => TestPixel::FlatColour,
                    4 | 7 => TestPixel::Uniform(colour),
                    _ => TestPixel::Split(colour, next()),
                };
                grid.push_test_pixel(pixel);
            }
            for j in rect.y0..rect.y1 {
                let mut row = vec![Vec3::ZERO; (rect.x1 - rect.x0) as usize];
                grid.gather_row(j, rect.x0, rect.x1, &mut row);
                for (i, got) in (rect.x0..rect.x1).zip(&row) {
                    assert_eq!(
                        got.to_array().map(f32::to_bits),
                        grid.gather(i, j).to_array().map(f32::to_bits),
                        "({i}, {j})"
                    );
                }
            }
        }
    }

    #[test]
    fn full_weights_are_the_whole_pixel() {
        assert_eq!(tent_weights(SubpixelMask::FULL), TENT_FULL_WEIGHTS);
        assert_eq!(tent_sums(SubpixelMask::FULL), TENT_FULL_SUMS);
        assert_eq!(TENT_FULL_WEIGHTS.iter().sum::<u32>(), FULL_PIXEL_WEIGHT);
    }
}
