//! Visibility per subpixel (intersection anti-aliasing, beyond the paper).
//!
//! In: a pixel's visible entries with their masks and shaded colours. Out: 64 one-subpixel
//! [`Fragment`]s in subpixel order, each the front-to-back composite of the entries that
//! cover its subpixel, ordered by their depth planes evaluated at its centre (ties by
//! object id). Where the paper resolves a pixel's visibility once, in list order (§6), this
//! resolves it at each subpixel, so surfaces that intersect inside a pixel are
//! anti-aliased too.
//!
//! Most pixels need no depth at any subpixel: wherever two entries share a subpixel, one
//! lies in front of the other over the whole pixel (the front and back of a mesh; the
//! neighbours of a mesh's shared edges share none). Their order is then one order for the
//! pixel ([`pixel_depth_order`]), and a subpixel's composite depends only on which entries
//! cover it, so a run of subpixels with the same ones is composited once. Else each
//! subpixel's entries are evaluated and sorted. Either way every subpixel gets the
//! operations of [`composite`] over the same entries in the same order, so the same bits.

use glam::Vec3;

use super::{Fragment, Resolver};
use crate::geometry::FrameSetup;
use crate::opp::primitive::Plane;
use crate::opp::{ShadingEntry, SubpixelMask};

/// The most entries a pixel may have for [`pixel_depth_order`] to look for one order (it
/// compares every pair); pixels with more take the per-subpixel path.
const MAX_ORDERED: usize = 16;

impl Resolver {
    /// Visibility per subpixel from the entries' depth planes: at each subpixel centre the
    /// entries covering it are ordered by their depth there (ties by object id) and
    /// composited front to back until opaque.
    pub fn resolve_per_subpixel(
        &mut self,
        setup: &FrameSetup,
        i: i32,
        j: i32,
        visible: &[(ShadingEntry, SubpixelMask)],
        colours: &[Vec3],
    ) -> &[Fragment] {
        self.open.clear();
        self.done.clear();
        if pixel_depth_order(setup, i, j, visible, &mut self.order) {
            self.composite_in_pixel_order(setup, visible, colours);
        } else {
            self.composite_each_subpixel(setup, i, j, visible, colours);
        }
        &self.done
    }

    /// Every subpixel's entries in `self.order`, the pixel's one order. Subpixels covered
    /// by the same entries as the one before them take its colour: a run is composited
    /// once.
    fn composite_in_pixel_order(
        &mut self,
        setup: &FrameSetup,
        visible: &[(ShadingEntry, SubpixelMask)],
        colours: &[Vec3],
    ) {
        let order = &self.order;
        // Bit `b` set where some entry covers subpixel `b` but not `b − 1` or the other
        // way round: where runs begin (and at subpixel 0).
        let changes = order.iter().fold(1u64, |c, &k| {
            let m = visible[k].1 .0;
            c | (m ^ m << 1)
        });
        let mut colour = Vec3::ZERO;
        for bit in 0..64 {
            if changes >> bit & 1 == 1 {
                let layers = order
                    .iter()
                    .copied()
                    .filter(|&k| visible[k].1 .0 >> bit & 1 == 1);
                colour = composite(setup, layers, visible, colours);
            }
            self.done.push(Fragment {
                mask: SubpixelMask(1 << bit),
                colour,
            });
        }
    }

    /// Each subpixel's entries ordered by their depth at its centre (ties by object id).
    fn composite_each_subpixel(
        &mut self,
        setup: &FrameSetup,
        i: i32,
        j: i32,
        visible: &[(ShadingEntry, SubpixelMask)],
        colours: &[Vec3],
    ) {
        let layers = &mut self.layers;
        for bit in 0..64u32 {
            let (x, y) = subpixel_centre(i, j, bit);
            layers.clear();
            for (k, (entry, mask)) in visible.iter().enumerate() {
                if mask.0 >> bit & 1 == 1 {
                    let depth = setup.objects[entry.object.0 as usize].depth().eval(x, y);
                    layers.push((depth, entry.object.0, k));
                }
            }
            layers.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let colour = composite(setup, layers.iter().map(|l| l.2), visible, colours);
            self.done.push(Fragment {
                mask: SubpixelMask(1 << bit),
                colour,
            });
        }
    }
}

