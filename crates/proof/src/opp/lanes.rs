//! An object processor's edge distances in vector lanes: the four distances of one pixel
//! side by side, stepped along a scanline and classified in a handful of instructions; and,
//! for an object whose box is at most [`ROW_LANES`] pixels wide, a whole row of its box at
//! once, eight pixels side by side in 32-bit lanes per edge and register ([`BoxRows`]).
//!
//! In: the centre distances of a pixel ([`super::distances_at`]), the per-edge step of one
//! pixel to the right ([`super::step_right`]) and the classifier's per-edge margins. Out:
//! the same distances and the same classes as the scalar functions ([`super::step_right`],
//! [`super::coverage::against_margins`]), lane for lane: the sums are the same wrapping
//! `i64` sums, and a sign bit is what the scalar compare with zero reads. Built for AVX2
//! (the workspace targets x86-64-v3); elsewhere the lanes are a plain array and the
//! functions the scalar ones.

use super::coverage::Coverage;
use super::fixed::{Edge, FixedPoint, HALF_PIXEL, PIXEL};
use super::primitive::EdgeLanes;
use super::MAX_EDGES;

/// The centre of pixel `(i, j)` in grid units, if both coordinates lie within ±2^31 (the
/// centres of any image's pixels do, by far): the 32-bit factors of [`distances`].
#[inline(always)]
fn centre_i32(i: i32, j: i32) -> Option<(i32, i32)> {
    let (x, y) = (i as i64 * PIXEL + HALF_PIXEL, j as i64 * PIXEL + HALF_PIXEL);
    Some((i32::try_from(x).ok()?, i32::try_from(y).ok()?))
}

/// The edge distances at the centre of pixel `(i, j)`, `a·x + b·y + c` per edge: the same
/// integers as [`super::fixed::Edge::at_pixel_centre`] for each edge, in one vector
/// evaluation where the centre's coordinates fit 32 bits (the directions always do:
/// [`EdgeLanes::MAX_DIRECTION`]), so that each product is one signed 32 × 32 → 64-bit
/// multiply, exact.
#[inline(always)]
pub fn distances(edges: &EdgeLanes, i: i32, j: i32) -> [i64; MAX_EDGES] {
    Lanes::distances(edges, i, j).to_array()
}

/// A triangle's edges `p0 → p1`, `p1 → p2`, `p2 → p0` ([`Edge::from_to`]) and the unused
/// fourth ([`Edge::default`]) as [`EdgeLanes`], with each one's [`Edge::subpixel_reach`]:
/// the same integers, computed side by side where every corner lies within ±2^29 (every
/// snapped one does), else edge by edge.
#[inline(always)]
pub fn triangle_edges(p: [FixedPoint; 3]) -> (EdgeLanes, [i64; MAX_EDGES]) {
    if corners_side_by_side(&p) {
        return imp::triangle_edges(p);
    }
    triangle_edges_one_by_one(p)
}

/// Whether every corner lies within ±[`SIDE_BY_SIDE_CORNER`], where [`triangle_edges`]
/// forms the edges side by side.
#[inline(always)]
fn corners_side_by_side(p: &[FixedPoint; 3]) -> bool {
    p.iter()
        .all(|q| q.x.abs() < SIDE_BY_SIDE_CORNER && q.y.abs() < SIDE_BY_SIDE_CORNER)
}

/// [`triangle_edges`]' bound on the corners: within it the directions (differences of two
/// coordinates) stay below 2^30 and the sums of their magnitudes below 2^31, so each
/// product is one signed 32 × 32 → 64-bit multiply, exact, and every sum fits 64 bits.
const SIDE_BY_SIDE_CORNER: i64 = 1 << 29;

/// [`triangle_edges`] edge by edge: the definition.
fn triangle_edges_one_by_one(p: [FixedPoint; 3]) -> (EdgeLanes, [i64; MAX_EDGES]) {
    let edges = [
        Edge::from_to(p[0], p[1]),
        Edge::from_to(p[1], p[2]),
        Edge::from_to(p[2], p[0]),
        Edge::default(),
    ];
    (EdgeLanes::new(edges), edges.map(|e| e.subpixel_reach()))
}

