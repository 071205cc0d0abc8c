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
        edge_mask_narrow(edge, d as i32)
    } else {
        edge_mask_wide(edge, d)
    }
}

/// Subpixel (0, 0) sits 3.5 subpixels left of and above the pixel centre; each further
/// column adds `a·SUBPIXEL`, each further row `b·SUBPIXEL`.
#[inline]
fn edge_mask_narrow(edge: &Edge, d: i32) -> SubpixelMask {
    let (a, b) = (edge.a as i32, edge.b as i32);
    let step_x = a * SUBPIXEL as i32;
    let step_y = b * SUBPIXEL as i32;
    let first = d - (a + b) * SUBPIXEL_REACH as i32;
    let columns: [i32; 8] = std::array::from_fn(|col| first + col as i32 * step_x);
    let mut bits = 0u64;
    for row in 0..8 {
        let offset = row as i32 * step_y;
        let mut row_bits = 0u64;
        for (col, &c) in columns.iter().enumerate() {
            row_bits |= u64::from(c + offset >= 0) << col;
        }
        bits |= row_bits << (row * 8);
    }
    SubpixelMask(bits)
}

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
    let mut mask = SubpixelMask::FULL;
    for (edge, &dk) in setup.edges.iter().zip(d) {
        mask = mask & edge_mask(edge, dk);
        if mask.is_empty() {
            break;
        }
    }
    mask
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
