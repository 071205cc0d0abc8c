//! The comparator and the per-pixel object list (§3.2, §4.3).
//!
//! In: list entries for one pixel, from the object processors in any order. Out: the list
//! the OPP emits — every entry whose class is not `None`, sorted by (depth, object id), closest
//! first, cut after the first entry that is opaque and `Full`. That rule does not depend on
//! the order of insertion; [`insert`] and [`build_list`] both produce it, and the cycle-level
//! simulator's stream comparator uses [`precedes`] and [`cuts_list`] to produce it in time.
//! With intersection anti-aliasing (beyond the paper) the rule keeps more: see
//! [`build_list_subpixel`]. A [`PixelList`] gathers one pixel's list entry by entry, with the
//! comparator's early cut and, under a memory budget, a cap on its length; it keeps only
//! what the rule reads of each entry (a [`Candidate`]), and the rest of the entry is emitted
//! for the entries the filter stage walks. The rule functions take either (see [`Listed`]).

use std::cmp::Ordering;

use super::coverage::Coverage;
use super::primitive::{ObjectSetup, MAX_EDGES};
use super::{distances_at, emit_entry_at_depth, emit_entry_for_shading};
use crate::geometry::FrameSetup;
#[cfg(target_arch = "x86_64")]
use crate::vector_unit::VectorUnit;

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

/// An entry as the shading stage needs it: the object, its coverage class, the depth and
/// the attribute, without the edge distances, which the filter stage's visibility pass has
/// made the entry's subpixel mask of by then. Half the bytes of an [`Entry`] beside its
/// mask, so that what the pass hands on to the shading stage and the filter is half the
/// memory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingEntry {
    pub object: ObjectId,
    pub coverage: Coverage,
    pub depth: f32,
    pub attr: [f32; 3],
}

impl Entry {
    /// The entry as the shading stage needs it.
    #[inline(always)]
    pub fn for_shading(&self) -> ShadingEntry {
        ShadingEntry {
            object: self.object,
            coverage: self.coverage,
            depth: self.depth,
            attr: self.attr,
        }
    }
}

/// What the comparator keeps of an entry while a pixel's list is gathered: the object, its
/// coverage class and its depth at the pixel centre — all the list rule reads. The rest of
/// the entry (the interpolated attribute, the edge distances) is a function of the object
/// and the pixel, so the renderer emits it ([`Listed::emit`]) only for the entries the
/// filter stage walks, not for those the rule or the visibility pass discards.
///
/// All three are one integer, so that sorting compares and moves eight bytes: the depth's
/// rank as in [`sort_key`] above the object's id above one bit for `Full`. Keys order as
/// `sort_key` orders (depth, id), since the objects of one list are distinct; the id then
/// has 31 bits ([`MAX_OBJECTS`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Candidate {
    key: u64,
}

/// How many objects a frame may have for its ids to fit a [`Candidate`] (`2^31`): at the
/// 192 bytes an object's setup takes, 412 GB of objects.
pub const MAX_OBJECTS: usize = 1 << 31;

impl Candidate {
    /// A candidate of a class other than `None` (the object processors offer no `None`
    /// entries) of an object whose id is below [`MAX_OBJECTS`].
    #[inline]
    pub fn new(object: ObjectId, coverage: Coverage, depth: f32) -> Candidate {
        debug_assert!(coverage != Coverage::None && (object.0 as usize) < MAX_OBJECTS);
        let ranked = sort_key(depth, 0);
        Candidate {
            key: ranked | u64::from(object.0) << 1 | u64::from(coverage == Coverage::Full),
        }
    }
}

/// An item of a pixel's list: an [`Entry`], or the [`Candidate`] the renderer gathers.
pub trait Listed: Copy {
    fn object(&self) -> ObjectId;
    fn coverage(&self) -> Coverage;
    fn depth(&self) -> f32;
    /// The item's place in the comparator's order ([`sort_key`]).
    #[inline]
    fn key(&self) -> u64 {
        sort_key(self.depth(), self.object().0)
    }
    /// The whole entry of pixel `(i, j)`: what the object processor emits there.
    fn emit(&self, setup: &FrameSetup, i: i32, j: i32) -> Entry;
    /// The entry as the shading stage needs it, which may leave out a fast-Phong object's
    /// colour ([`super::emit_entry_for_shading`]).
    #[inline]
    fn emit_for_shading(&self, setup: &FrameSetup, i: i32, j: i32) -> Entry {
        self.emit(setup, i, j)
    }
}

impl Listed for Entry {
    #[inline]
    fn object(&self) -> ObjectId {
        self.object
    }
    #[inline]
    fn coverage(&self) -> Coverage {
        self.coverage
    }
    #[inline]
    fn depth(&self) -> f32 {
        self.depth
    }
    #[inline]
    fn emit(&self, _: &FrameSetup, _: i32, _: i32) -> Entry {
        *self
    }
}