/// The centre of subpixel `bit` (row-major, 8 to a row) of pixel `(i, j)`.
#[inline]
fn subpixel_centre(i: i32, j: i32, bit: u32) -> (f32, f32) {
    (
        i as f32 + ((bit % 8) as f32 + 0.5) / 8.0,
        j as f32 + ((bit / 8) as f32 + 0.5) / 8.0,
    )
}

/// One subpixel's colour: the entries `layers` (indices into `visible`, front to back)
/// composited over each other and the background, stopping once nothing behind shows.
#[inline]
fn composite(
    setup: &FrameSetup,
    layers: impl Iterator<Item = usize>,
    visible: &[(ShadingEntry, SubpixelMask)],
    colours: &[Vec3],
) -> Vec3 {
    let (mut colour, mut transmittance) = (Vec3::ZERO, 1.0f32);
    for k in layers {
        let opacity = setup.luts.opacity(visible[k].0.object).min(1.0);
        colour += colours[k] * (opacity * transmittance);
        transmittance *= 1.0 - opacity;
        if transmittance <= 0.0 {
            break;
        }
    }
    colour + setup.background * transmittance
}

/// Whether the entries of pixel `(i, j)` have one depth order at all its subpixels: every
/// two that share a subpixel lie apart in depth over the whole pixel (their
/// [`depth_range`]s do not meet). If so, `order` becomes the entries' indices closest
/// first: at every subpixel the entries covering it are then in their depth order there.
fn pixel_depth_order(
    setup: &FrameSetup,
    i: i32,
    j: i32,
    visible: &[(ShadingEntry, SubpixelMask)],
    order: &mut Vec<usize>,
) -> bool {
    let n = visible.len();
    if n > MAX_ORDERED {
        return false;
    }
    let mut ranges = [(0.0f32, 0.0f32); MAX_ORDERED];
    for (range, (entry, _)) in ranges.iter_mut().zip(visible) {
        match depth_range(&setup.objects[entry.object.0 as usize].depth(), i, j) {
            Some(r) => *range = r,
            None => return false,
        }
    }
    for a in 0..n {
        for b in a + 1..n {
            let (ra, rb) = (ranges[a], ranges[b]);
            let apart = ra.1 < rb.0 || rb.1 < ra.0;
            if visible[a].1 .0 & visible[b].1 .0 != 0 && !apart {
                return false;
            }
        }
    }
    // Of two entries apart, the closer one's range begins first.
    order.clear();
    order.extend(0..n);
    order.sort_unstable_by(|&a, &b| ranges[a].0.total_cmp(&ranges[b].0));
    true
}

