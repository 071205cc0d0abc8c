//! The subpixel mask of one object at one pixel (§6.1).
//!
//! In: the edge distances `d` at the pixel centre that the OPP hands on, and the edge
//! directions `(a, b)` from the object's registers (the LUT). Out: an 8×8
//! [`SubpixelMask`]. As the paper does, the distance of each subpixel centre is the
//! pixel-centre distance plus multiples of the direction: `d_sp = d + x_i·a + y_i·b`, added
//! up incrementally along each subscanline. All arithmetic is exact integers, so the mask is
//! the exact point-in-object test at the 64 subpixel centres, with the top-left fill rule.

use crate::opp::fixed::{Edge, SubpixelMask, SUBPIXEL, SUBPIXEL_REACH};
use crate::opp::primitive::{ObjectSetup, MAX_EDGES};

/// The mask of the half-plane `E ≥ 0` of one edge, given `d = E(pixel centre)`.
#[inline]
pub fn edge_mask(edge: &Edge, d: i64) -> SubpixelMask {
    let reach = edge.subpixel_reach();
    if d - reach >= 0 {
        return SubpixelMask::FULL;
    }
    if d + reach < 0 {
        return SubpixelMask::EMPTY;
    }
    // Here |d| ≤ reach, so every subpixel value lies within ±2·reach: when that fits in
    // 32 bits (edges shorter than ~16 000 pixels) the narrow path computes the same signs.
    if reach < (1 << 29) {
        SubpixelMask(simd::crossing_mask_scalar(&[narrow_params(edge, d)]))
    } else {
        edge_mask_wide(edge, d)
    }
}

/// Subpixel (0, 0) sits 3.5 subpixels left of and above the pixel centre; each further
/// column adds `a·SUBPIXEL`, each further row `b·SUBPIXEL`.
/// The same in 64 bits, for edges too long for the narrow path.
fn edge_mask_wide(edge: &Edge, d: i64) -> SubpixelMask {
    let step_x = edge.a * SUBPIXEL;
    let step_y = edge.b * SUBPIXEL;
    let mut row_start = d - (edge.a + edge.b) * SUBPIXEL_REACH;
    let mut bits = 0u64;
    for row in 0..8 {
        let mut e = row_start;
        for col in 0..8 {
            bits |= u64::from(e >= 0) << (row * 8 + col);
            e += step_x;
        }
        row_start += step_y;
    }
    SubpixelMask(bits)
}

/// The mask of an object: the intersection of its edges' half-planes.
#[inline]
pub fn object_mask(setup: &ObjectSetup, d: &[i64; MAX_EDGES]) -> SubpixelMask {
    // Sort the edges into "covers the whole pixel" (skipped), "covers none" (done) and
    // "crosses the pixel" (evaluated per subpixel).
    let mut crossing = [(0i32, 0i32, 0i32); MAX_EDGES];
    let mut n = 0;
    let mut wide = false;
    for ((edge, &dk), &reach) in setup.edges.iter().zip(d).zip(&setup.reach) {
        if dk - reach >= 0 {
            continue;
        }
        if dk + reach < 0 {
            return SubpixelMask::EMPTY;
        }
        wide |= reach >= 1 << 29;
        crossing[n] = narrow_params(edge, dk);
        n += 1;
    }
    if n == 0 {
        return SubpixelMask::FULL;
    }
    if wide {
        return object_mask_wide(setup, d);
    }
    simd::crossing_mask(&crossing[..n])
}

/// Rare: [`object_mask`] with an edge longer than the 32-bit path allows. Out of line, so
/// that the common path stays small.
#[cold]
#[inline(never)]
fn object_mask_wide(setup: &ObjectSetup, d: &[i64; MAX_EDGES]) -> SubpixelMask {
    let mut mask = SubpixelMask::FULL;
    for (edge, &dk) in setup.edges.iter().zip(d) {
        mask = mask & edge_mask(edge, dk);
    }
    mask
}

/// The narrow path's three numbers for an edge that crosses the pixel: the value at
/// subpixel (0, 0), and the steps per column and per row.
#[inline]
fn narrow_params(edge: &Edge, d: i64) -> (i32, i32, i32) {
    let (a, b) = (edge.a as i32, edge.b as i32);
    (
        d as i32 - (a + b) * SUBPIXEL_REACH as i32,
        a * SUBPIXEL as i32,
        b * SUBPIXEL as i32,
    )
}

/// The intersection of crossing edges' half-planes over the 8×8 subpixel centres.
mod simd {
    /// Portable: one row of eight subpixels at a time.
    pub fn crossing_mask_scalar(edges: &[(i32, i32, i32)]) -> u64 {
        let mut bits = 0u64;
        for row in 0..8 {
            let mut row_bits = 0xffu64;
            for &(first, step_x, step_y) in edges {
                let start = first + row * step_y;
                let mut e = 0u64;
                for col in 0..8 {
                    e |= u64::from(start + col * step_x >= 0) << col;
                }
                row_bits &= e;
            }
            bits |= row_bits << (row * 8);
        }
        bits
    }