impl Listed for Candidate {
    #[inline]
    fn object(&self) -> ObjectId {
        ObjectId((self.key as u32) >> 1)
    }
    #[inline]
    fn coverage(&self) -> Coverage {
        if self.key & 1 == 1 {
            Coverage::Full
        } else {
            Coverage::Partial
        }
    }
    #[inline]
    fn depth(&self) -> f32 {
        depth_of_key(self.key)
    }
    #[inline]
    fn key(&self) -> u64 {
        self.key
    }
    /// [`super::emit_entry`] with the distances at the pixel centre (exact integers, so the same
    /// as the scan's incremental ones) and the depth the key holds (its exact bits).
    #[inline]
    fn emit(&self, setup: &FrameSetup, i: i32, j: i32) -> Entry {
        let id = self.object();
        let d = distances_at(&setup.objects[id.0 as usize], i, j);
        emit_entry_at_depth(setup, id, self.coverage(), self.depth(), i, j, &d)
    }
    #[inline]
    fn emit_for_shading(&self, setup: &FrameSetup, i: i32, j: i32) -> Entry {
        let id = self.object();
        let d = distances_at(&setup.objects[id.0 as usize], i, j);
        emit_entry_for_shading(setup, id, self.coverage(), self.depth(), i, j, &d)
    }
}

/// The comparator's decision: does `a` come before `b` in a list? Closer first; equal depths
/// by object id, so no result depends on order or thread count.
#[inline]
pub fn precedes(a: &Entry, b: &Entry) -> bool {
    order(a, b) == Ordering::Less
}

#[inline]
pub fn order<L: Listed>(a: &L, b: &L) -> Ordering {
    a.key().cmp(&b.key())
}

/// The comparator's order as one integer, so that comparing keys is comparing (depth, id)
/// with the depth in `f32::total_cmp` order: the depth's bits ranked (negative values have
/// their magnitude bits flipped, as `total_cmp` does, and the sign bit flipped turns the
/// signed order into an unsigned one), then the id.
#[inline]
pub fn sort_key(depth: f32, id: u32) -> u64 {
    let bits = depth.to_bits();
    let ranked = if bits >> 31 == 1 {
        !bits
    } else {
        bits | 0x8000_0000
    };
    (ranked as u64) << 32 | id as u64
}

/// The depth a [`sort_key`] was made from (the inverse of its ranking).
#[inline]
pub fn depth_of_key(key: u64) -> f32 {
    let ranked = (key >> 32) as u32;
    f32::from_bits(if ranked >> 31 == 1 {
        ranked & 0x7fff_ffff
    } else {
        !ranked
    })
}

/// Does this entry end the list — an opaque object covering the whole pixel?
#[inline]
pub fn cuts_list<L: Listed>(entry: &L, opaque: bool) -> bool {
    opaque && entry.coverage() == Coverage::Full
}

