//! The timing state of one pass of the object processor chain (§4.3): where words are
//! buffered, where the stream has holes, who stalls — the *when* of the OPP; the *what*
//! (which entries, in which order) is the comparator's, in [`crate::opp`].
//!
//! # Hardware mapping
//!
//! A chain of `N` OPs. Each link between neighbours carries one word per time slot (a pixel
//! header or a list entry, 1 word wide). Each OP has a comparator register (latency
//! `op_latency` slots) and in front of it a FIFO of `D` words (`fifo_depth`).
//!
//! # The model: dense streams, holes and backlog
//!
//! With its input saturated (the geometry processor or the list memory offers a word every
//! slot), every link would carry a word every slot if no OP changed the length of a list.
//! Two things do:
//!
//! * a **jam** (the OP inserts its own entry, §4.3): the OP emits one word more than it reads,
//!   so for one slot it cannot take its input. That word of *backlog* is stored in its own
//!   FIFO if there is room; otherwise the upstream neighbour's output is blocked for that
//!   slot (a *stall*), and the backlog lands in the nearest FIFO upstream that has room —
//!   every full OP in between stalls one slot. With no room anywhere the geometry processor
//!   (or the list memory) waits one slot: an *input stall*.
//! * a **hole** (an opaque `Full` entry cuts the list, §4.3): the discarded tail frees slots
//!   on the outgoing link. A hole is first filled from the OP's own FIFO (the FIFO "supplies
//!   data quickly"); what it cannot fill travels downstream as *bubbles* at link speed behind
//!   the pixel, and each OP it passes fills it from its backlog, until it reaches the output
//!   as idle slots. Bubbles never move upstream, so backlog stored upstream of a hole cannot
//!   fill it, and backlog pushed out of the chain (input stalls) fills nothing.
//!
//! The own entry that cuts a list takes the slot of the first discarded entry: inserting a
//! cutting entry in front of `h ≥ 1` entries is no jam and `h − 1` holes.
//!
//! A pass then takes `T = N·op_latency + W_out + B_out` slots: the fill latency, the words
//! that leave the chain, and the bubbles that reach its output (including those behind the
//! last pixel, where its discarded tail would have been).
//!
//! # Approximation
//!
//! Events are applied pixel by pixel in stream order: all of a pixel's jams, holes and the
//! travel of its trailing bubbles along the whole chain happen before the next pixel enters.
//! This is exact for the order of events *at each OP* (a pixel's bubbles follow its words, and
//! everything at an OP happens in stream order) but ignores when, in absolute time, a
//! backlog word spilled upstream arrives relative to bubbles already in flight between the
//! spilling OP and its target; a bubble that would have met the spilled word upstream meets
//! the full FIFO of the spilling OP instead, so the counts of filled holes agree and only the
//! OP that fills it differs. Back-pressure reaches its target in the same slot (no
//! per-OP propagation delay of the ready signal). The words of one pixel travel back to back;
//! gaps only open between pixels. An OP that the current pixel does not touch and that holds
//! no backlog is a pure delay of `op_latency` and costs nothing to simulate; OPs with backlog
//! are found in an ordered set, and the nearest FIFO with room by another, so one event
//! costs `O(log N)`.
//!
//! # Accounting
//!
//! Per OP `k` over a pass, with `λ = op_latency`: `T = (k+1)·λ` (fill) `+ W_k` (busy: words
//! out) `+ S_k` (stalled: output blocked) `+ B_k` (bubbles passing its output) `+ drain_k`,
//! where `drain_k = (N−1−k)·λ + Σ_{j>k} backlog_j` at the end of the pass. [`Chain::check`]
//! verifies this for every OP.

use std::collections::BTreeSet;