    #[cfg(target_arch = "x86_64")]
    #[inline]
    pub fn crossing_mask(edges: &[(i32, i32, i32)]) -> super::SubpixelMask {
        use std::sync::OnceLock;
        static AVX2: OnceLock<bool> = OnceLock::new();
        if *AVX2.get_or_init(|| std::is_x86_feature_detected!("avx2")) {
            // SAFETY: the CPU supports AVX2 (checked at run time just above), which is all
            // `crossing_mask_avx2` requires; it touches no memory but its argument slice.
            super::SubpixelMask(unsafe { crossing_mask_avx2(edges) })
        } else {
            super::SubpixelMask(crossing_mask_scalar(edges))
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    pub fn crossing_mask(edges: &[(i32, i32, i32)]) -> super::SubpixelMask {
        super::SubpixelMask(crossing_mask_scalar(edges))
    }

    /// Eight subpixels (one subscanline) per 256-bit compare: the same integer sums and
    /// signs as the scalar path, so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn crossing_mask_avx2(edges: &[(i32, i32, i32)]) -> u64 {
        use std::arch::x86_64::*;
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let minus_one = _mm256_set1_epi32(-1);
        let mut columns = [_mm256_setzero_si256(); super::MAX_EDGES];
        let mut steps = [_mm256_setzero_si256(); super::MAX_EDGES];
        for (k, &(first, step_x, step_y)) in edges.iter().enumerate() {
            columns[k] = _mm256_add_epi32(
                _mm256_set1_epi32(first),
                _mm256_mullo_epi32(lanes, _mm256_set1_epi32(step_x)),
            );
            steps[k] = _mm256_set1_epi32(step_y);
        }
        let mut bits = 0u64;
        for row in 0..8 {
            let mut inside = _mm256_set1_epi32(-1);
            for k in 0..edges.len() {
                inside = _mm256_and_si256(inside, _mm256_cmpgt_epi32(columns[k], minus_one));
                columns[k] = _mm256_add_epi32(columns[k], steps[k]);
            }
            let row_bits = _mm256_movemask_ps(_mm256_castsi256_ps(inside)) as u32 as u64;
            bits |= row_bits << (row * 8);
        }
        bits
    }

    #[cfg(test)]
    mod tests {
        #[test]
        fn simd_and_scalar_paths_agree() {
            let mut seed = 7u64;
            let mut next = || {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed % 200_001) as i32 - 100_000
            };
            for _ in 0..20_000 {
                let edges: Vec<(i32, i32, i32)> =
                    (0..3).map(|_| (next() * 20, next(), next())).collect();
                for n in 1..=3 {
                    assert_eq!(
                        super::crossing_mask(&edges[..n]).0,
                        super::crossing_mask_scalar(&edges[..n])
                    );
                }
            }
        }
    }
}

/// Whether the pixel centre itself is inside the object: the one sample of the `center`
/// filter.
#[inline]
pub fn centre_inside(d: &[i64; MAX_EDGES]) -> bool {
    d.iter().all(|&dk| dk >= 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The narrow and wide paths agree with the definition, subpixel by subpixel, over a
    /// sweep of edge orientations, lengths and offsets.
    #[test]
    fn edge_mask_is_the_sign_of_the_edge_at_each_subpixel_centre() {
        let mut checked = 0;
        for a in (-2000i64..=2000)
            .step_by(37)
            .chain([0, 1, -1, 1 << 26, -(1 << 26)])
        {
            for b in (-2000i64..=2000).step_by(53).chain([0, 1, -1, 1 << 25]) {
                let edge = Edge { a, b, c: 0 };
                let reach = edge.subpixel_reach();
                for d in [
                    -reach - 1,
                    -reach,
                    -reach / 2,
                    -1,
                    0,
                    1,
                    reach / 3,
                    reach - 1,
                    reach,
                ] {
                    let mask = edge_mask(&edge, d);
                    for row in 0..8i64 {
                        for col in 0..8i64 {
                            let e = d
                                + a * (col * SUBPIXEL - SUBPIXEL_REACH)
                                + b * (row * SUBPIXEL - SUBPIXEL_REACH);
                            assert_eq!(
                                mask.contains(col as u32, row as u32),
                                e >= 0,
                                "a {a} b {b} d {d} ({col}, {row})"
                            );
                        }
                    }
                    assert_eq!(edge_mask_wide(&edge, d), mask);
                    checked += 1;
                }
            }
        }
        assert!(checked > 10_000);
    }
}