impl Lanes {
    /// [`distances`] in lanes.
    #[inline(always)]
    pub fn distances(edges: &EdgeLanes, i: i32, j: i32) -> Lanes {
        match centre_i32(i, j) {
            Some((x, y)) => imp::distances(edges, x, y),
            None => Lanes::new(std::array::from_fn(|k| edges.get(k).at_pixel_centre(i, j))),
        }
    }
}

// SAFETY (every `unsafe` block below): the blocks call AVX2 intrinsics that compute on
// registers (the few that load from memory say what they read). They are compiled only
// when the whole build targets AVX2 (`cfg(target_feature = "avx2")`), in which case the
// compiler emits AVX2 instructions in all of this crate's code anyway: a CPU without AVX2
// could not run the crate at all, so these blocks add no requirement (the `proof` binary
// checks the CPU before it starts).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod imp {
    use super::{box_fits, Coverage, EdgeLanes, FixedPoint, NarrowBox, LANES_MAGNITUDE, MAX_EDGES};
    use std::arch::x86_64::*;

    /// The rows of a narrow box, one at a time: per edge the offsets of the row's pixels
    /// from its first, eight to a register (`R` registers), with the margin added
    /// (`outside`) and taken off (`not_inside`), and the first pixels' distances.
    #[derive(Clone, Copy)]
    pub struct RowLanes<const R: usize> {
        outside: [[__m256i; R]; MAX_EDGES],
        not_inside: [[__m256i; R]; MAX_EDGES],
        /// The current row's first distances (lanes 0..4) and the step down to the next.
        first: __m128i,
        down: __m128i,
        row: u64,
        /// Whether the last edge is null (a triangle's fourth): its values are zero at every
        /// pixel and never set a sign bit, so the rows leave it out.
        null_last: bool,
    }

    impl<const R: usize> RowLanes<R> {
        /// `None` unless [`fits_lanes`] accepts the box for `R` registers.
        #[inline(always)]
        pub fn new(b: &NarrowBox) -> Option<RowLanes<R>> {
            let NarrowBox {
                first: d,
                step,
                down,
                margin,
                width,
                height,
            } = *b;
            if !box_fits::<R>(width, height) {
                return None;
            }
            unsafe {
                // `v ^ (v < 0 ? −1 : 0)` is `v` or, where `v` is negative, `−v − 1`: below
                // 2^25 in every lane of every input exactly when each input lies in
                // `−2^25..2^25`, as `fits_lanes` asks.
                let magnitude =
                    |v: __m256i| _mm256_xor_si256(v, _mm256_cmpgt_epi64(_mm256_setzero_si256(), v));
                let all = _mm256_or_si256(
                    _mm256_or_si256(magnitude(d.0), magnitude(step.0)),
                    _mm256_or_si256(magnitude(down.0), magnitude(margin.0)),
                );
                let high = _mm256_set1_epi64x(!(LANES_MAGNITUDE - 1));
                if _mm256_testz_si256(all, high) == 0 {
                    return None;
                }
            }
            // The low halves of the four 64-bit lanes: exact for what fits, and the sums
            // below wrap as 32-bit sums do, which lands on the distances, which fit.
            let low = |v: Lanes| unsafe {
                _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
                    v.0,
                    _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6),
                ))
            };
            let (steps, margins) = (low(step), low(margin));
            // Register `q` holds pixels `8q..8q + 8` of a row.
            let pixels = |q: usize| unsafe {
                _mm256_add_epi32(
                    _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
                    _mm256_set1_epi32(8 * q as i32),
                )
            };
            let edge = |e: usize| unsafe {
                let pick = _mm256_set1_epi32(e as i32);
                let wide =
                    |v: __m128i| _mm256_permutevar8x32_epi32(_mm256_castsi128_si256(v), pick);
                let (s, m) = (wide(steps), wide(margins));
                let offsets: [__m256i; R] =
                    std::array::from_fn(|q| _mm256_mullo_epi32(s, pixels(q)));
                (
                    offsets.map(|o| _mm256_add_epi32(o, m)),
                    offsets.map(|o| _mm256_sub_epi32(o, m)),
                )
            };
            let edges: [([__m256i; R], [__m256i; R]); MAX_EDGES] = std::array::from_fn(edge);
            // Where the last edge's distance, steps and margin are all zero (a triangle's
            // fourth edge is null), its values are zero at every pixel and never set a sign
            // bit: the rows skip it, the same classes for a quarter less work.
            const _: () = assert!(MAX_EDGES == 4, "lane 3 is the last edge's");
            // SAFETY: AVX2 on registers (see above).
            let null_last = unsafe {
                let any = _mm256_or_si256(
                    _mm256_or_si256(d.0, step.0),
                    _mm256_or_si256(down.0, margin.0),
                );
                _mm256_extract_epi64::<3>(any) == 0
            };
            Some(RowLanes {
                outside: edges.map(|e| e.0),
                not_inside: edges.map(|e| e.1),
                first: low(d),
                down: low(down),
                row: (1u64 << width) - 1,
                null_last,
            })
        }

        /// The current row's classes, bit `k` for its `k`th pixel (covered at all, covered
        /// whole); then steps down a row.
        #[inline(always)]
        pub fn next_row(&mut self) -> (u64, u64) {
            unsafe {
                let mut outside = [_mm256_setzero_si256(); R];
                let mut not_inside = [_mm256_setzero_si256(); R];
                for e in 0..MAX_EDGES {
                    if e == MAX_EDGES - 1 && self.null_last {
                        break;
                    }
                    let first = _mm256_permutevar8x32_epi32(
                        _mm256_castsi128_si256(self.first),
                        _mm256_set1_epi32(e as i32),
                    );
                    for q in 0..R {
                        outside[q] = _mm256_or_si256(
                            outside[q],
                            _mm256_add_epi32(first, self.outside[e][q]),
                        );
                        not_inside[q] = _mm256_or_si256(
                            not_inside[q],
                            _mm256_add_epi32(first, self.not_inside[e][q]),
                        );
                    }
                }
                self.first = _mm_add_epi32(self.first, self.down);
                // A lane's sign bit is set where some edge says `None` (or not `Full`).
                let sign = |v: &[__m256i; R]| {
                    (0..R).fold(0u64, |bits, q| {
                        bits | (_mm256_movemask_ps(_mm256_castsi256_ps(v[q])) as u64) << (8 * q)
                    })
                };
                let covered = !sign(&outside) & self.row;
                (covered, !sign(&not_inside) & covered)
            }
        }
    }

    /// [`super::distances`] for a centre `(x, y)` in grid units.
    #[inline(always)]
    pub fn distances(edges: &EdgeLanes, x: i32, y: i32) -> Lanes {
        // SAFETY: the loads read whole arrays they are given by reference: the 32 bytes of
        // an `[i64; 4]`, the 16 of an `[i32; 4]`.
        let load = |v: &[i64; MAX_EDGES]| unsafe { _mm256_loadu_si256(v.as_ptr().cast()) };
        // The directions, 32 bits each, widened to a 64-bit lane each.
        let widen = |v: &[i32; MAX_EDGES]| unsafe {
            _mm256_cvtepi32_epi64(_mm_loadu_si128(v.as_ptr().cast()))
        };
        unsafe {
            // `vpmuldq` multiplies each lane's low 32 bits, signed: the directions.
            let ax = _mm256_mul_epi32(widen(&edges.a), _mm256_set1_epi64x(x as i64));
            let by = _mm256_mul_epi32(widen(&edges.b), _mm256_set1_epi64x(y as i64));
            Lanes(_mm256_add_epi64(_mm256_add_epi64(ax, by), load(&edges.c)))
        }
    }

    /// [`super::triangle_edges`] side by side, for corners within its bound: per lane the
    /// side from corner `k` to `k + 1`, `a = p.y − q.y`, `b = q.x − p.x`,
    /// `c = −a·p.x − b·p.y − (top-left ? 0 : 1)` as [`Edge::through`] forms it, lane 3 the
    /// zero edge; the reach `(|a| + |b|)·SUBPIXEL_REACH`.
    #[inline(always)]
    pub fn triangle_edges(p: [FixedPoint; 3]) -> (EdgeLanes, [i64; MAX_EDGES]) {
        use crate::opp::fixed::SUBPIXEL_REACH;
        unsafe {
            let lanes = |v: [i64; 3]| _mm256_setr_epi64x(v[0], v[1], v[2], 0);
            let (px, py) = (lanes(p.map(|q| q.x)), lanes(p.map(|q| q.y)));
            let next = [p[1], p[2], p[0]];
            let (qx, qy) = (lanes(next.map(|q| q.x)), lanes(next.map(|q| q.y)));
            let zero = _mm256_setzero_si256();
            let a = _mm256_sub_epi64(py, qy);
            let b = _mm256_sub_epi64(qx, px);
            // −1 where the edge is top-left (`a > 0`, or `a = 0` and `b > 0`), else 0.
            let top_left = _mm256_or_si256(
                _mm256_cmpgt_epi64(a, zero),
                _mm256_and_si256(_mm256_cmpeq_epi64(a, zero), _mm256_cmpgt_epi64(b, zero)),
            );
            let products = _mm256_add_epi64(_mm256_mul_epi32(a, px), _mm256_mul_epi32(b, py));
            // `−products − (top-left ? 0 : 1)`, and the zero edge's `c` is 0.
            let c = _mm256_sub_epi64(_mm256_sub_epi64(_mm256_set1_epi64x(-1), top_left), products);
            let c = _mm256_blend_epi32::<0b1100_0000>(c, zero);
            let magnitude = |v: __m256i| {
                let negative = _mm256_cmpgt_epi64(zero, v);
                _mm256_sub_epi64(_mm256_xor_si256(v, negative), negative)
            };
            let reach = _mm256_mul_epi32(
                _mm256_add_epi64(magnitude(a), magnitude(b)),
                _mm256_set1_epi64x(SUBPIXEL_REACH),
            );
            let array = |v: __m256i| Lanes(v).to_array();
            (
                EdgeLanes {
                    // Below 2^30 in magnitude: differences of corners within
                    // `SIDE_BY_SIDE_CORNER` (2^29).
                    a: array(a).map(|v| v as i32),
                    b: array(b).map(|v| v as i32),
                    c: array(c),
                },
                array(reach),
            )
        }
    }

    /// Four `i64` lanes, one per edge.
    #[derive(Clone, Copy)]
    pub struct Lanes(__m256i);

    impl Lanes {
        #[inline(always)]
        pub fn new(v: [i64; MAX_EDGES]) -> Lanes {
            Lanes(unsafe { _mm256_set_epi64x(v[3], v[2], v[1], v[0]) })
        }

        #[inline(always)]
        pub fn plus(self, other: Lanes) -> Lanes {
            Lanes(unsafe { _mm256_add_epi64(self.0, other.0) })
        }

        /// The lanes as an array: the register stored whole, so that a 256-bit load of
        /// the array takes its value from the store.
        #[inline(always)]
        pub fn to_array(self) -> [i64; MAX_EDGES] {
            // SAFETY: `__m256i` and `[i64; 4]` are 32 bytes of plain integers each.
            unsafe { std::mem::transmute::<__m256i, [i64; MAX_EDGES]>(self.0) }
        }

        /// `None` when `d + margin < 0` in some lane, `Full` when `d − margin ≥ 0` in every
        /// lane, else `Partial`.
        #[inline(always)]
        pub fn against(self, margin: Lanes) -> Coverage {
            // The lanes' sign bits, of `d + margin` and of `d − margin`.
            let (outside, not_inside) = unsafe {
                let sign = |v: __m256i| _mm256_movemask_pd(_mm256_castsi256_pd(v));
                (
                    sign(_mm256_add_epi64(self.0, margin.0)),
                    sign(_mm256_sub_epi64(self.0, margin.0)),
                )
            };
            if outside != 0 {
                Coverage::None
            } else if not_inside == 0 {
                Coverage::Full
            } else {
                Coverage::Partial
            }
        }
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
mod imp {
    use super::{fits_lanes, Coverage, EdgeLanes, FixedPoint, NarrowBox, MAX_EDGES};

    /// [`super::triangle_edges`]: edge by edge here.
    #[inline(always)]
    pub fn triangle_edges(p: [FixedPoint; 3]) -> (EdgeLanes, [i64; MAX_EDGES]) {
        super::triangle_edges_one_by_one(p)
    }

    /// The rows of a narrow box, one at a time (each pixel's lanes by themselves here,
    /// whatever `R`): the box, its `first` the current row's.
    #[derive(Clone, Copy)]
    pub struct RowLanes<const R: usize>(NarrowBox);

    impl<const R: usize> RowLanes<R> {
        #[inline(always)]
        pub fn new(b: &NarrowBox) -> Option<RowLanes<R>> {
            fits_lanes::<R>(b).then_some(RowLanes(*b))
        }

        #[inline(always)]
        pub fn next_row(&mut self) -> (u64, u64) {
            let b = &mut self.0;
            let (mut covered, mut full) = (0, 0);
            let mut d = b.first;
            for k in 0..b.width {
                let coverage = d.against(b.margin);
                covered |= u64::from(coverage != Coverage::None) << k;
                full |= u64::from(coverage == Coverage::Full) << k;
                d = d.plus(b.step);
            }
            b.first = b.first.plus(b.down);
            (covered, full)
        }
    }

    /// [`super::distances`] for a centre `(x, y)` in grid units.
    #[inline(always)]
    pub fn distances(edges: &EdgeLanes, x: i32, y: i32) -> Lanes {
        Lanes(std::array::from_fn(|k| {
            edges.get(k).eval(x as i64, y as i64)
        }))
    }

    /// Four `i64` lanes, one per edge.
    #[derive(Clone, Copy)]
    pub struct Lanes([i64; MAX_EDGES]);

    impl Lanes {
        #[inline(always)]
        pub fn new(v: [i64; MAX_EDGES]) -> Lanes {
            Lanes(v)
        }

        #[inline(always)]
        pub fn plus(self, other: Lanes) -> Lanes {
            Lanes(std::array::from_fn(|k| self.0[k].wrapping_add(other.0[k])))
        }

        pub fn to_array(self) -> [i64; MAX_EDGES] {
            self.0
        }

        #[inline(always)]
        pub fn against(self, margin: Lanes) -> Coverage {
            crate::opp::coverage::against_margins(&self.0, &margin.0)
        }
    }
}

pub use imp::{Lanes, RowLanes};

impl RowLanes<1> {
    /// [`RowLanes::next_row`] for the box's first `height` rows (at most eight; the box is
    /// at most eight wide, one register per edge), row `y`'s bits at bit `8·y`.
    #[inline(always)]
    pub fn all_rows(&mut self, height: i32) -> (u64, u64) {
        debug_assert!((0..=8).contains(&height));
        let (mut covered, mut full) = (0, 0);
        for y in 0..height {
            let (c, f) = self.next_row();
            covered |= c << (8 * y);
            full |= f << (8 * y);
        }
        (covered, full)
    }
}

/// A box of an object's pixels for [`BoxRows`]: the distances at its first pixel, their
/// steps one pixel right and one down, the classifier's margins, and its size in pixels.
#[derive(Clone, Copy)]
pub struct NarrowBox {
    pub first: Lanes,
    pub step: Lanes,
    pub down: Lanes,
    pub margin: Lanes,
    pub width: i32,
    pub height: i32,
}

/// The widest box whose rows [`RowLanes`] classifies whole (in two registers per edge).
pub const ROW_LANES: i32 = 16;

/// The tallest box whose rows [`RowLanes`] classifies whole, and the bound of its inputs:
/// each in `−2^25..2^25`, a distance in the box with its margin added or taken off is at
/// most `2^25·(1 + 15 + 22 + 1) < 2^31` in magnitude.
const ROW_LANES_HEIGHT: i32 = 23;
const LANES_MAGNITUDE: i64 = 1 << 25;

/// Whether a box of `width` by `height` pixels is one a [`RowLanes`] of `R` registers per
/// edge can take.
#[inline(always)]
fn box_fits<const R: usize>(width: i32, height: i32) -> bool {
    (1..=8 * R as i32).contains(&width)
        && 8 * R as i32 <= ROW_LANES
        && (1..=ROW_LANES_HEIGHT).contains(&height)
}

/// A narrow box's rows, in one register per edge when eight pixels wide at most, else two.
// One lives in registers and on the stack for one object's scan; boxing the larger variant
// would allocate per object.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy)]
pub enum BoxRows {
    One(RowLanes<1>),
    Two(RowLanes<2>),
}

impl BoxRows {
    /// [`RowLanes::new`] with as few registers as the box's width needs; `None` where
    /// that refuses the box.
    #[inline(always)]
    pub fn new(b: &NarrowBox) -> Option<BoxRows> {
        if b.width <= 8 {
            RowLanes::new(b).map(BoxRows::One)
        } else {
            RowLanes::new(b).map(BoxRows::Two)
        }
    }

    /// [`RowLanes::next_row`].
    #[inline(always)]
    pub fn next_row(&mut self) -> (u64, u64) {
        match self {
            BoxRows::One(rows) => rows.next_row(),
            BoxRows::Two(rows) => rows.next_row(),
        }
    }
}

/// Whether [`RowLanes`] takes box `b` in `R` registers per edge: at most `8·R` (and
/// [`ROW_LANES`]) by [`ROW_LANES_HEIGHT`] pixels, and every input (first distances, steps,
/// margins) in `−LANES_MAGNITUDE..LANES_MAGNITUDE`, so that every distance of the box with
/// its margin added or taken off, `d + x·step + y·down ± margin`, fits 32 bits: then the
/// 32-bit sums of [`RowLanes`] are the 64-bit ones of [`Lanes`], and so are their signs.
/// (The AVX2 path tests the same in vector lanes.)
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
fn fits_lanes<const R: usize>(b: &NarrowBox) -> bool {
    box_fits::<R>(b.width, b.height)
        && [b.first, b.step, b.down, b.margin].iter().all(|v| {
            v.to_array()
                .iter()
                .all(|x| (-LANES_MAGNITUDE..LANES_MAGNITUDE).contains(x))
        })
}

impl std::ops::Add for Lanes {
    type Output = Lanes;

    /// Lane by lane, wrapping (the distances stay far from overflow: see `fixed`).
    #[inline(always)]
    fn add(self, other: Lanes) -> Lanes {
        self.plus(other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::opp::coverage::against_margins;
    use crate::opp::fixed::Edge;

    /// A triangle's edges side by side are [`Edge::from_to`]'s, edge by edge, and so are
    /// their reaches: for corners near the origin, across the snapped grid, up to the
    /// side-by-side bound (with the largest directions it allows), beyond it (edge by edge,
    /// where the definition's products still fit 64 bits), with shared corners and sides
    /// along the axes (the fill rule's cases).
    #[test]
    fn triangle_edges_are_each_sides_edge() {
        let mut rng = crate::test_rng::XorShift(0x6a09_e667_f3bc_c909);
        let mut next = |range: i64| (rng.next_u64() % (2 * range as u64 + 1)) as i64 - range;
        let edge = SIDE_BY_SIDE_CORNER - 1;
        let mut side_by_side = 0;
        for round in 0..20_000 {
            // Around a centre, so that far corners still make directions below 2^30.
            let (centre, spread) = [
                (0, 1000),
                (0, 1 << 23),
                (0, edge),
                (1 << 30, 1 << 28),
                (0, 3),
            ][round % 5];
            let mut corner = || FixedPoint {
                x: centre + next(spread),
                y: centre + next(spread),
            };
            let mut p = [corner(), corner(), corner()];
            match round % 7 {
                0 => p[2] = p[0],
                1 => p[1].y = p[0].y,
                2 => p[2].x = p[1].x,
                _ => {}
            }
            let expected = triangle_edges_one_by_one(p);
            let got = triangle_edges(p);
            assert_eq!(got.0.all(), expected.0.all(), "{p:?}");
            assert_eq!(got.1, expected.1, "{p:?}");
            if corners_side_by_side(&p) {
                let direct = imp::triangle_edges(p);
                assert_eq!((direct.0.all(), direct.1), (expected.0.all(), expected.1));
                side_by_side += 1;
            }
        }
        assert!(
            side_by_side > 10_000 && side_by_side < 20_000,
            "{side_by_side}"
        );
    }

    /// The distances of a pixel centre, side by side, are each edge's own
    /// [`Edge::at_pixel_centre`]: for directions up to the largest [`EdgeLanes`] takes,
    /// any offset, and pixels near the origin, far out, and beyond the 32-bit centres
    /// (the one-by-one path), wherever the edge's own value fits 64 bits (with the largest
    /// directions, pixels out to 2^22; beyond the 32-bit centres, directions to 2^22).
    #[test]
    fn distances_are_each_edges_at_the_pixel_centre() {
        let mut rng = crate::test_rng::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut next = |range: i64| (rng.next_u64() % (2 * range as u64 + 1)) as i64 - range;
        let limit = EdgeLanes::MAX_DIRECTION - 1;
        let far = i32::MAX as i64;
        let (mut near, mut one_by_one) = (0, 0);
        for round in 0..20_000 {
            let (scale, pixels) = [
                (100, 1 << 10),
                (1 << 24, 1 << 22),
                (limit, 1 << 22),
                (100, far),
                (1 << 22, far),
            ][round % 5];
            let edges: [Edge; MAX_EDGES] = std::array::from_fn(|_| Edge {
                a: next(scale),
                b: next(scale),
                c: next(1 << 55),
            });
            let (i, j) = (next(pixels) as i32, next(pixels) as i32);
            match centre_i32(i, j) {
                Some(_) => near += 1,
                None => one_by_one += 1,
            }
            let lanes = EdgeLanes::new(edges);
            assert_eq!(
                distances(&lanes, i, j),
                edges.map(|e| e.at_pixel_centre(i, j)),
                "{edges:?} ({i}, {j})"
            );
        }
        assert!(near > 10_000 && one_by_one > 5_000, "{near} {one_by_one}");
    }

    /// A narrow box's rows classify as its pixels one by one, wherever the 32-bit lanes are
    /// accepted; boxes whose distances leave 32 bits are refused.
    #[test]
    fn row_lanes_classify_as_pixels_one_by_one() {
        let mut rng = crate::test_rng::XorShift(0x2545_f491_4f6c_dd1d);
        let mut next = || rng.next_u64();
        let (mut accepted, mut refused, mut two, mut small) = (0, 0, 0, 0);
        // What `BoxRows` picks: one register per edge up to eight pixels, else two.
        let fits = |b: &NarrowBox| {
            if b.width <= 8 {
                fits_lanes::<1>(b)
            } else {
                fits_lanes::<2>(b)
            }
        };
        let narrow_box = |d, step, down, margin, width, height| NarrowBox {
            first: Lanes::new(d),
            step: Lanes::new(step),
            down: Lanes::new(down),
            margin: Lanes::new(margin),
            width,
            height,
        };
        for round in 0..50_000 {
            // Distances near the classes' edges, and now and then near the 32-bit limit.
            let scale: i64 = match round % 10 {
                0 => 1 << 27,
                1 => 1 << 23,
                _ => 4096,
            };
            let pick = |r: u64, s: i64| (r % (2 * s as u64 + 1)) as i64 - s;
            let d: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next(), 4 * scale));
            let step: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next(), scale));
            let down: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next(), scale));
            let margin: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next(), scale).abs());
            let (mut d, mut step, mut down, mut margin) = (d, step, down, margin);
            // A triangle's null last edge (zero everywhere, so skipped), and now and then
            // one whose last lane is zero in all but one of the four (not skipped).
            let last = MAX_EDGES - 1;
            if round % 4 == 3 || round % 8 == 5 {
                let keep = (next() % 4) as usize;
                for (k, v) in [&mut d, &mut step, &mut down, &mut margin]
                    .into_iter()
                    .enumerate()
                {
                    if round % 4 == 3 || k != keep {
                        v[last] = 0;
                    }
                }
            }
            let (width, height) = (1 + (next() % 18) as i32, 1 + (next() % 25) as i32);
            let b = narrow_box(d, step, down, margin, width, height);
            let taken = BoxRows::new(&b);
            assert_eq!(
                taken.is_some(),
                fits(&b),
                "{d:?} {step:?} {down:?} {margin:?} {width}×{height}"
            );
            let Some(mut rows) = taken else {
                refused += 1;
                continue;
            };
            accepted += 1;
            two += usize::from(matches!(rows, BoxRows::Two(_)));
            // A box of up to eight rows, all at once, is its rows one by one, eight bits
            // a row.
            let packed = match rows {
                BoxRows::One(mut all) if height <= 8 => Some(all.all_rows(height)),
                _ => None,
            };
            let mut one_by_one = (0, 0);
            let mut first = Lanes::new(d);
            for y in 0..height {
                let (covered, full) = rows.next_row();
                if y < 8 {
                    one_by_one.0 |= covered << (8 * y);
                    one_by_one.1 |= full << (8 * y);
                }
                let mut at = first;
                for k in 0..width {
                    let class = at.against(Lanes::new(margin));
                    assert_eq!(covered >> k & 1 == 1, class != Coverage::None, "{d:?} {k}");
                    assert_eq!(full >> k & 1 == 1, class == Coverage::Full, "{d:?} {k}");
                    at = at + Lanes::new(step);
                }
                assert_eq!(covered >> width, 0);
                first = first + Lanes::new(down);
            }
            if let Some(packed) = packed {
                assert_eq!(
                    packed, one_by_one,
                    "{d:?} {step:?} {down:?} {width}×{height}"
                );
                small += 1;
            }
        }
        assert!(small > 1_000, "{small}");
        assert!(
            accepted > 10_000 && refused > 1_000 && two > 3_000,
            "{accepted} {refused} {two}"
        );
        // At the bound exactly, in each input, for either number of registers.
        for width in [8, 16] {
            for v in [
                LANES_MAGNITUDE - 1,
                LANES_MAGNITUDE,
                -LANES_MAGNITUDE,
                -LANES_MAGNITUDE - 1,
            ] {
                for input in 0..4 {
                    let mut inputs = [[3i64, -5, 7, 0]; 4];
                    inputs[input][input] = v;
                    let [d, step, down, margin] = inputs;
                    let b = narrow_box(d, step, down, margin, width, ROW_LANES_HEIGHT);
                    let taken = BoxRows::new(&b);
                    let fits = fits(&b);
                    assert_eq!(taken.is_some(), fits, "{v} in input {input}, width {width}");
                    assert_eq!(fits, (-LANES_MAGNITUDE..LANES_MAGNITUDE).contains(&v));
                }
            }
        }
    }

    /// Lane for lane the scalar sums and classes, on values around zero and the margins
    /// (where the classes change) and on large ones.
    #[test]
    fn lanes_classify_and_step_as_the_scalar_functions() {
        let mut rng = crate::test_rng::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut next = || rng.next_u64();
        let pick = |r: u64| -> i64 {
            match r % 4 {
                0 => (r >> 8) as i64 % 7 - 3,
                1 => (r >> 8) as i64 % 1000 - 500,
                2 => (r >> 8) as i64 % (1 << 50),
                _ => -((r >> 8) as i64 % (1 << 50)),
            }
        };
        for _ in 0..100_000 {
            let d: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next()));
            let m: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next()).abs());
            let s: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next()));
            let lanes = Lanes::new(d);
            assert_eq!(
                lanes.against(Lanes::new(m)),
                against_margins(&d, &m),
                "{d:?} {m:?}"
            );
            assert_eq!(lanes.to_array(), d);
            let stepped: [i64; MAX_EDGES] = std::array::from_fn(|k| d[k] + s[k]);
            assert_eq!((lanes + Lanes::new(s)).to_array(), stepped);
            // The margin itself is where `Full` begins and `None` ends.
            assert_eq!(
                Lanes::new(m).against(Lanes::new(m)),
                against_margins(&m, &m)
            );
        }
    }
}