/// One pass's chain state.
pub struct Chain {
    n: u32,
    depth: u32,
    latency: u64,
    /// Words of backlog in each OP's FIFO (≤ depth).
    backlog: Vec<u32>,
    /// OPs with backlog > 0.
    backlogged: BTreeSet<u32>,
    /// OPs with backlog < depth.
    room: BTreeSet<u32>,
    /// `occupancy[v]`: OPs whose FIFO holds `v` words.
    occupancy: Vec<u64>,
    /// Difference arrays over OP index: slots each OP's output was blocked, bubbles that
    /// passed each OP's output.
    stall_diff: Vec<i64>,
    bubble_diff: Vec<i64>,
    /// Per OP: jams, holes.
    pub jams: Vec<u64>,
    pub holes: Vec<u64>,
    /// Slots the input waited because no FIFO had room.
    pub input_stalls: u64,
    /// Idle slots inserted at the input (the load bus was late).
    pub input_gaps: u64,
    pub words_in: u64,
    pub words_out: u64,
    /// Bubbles that reached the output ahead of a word.
    pub bubbles_out: u64,
    /// Bubbles behind the last word to leave so far.
    pending: u64,
    /// Bubbles filled from backlog (holes that cost nothing).
    pub bubbles_filled: u64,
    /// `fifo_occupancy[v]`: samples (one per OP per pixel) of a FIFO holding `v` words.
    pub fifo_occupancy: Vec<u64>,
    /// Largest backlog the chain held at once.
    pub max_backlog: u64,
    backlog_total: u64,
}

impl Chain {
    pub fn new(n: u32, depth: u32, latency: u32) -> Chain {
        let mut occupancy = vec![0; depth as usize + 1];
        occupancy[0] = n as u64;
        Chain {
            n,
            depth,
            latency: latency as u64,
            backlog: vec![0; n as usize],
            backlogged: BTreeSet::new(),
            room: if depth > 0 {
                (0..n).collect()
            } else {
                BTreeSet::new()
            },
            occupancy,
            stall_diff: vec![0; n as usize + 1],
            bubble_diff: vec![0; n as usize + 1],
            jams: vec![0; n as usize],
            holes: vec![0; n as usize],
            input_stalls: 0,
            input_gaps: 0,
            words_in: 0,
            words_out: 0,
            bubbles_out: 0,
            pending: 0,
            bubbles_filled: 0,
            fifo_occupancy: vec![0; depth as usize + 1],
            max_backlog: 0,
            backlog_total: 0,
        }
    }

    pub fn ops(&self) -> u32 {
        self.n
    }

    pub fn latency(&self) -> u64 {
        self.latency
    }

    /// The fill latency: slots from the first word entering to it leaving the chain.
    pub fn fill(&self) -> u64 {
        self.n as u64 * self.latency
    }

    /// Slots the pass has taken so far: up to the end of the last pixel's stream, including
    /// the slots its discarded tail occupied (the bubbles behind it).
    pub fn cycles(&self) -> u64 {
        self.fill() + self.words_out + self.bubbles_out + self.pending
    }

    /// The slot at which the input hands the next word to OP 0.
    pub fn input_clock(&self) -> u64 {
        self.words_in + self.input_stalls + self.input_gaps
    }

    fn set_backlog(&mut self, k: u32, value: u32) {
        let old = self.backlog[k as usize];
        self.occupancy[old as usize] -= 1;
        self.occupancy[value as usize] += 1;
        self.backlog[k as usize] = value;
        if old == 0 && value > 0 {
            self.backlogged.insert(k);
        } else if old > 0 && value == 0 {
            self.backlogged.remove(&k);
        }
        if old < self.depth && value == self.depth {
            self.room.remove(&k);
        } else if old == self.depth && value < self.depth {
            self.room.insert(k);
        }
        self.backlog_total = self.backlog_total + value as u64 - old as u64;
        self.max_backlog = self.max_backlog.max(self.backlog_total);
    }