/// Applies the list rule to entries gathered in any order.
pub fn build_list<L: Listed>(entries: &mut Vec<L>, is_opaque: impl Fn(ObjectId) -> bool) {
    entries.retain(|e| e.coverage() != Coverage::None);
    entries.sort_unstable_by_key(L::key);
    if let Some(cut) = entries
        .iter()
        .position(|e| cuts_list(e, is_opaque(e.object())))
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
    let depth = setup.depth();
    (depth.dx.abs() + depth.dy.abs()) * (7.0 / 16.0) * (1.0 + 1e-4) + 1e-6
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
pub fn build_list_subpixel<L: Listed>(
    entries: &mut Vec<L>,
    is_opaque: impl Fn(ObjectId) -> bool,
    reach: impl Fn(ObjectId) -> f32,
) {
    entries.retain(|e| e.coverage() != Coverage::None);
    entries.sort_unstable_by_key(L::key);
    let far = entries
        .iter()
        .filter(|e| cuts_list(*e, is_opaque(e.object())))
        .map(|e| e.depth() + reach(e.object()))
        .fold(f32::INFINITY, f32::min);
    entries.retain(|e| !behind_everywhere(e.depth(), reach(e.object()), far));
}

/// Cuts a list being gathered to its `cap` closest entries by (depth, id), in no particular
/// order; returns how many it dropped. Linear time, so a list that is cut every `cap`
/// insertions costs O(1) per entry.
pub fn keep_closest<L: Listed>(list: &mut Vec<L>, cap: usize) -> usize {
    if list.len() <= cap {
        return 0;
    }
    let dropped = list.len() - cap;
    if cap == 0 {
        list.clear();
        return dropped;
    }
    list.select_nth_unstable_by_key(cap - 1, L::key);
    list.truncate(cap);
    dropped
}

/// The list rule the frame asks for: the paper's, or the per-subpixel one.
pub fn apply_list_rule<L: Listed>(setup: &FrameSetup, entries: &mut Vec<L>) {
    // One entry or none: nothing to sort or cut (the OPs emit no `None` entries, and
    // `build_list` would keep a lone entry).
    if entries.len() <= 1 && entries.iter().all(|e| e.coverage() != Coverage::None) {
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

/// One pixel's list while it is gathered, with what its comparator knows beyond it.
#[derive(Clone, Debug)]
pub struct PixelList {
    pub entries: Vec<Candidate>,
    /// The comparator's early cut under the paper's rule: the [`sort_key`] of the closest
    /// opaque `Full` entry so far.
    cut: u64,
    /// The early cut with intersection anti-aliasing: the farthest depth over the pixel of
    /// the opaque `Full` entry whose farthest depth is closest.
    far: f32,
    /// Under the paper's rule: an entry whose key is greater cannot be on the list. It is
    /// the cut, or, once the list has been cut to its cap, the farthest entry kept if that
    /// is closer.
    bound: u64,
    /// Entries dropped for the cap.
    pub dropped: u64,
}

impl Default for PixelList {
    fn default() -> PixelList {
        PixelList {
            entries: Vec::new(),
            cut: NO_CUT,
            far: f32::INFINITY,
            bound: NO_CUT,
            dropped: 0,
        }
    }
}

impl PixelList {
    /// Empties the list for the next tile, keeping its allocation.
    pub fn clear(&mut self) {
        self.entries.clear();
        self.cut = NO_CUT;
        self.far = f32::INFINITY;
        self.bound = NO_CUT;
        self.dropped = 0;
    }

    /// Cuts the list to its `cap` closest entries. Under the paper's rule the entries
    /// behind the cut are left for [`PixelList::finish`] (they are never among the closest
    /// kept once the cut entry is); under the per-subpixel rule those behind the closest
    /// cut at every subpixel are removed first.
    #[cold]
    fn bound_to(&mut self, setup: &FrameSetup, cap: usize) {
        if setup.intersection_aa {
            retain_in_front(setup, self.far, &mut self.entries);
            self.dropped += keep_closest(&mut self.entries, cap) as u64;
        } else {
            let cut_off = keep_closest(&mut self.entries, cap);
            self.dropped += cut_off as u64;
            if cut_off > 0 && cap > 0 {
                // `keep_closest` leaves the farthest kept entry last.
                self.bound = self.bound.min(self.entries[cap - 1].key);
            }
        }
    }

    /// The list rule on the gathered list, then the cap.
    #[inline]
    pub fn finish(&mut self, setup: &FrameSetup, cap: usize) {
        // No entry, or one with none dropped under the paper's rule and a cap of at least
        // one: nothing to sort, cut or cap. Decided where this is inlined, so that those
        // lists (a third of a fine teapot frame's covered pixels) cost no call (0.3 M
        // instructions a frame).
        let one = self.entries.len() == 1;
        let needs_rule = !one || self.dropped > 0 || setup.intersection_aa || cap == 0;
        if !self.entries.is_empty() && needs_rule {
            self.apply_rule_and_cap(setup, cap);
        }
    }

    /// [`PixelList::finish`] of a list that may need it.
    #[inline(never)]
    fn apply_rule_and_cap(&mut self, setup: &FrameSetup, cap: usize) {
        if !setup.intersection_aa && self.dropped == 0 {
            // Nothing dropped: the bound is the cut, the closest opaque `Full` entry
            // offered, so the rule's cut is known. The OPs offer no `None` entries, so the
            // rule is "sort, then drop what lies behind the cut" (keys are unique).
            if self.entries.len() > 1 {
                // Those at or before the cut are a prefix of the sorted list (without a cut
                // every entry: `gather_under_rule` took none behind the bound, which is
                // then `NO_CUT`), counted without a branch on the data (a binary search
                // over a few entries waits on each of its steps in turn).
                let kept = sort_candidates(&mut self.entries, self.cut);
                self.entries.truncate(kept);
            }
        } else {
            if setup.intersection_aa && self.dropped > 0 {
                // The cut entry itself may have been dropped: the rule alone would not see it.
                retain_in_front(setup, self.far, &mut self.entries);
            }
            apply_list_rule(setup, &mut self.entries);
        }
        if self.entries.len() > cap {
            self.dropped += (self.entries.len() - cap) as u64;
            self.entries.truncate(cap);
        }
    }
}

/// An object offering its entries to pixels' lists, with what the comparator needs of it.
pub struct Offer<'a> {
    pub id: u32,
    pub object: &'a ObjectSetup,
    /// The object's [`depth_reach`], with intersection anti-aliasing.
    pub reach: Option<f32>,
    /// Whether the object is opaque, looked up once for all its offers.
    opaque: bool,
    /// The lists' cap, and the length at which a list is cut to it (`2·cap`).
    cap: usize,
    limit: usize,
}

impl<'a> Offer<'a> {
    /// Object `id` of `setup` (`object`), offering to lists of at most `cap` entries.
    #[inline(always)]
    pub fn new(setup: &FrameSetup, cap: usize, id: u32, object: &'a ObjectSetup) -> Offer<'a> {
        Offer {
            id,
            object,
            // With intersection anti-aliasing the early cut compares depth ranges.
            reach: setup.intersection_aa.then(|| depth_reach(object)),
            opaque: setup.luts.is_opaque(ObjectId(id)),
            cap,
            limit: cap.saturating_mul(2),
        }
    }

    /// Adds the entry (as a [`Candidate`]) to a pixel's list, `coverage` its class (not
    /// `None`) and `depth` its [`entry_depth`](super::entry_depth) there, unless the early
    /// cut or the cap rules it out (counting it as dropped if it is the cap); cuts the list
    /// to the cap when it reaches twice that.
    #[inline(always)]
    pub fn gather(&self, setup: &FrameSetup, list: &mut PixelList, coverage: Coverage, depth: f32) {
        if self.reach.is_some() {
            self.gather_under_rule::<true>(setup, list, coverage, depth)
        } else {
            self.gather_under_rule::<false>(setup, list, coverage, depth)
        }
    }

    /// [`Offer::gather`] for a scan that knows which list rule its frame follows:
    /// `PER_SUBPIXEL` is whether visibility is resolved per subpixel (intersection
    /// anti-aliasing, where the offer has its depth reach), so that the scan's copy for
    /// the paper's rule looks at no reach (0.7 % of a fine teapot frame's instructions).
    #[inline(always)]
    pub fn gather_under_rule<const PER_SUBPIXEL: bool>(
        &self,
        setup: &FrameSetup,
        list: &mut PixelList,
        coverage: Coverage,
        depth: f32,
    ) {
        debug_assert_eq!(self.reach.is_some(), PER_SUBPIXEL, "the offer's list rule");
        // The comparator's early cut looks at the depth alone: interpolate the rest only
        // for entries that stay. What `cuts_list` decides: opaque and covering the pixel.
        let key = Candidate::new(ObjectId(self.id), coverage, depth).key;
        let cuts = coverage == Coverage::Full && self.opaque;
        // Under the paper's rule the reach is not looked at: that copy holds no test of it.
        // (As a guard: the reach first made `None` there took 0.2 M instructions more a
        // teapot frame.) `_` is the paper's rule, and the reach is `None` exactly there.
        match self.reach {
            Some(reach) if PER_SUBPIXEL => {
                if behind_everywhere(depth, reach, list.far) {
                    return;
                }
                if cuts && depth + reach < list.far {
                    list.far = depth + reach;
                }
            }
            _ => {
                if key > list.bound {
                    if key <= list.cut {
                        list.dropped += 1;
                    }
                    return;
                }
                if cuts {
                    // Not behind the bound, so in front of the cut and the limit.
                    list.cut = key;
                    list.bound = key;
                }
            }
        }
        list.entries.push(Candidate { key });
        if list.entries.len() >= self.limit {
            list.bound_to(setup, self.cap);
        }
    }
}

/// Lists up to this long are sorted by a sorting network in vector registers: two 512-bit
/// ones where the CPU has AVX-512 (a fifth of the bunny's covered pixels have lists of 9
/// to 16), four 256-bit ones past [`SMALL_NETWORK_MAX`] where the build targets AVX2.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const NETWORK_SORT_MAX: usize = 16;

/// Sorts candidates into the comparator's order, and returns how many have keys at most
/// `bound` (a prefix of the sorted list). A short list (most are) is sorted without
/// branches on the data, where an insertion sort mispredicts about once per element: by a
/// sorting network in registers where the CPU has AVX-512, else up to eight by a network
/// of scalar compare-exchanges and up to 16 by a network in AVX2 registers.
#[inline]
fn sort_candidates(list: &mut [Candidate], bound: u64) -> usize {
    let n = list.len();
    #[cfg(target_arch = "x86_64")]
    if n <= NETWORK_SORT_MAX && VectorUnit::Avx512.is_available() {
        // SAFETY: `network_sort_avx512` requires AVX-512F alone, which the CPU has (just
        // asked), and a list of at most `NETWORK_SORT_MAX` (checked).
        return unsafe { network_sort_avx512(list, bound) };
    }
    sort_without_avx512(list);
    if bound == NO_CUT {
        // Every key is at most that (`gather_under_rule` takes none behind a list's bound,
        // which is at most it): without a cut, as most lists are, no key is looked at again.
        return n;
    }
    list.iter().filter(|e| e.key <= bound).count()
}

/// [`sort_candidates`]'s sort where the AVX-512 network does not serve.
#[inline]
fn sort_without_avx512(list: &mut [Candidate]) {
    let n = list.len();
    if n <= SMALL_NETWORK_MAX {
        return small_network_sort(list);
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if n <= NETWORK_SORT_MAX {
        return network_sort_avx2(list);
    }
    list.sort_unstable_by_key(|c| c.key);
}

/// Lists up to this long are sorted by a sorting network in scalar registers.
const SMALL_NETWORK_MAX: usize = 8;

/// [`sort_candidates`]'s sort of a list of two to [`SMALL_NETWORK_MAX`] candidates: the
/// optimal networks of 1, 3, 5, 9, 12, 16 and 19 compare-exchanges, each an unsigned
/// minimum and maximum of two keys (compares and conditional moves, no branch on the data),
/// written out per length, the keys in registers. They replaced a rank sort (each key's
/// place the number of keys below it) of lists up to eight; callgrind per frame, fine
/// teapot 127.6 → 126.5 → 124.6 M instructions with networks up to four and then up to
/// eight, bunny 294.7 → 294.2 → 288.6 M (networks up to four as a loop over a table of
/// pairs ran 0.1 and 0.5 M more than the rank sort).
#[inline]
fn small_network_sort(list: &mut [Candidate]) {
    /// The network of `pairs` on a list of `N`, its keys in registers.
    macro_rules! network {
        ($n:literal: $(($a:literal, $b:literal))*) => {{
            let mut k = [0u64; $n];
            for (k, c) in k.iter_mut().zip(list.iter()) {
                *k = c.key;
            }
            $(
                let (x, y) = (k[$a], k[$b]);
                (k[$a], k[$b]) = (x.min(y), x.max(y));
            )*
            for (c, &k) in list.iter_mut().zip(&k) {
                c.key = k;
            }
        }};
    }
    match list.len() {
        2 => network!(2: (0, 1)),
        3 => network!(3: (0, 1) (1, 2) (0, 1)),
        4 => network!(4: (0, 1) (2, 3) (0, 2) (1, 3) (1, 2)),
        5 => network!(5: (0, 1) (3, 4) (2, 4) (2, 3) (0, 3) (0, 2) (1, 4) (1, 3) (1, 2)),
        6 => network!(6: (1, 2) (4, 5) (0, 2) (3, 5) (0, 1) (3, 4) (2, 5) (0, 3) (1, 4) (2, 4)
            (1, 3) (2, 3)),
        7 => network!(7: (0, 6) (2, 3) (4, 5) (0, 2) (1, 4) (3, 6) (0, 1) (2, 5) (3, 4) (1, 2)
            (4, 6) (2, 3) (4, 5) (1, 2) (3, 4) (5, 6)),
        8 => network!(8: (0, 2) (1, 3) (4, 6) (5, 7) (0, 4) (1, 5) (2, 6) (3, 7) (0, 1) (2, 3)
            (4, 5) (6, 7) (2, 4) (3, 5) (1, 4) (3, 6) (1, 2) (3, 4) (5, 6)),
        _ => {}
    }
}

/// [`sort_candidates`]'s sort of a list of at most [`NETWORK_SORT_MAX`] = 16 in two 512-bit
/// registers of eight keys, the lanes past the list filled with `u64::MAX`, which sort last:
/// Batcher's bitonic network. Each register is sorted by six compare-exchange stages (a
/// permute, an unsigned minimum and maximum and a blend each); for more than eight keys the
/// two sorted halves are merged (the second reversed, the lane-wise minima and maxima, then
/// the last three stages in each). Then masked stores of the first `n` lanes, and the keys
/// at most `bound` counted in the registers: read back for the count, the keys waited for
/// the masked stores, which do not forward to narrower loads (the object processor column
/// 0.967× on the teapot, one thread, 10 alternated rounds). Nothing else leaves the
/// registers: the rank sort it replaces wrote its result to the stack and copied it back
/// with a call to `memcpy` (1.3–1.7 % of a teapot frame's cycles, perf), and lists of 9 to
/// 16 went to the standard library's insertion sort.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn network_sort_avx512(list: &mut [Candidate], bound: u64) -> usize {
    use std::arch::x86_64::*;
    /// Per stage, the lane each lane is compared with (`i ^ j`) and the lanes that keep
    /// the larger key: for the bitonic stage `(k, j)`, lane `i` keeps the maximum when
    /// `i & j` and `i & k` differ in being zero (ascending runs where `i & k` is zero).
    /// The last three (`k = 8`) sort a bitonic sequence of eight.
    const STAGES: [(i64, __mmask8); 6] = [
        (1, 0x66), // k = 2, j = 1
        (2, 0x3c), // k = 4, j = 2
        (1, 0x5a), // k = 4, j = 1
        (4, 0xf0), // k = 8, j = 4
        (2, 0xcc), // k = 8, j = 2
        (1, 0xaa), // k = 8, j = 1
    ];
    let lanes = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
    let exchange = |keys: __m512i, (j, keeps_max): (i64, __mmask8)| {
        let partner = _mm512_permutexvar_epi64(_mm512_xor_si512(lanes, _mm512_set1_epi64(j)), keys);
        let (lo, hi) = (
            _mm512_min_epu64(keys, partner),
            _mm512_max_epu64(keys, partner),
        );
        _mm512_mask_blend_epi64(keeps_max, lo, hi)
    };
    let n = list.len();
    debug_assert!(n <= NETWORK_SORT_MAX);
    let valid = ((1u32 << n) - 1) as u16;
    let (first, second) = (valid as __mmask8, (valid >> 8) as __mmask8);
    let keys = list.as_mut_ptr().cast::<i64>();
    // SAFETY (the loads and stores): a masked load or store touches only the lanes of its
    // mask, keys of the list (a `Candidate` is its `u64`, `repr(transparent)`): `first` the
    // list's first up to eight, `second` the rest, from `keys + 8` (a list of more than
    // eight). The other lanes are neither read nor written nor able to fault; loaded, they
    // are `u64::MAX`, and the sort leaves them past the list's keys (keys are unique, so
    // besides the padding at most one key is `MAX`, and equal keys are the same value).
    let mut low = unsafe { _mm512_mask_loadu_epi64(_mm512_set1_epi64(-1), first, keys) };
    low = STAGES.into_iter().fold(low, exchange);
    let bound = _mm512_set1_epi64(bound as i64);
    let at_most = |keys: __m512i, valid: __mmask8| {
        _mm512_mask_cmple_epu64_mask(valid, keys, bound).count_ones() as usize
    };
    let mut counted = 0;
    if n > 8 {
        let high = unsafe { _mm512_mask_loadu_epi64(_mm512_set1_epi64(-1), second, keys.add(8)) };
        let high = STAGES.into_iter().fold(high, exchange);
        let reversed = _mm512_permutexvar_epi64(_mm512_setr_epi64(7, 6, 5, 4, 3, 2, 1, 0), high);
        // The eight smallest and the eight largest, each a bitonic sequence.
        let (lo, hi) = (
            _mm512_min_epu64(low, reversed),
            _mm512_max_epu64(low, reversed),
        );
        low = STAGES[3..].iter().copied().fold(lo, exchange);
        let high = STAGES[3..].iter().copied().fold(hi, exchange);
        unsafe { _mm512_mask_storeu_epi64(keys.add(8), second, high) };
        counted = at_most(high, second);
    }
    unsafe { _mm512_mask_storeu_epi64(keys, first, low) };
    counted + at_most(low, first)
}

/// [`sort_candidates`]'s sort of a list of 9 to [`NETWORK_SORT_MAX`] = 16 candidates in
/// four 256-bit registers of four keys, where the build targets AVX2 (the Zen 1 machine of
/// the tenth round: there the standard library's insertion sort of these lists took about
/// half of the list rule's time on the bunny, perf). The same bitonic network as
/// [`network_sort_avx512`]'s, with lane `i` in lane `i % 4` of register `i / 4`: stages
/// whose partners are four or eight lanes apart pair whole registers, the others exchange
/// within each register (halves swapped, or neighbouring lanes) and blend by an immediate.
/// AVX2 compares signed 64-bit integers only, so the keys are compared with their top bit
/// flipped, which orders them as unsigned ones. The lanes past the list are `u64::MAX` and
/// sort last (keys are unique, so besides the padding at most one key is `MAX`, and equal
/// keys are the same value). No masked store: those are microcoded on AMD's Zen 1 and 2.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
fn network_sort_avx2(list: &mut [Candidate]) {
    use std::arch::x86_64::*;
    let n = list.len();
    assert!(n > 8 && n <= NETWORK_SORT_MAX);
    // SAFETY: the build targets AVX2 (the `cfg`), all these intrinsics need. The plain
    // loads and stores through `keys` touch the list's first eight keys, in bounds since
    // `n > 8` (a `Candidate` is its `u64`, `repr(transparent)`); the masked loads of the
    // rest read only the lanes `8..n` of their masks (the others can neither be read nor
    // fault), and what the network leaves in lanes `8..n` is copied back through a checked
    // slice once `keys` is no longer used.
    unsafe {
        let keys = list.as_mut_ptr().cast::<i64>();
        let top = _mm256_set1_epi64x(i64::MIN);
        let padding = _mm256_set1_epi64x(-1);
        let count = _mm256_set1_epi64x(n as i64);
        // Lanes `first..first + 4` of the list's keys past the eighth, `MAX` past its end.
        let rest = |first: i64| {
            let lane = _mm256_setr_epi64x(8 + first, 9 + first, 10 + first, 11 + first);
            let wanted = _mm256_cmpgt_epi64(count, lane);
            // `wrapping_add`: with a list of at most 12 the second register's address lies
            // past the list, and no lane of it is read.
            let loaded = _mm256_maskload_epi64(keys.wrapping_add(8 + first as usize), wanted);
            _mm256_blendv_epi8(padding, loaded, wanted)
        };
        let mut r = [
            _mm256_loadu_si256(keys.cast()),
            _mm256_loadu_si256(keys.add(4).cast()),
            rest(0),
            rest(4),
        ]
        .map(|v| _mm256_xor_si256(v, top));
        sort_sixteen_avx2(&mut r);
        let [a, b, c, d] = r.map(|v| _mm256_xor_si256(v, top));
        _mm256_storeu_si256(keys.cast(), a);
        _mm256_storeu_si256(keys.add(4).cast(), b);
        let mut high = [0u64; 8];
        _mm256_storeu_si256(high.as_mut_ptr().cast(), c);
        _mm256_storeu_si256(high.as_mut_ptr().add(4).cast(), d);
        for (slot, &key) in list[8..].iter_mut().zip(&high) {
            *slot = Candidate { key };
        }
    }
}

/// The bitonic network of sixteen signed keys, lane `i` in lane `i % 4` of `r[i / 4]`,
/// ascending: stage `(k, j)` pairs lane `i` with `i ^ j`, and lane `i` keeps the larger
/// key when `i & j` and `i & k` differ in being zero. Its stages up to `k = 8` sort each
/// half of eight ([`sort_eight_avx2`]): the first ascending, the second descending.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn sort_sixteen_avx2(r: &mut [std::arch::x86_64::__m256i; 4]) {
    let [a, b, c, d] = r;
    let (mut low, mut high) = ([*a, *b], [*c, *d]);
    sort_eight_avx2(&mut low, false);
    sort_eight_avx2(&mut high, true);
    *r = [low[0], low[1], high[0], high[1]];
    // k = 16: one run, ascending.
    across_registers(r, 0, 2);
    across_registers(r, 1, 3);
    across_registers(r, 0, 1);
    across_registers(r, 2, 3);
    r.iter_mut().for_each(|x| *x = within_register(*x, false));
}

/// The bitonic network's stages up to `k = 8` on eight keys in two registers: sorted
/// ascending, or descending (lanes `8..16` of [`sort_sixteen_avx2`]'s, whose stages up to
/// `k = 4` are those of lanes `0..8`).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn sort_eight_avx2(r: &mut [std::arch::x86_64::__m256i; 2], descending: bool) {
    // k = 2: runs of two, ascending and descending in turn.
    r.iter_mut().for_each(|x| *x = across_lanes::<1, L12>(*x));
    // k = 4: each register one run, the first ascending, the second descending.
    r[0] = within_register(r[0], false);
    r[1] = within_register(r[1], true);
    // k = 8: one run.
    let (lo, hi) = min_max(r[0], r[1]);
    *r = if descending { [hi, lo] } else { [lo, hi] };
    r.iter_mut()
        .for_each(|x| *x = within_register(*x, descending));
}

/// A merge's last two stages (partners 2, then 1 lane apart) on one register whose four
/// keys form a bitonic run: they come out sorted, ascending or descending.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn within_register(x: std::arch::x86_64::__m256i, descending: bool) -> std::arch::x86_64::__m256i {
    if descending {
        across_lanes::<1, L02>(across_lanes::<2, L01>(x))
    } else {
        across_lanes::<1, L13>(across_lanes::<2, L23>(x))
    }
}

