//! The comparator and the per-pixel object list (§3.2, §4.3).
//!
//! In: list entries for one pixel, from the object processors in any order. Out: the list
//! the OPP emits — every entry whose class is not `None`, sorted by (depth, object id), closest
//! first, cut after the first entry that is opaque and `Full`. That rule does not depend on
//! the order of insertion; [`insert`] and [`build_list`] both produce it, and the cycle-level
//! simulator's stream comparator uses [`precedes`] and [`cuts_list`] to produce it in time.
//! With intersection anti-aliasing (beyond the paper) the rule keeps more: see
//! [`build_list_subpixel`].

use std::cmp::Ordering;

use super::coverage::Coverage;
use super::primitive::{ObjectSetup, MAX_EDGES};
use crate::geometry::FrameSetup;

/// Numbers the objects (primitives) of one frame; also the index of its LUT entries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct ObjectId(pub u32);

/// What an object processor emits for one pixel (§4.1): the object identifier, the depth,
/// the interpolated normal (or colour) and the edge distances at the pixel centre, plus the
/// coverage class the comparator needs. Per-object constants come from the LUTs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    pub object: ObjectId,
    pub coverage: Coverage,
    /// Depth of the object's plane at the pixel centre, in `[0, 1]`.
    pub depth: f32,
    /// Interpolated normal (Phong) or colour (all other shading algorithms).
    pub attr: [f32; 3],
    /// Scaled distances of the pixel centre from the object's bounding lines.
    pub distances: [i64; MAX_EDGES],
}

/// The comparator's decision: does `a` come before `b` in a list? Closer first; equal depths
/// by object id, so no result depends on order or thread count.
#[inline]
pub fn precedes(a: &Entry, b: &Entry) -> bool {
    order(a, b) == Ordering::Less
}

#[inline]
pub fn order(a: &Entry, b: &Entry) -> Ordering {
    a.depth.total_cmp(&b.depth).then(a.object.cmp(&b.object))
}

/// Does this entry end the list — an opaque object covering the whole pixel?
#[inline]
pub fn cuts_list(entry: &Entry, opaque: bool) -> bool {
    opaque && entry.coverage == Coverage::Full
}

/// Applies the list rule to entries gathered in any order.
pub fn build_list(entries: &mut Vec<Entry>, is_opaque: impl Fn(ObjectId) -> bool) {
    entries.retain(|e| e.coverage != Coverage::None);
    entries.sort_unstable_by(order);
    if let Some(cut) = entries
        .iter()
        .position(|e| cuts_list(e, is_opaque(e.object)))
    {
        entries.truncate(cut + 1);
    }
}

/// Inserts one entry into a list that already obeys the rule, keeping it so: what a chain
/// of comparators does as the object passes along it.
pub fn insert(list: &mut Vec<Entry>, entry: Entry, is_opaque: impl Fn(ObjectId) -> bool) {
    if entry.coverage == Coverage::None {
        return;
    }
    let at = list.partition_point(|e| precedes(e, &entry));
    // Behind an entry that cuts the list: discarded, with the rest of the list.
    if at > 0 && cuts_list(&list[at - 1], is_opaque(list[at - 1].object)) {
        return;
    }
    let cuts = cuts_list(&entry, is_opaque(entry.object));
    list.insert(at, entry);
    if cuts {
        list.truncate(at + 1);
    }
}

/// How far an object's depth can be from its pixel-centre value at any subpixel centre of
/// a pixel (the centres lie within 7/16 pixel of the pixel centre in x and y), rounded up
/// generously for the `f32` evaluation of the plane.
#[inline]
pub fn depth_reach(setup: &ObjectSetup) -> f32 {
    (setup.depth.dx.abs() + setup.depth.dy.abs()) * (7.0 / 16.0) * (1.0 + 1e-4) + 1e-6
}

/// Whether an entry with centre depth `depth` and [`depth_reach`] `reach` lies behind the
/// plane of an opaque `Full` entry whose farthest depth over the pixel is `far`, at every
/// subpixel.
#[inline]
pub fn behind_everywhere(depth: f32, reach: f32, far: f32) -> bool {
    depth - reach > far
}

/// The list rule when visibility is resolved per subpixel (intersection anti-aliasing):
/// every object whose class is not `None`, sorted by (depth, id), without those that lie
/// behind an opaque `Full` entry at every subpixel — an entry after such an entry in depth
/// order may still be in front of it at some subpixel, where the two intersect.
pub fn build_list_subpixel(
    entries: &mut Vec<Entry>,
    is_opaque: impl Fn(ObjectId) -> bool,
    reach: impl Fn(ObjectId) -> f32,
) {
    entries.retain(|e| e.coverage != Coverage::None);
    entries.sort_unstable_by(order);
    let far = entries
        .iter()
        .filter(|e| cuts_list(e, is_opaque(e.object)))
        .map(|e| e.depth + reach(e.object))
        .fold(f32::INFINITY, f32::min);
    entries.retain(|e| !behind_everywhere(e.depth, reach(e.object), far));
}

/// Cuts a list being gathered to its `cap` closest entries by (depth, id), in no particular
/// order; returns how many it dropped. Linear time, so a list that is cut every `cap`
/// insertions costs O(1) per entry.
pub fn keep_closest(list: &mut Vec<Entry>, cap: usize) -> usize {
    if list.len() <= cap {
        return 0;
    }
    let dropped = list.len() - cap;
    if cap == 0 {
        list.clear();
        return dropped;
    }
    list.select_nth_unstable_by(cap - 1, order);
    list.truncate(cap);
    dropped
}

/// The list rule the frame asks for: the paper's, or the per-subpixel one.
pub fn apply_list_rule(setup: &FrameSetup, entries: &mut Vec<Entry>) {
    // One entry or none: nothing to sort or cut (the OPs emit no `None` entries, and
    // `build_list` would keep a lone entry).
    if entries.len() <= 1 && entries.iter().all(|e| e.coverage != Coverage::None) {
        return;
    }
    if setup.intersection_aa {
        build_list_subpixel(
            entries,
            |o| setup.luts.is_opaque(o),
            |o| depth_reach(&setup.objects[o.0 as usize]),
        );
    } else {
        build_list(entries, |o| setup.luts.is_opaque(o));
    }
}
