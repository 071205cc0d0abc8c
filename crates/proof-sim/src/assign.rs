//! Assignment of objects to object processors (§4.2): which OP of the chain holds which
//! object, in which pass.
//!
//! In: the objects' pixel bounding boxes from the geometry processor, the number of OPs and
//! the remedy for more objects than OPs. Out: an [`Assignment`] — per object its pass and its
//! position in the chain.
//!
//! * **Feedback** lays the objects out in a [`ChainOrder`] (by default the geometry
//!   processor's): the `r`-th object goes to OP `r mod N` in pass `r / N`, so there are
//!   `ceil(objects / N)` passes. The order decides where along the chain jams and holes
//!   happen (§4.3: the FIFO length depends on "the kind of distribution of the objects along
//!   the pipeline"): front to back, the first OPs' opaque entries cut the lists early and the
//!   later OPs' entries are discarded; back to front, every OP inserts in front and cuts.
//! * **Reuse** colours the interval graph of the objects' screen row ranges greedily: objects
//!   are taken by first row, and each goes to the OP whose previous object's rows ended
//!   earliest, if that is before the new object's first row, otherwise to a new OP. For
//!   interval graphs this uses the fewest OPs possible (the largest number of objects that
//!   share one row). An OP then holds several objects whose y-ranges do not overlap and
//!   switches between them between scanlines. Colour classes beyond `N` go to further
//!   passes, fed back as above.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use proof::geometry::FrameSetup;

use crate::config::{ChainOrder, Remedy};

/// Where one object sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Placement {
    pub pass: u32,
    /// Position in the chain, 0 = next to the geometry processor.
    pub op: u32,
}

/// The objects of a frame laid out on the OPP.
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    pub remedy: Remedy,
    /// OPs in the chain.
    pub ops: u32,
    pub passes: u32,
    /// OPs one pass would need for all objects (objects for feedback, colours for reuse).
    pub ops_needed: u32,
    /// Per object (indexed by `ObjectId`).
    pub placement: Vec<Placement>,
}

impl Assignment {
    pub fn new(
        setup: &FrameSetup,
        ops: Option<u32>,
        remedy: Remedy,
        order: ChainOrder,
    ) -> Assignment {
        let objects = setup.objects.len() as u32;
        let n = ops.unwrap_or(objects).max(1);
        match remedy {
            Remedy::Feedback => feedback(&chain_order(setup, order), n),
            Remedy::Reuse => reuse(setup, n),
        }
    }

    pub fn objects(&self) -> usize {
        self.placement.len()
    }

    /// Objects per OP slot actually used (1 for feedback).
    pub fn reuse_factor(&self) -> f64 {
        if self.ops_needed == 0 {
            0.0
        } else {
            self.objects() as f64 / self.ops_needed as f64
        }
    }

    /// The objects of one pass, as `(op, object)` pairs.
    pub fn pass_objects(&self, pass: u32) -> Vec<(u32, u32)> {
        self.placement
            .iter()
            .enumerate()
            .filter(|(_, p)| p.pass == pass)
            .map(|(o, p)| (p.op, o as u32))
            .collect()
    }
}

/// The objects in the order they are laid out along the chain.
pub fn chain_order(setup: &FrameSetup, order: ChainOrder) -> Vec<u32> {
    let mut ids: Vec<u32> = (0..setup.objects.len() as u32).collect();
    let depth = |o: u32| {
        let s = &setup.objects[o as usize];
        let r = s.pixels;
        s.depth()
            .eval((r.x0 + r.x1) as f32 * 0.5, (r.y0 + r.y1) as f32 * 0.5)
    };
    match order {
        ChainOrder::Geometry => {}
        ChainOrder::FrontToBack => {
            ids.sort_by(|&a, &b| depth(a).total_cmp(&depth(b)).then(a.cmp(&b)))
        }
        ChainOrder::BackToFront => {
            ids.sort_by(|&a, &b| depth(b).total_cmp(&depth(a)).then(a.cmp(&b)))
        }
    }
    ids
}

fn feedback(order: &[u32], n: u32) -> Assignment {
    let objects = order.len() as u32;
    let mut placement = vec![Placement { pass: 0, op: 0 }; order.len()];
    for (rank, &o) in order.iter().enumerate() {
        let rank = rank as u32;
        placement[o as usize] = Placement {
            pass: rank / n,
            op: rank % n,
        };
    }
    Assignment {
        remedy: Remedy::Feedback,
        ops: n,
        passes: objects.div_ceil(n).max(1),
        ops_needed: objects,
        placement,
    }
}

/// The screen rows an object's bounding box covers, clipped to the screen.
pub fn rows(setup: &FrameSetup, object: usize) -> (i32, i32) {
    let r = setup.objects[object].pixels.intersect(&setup.screen());
    (r.y0, r.y1.max(r.y0))
}

fn reuse(setup: &FrameSetup, n: u32) -> Assignment {
    let objects = setup.objects.len();
    let mut order: Vec<usize> = (0..objects).collect();
    order.sort_by_key(|&o| (rows(setup, o).0, o));
    // Min-heap of (first free row, colour).
    let mut free: BinaryHeap<Reverse<(i32, u32)>> = BinaryHeap::new();
    let mut colour_of = vec![0u32; objects];
    let mut colours = 0u32;
    for o in order {
        let (y0, y1) = rows(setup, o);
        let colour = match free.peek() {
            Some(&Reverse((row, c))) if row <= y0 => {
                free.pop();
                c
            }
            _ => {
                colours += 1;
                colours - 1
            }
        };
        colour_of[o] = colour;
        free.push(Reverse((y1, colour)));
    }
    Assignment {
        remedy: Remedy::Reuse,
        ops: n,
        passes: colours.div_ceil(n).max(1),
        ops_needed: colours,
        placement: colour_of
            .iter()
            .map(|&c| Placement {
                pass: c / n,
                op: c % n,
            })
            .collect(),
    }
}