/// The least and the greatest value `plane.eval` gives at the subpixel centres of pixel
/// `(i, j)`; `None` if one is not finite.
///
/// They are its values at the four corner centres. `eval` is `v0 + dx·(x − x0) +
/// dy·(y − y0)` in `f32`, and each of its roundings is monotonic (a correctly rounded
/// sum or product never decreases as an operand grows, with the other fixed), so for a
/// fixed `y` its value moves one way as `x` grows, the way of `dx`'s sign, and likewise in
/// `y`: between the ends of each row, and the ends of each row between the corners.
fn depth_range(plane: &Plane, i: i32, j: i32) -> Option<(f32, f32)> {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for bit in [0, 7, 56, 63] {
        let (x, y) = subpixel_centre(i, j, bit);
        let v = plane.eval(x, y);
        if !v.is_finite() {
            return None;
        }
        lo = lo.min(v);
        hi = hi.max(v);
    }
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::visible_entries;
    use crate::render::pixel_list;
    use crate::test_rng::XorShift;
    use crate::test_scene::pixel_setup;

    /// The per-subpixel resolve as first written, the definition: at each subpixel, every
    /// entry covering it evaluated there, sorted, composited.
    fn by_definition(
        setup: &FrameSetup,
        i: i32,
        j: i32,
        visible: &[(ShadingEntry, SubpixelMask)],
        colours: &[Vec3],
    ) -> Vec<Fragment> {
        (0..64u32)
            .map(|bit| {
                let (x, y) = subpixel_centre(i, j, bit);
                let mut layers: Vec<(f32, u32, usize)> = visible
                    .iter()
                    .enumerate()
                    .filter(|(_, (_, mask))| mask.0 >> bit & 1 == 1)
                    .map(|(k, (e, _))| {
                        let depth = setup.objects[e.object.0 as usize].depth().eval(x, y);
                        (depth, e.object.0, k)
                    })
                    .collect();
                layers.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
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
                Fragment {
                    mask: SubpixelMask(1 << bit),
                    colour,
                }
            })
            .collect()
    }

    /// Random triangles, tilted in depth so that many intersect inside pixels, some of
    /// them transparent, and some lying flat at one depth (equal depths, ties by id).
    fn scene(rng: &mut XorShift) -> String {
        let mut next = move || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        let mut objects = String::new();
        for t in 0..14 {
            let flat = t % 5 == 4;
            let z0 = next();
            let corner = |next: &mut dyn FnMut() -> f32| {
                let z = if flat { z0 } else { next() };
                format!(
                    "[{:?}, {:?}, {:?}]",
                    next() * 16.0 - 2.0,
                    next() * 16.0 - 2.0,
                    z
                )
            };
            let (a, b, c) = (corner(&mut next), corner(&mut next), corner(&mut next));
            let opacity = if next() < 0.4 {
                0.2 + 0.6 * next()
            } else {
                1.0
            };
            objects += &format!(
                "[[objects]]\ntriangles = [[{a}, {b}, {c}]]\nmaterial = {{ kd = [{:?}, {:?}, {:?}], opacity = {opacity:?} }}\n",
                next(),
                next(),
                next()
            );
        }
        objects
    }

    #[test]
    fn the_resolve_is_the_definition_bit_for_bit_with_or_without_one_pixel_order() {
        let mut rng = XorShift(0x853c_49e6_748f_ea9b);
        let (mut ordered, mut per_subpixel) = (0, 0);
        let mut resolver = Resolver::new();
        for _ in 0..12 {
            let mut setup = pixel_setup(12, 12, [0.1, 0.2, 0.3], "box", &scene(&mut rng));
            setup.intersection_aa = true;
            for j in 0..12 {
                for i in 0..12 {
                    let list = pixel_list(&setup, i, j);
                    let mut visible = Vec::new();
                    visible_entries(&setup, &list, i, j, &mut visible);
                    if visible.is_empty() {
                        continue;
                    }
                    let colours: Vec<Vec3> = visible
                        .iter()
                        .map(|_| {
                            let mut c = || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
                            Vec3::new(c(), c(), c())
                        })
                        .collect();
                    let mut order = Vec::new();
                    if visible.len() > 1 {
                        if pixel_depth_order(&setup, i, j, &visible, &mut order) {
                            ordered += 1;
                        } else {
                            per_subpixel += 1;
                        }
                    }
                    let fast = resolver.resolve_per_subpixel(&setup, i, j, &visible, &colours);
                    let reference = by_definition(&setup, i, j, &visible, &colours);
                    assert_eq!(fast.len(), 64);
                    for (f, r) in fast.iter().zip(&reference) {
                        assert_eq!(f.mask, r.mask, "pixel ({i}, {j})");
                        assert_eq!(
                            f.colour.to_array().map(f32::to_bits),
                            r.colour.to_array().map(f32::to_bits),
                            "pixel ({i}, {j}), subpixel {:?}",
                            f.mask
                        );
                    }
                }
            }
        }
        // Both ways are taken, each many times.
        assert!(
            ordered > 200 && per_subpixel > 50,
            "{ordered} {per_subpixel}"
        );
    }

    /// The range holds `eval` at all 64 subpixel centres, for planes of every slope and
    /// reference point far and near.
    #[test]
    fn depth_ranges_hold_every_subpixel_value() {
        let mut rng = XorShift(0x2545_f491_4f6c_dd1d);
        let mut next = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        for _ in 0..20_000 {
            let scale = 10f64.powf(next() * 8.0 - 6.0) as f32;
            let plane = Plane {
                x0: ((next() - 0.5) * 2e4) as f32,
                y0: ((next() - 0.5) * 2e4) as f32,
                v0: next() as f32,
                dx: ((next() - 0.5) * scale as f64) as f32,
                dy: ((next() - 0.5) * scale as f64) as f32,
            };
            let (i, j) = ((next() * 4096.0) as i32, (next() * 4096.0) as i32);
            let (lo, hi) = depth_range(&plane, i, j).expect("finite");
            for bit in 0..64 {
                let (x, y) = subpixel_centre(i, j, bit);
                let v = plane.eval(x, y);
                assert!(
                    lo <= v && v <= hi,
                    "{plane:?} ({i}, {j}) bit {bit}: {v} not in {lo}..{hi}"
                );
            }
        }
    }
}
