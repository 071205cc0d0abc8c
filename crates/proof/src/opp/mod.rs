//! The object processor pipeline (§4): scan conversion, depth and normal interpolation,
//! coverage classification and the comparator that builds each pixel's depth-sorted list.
//!
//! In: the [`ObjectSetup`]s (OP registers) the geometry processor loaded. Out: per pixel, a
//! list of [`Entry`]s obeying the list rule of [`comparator`]. The functions here are what
//! one object processor does for one pixel; the renderer and the cycle-level simulator
//! schedule them differently and get the same lists.

pub mod classifier_stats;
pub mod comparator;
pub mod coverage;
pub mod fixed;
pub mod lanes;
pub mod primitive;

pub use comparator::{Entry, ObjectId, ShadingEntry};
pub use coverage::Coverage;
pub use fixed::SubpixelMask;
pub use primitive::{
    AttrPlanes, EdgeLanes, ObjectSetup, PixelRect, PlaneRow, PrimitiveKind, MAX_EDGES,
};

use crate::geometry::FrameSetup;
use fixed::PIXEL;

/// The edge distances of pixel `(i, j)`'s centre, the four side by side ([`lanes::distances`]).
#[inline]
pub fn distances_at(setup: &ObjectSetup, i: i32, j: i32) -> [i64; MAX_EDGES] {
    lanes::distances(&setup.edges, i, j)
}

/// One step right along a scanline: the incremental update of the distances (§4.4).
#[inline]
pub fn step_right(setup: &ObjectSetup, d: &mut [i64; MAX_EDGES]) {
    for (dk, step) in d.iter_mut().zip(right_step(setup)) {
        *dk += step;
    }
}

/// How much each distance changes one pixel to the right.
#[inline]
pub fn right_step(setup: &ObjectSetup) -> [i64; MAX_EDGES] {
    setup.edges.a.map(|a| i64::from(a) * PIXEL)
}

/// How much each distance changes one pixel down: what a scan adds to go from a row's
/// first pixel to the next row's.
#[inline]
pub fn down_step(setup: &ObjectSetup) -> [i64; MAX_EDGES] {
    setup.edges.b.map(|b| i64::from(b) * PIXEL)
}

/// What the processor holding object `object` of `frame` emits for pixel `(i, j)`, whose
/// centre distances are `d`: `None` if the object does not cover the pixel.
#[inline]
pub fn object_processor(
    frame: &FrameSetup,
    object: ObjectId,
    i: i32,
    j: i32,
    d: &[i64; MAX_EDGES],
) -> Option<Entry> {
    let setup = &frame.objects[object.0 as usize];
    let coverage = coverage::classify(frame.classifier, setup, i, j, d);
    if coverage == Coverage::None {
        return None;
    }
    Some(emit_entry(frame, object, coverage, i, j, d))
}

/// The centre of pixel column (or row) `i`, in pixels: where the object processors, the
/// shading stage and the scan's depth terms evaluate a pixel's planes, so that all form it
/// the same way.
#[inline(always)]
pub fn pixel_centre(i: i32) -> f32 {
    i as f32 + 0.5
}

/// The depth of the object's plane at the centre of pixel `(i, j)`.
#[inline(always)]
pub fn entry_depth(setup: &ObjectSetup, i: i32, j: i32) -> f32 {
    entry_depth_on(&depth_row(setup, j), i)
}

/// The object's depth plane along the centres of pixel row `j`, for [`entry_depth_on`].
#[inline(always)]
pub fn depth_row(setup: &ObjectSetup, j: i32) -> PlaneRow {
    setup.depth().along_row(pixel_centre(j))
}

/// [`entry_depth`] of pixel `(i, j)` from [`depth_row`] of row `j`: a scan of a row forms
/// the row's term once.
#[inline(always)]
pub fn entry_depth_on(row: &PlaneRow, i: i32) -> f32 {
    row.eval(pixel_centre(i))
}

/// The entry of a covered pixel: the second half of [`object_processor`], for schedulers
/// that classify first and may discard the entry on its depth before interpolating the rest.
#[inline(always)]
pub fn emit_entry(
    frame: &FrameSetup,
    object: ObjectId,
    coverage: Coverage,
    i: i32,
    j: i32,
    d: &[i64; MAX_EDGES],
) -> Entry {
    let depth = entry_depth(&frame.objects[object.0 as usize], i, j);
    emit_entry_at_depth(frame, object, coverage, depth, i, j, d)
}

/// [`emit_entry`] for a scheduler that kept the entry's [`entry_depth`], `depth`.
#[inline(always)]
pub fn emit_entry_at_depth(
    frame: &FrameSetup,
    object: ObjectId,
    coverage: Coverage,
    depth: f32,
    i: i32,
    j: i32,
    d: &[i64; MAX_EDGES],
) -> Entry {
    let mut entry = emit_entry_for_shading(frame, object, coverage, depth, i, j, d);
    if let Some(f) = frame.fast_phong(object) {
        // Fast Phong (§5.1): the OP evaluates the illumination model itself.
        entry.attr = f.colour_at_pixel(i, j);
    }
    entry
}

/// [`emit_entry_at_depth`] as the shading stage needs it, which lights a fast-Phong object
/// from the object's quadratics ([`crate::shade::shade_visible`]), not from the entry: that
/// entry's attribute (the OP's colour, the same bits) is left zero. The renderer's filter
/// stage walks its lists with this, and so evaluates the quadratics only for the entries it
/// can see, in the shading stage's batches.
#[inline(always)]
pub fn emit_entry_for_shading(
    frame: &FrameSetup,
    object: ObjectId,
    coverage: Coverage,
    depth: f32,
    i: i32,
    j: i32,
    d: &[i64; MAX_EDGES],
) -> Entry {
    let setup = &frame.objects[object.0 as usize];
    let (x, y) = (pixel_centre(i), pixel_centre(j));
    Entry {
        object,
        coverage,
        depth,
        attr: if frame.is_fast_phong(object) {
            [0.0; 3]
        } else {
            setup.attr.eval(x, y)
        },
        distances: *d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scene::pixel_setup;

    /// Stepping the distances right and down from a corner of an object's box reaches
    /// exactly the distances at every pixel of it.
    #[test]
    fn steps_right_and_down_are_the_distances() {
        let objects = r#"
            [[objects]]
            triangles = [
                [[-3.2, 2.5, 0.5], [90.1, 31.7, 0.5], [20.3, 75.9, 0.5]],
                [[40.5, 10.25, 0.2], [41.0, 60.0, 0.2], [39.75, 33.3, 0.2]],
                [[5.0, 70.0, 0.7], [88.8, 71.1, 0.7], [60.0, 72.4, 0.7]],
            ]
        "#;
        let setup = pixel_setup(96, 80, [0.0; 3], "tent", objects);
        assert!(!setup.objects.is_empty());
        for object in &setup.objects {
            let r = object.pixels;
            let mut first = distances_at(object, r.x0, r.y0);
            for j in r.y0..r.y1 {
                let mut d = first;
                for i in r.x0..r.x1 {
                    assert_eq!(d, distances_at(object, i, j), "({i}, {j})");
                    step_right(object, &mut d);
                }
                for (f, step) in first.iter_mut().zip(down_step(object)) {
                    *f += step;
                }
            }
        }
    }
}
