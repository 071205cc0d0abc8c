//! Helpers the integration tests share.

// Each test binary includes this module and uses a part of it.
#![allow(dead_code)]

use proof::filter::mask::object_mask;
use proof::geometry::FrameSetup;
use proof::opp::coverage::classify;
use proof::opp::{distances_at, Coverage, ObjectSetup};
use proof::scene::ClassifierKind;

/// A simple deterministic generator (a 64-bit LCG), so the tests need no seed handling.
pub struct Lcg(pub u64);

impl Lcg {
    /// The next number in `[0, 1)`.
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Asserts that every classifier is good-natured for `object` at pixel `(i, j)` — never
/// `None` where the exact mask has a subpixel, never `Full` where it lacks one — and
/// returns the exact class and each classifier's, in [`ClassifierKind::ALL`] order.
pub fn assert_good_natured_at(
    object: &ObjectSetup,
    i: i32,
    j: i32,
) -> (Coverage, [Coverage; ClassifierKind::ALL.len()]) {
    let d = distances_at(object, i, j);
    let mask = object_mask(object, &d);
    let classes = ClassifierKind::ALL.map(|kind| {
        let class = classify(kind, object, i, j, &d);
        assert!(
            class != Coverage::None || mask.is_empty(),
            "{kind:?} says None at ({i}, {j}) but the mask is\n{}",
            mask.picture()
        );
        assert!(
            class != Coverage::Full || mask.is_full(),
            "{kind:?} says Full at ({i}, {j}) but the mask is\n{}",
            mask.picture()
        );
        class
    });
    (Coverage::of_mask(mask), classes)
}

/// How many objects claim each subpixel centre of the screen: `counts[pixel][bit]`.
pub fn cover_counts(setup: &FrameSetup) -> Vec<[u8; 64]> {
    let w = setup.width as i32;
    let mut counts = vec![[0u8; 64]; (setup.width * setup.height) as usize];
    for object in &setup.objects {
        let r = object.pixels.intersect(&setup.screen());
        for j in r.y0..r.y1 {
            for i in r.x0..r.x1 {
                let mask = object_mask(object, &distances_at(object, i, j));
                for (bit, count) in counts[(j * w + i) as usize].iter_mut().enumerate() {
                    *count += (mask.0 >> bit & 1) as u8;
                }
            }
        }
    }
    counts
}