    /// OP `k` emits one word more than it reads.
    pub fn jam(&mut self, k: u32) {
        self.jams[k as usize] += 1;
        let target = self.room.range(..=k).next_back().copied();
        let first_stalled = match target {
            Some(t) => {
                self.set_backlog(t, self.backlog[t as usize] + 1);
                t
            }
            None => {
                self.input_stalls += 1;
                0
            }
        };
        // OPs first_stalled..k had their outputs blocked for one slot.
        self.stall_diff[first_stalled as usize] += 1;
        self.stall_diff[k as usize] -= 1;
    }

    fn pass_bubbles(&mut self, from: u32, to: u32, g: u64) {
        if g > 0 && from < to {
            self.bubble_diff[from as usize] += g as i64;
            self.bubble_diff[to as usize] -= g as i64;
        }
    }

    /// A gap of `g` bubbles travels past the outputs of OPs `from..to`, filled from their
    /// backlog on the way.
    pub fn travel(&mut self, g: &mut u64, from: u32, to: u32) {
        let mut at = from;
        while *g > 0 && at < to {
            let Some(k) = self.backlogged.range(at..to).next().copied() else {
                self.pass_bubbles(at, to, *g);
                return;
            };
            self.pass_bubbles(at, k, *g);
            let b = self.backlog[k as usize];
            let take = (*g).min(b as u64) as u32;
            self.set_backlog(k, b - take);
            self.bubbles_filled += take as u64;
            *g -= take as u64;
            self.pass_bubbles(k, k + 1, *g);
            at = k + 1;
        }
    }

    /// OP `k` discards `h` words of the list passing it.
    pub fn hole(&mut self, k: u32, h: u64, g: &mut u64) {
        self.holes[k as usize] += h;
        *g += h;
    }

    /// The input idles `g` slots before the next word (a late load).
    pub fn input_gap(&mut self, g: u64) {
        self.input_gaps += g;
        let mut g = g;
        self.travel(&mut g, 0, self.n);
        self.pending += g;
    }

    /// A pixel of `words_in` words enters; returns the slot at which its header will leave
    /// the chain, once the caller has applied its events and called [`Chain::leave`].
    pub fn enter(&mut self, words_in: u64) {
        self.words_in += words_in;
        for (v, c) in self.occupancy.iter().enumerate() {
            self.fifo_occupancy[v] += c;
        }
    }

    /// The pixel leaves the chain with `words_out` words, trailed by `g` bubbles; returns
    /// the slot its header leaves the last OP.
    pub fn leave(&mut self, words_out: u64, g: u64) -> u64 {
        self.bubbles_out += self.pending;
        self.pending = 0;
        let slot = self.cycles();
        self.words_out += words_out;
        self.pending = g;
        slot
    }

    /// Bubbles behind the last pixel that has left (counted in [`Chain::cycles`]).
    pub fn trailing_bubbles(&self) -> u64 {
        self.pending
    }

    /// Per OP: (busy, stalled, bubbles) over the pass, given the words the pass carried in.
    pub fn per_op(&self) -> Vec<(u64, u64, u64)> {
        let mut out = Vec::with_capacity(self.n as usize);
        let (mut words, mut stall, mut bubbles) = (self.words_in as i64, 0i64, 0i64);
        for k in 0..self.n as usize {
            words += self.jams[k] as i64 - self.holes[k] as i64;
            stall += self.stall_diff[k];
            bubbles += self.bubble_diff[k];
            out.push((words as u64, stall as u64, bubbles as u64));
        }
        out
    }

    /// Slots after OP `k`'s last word until the pass ends: the downstream latency and the
    /// backlog still ahead of that word.
    pub fn drain(&self) -> Vec<u64> {
        let mut out = vec![0; self.n as usize];
        let mut ahead = 0u64;
        for k in (0..self.n as usize).rev() {
            out[k] = (self.n as u64 - 1 - k as u64) * self.latency + ahead;
            ahead += self.backlog[k] as u64;
        }
        out
    }

