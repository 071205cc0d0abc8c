//! The object processor pipeline (§4), pass by pass: the geometry processor pushes pixels in
//! scanline order; each OP's primitive processor emits its entry for the pixel and its
//! comparator merges it into the passing list; [`crate::chain`] times the streams.
//!
//! In: a [`FrameSetup`], an [`Assignment`] of objects to OPs and passes, an [`OppConfig`].
//! Out: an [`OppRun`] — every pixel's list (row-major, exactly the list rule's), the slot at
//! which each pixel's header leaves the OPP, per-pass and per-OP counts.
//!
//! # Hardware mapping
//!
//! | unit | width | latency |
//! |---|---|---|
//! | link OP→OP | 1 word (header or entry) per slot | — |
//! | primitive processor (§4.3) | one pixel per header | hidden: steps its edge distances (§4.4) while the previous pixel passes |
//! | comparator (§4.3) | 1 word per slot | `op_latency` (fill only) |
//! | FIFO (§4.3) | `fifo_depth` words | — |
//! | load bus | one object's registers per `load_cycles` | overlapped (shadow registers) |
//!
//! A pixel's stream is its header followed by its list entries. Only the OPs whose object
//! covers the pixel (`object_processor` returns an entry) do anything for it; the rest pass
//! the stream on. The comparator's decisions are the library's ([`precedes`], [`cuts_list`]):
//! the entry goes in front of the first entry it precedes, unless the entry before that cuts
//! the list (then it is discarded), and if it cuts the list itself the tail is discarded.
//!
//! # More objects than OPs (§4.2)
//!
//! Each pass streams the whole frame through the chain: the first pass carries bare headers,
//! later passes (feedback) the lists the previous pass left in a list memory that delivers one
//! word per slot. The OPs' registers for a pass are written over the load bus into shadow
//! registers during the previous pass (the first pass's during the previous frame's last);
//! if that takes longer than the pass it overlaps, the difference is a load stall. With reuse,
//! an OP's next object is written into its shadow register once its current object has become
//! active, and must be there before the next object's first scanline; if the bus is late, the
//! input idles (bubbles at the input).

use proof::geometry::FrameSetup;
use proof::opp::comparator::{behind_everywhere, cuts_list, depth_reach, precedes};
use proof::opp::{distances_at, object_processor, step_right, Entry, ObjectId};

use crate::assign::{rows, Assignment};
use crate::chain::Chain;
use crate::config::OppConfig;
use crate::stats::count;

/// What one OP did over the frame (summed over passes).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct OpCounts {
    /// Slots its output carried a word.
    pub busy: u64,
    /// Slots its output was blocked by a full FIFO downstream.
    pub stalled: u64,
    /// Slots it had nothing to send: fill, bubbles, drain.
    pub idle: u64,
    /// Entries its primitive processor emitted (pixels its object covers).
    pub produced: u64,
    /// Entries its comparator put into a list.
    pub inserted: u64,
    /// Own entries discarded behind an opaque `Full` entry.
    pub discarded: u64,
    /// Entries of passing lists it discarded (list tails behind its own cutting entry).
    pub dropped: u64,
    pub jams: u64,
    pub holes: u64,
}

/// One pass over the frame.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PassCounts {
    pub objects: u64,
    /// Slots from the pass's first word entering to its last leaving.
    pub cycles: u64,
    /// Slots the pass waited before starting because its objects were not loaded yet.
    pub load_stall: u64,
    /// Slots the load bus needed for the objects loaded before the pass.
    pub load_cycles: u64,
    pub words_in: u64,
    pub words_out: u64,
    pub entries_in: u64,
    pub entries_out: u64,
    pub bubbles_out: u64,
    pub bubbles_filled: u64,
    pub input_stalls: u64,
    /// Idle slots at the input while the load bus was late (reuse).
    pub input_gaps: u64,
    pub max_backlog: u64,
    /// The per-OP cycle balance of [`Chain::check`].
    pub balanced: bool,
}

/// The OPP's result for a frame.
pub struct OppRun {
    pub assignment: Assignment,
    /// Per pixel (`j·W + i`), the list that leaves the OPP.
    pub lists: Vec<Vec<Entry>>,
    /// Per pixel, the slot (from the frame's start) its header leaves the OPP.
    pub exit_slot: Vec<u64>,
    pub passes: Vec<PassCounts>,
    /// Indexed by chain position.
    pub ops: Vec<OpCounts>,
    /// `fifo_occupancy[v]`: samples (one per OP per pixel per pass) of a FIFO holding `v`.
    pub fifo_occupancy: Vec<u64>,
    /// `stations[n]`: pixel passes in which `n` OPs emitted an entry.
    pub stations: Vec<u64>,
    pub list_lengths: Vec<u64>,
    /// Slots for the whole frame: every pass and every load stall.
    pub cycles: u64,
}

