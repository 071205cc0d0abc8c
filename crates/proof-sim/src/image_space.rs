//! The image-space machine PROOF is compared with (§2): `M` processors, each owning the
//! pixels of one class of an interleaved `a × b` partition of the screen (pixel `(i, j)`
//! belongs to processor `(i mod a, j mod b)`), every object broadcast to all of them — a
//! distributed z-buffer.
//!
//! In: the objects' pixel bounding boxes from the geometry processor, an
//! [`ImageSpaceConfig`]. Out: an [`ImageSpaceRun`] — the frame's slots and the busiest
//! processor's load.
//!
//! # Hardware mapping
//!
//! | unit | width | cost |
//! |---|---|---|
//! | broadcast bus | one object description per `broadcast_cycles` | — |
//! | pixel processor | its own pixels of each object's bounding box | `object_cycles` per object (edge setup, bounding-box test) + `pixel_cycles` per own pixel in the box (coverage, depth compare, store) + `pixel_cycles` per own pixel per frame (clear and read out) |
//!
//! Each processor queues the broadcast objects and works through them at its own pace; the
//! frame is done when the bus has sent every object and the busiest processor has finished
//! (`max(objects · broadcast_cycles, max_m load_m)`). Interleaving balances the load: every
//! processor sees every object, so the frame time grows with the object count whatever `M`
//! is — the property of image-space partitioning the paper contrasts with the OPP's. The
//! model covers visibility only (as the OPP does); shading and filtering would follow.

use proof::geometry::FrameSetup;
use serde::Serialize;

/// Parameters of the image-space machine.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImageSpaceConfig {
    pub processors: u32,
    pub broadcast_cycles: u32,
    pub object_cycles: u32,
    pub pixel_cycles: u32,
}

impl Default for ImageSpaceConfig {
    fn default() -> Self {
        ImageSpaceConfig {
            processors: 4096,
            broadcast_cycles: 8,
            object_cycles: 4,
            pixel_cycles: 1,
        }
    }
}

/// One frame on the image-space machine.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ImageSpaceRun {
    /// Processors actually used (`a·b ≤ M`).
    pub processors: u32,
    pub grid: (u32, u32),
    pub objects: u64,
    /// Slots the broadcast bus needs.
    pub broadcast: u64,
    pub max_load: u64,
    pub total_load: u64,
    pub cycles: u64,
}

/// The interleave grid `a × b` for `m` processors: as square as possible, `a·b ≤ m`.
pub fn grid(m: u32) -> (u32, u32) {
    let a = (m as f64).sqrt().floor().max(1.0) as u32;
    (a, (m / a).max(1))
}

/// How many of `lo..hi` are `≡ u (mod a)`.
fn in_class(lo: i32, hi: i32, u: i32, a: i32) -> u64 {
    let upto = |n: i32| {
        if n > u {
            ((n - u + a - 1) / a) as u64
        } else {
            0
        }
    };
    upto(hi) - upto(lo)
}

pub fn run(setup: &FrameSetup, cfg: &ImageSpaceConfig) -> ImageSpaceRun {
    let (a, b) = grid(cfg.processors);
    let (ai, bi) = (a as i32, b as i32);
    let mut load = vec![0u64; (a * b) as usize];
    let screen = setup.screen();
    for object in &setup.objects {
        let r = object.pixels.intersect(&screen);
        if r.is_empty() {
            continue;
        }
        // Only the classes the box meets get pixel work.
        let us = (r.x1 - r.x0).min(ai);
        let vs = (r.y1 - r.y0).min(bi);
        for du in 0..us {
            let u = (r.x0 + du).rem_euclid(ai);
            let cx = in_class(r.x0, r.x1, u, ai);
            for dv in 0..vs {
                let v = (r.y0 + dv).rem_euclid(bi);
                let cy = in_class(r.y0, r.y1, v, bi);
                load[(u * bi + v) as usize] += cfg.pixel_cycles as u64 * cx * cy;
            }
        }
    }
    let objects = setup.objects.len() as u64;
    // Every processor clears and reads out its own pixels once a frame.
    let owned = (setup.width as u64).div_ceil(a as u64) * (setup.height as u64).div_ceil(b as u64);
    let fixed = objects * cfg.object_cycles as u64 + owned * cfg.pixel_cycles as u64;
    let max_load = load.iter().max().copied().unwrap_or(0) + fixed;
    let total_load = load.iter().sum::<u64>() + fixed * load.len() as u64;
    let broadcast = objects * cfg.broadcast_cycles as u64;
    ImageSpaceRun {
        processors: a * b,
        grid: (a, b),
        objects,
        broadcast,
        max_load,
        total_load,
        cycles: broadcast.max(max_load),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interleave_classes_count_every_pixel_once() {
        for (lo, hi) in [(0, 10), (3, 17), (5, 6), (7, 7)] {
            let total: u64 = (0..4).map(|u| in_class(lo, hi, u, 4)).sum();
            assert_eq!(total, (hi - lo) as u64);
        }
        assert_eq!(grid(4096), (64, 64));
        assert_eq!(grid(10), (3, 3));
    }
}