    /// Checks the per-OP cycle balance `T = fill + busy + stalled + bubbles + drain` for
    /// every OP; `Err` names the first OP that does not balance.
    pub fn check(&self) -> Result<(), String> {
        let t = self.cycles();
        let drain = self.drain();
        for (k, (busy, stalled, bubbles)) in self.per_op().into_iter().enumerate() {
            let fill = (k as u64 + 1) * self.latency;
            let sum = fill + busy + stalled + bubbles + drain[k];
            if sum != t {
                return Err(format!(
                    "OP {k}: fill {fill} + busy {busy} + stalled {stalled} + bubbles {bubbles} \
                     + drain {} = {sum} != {t} cycles",
                    drain[k]
                ));
            }
        }
        Ok(())
    }

    /// Backlog words still in the FIFOs.
    pub fn backlog_left(&self) -> u64 {
        self.backlog_total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pixel with the given events `(op, jam, holes)` through the chain, the way
    /// `opp` drives it.
    fn pixel(c: &mut Chain, words_in: u64, events: &[(u32, bool, u64)]) -> u64 {
        c.enter(words_in);
        let mut g = 0;
        let mut at = 0;
        let mut words = words_in;
        for &(k, jam, holes) in events {
            c.travel(&mut g, at, k);
            if jam {
                c.jam(k);
                words += 1;
            }
            if holes > 0 {
                c.hole(k, holes, &mut g);
                words -= holes;
            }
            c.travel(&mut g, k, k + 1);
            at = k + 1;
        }
        c.travel(&mut g, at, c.ops());
        c.leave(words, g)
    }

    #[test]
    fn an_empty_chain_is_its_fill_latency_plus_one_slot_per_pixel() {
        let mut c = Chain::new(5, 1, 2);
        for p in 0..10 {
            assert_eq!(pixel(&mut c, 1, &[]), 10 + p);
        }
        assert_eq!(c.cycles(), 10 + 10);
        c.check().unwrap();
    }

    #[test]
    fn without_fifos_every_jam_stalls_the_input_and_holes_are_not_filled() {
        let mut c = Chain::new(4, 0, 1);
        pixel(&mut c, 1, &[(2, true, 0)]);
        // A pixel that arrives with one entry, which OP 3 cuts: a hole nothing fills.
        pixel(&mut c, 2, &[(3, true, 0)]);
        pixel(&mut c, 3, &[(1, false, 2)]);
        pixel(&mut c, 1, &[]);
        assert_eq!(c.input_stalls, 2);
        assert_eq!(c.bubbles_filled, 0);
        assert_eq!(c.bubbles_out, 2);
        c.check().unwrap();
    }

    #[test]
    fn a_fifo_fills_a_later_hole_downstream_but_not_one_upstream() {
        // Jam at OP 1 stores a word there; a hole at OP 0 (upstream) reaches it and is filled.
        let mut c = Chain::new(3, 1, 1);
        pixel(&mut c, 1, &[(1, true, 0)]);
        pixel(&mut c, 3, &[(0, false, 1)]);
        assert_eq!(c.bubbles_filled, 1);
        assert_eq!(c.bubbles_out, 0);
        // A jam at OP 0, then a hole at OP 2: the bubble cannot reach the backlog at OP 0.
        pixel(&mut c, 1, &[(0, true, 0)]);
        pixel(&mut c, 3, &[(2, false, 1)]);
        pixel(&mut c, 1, &[]);
        assert_eq!(c.bubbles_filled, 1);
        assert_eq!(c.bubbles_out, 1);
        c.check().unwrap();
    }

    #[test]
    fn backlog_spills_to_the_nearest_fifo_upstream_with_room() {
        let mut c = Chain::new(4, 1, 1);
        pixel(&mut c, 1, &[(3, true, 0)]);
        pixel(&mut c, 1, &[(3, true, 0)]);
        assert_eq!(c.backlog[3], 1);
        assert_eq!(c.backlog[2], 1);
        assert_eq!(c.input_stalls, 0);
        let per_op = c.per_op();
        assert_eq!(per_op[2].1, 1, "OP 2 stalled once: {per_op:?}");
        pixel(&mut c, 1, &[]);
        c.check().unwrap();
    }
}