impl OppRun {
    pub fn entries_out(&self) -> u64 {
        self.lists.iter().map(|l| l.len() as u64).sum()
    }

    /// Sum of one per-OP counter.
    pub fn total(&self, f: impl Fn(&OpCounts) -> u64) -> u64 {
        self.ops.iter().map(f).sum()
    }
}

/// The comparator's effect on one list.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Behind an opaque `Full` entry: dropped, the list unchanged.
    Discarded,
    /// Put into the list; `dropped` entries behind it were cut off.
    Inserted { dropped: usize },
}

/// One comparator merging its own entry into a passing list that obeys the list rule.
pub fn comparator(list: &mut Vec<Entry>, own: Entry, opaque: impl Fn(ObjectId) -> bool) -> Outcome {
    let at = list.partition_point(|e| precedes(e, &own));
    if at > 0 && cuts_list(&list[at - 1], opaque(list[at - 1].object)) {
        return Outcome::Discarded;
    }
    let cuts = cuts_list(&own, opaque(own.object));
    list.insert(at, own);
    let dropped = if cuts { list.len() - at - 1 } else { 0 };
    list.truncate(list.len() - dropped);
    Outcome::Inserted { dropped }
}

/// The comparator under intersection anti-aliasing (the library's
/// [`proof::opp::comparator::build_list_subpixel`] rule): an entry is discarded only if it
/// lies behind an opaque `Full` entry of the list at every subpixel, and an opaque `Full`
/// entry drops the entries behind it at every subpixel (not a suffix: an entry later in
/// depth order may still cross it).
pub fn comparator_subpixel(setup: &FrameSetup, list: &mut Vec<Entry>, own: Entry) -> Outcome {
    let reach = |e: &Entry| depth_reach(&setup.objects[e.object.0 as usize]);
    let opaque_full = |e: &Entry| cuts_list(e, setup.luts.is_opaque(e.object));
    let own_reach = reach(&own);
    if list
        .iter()
        .any(|e| opaque_full(e) && behind_everywhere(own.depth, own_reach, e.depth + reach(e)))
    {
        return Outcome::Discarded;
    }
    let at = list.partition_point(|e| precedes(e, &own));
    list.insert(at, own);
    let before = list.len();
    if opaque_full(&own) {
        let far = own.depth + own_reach;
        list.retain(|e| !behind_everywhere(e.depth, reach(e), far));
    }
    Outcome::Inserted {
        dropped: before - list.len(),
    }
}

/// Runs the OPP over the frame. `progress(rows)` is called as scanlines are done.
pub fn run(
    setup: &FrameSetup,
    assignment: Assignment,
    cfg: &OppConfig,
    progress: &mut dyn FnMut(u64),
) -> OppRun {
    let pixels = setup.width as usize * setup.height as usize;
    let n = assignment.ops;
    let mut run = OppRun {
        lists: vec![Vec::new(); pixels],
        exit_slot: vec![0; pixels],
        passes: Vec::new(),
        ops: vec![OpCounts::default(); n as usize],
        fifo_occupancy: Vec::new(),
        stations: Vec::new(),
        list_lengths: Vec::new(),
        cycles: 0,
        assignment,
    };
    let mut pass_exit = vec![0u64; pixels];
    for pass in 0..run.assignment.passes {
        let mut chain = Chain::new(n, cfg.fifo_depth, cfg.op_latency);
        let mut counts = Pass::new(n);
        let objects = run.assignment.pass_objects(pass);
        let load_cycles = preloaded(&objects) * cfg.load_cycles as u64;
        counts.entries_in = run.lists.iter().map(|l| l.len() as u64).sum();
        stream_pass(
            setup,
            &objects,
            cfg,
            &mut chain,
            &mut counts,
            &mut run,
            &mut pass_exit,
            progress,
        );
        let pass_counts = counts.finish(&chain, &mut run, objects.len(), load_cycles);
        run.passes.push(pass_counts);
        run.exit_slot.copy_from_slice(&pass_exit);
    }
    schedule_passes(&mut run);
    for l in &run.lists {
        count(&mut run.list_lengths, l.len(), 1);
    }
    run
}

/// Objects written before a pass starts: all of them for feedback, each OP's first for reuse.
fn preloaded(objects: &[(u32, u32)]) -> u64 {
    let mut ops: Vec<u32> = objects.iter().map(|&(op, _)| op).collect();
    ops.sort_unstable();
    ops.dedup();
    ops.len() as u64
}

