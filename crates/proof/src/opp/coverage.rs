//! Coverage calculation (§4.5): is a pixel covered by an object not at all, partially or
//! completely?
//!
//! In: an object's registers and its edge distances at the pixel centre. Out: a
//! [`Coverage`] class. Every classifier here is *good-natured*: it never says `None` when a
//! subpixel of the object is covered, and never `Full` unless all 64 are. They differ in how
//! many *false partials* they produce — pixels called partial that are really empty or
//! full — which only lengthen the lists.

use super::fixed::{SubpixelMask, PIXEL, SUBPIXEL};
use super::primitive::{ObjectSetup, PixelRect, MAX_EDGES};
use crate::filter::mask::object_mask;
use crate::scene::ClassifierKind;

/// The degree to which an object covers a pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Coverage {
    None,
    Partial,
    Full,
}

impl Coverage {
    /// The class the exact subpixel mask implies.
    pub fn of_mask(mask: SubpixelMask) -> Coverage {
        if mask.is_empty() {
            Coverage::None
        } else if mask.is_full() {
            Coverage::Full
        } else {
            Coverage::Partial
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Coverage::None => "none",
            Coverage::Partial => "partial",
            Coverage::Full => "full",
        }
    }
}

/// Classifies pixel `(i, j)` whose edge distances at the centre are `d`.
#[inline]
pub fn classify(
    kind: ClassifierKind,
    setup: &ObjectSetup,
    i: i32,
    j: i32,
    d: &[i64; MAX_EDGES],
) -> Coverage {
    match kind {
        ClassifierKind::Grown => grown(setup, d),
        ClassifierKind::Refined => refined(setup, i, j, d),
        ClassifierKind::Exact => exact(setup, d),
    }
}

/// Exact: the class of the pixel's subpixel mask.
#[inline]
pub fn exact(setup: &ObjectSetup, d: &[i64; MAX_EDGES]) -> Coverage {
    Coverage::of_mask(object_mask(setup, d))
}

/// The paper's grown triangle: every line pushed out by half the pixel diagonal, and the
/// pixel centre tested against it; `Full` when the centre is inside the triangle shrunk by
/// the same amount.
#[inline]
pub fn grown(setup: &ObjectSetup, d: &[i64; MAX_EDGES]) -> Coverage {
    against_margins(d, &setup.grow())
}

/// `None` when the centre distances `d` fall short of `−margin` on some edge, `Full` when
/// they reach `margin` on every edge, else `Partial`. Every edge is tested, without an early
/// exit, so that the four compares run side by side in vector lanes.
#[inline(always)]
pub fn against_margins(d: &[i64; MAX_EDGES], margin: &[i64; MAX_EDGES]) -> Coverage {
    let mut outside = false;
    let mut inside = true;
    for (&dk, &m) in d.iter().zip(margin) {
        outside |= dk + m < 0;
        inside &= dk - m >= 0;
    }
    if outside {
        Coverage::None
    } else if inside {
        Coverage::Full
    } else {
        Coverage::Partial
    }
}

/// Refined: each line tested against the box of the pixel's subpixel centres (its extreme
/// value over that box, `d ± (|a| + |b|)·112`), and the box tested against the object's
/// bounding box, which removes the grown triangle's false partials beyond acute corners.
#[inline]
pub fn refined(setup: &ObjectSetup, i: i32, j: i32, d: &[i64; MAX_EDGES]) -> Coverage {
    if !centres_meet_bounds(setup, i, 0) || !centres_meet_bounds(setup, j, 1) {
        return Coverage::None;
    }
    against_margins(d, &setup.reach)
}

/// Whether the subpixel centres of pixel column `p` (`axis` 0) or row `p` (`axis` 1) lie
/// within the object's bounding box along that axis: the first half of [`refined`].
#[inline]
fn centres_meet_bounds(setup: &ObjectSetup, p: i32, axis: usize) -> bool {
    let (first, last) = centres_in_bounds(setup, axis);
    (first..=last).contains(&(p as i64))
}

/// The columns (`axis` 0) or rows (`axis` 1) of pixels whose subpixel centres lie within
/// the object's bounding box along that axis, `first..=last`: pixel `p` is one when its
/// last centre `p·PIXEL + PIXEL − SUBPIXEL/2` is at least the box's low end and its first
/// `p·PIXEL + SUBPIXEL/2` at most its high end.
#[inline]
fn centres_in_bounds(setup: &ObjectSetup, axis: usize) -> (i64, i64) {
    let (lo, hi) = setup.bounds();
    let (lo, hi) = [(lo.x, hi.x), (lo.y, hi.y)][axis];
    (
        -(PIXEL - SUBPIXEL / 2 - lo).div_euclid(PIXEL),
        (hi - SUBPIXEL / 2).div_euclid(PIXEL),
    )
}

/// The pixels of `r` whose subpixel centres meet the object's bounding box: where
/// [`refined`] goes on to test the edges (outside it, `refined` says `None`), `r` cut to
/// `centres_in_bounds` along each axis.
pub fn refined_box(setup: &ObjectSetup, r: PixelRect) -> PixelRect {
    if r.is_empty() {
        return r;
    }
    let cut = |axis: usize, p0: i32, p1: i32| -> (i32, i32) {
        let (first, last) = centres_in_bounds(setup, axis);
        let start = first.clamp(p0 as i64, p1 as i64);
        (start as i32, (last + 1).clamp(start, p1 as i64) as i32)
    };
    let (x0, x1) = cut(0, r.x0, r.x1);
    let (y0, y1) = cut(1, r.y0, r.y1);
    PixelRect { x0, y0, x1, y1 }
}