// The lanes of a register that keep the larger key in a stage of the AVX2 network: 1 and
// 2, 2 and 3, 0 and 1, 1 and 3, 0 and 2 (as `vpblendd` immediates, two bits a 64-bit lane).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
const L12: i32 = 0x3c;
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
const L23: i32 = 0xf0;
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
const L01: i32 = 0x0f;
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
const L13: i32 = 0xcc;
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
const L02: i32 = 0x33;

/// Lane by lane, the smaller and the larger of two signed keys.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn min_max(
    a: std::arch::x86_64::__m256i,
    b: std::arch::x86_64::__m256i,
) -> (std::arch::x86_64::__m256i, std::arch::x86_64::__m256i) {
    use std::arch::x86_64::*;
    // SAFETY: the build targets AVX2 (the `cfg`), all these register operations need.
    unsafe {
        let a_greater = _mm256_cmpgt_epi64(a, b);
        (
            _mm256_blendv_epi8(a, b, a_greater),
            _mm256_blendv_epi8(b, a, a_greater),
        )
    }
}

/// Partners `J` = 1 or 2 lanes apart, within a register (its neighbouring lanes swapped,
/// or its halves); the larger key goes to the 32-bit lanes of `MAX` (a `vpblendd`
/// immediate).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn across_lanes<const J: usize, const MAX: i32>(
    x: std::arch::x86_64::__m256i,
) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    // SAFETY: the build targets AVX2 (the `cfg`), all these register operations need.
    unsafe {
        let partner = match J {
            1 => _mm256_shuffle_epi32::<0x4e>(x),
            2 => _mm256_permute4x64_epi64::<0x4e>(x),
            _ => unreachable!("partners within a register are 1 or 2 lanes apart"),
        };
        let (lo, hi) = min_max(x, partner);
        _mm256_blend_epi32::<MAX>(lo, hi)
    }
}