/// Load stalls between passes (each pass's loads overlap the previous pass; the first
/// pass's the previous frame's last), the frame's cycles, and the last pass's exit slots
/// moved to frame time.
fn schedule_passes(run: &mut OppRun) {
    let count = run.passes.len();
    let mut start = 0u64;
    for q in 0..count {
        let before = run.passes[(q + count - 1) % count].cycles;
        let stall = run.passes[q].load_cycles.saturating_sub(before);
        run.passes[q].load_stall = stall;
        start += stall;
        if q + 1 < count {
            start += run.passes[q].cycles;
        }
    }
    let last = run.passes.last().map_or(0, |p| p.cycles);
    run.cycles = start + last;
    for s in &mut run.exit_slot {
        *s += start;
    }
}

/// Per-pass scratch: per-OP counts of the comparator's outcomes.
struct Pass {
    produced: Vec<u64>,
    inserted: Vec<u64>,
    discarded: Vec<u64>,
    dropped: Vec<u64>,
    entries_in: u64,
    /// Reuse: per object, the row at which its predecessor on the same OP became active.
    rows_started: Vec<u64>,
}

impl Pass {
    fn new(n: u32) -> Pass {
        Pass {
            produced: vec![0; n as usize],
            inserted: vec![0; n as usize],
            discarded: vec![0; n as usize],
            dropped: vec![0; n as usize],
            entries_in: 0,
            rows_started: Vec::new(),
        }
    }

    fn finish(
        self,
        chain: &Chain,
        run: &mut OppRun,
        objects: usize,
        load_cycles: u64,
    ) -> PassCounts {
        let drain = chain.drain();
        for (k, (busy, stalled, bubbles)) in chain.per_op().into_iter().enumerate() {
            let op = &mut run.ops[k];
            let fill = (k as u64 + 1) * chain.latency();
            op.busy += busy;
            op.stalled += stalled;
            op.idle += fill + bubbles + drain[k];
            op.produced += self.produced[k];
            op.inserted += self.inserted[k];
            op.discarded += self.discarded[k];
            op.dropped += self.dropped[k];
            op.jams += chain.jams[k];
            op.holes += chain.holes[k];
        }
        if run.fifo_occupancy.len() < chain.fifo_occupancy.len() {
            run.fifo_occupancy.resize(chain.fifo_occupancy.len(), 0);
        }
        for (a, b) in run.fifo_occupancy.iter_mut().zip(&chain.fifo_occupancy) {
            *a += b;
        }
        PassCounts {
            objects: objects as u64,
            cycles: chain.cycles(),
            load_stall: 0,
            load_cycles,
            words_in: chain.words_in,
            words_out: chain.words_out,
            entries_in: self.entries_in,
            entries_out: run.lists.iter().map(|l| l.len() as u64).sum(),
            bubbles_out: chain.bubbles_out + chain.trailing_bubbles(),
            bubbles_filled: chain.bubbles_filled,
            input_stalls: chain.input_stalls,
            input_gaps: chain.input_gaps,
            max_backlog: chain.max_backlog,
            balanced: chain.check().is_ok(),
        }
    }
}

/// The load bus under reuse: per object of the pass, its predecessor on the same OP.
struct LoadBus {
    cycles_per_object: u64,
    free_at: u64,
    /// Per object of the pass (by index into the pass's list): predecessor's index.
    predecessor: Vec<Option<usize>>,
    /// Objects of the pass by first row, with their indexes.
    by_row: Vec<(i32, usize)>,
    next: usize,
}

impl LoadBus {
    fn new(setup: &FrameSetup, objects: &[(u32, u32)], cycles_per_object: u32) -> LoadBus {
        let mut by_op: Vec<(u32, i32, usize)> = objects
            .iter()
            .enumerate()
            .map(|(x, &(op, o))| (op, rows(setup, o as usize).0, x))
            .collect();
        by_op.sort_unstable();
        let mut predecessor = vec![None; objects.len()];
        for w in by_op.windows(2) {
            if w[0].0 == w[1].0 {
                predecessor[w[1].2] = Some(w[0].2);
            }
        }
        let mut by_row: Vec<(i32, usize)> = by_op.iter().map(|&(_, y0, x)| (y0, x)).collect();
        by_row.sort_unstable();
        LoadBus {
            cycles_per_object: cycles_per_object as u64,
            free_at: 0,
            predecessor,
            by_row,
            next: 0,
        }
    }

