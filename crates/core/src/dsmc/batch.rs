//! Candidates drawn ahead, a batch at a time: drawn (kinds, particles, acceptance fractions,
//! times) and tested against the velocities before any of them is performed, then performed in
//! order by the loop (`engine.rs`), which re-tests the few that an earlier collision of the
//! batch concerns.

use super::random::draw_index_below;
use super::selection::{Column, Kind};
use super::{difference, squared};
use crate::util::prefetch;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Candidates drawn per batch (at most 64: the batch's bit masks are `u64`).
pub(super) const BATCH: usize = 64;
/// Marks the particle slots of an excess candidate, drawn only when its turn comes.
pub(super) const UNDRAWN: u32 = u32::MAX;

/// A batch of candidates drawn ahead (see `DsmcEngine::events`).
#[derive(Clone, Debug)]
pub(super) struct Batch {
    /// Candidates `next..len` are still to be performed; `drawn`: drawn but not yet tested.
    pub(super) len: usize,
    pub(super) next: usize,
    pub(super) drawn: bool,
    pub(super) kind: [u16; BATCH],
    pub(super) a: [u32; BATCH],
    pub(super) b: [u32; BATCH],
    pub(super) fraction: [f64; BATCH],
    /// `fraction × (C_i + C_j)`: the acceptance threshold of the bulk bound.
    pub(super) threshold: [f64; BATCH],
    /// Event times, by repeated addition of `1/R̂`.
    pub(super) time: [f64; BATCH],
    /// Candidates that may collide, and those among them to re-evaluate from the current
    /// state when their turn comes.
    pub(super) pending: u64,
    pub(super) careful: u64,
    /// Per bucket of particles (index mod [`STAMP_BUCKETS`]), the tag `generation·64 + q` of
    /// the last candidate q of a batch that drew a particle of that bucket: a collision
    /// whose particles' buckets carry no tag of this batch beyond its own position cannot
    /// concern a later candidate, and needs no scan of the batch. Older tags only cause
    /// needless scans, so the table is never cleared.
    pub(super) stamps: Vec<u16>,
    /// `generation·64` of this batch (wrapping: 2¹⁰ generations).
    pub(super) tag_base: u16,
    /// Debug builds: the particles collided since the fill.
    #[cfg(debug_assertions)]
    pub(super) collided: Vec<u32>,
}

/// Buckets of [`Batch::stamps`] (2¹³, 16 KiB a batch: with 128 slots a batch, about 3% of the
/// collisions scan it).
pub(super) const STAMP_BUCKETS: usize = 1 << 13;

impl Batch {
    pub(super) fn new() -> Self {
        Batch {
            len: 0,
            next: 0,
            drawn: false,
            kind: [0; BATCH],
            a: [0; BATCH],
            b: [0; BATCH],
            fraction: [0.0; BATCH],
            threshold: [0.0; BATCH],
            time: [0.0; BATCH],
            pending: 0,
            careful: 0,
            // (A value that is, or later looks like, a tag of some batch only causes a scan.)
            stamps: vec![u16::MAX; STAMP_BUCKETS],
            tag_base: 0,
            #[cfg(debug_assertions)]
            collided: Vec::new(),
        }
    }

    /// Whether a candidate after position `k` of this batch may involve `particle`.
    #[inline(always)]
    pub(super) fn may_be_later(&self, particle: u32, k: usize) -> bool {
        // SAFETY: the bucket is below STAMP_BUCKETS, the table's length.
        let stamp = unsafe { *self.stamps.get_unchecked(particle as usize % STAMP_BUCKETS) };
        // Position of the stamp in this batch (≥ 64 if of another generation), beyond k.
        let position = stamp.wrapping_sub(self.tag_base);
        position < BATCH as u16 && position > k as u16
    }

    /// Voids the candidates not yet performed, and those drawn ahead.
    pub(super) fn discard(&mut self) {
        self.len = 0;
        self.next = 0;
        self.drawn = false;
        self.pending = 0;
        self.careful = 0;
    }

    /// Draws the next `BATCH` candidates after time `now` — kinds, particles, acceptance
    /// fractions, times — and asks for their particles' cache lines. [`Batch::test`] decides
    /// them later, from the velocities current then. (Not inlined: its loop then has the
    /// registers to itself, the generator's state included.)
    #[inline(never)]
    pub(super) fn draw<const D: usize>(
        &mut self,
        kinds: &[Kind],
        columns: &[Column],
        velocities: &[[f64; D]],
        now: f64,
        inverse_rate: f64,
        rng: &mut Xoshiro256PlusPlus,
    ) {
        const TWO_POW_M32: f64 = 1.0 / 4_294_967_296.0;
        let column_count = columns.len() as u64;
        // A new generation of tags (2¹⁰ of them, then they repeat: harmless, see `stamps`).
        self.tag_base = self.tag_base.wrapping_add(BATCH as u16);
        let tag_base = self.tag_base;
        let stamps = &mut self.stamps[..STAMP_BUCKETS];
        let mut t = now;
        for k in 0..BATCH {
            t += inverse_rate;
            self.time[k] = t;
            // The kind (alias table, 32 bits) and the acceptance fraction (32 bits).
            let word = rng.next_u64();
            // (Integer to f64 through i64: one instruction on x86-64, unlike u64.)
            let fraction = ((word & 0xffff_ffff) as i64) as f64 * TWO_POW_M32;
            self.fraction[k] = fraction;
            let column_product = (word >> 32) * column_count;
            // SAFETY: (word >> 32)·count < 2³²·count, so the column is below count.
            let column = unsafe { columns.get_unchecked((column_product >> 32) as usize) };
            let kind = &column.choices[((column_product & 0xffff_ffff) < column.threshold) as usize];
            self.kind[k] = kind.index as u16;
            debug_assert!((kind.index as usize) < kinds.len());
            if kind.excess {
                self.a[k] = UNDRAWN;
                self.b[k] = UNDRAWN;
            } else {
                self.threshold[k] = fraction * kind.cap_sum;
                let word = rng.next_u64();
                let a = kind.start_i as usize + draw_index_below(rng, (word >> 32) as u32, kind.count_i, kind.reject_i);
                let b = kind.start_j as usize + draw_index_below(rng, word as u32, kind.count_j, kind.reject_j);
                prefetch_particle(velocities, a);
                prefetch_particle(velocities, b);
                self.a[k] = a as u32;
                self.b[k] = b as u32;
                let tag = tag_base.wrapping_add(k as u16);
                stamps[a % STAMP_BUCKETS] = tag;
                stamps[b % STAMP_BUCKETS] = tag;
            }
        }
        self.drawn = true;
        self.len = 0;
        self.next = 0;
    }

    /// Tests the drawn candidates against the current velocities with the bulk bound
    /// `C_i + C_j` and makes them the ones to perform. A candidate this rejects is rejected
    /// by its exact bound `M_ab ≥ C_i + C_j` too; one it accepts is checked for tail particles
    /// (whose `M_ab` is larger) at its turn.
    #[inline(never)]
    pub(super) fn test<const D: usize>(&mut self, velocities: &[[f64; D]]) {
        debug_assert!(self.drawn);
        let (mut pending, mut careful) = (0u64, 0u64);
        #[cfg(debug_assertions)]
        self.collided.clear();
        for k in 0..BATCH {
            if self.a[k] == UNDRAWN {
                pending |= 1 << k;
                careful |= 1 << k;
                continue;
            }
            let (a, b) = (self.a[k] as usize, self.b[k] as usize);
            debug_assert!(a < velocities.len() && b < velocities.len());
            // SAFETY: a and b were drawn in `start..start + count` of their species, inside the
            // particle array.
            let (v1, v2) = unsafe { (velocities.get_unchecked(a), velocities.get_unchecked(b)) };
            let threshold = self.threshold[k];
            let accept = threshold * threshold < squared(&difference(v1, v2));
            pending |= (accept as u64) << k;
        }
        self.len = BATCH;
        self.next = 0;
        self.drawn = false;
        self.pending = pending;
        self.careful = careful;
    }

    /// After candidate `k` made particles `a` and `b` collide: the later candidates involving
    /// either must be re-evaluated.
    #[inline(always)]
    pub(super) fn touched(&mut self, k: usize, a: u32, b: u32) {
        if self.may_be_later(a, k) || self.may_be_later(b, k) {
            self.touched_scan(k, a, b);
        }
    }

    #[inline(never)]
    pub(super) fn touched_scan(&mut self, k: usize, a: u32, b: u32) {
        let mut hit = 0u64;
        for q in k + 1..self.len {
            let (x, y) = (self.a[q], self.b[q]);
            hit |= (((x == a) | (x == b) | (y == a) | (y == b)) as u64) << q;
        }
        self.pending |= hit;
        self.careful |= hit;
    }
}


/// Asks for the cache lines of particle `a`'s velocity (both, when it straddles two: in d = 3,
/// one velocity in four does).
#[inline(always)]
pub(super) fn prefetch_particle<const D: usize>(velocities: &[[f64; D]], a: usize) {
    let first = velocities.as_ptr().wrapping_add(a);
    prefetch(first);
    if D == 3 {
        prefetch((first as *const u8).wrapping_add(std::mem::size_of::<[f64; D]>() - 1));
    }
}

impl Batch {
    /// Rebuilds [`Batch::stamps`] from this batch's own candidates, for a batch restored from a
    /// checkpoint (the tags of older batches it had only caused needless scans).
    pub(super) fn restamp(&mut self) {
        self.stamps.fill(u16::MAX);
        for k in 0..BATCH {
            let (a, b) = (self.a[k], self.b[k]);
            if a != UNDRAWN {
                let tag = self.tag_base.wrapping_add(k as u16);
                self.stamps[a as usize % STAMP_BUCKETS] = tag;
                self.stamps[b as usize % STAMP_BUCKETS] = tag;
            }
        }
    }
}