/// Partners in registers `a` and `b` (`j = 4, 8`): `a` keeps the smaller keys.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn across_registers(r: &mut [std::arch::x86_64::__m256i; 4], a: usize, b: usize) {
    (r[a], r[b]) = min_max(r[a], r[b]);
}

/// Removes the entries that lie behind `far` (an opaque `Full` entry's farthest depth over
/// the pixel) at every subpixel.
fn retain_in_front<L: Listed>(setup: &FrameSetup, far: f32, list: &mut Vec<L>) {
    list.retain(|e| {
        let reach = depth_reach(&setup.objects[e.object().0 as usize]);
        !behind_everywhere(e.depth(), reach, far)
    });
}

/// The key of no cut yet, `sort_key(∞, u32::MAX)`: what a list's comparator starts with.
const NO_CUT: u64 = (0xff80_0000u64 << 32) | u32::MAX as u64;

#[cfg(test)]
mod tests {
    use super::*;

    /// `sort_key` orders as `total_cmp` on the depth, then the id, on the awkward values too.
    #[test]
    fn sort_key_is_the_comparators_order() {
        let depths = [
            f32::NEG_INFINITY,
            -1.0,
            -f32::MIN_POSITIVE,
            -1e-45,
            -0.0,
            0.0,
            1e-45,
            f32::MIN_POSITIVE,
            0.5,
            1.0,
            f32::MAX,
            f32::INFINITY,
            f32::NAN,
            -f32::NAN,
        ];
        for &a in &depths {
            for &b in &depths {
                for (ia, ib) in [(0, 0), (0, 1), (1, 0), (7, u32::MAX)] {
                    assert_eq!(depth_of_key(sort_key(a, ia)).to_bits(), a.to_bits());
                    assert_eq!(sort_key(f32::INFINITY, u32::MAX), NO_CUT);
                    let expected = a.total_cmp(&b).then(ia.cmp(&ib));
                    assert_eq!(
                        sort_key(a, ia).cmp(&sort_key(b, ib)),
                        expected,
                        "{a} {ia} {b} {ib}"
                    );
                }
            }
        }
    }