    /// When the objects first needed at row `j` are all loaded; `started[x]` is the slot
    /// object `x` became active (its first row began).
    fn ready_for_row(&mut self, j: i32, started: &[u64]) -> u64 {
        let mut ready = 0;
        while self.next < self.by_row.len() && self.by_row[self.next].0 <= j {
            let x = self.by_row[self.next].1;
            if let Some(p) = self.predecessor[x] {
                let start = self.free_at.max(started[p]);
                self.free_at = start + self.cycles_per_object;
                ready = ready.max(self.free_at);
            }
            self.next += 1;
        }
        ready
    }
}

/// Streams every pixel of the frame through the chain once.
#[allow(clippy::too_many_arguments)]
fn stream_pass(
    setup: &FrameSetup,
    objects: &[(u32, u32)],
    cfg: &OppConfig,
    chain: &mut Chain,
    counts: &mut Pass,
    run: &mut OppRun,
    exit: &mut [u64],
    progress: &mut dyn FnMut(u64),
) {
    let (w, h) = (setup.width as i32, setup.height as i32);
    let mut order: Vec<usize> = (0..objects.len()).collect();
    order.sort_by_key(|&x| rows(setup, objects[x].1 as usize).0);
    let mut bus = LoadBus::new(setup, objects, cfg.load_cycles);
    counts.rows_started = vec![0; objects.len()];
    let mut active: Vec<usize> = Vec::new();
    let mut next = 0;
    let mut buckets: Vec<Vec<(u32, Entry)>> = vec![Vec::new(); w as usize];
    for j in 0..h {
        // The objects whose rows include j, in chain order.
        active.retain(|&x| rows(setup, objects[x].1 as usize).1 > j);
        while next < order.len() && rows(setup, objects[order[next]].1 as usize).0 <= j {
            active.push(order[next]);
            next += 1;
        }
        active.sort_unstable_by_key(|&x| objects[x]);
        // The load bus must have written the row's new objects.
        let ready = bus.ready_for_row(j, &counts.rows_started);
        let clock = chain.input_clock();
        if ready > clock {
            chain.input_gap(ready - clock);
        }
        let row_start = chain.input_clock();
        for &x in &active {
            if rows(setup, objects[x].1 as usize).0 == j {
                counts.rows_started[x] = row_start;
            }
        }
        primitive_processors(setup, objects, &active, j, &mut buckets);
        for i in 0..w {
            let p = (j * w + i) as usize;
            exit[p] = pixel(setup, chain, counts, run, p, &mut buckets[i as usize]);
        }
        progress(1);
    }
}

/// Every active OP's entries for row `j`, into per-pixel buckets in chain order.
fn primitive_processors(
    setup: &FrameSetup,
    objects: &[(u32, u32)],
    active: &[usize],
    j: i32,
    buckets: &mut [Vec<(u32, Entry)>],
) {
    let w = setup.width as i32;
    for &x in active {
        let (op, o) = objects[x];
        let object = &setup.objects[o as usize];
        let (x0, x1) = (object.pixels.x0.max(0), object.pixels.x1.min(w));
        if x0 >= x1 {
            continue;
        }
        let mut d = distances_at(object, x0, j);
        for i in x0..x1 {
            if let Some(e) = object_processor(setup, ObjectId(o), i, j, &d) {
                buckets[i as usize].push((op, e));
            }
            step_right(object, &mut d);
        }
    }
}

/// One pixel through the chain: its stations' comparators and the timing of its stream.
fn pixel(
    setup: &FrameSetup,
    chain: &mut Chain,
    counts: &mut Pass,
    run: &mut OppRun,
    p: usize,
    stations: &mut Vec<(u32, Entry)>,
) -> u64 {
    let list = &mut run.lists[p];
    chain.enter(1 + list.len() as u64);
    count(&mut run.stations, stations.len(), 1);
    let mut gap = 0;
    let mut at = 0;
    for (op, entry) in stations.drain(..) {
        let k = op as usize;
        chain.travel(&mut gap, at, op);
        counts.produced[k] += 1;
        let outcome = if setup.intersection_aa {
            comparator_subpixel(setup, list, entry)
        } else {
            comparator(list, entry, |o| setup.luts.is_opaque(o))
        };
        match outcome {
            Outcome::Discarded => counts.discarded[k] += 1,
            Outcome::Inserted { dropped } => {
                counts.inserted[k] += 1;
                counts.dropped[k] += dropped as u64;
                match dropped {
                    0 => chain.jam(op),
                    // The own entry takes the first discarded entry's slot.
                    1 => {}
                    d => chain.hole(op, d as u64 - 1, &mut gap),
                }
            }
        }
        chain.travel(&mut gap, op, op + 1);
        at = op + 1;
    }
    chain.travel(&mut gap, at, chain.ops());
    chain.leave(1 + list.len() as u64, gap)
}
