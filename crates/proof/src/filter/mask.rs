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
    let step_x = edge.a * SUBPIXEL;
    let step_y = edge.b * SUBPIXEL;
    // Subpixel (0, 0) sits 3.5 subpixels left of and above the centre.
    let mut row_start = d - (edge.a + edge.b) * SUBPIXEL_REACH;
    let mut bits = 0u64;
    for row in 0..8 {
        let mut e = row_start;
        let mut row_bits = 0u64;
        for col in 0..8 {
            row_bits |= u64::from(e >= 0) << col;
            e += step_x;
        }
        bits |= row_bits << (row * 8);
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