    /// The small lists' networks and the sorting networks in vector registers give
    /// the order a comparison sort gives, for every length up to past their limits, on keys
    /// with equal depths and awkward ids; and the count of keys at most a bound (none, a
    /// list's key, one either side of it, every key) is the sorted list's.
    #[test]
    fn candidates_sort_as_the_comparator_orders() {
        let mut rng = crate::test_rng::XorShift(0x2545_f491_4f6c_dd1d);
        let mut next = || rng.next_u64();
        for n in 0..=NETWORK_SORT_MAX + 4 {
            for _ in 0..200 {
                let mut ids: Vec<u32> = Vec::new();
                while ids.len() < n {
                    let id = (next() % 40) as u32;
                    if !ids.contains(&id) {
                        ids.push(id);
                    }
                }
                let mut list: Vec<Candidate> = ids
                    .iter()
                    .map(|&id| {
                        let depth = [0.0, -0.0, 0.25, 0.5, 1.0][(next() % 5) as usize];
                        Candidate::new(ObjectId(id), Coverage::Partial, depth)
                    })
                    .collect();
                let mut expected = list.clone();
                expected.sort_by_key(|c| c.key);
                let bound = match (next() % 5, list.first()) {
                    (0, _) | (_, None) => NO_CUT,
                    (1, _) => u64::MAX,
                    (k, Some(_)) => {
                        let key = list[(next() % n as u64) as usize].key;
                        [key, key.wrapping_sub(1), key.wrapping_add(1)][k as usize - 2]
                    }
                };
                let at_most = expected.iter().filter(|c| c.key <= bound).count();
                // Each path the CPU has, whichever `sort_candidates` picks.
                if n <= SMALL_NETWORK_MAX {
                    let mut small = list.clone();
                    small_network_sort(&mut small);
                    assert_eq!(small, expected);
                }
                #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
                if n > SMALL_NETWORK_MAX && n <= NETWORK_SORT_MAX {
                    let mut four = list.clone();
                    network_sort_avx2(&mut four);
                    assert_eq!(four, expected);
                }
                if n <= NETWORK_SORT_MAX {
                    #[cfg(target_arch = "x86_64")]
                    if VectorUnit::Avx512.is_available() {
                        let mut wide = list.clone();
                        // SAFETY: the CPU has AVX-512F (just asked); `n` is at most
                        // `NETWORK_SORT_MAX`.
                        let counted = unsafe { network_sort_avx512(&mut wide, bound) };
                        assert_eq!((wide, counted), (expected.clone(), at_most));
                    }
                }
                assert_eq!(sort_candidates(&mut list, bound), at_most);
                assert_eq!(list, expected);
            }
        }
    }
}
