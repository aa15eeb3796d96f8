//! The event calendar: one key per particle, a bucket calendar after Paul (J. Comput. Phys.
//! 221, 615 (2007)).
//!
//! Time is cut into buckets of a fixed width; a ring of `nb` buckets covers the near future
//! and an overflow list everything later. Only the *current* bucket is ordered: its live
//! entries are sorted when it comes up and popped in turn; a key that moves to a later bucket
//! is simply appended to that bucket's list (O(1), one or two cache lines, instead of a sift
//! through a heap of N entries, which for large N is a cache miss per level). Entries are
//! tagged with the particle's stamp at insertion; every update bumps the stamp, so superseded
//! entries are recognised and skipped when they are reached, in the ring and in the current
//! bucket alike. The overflow list is swept once per turn of the ring.
//!
//! Keys are ordered by `(time, particle)`, a total order, so the sequence of events popped is a
//! function of the keys alone (not of the bucket width or of the order of insertions): a
//! calendar rebuilt from the same keys pops in the same order ([`Calendar::same_keys`]).

use crate::util::{huge_page_filled, huge_page_vec, NONE};

/// An entry of the current bucket: event time, the particle that owns it and its stamp when
/// the entry was made.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
struct Entry {
    time: f64,
    owner: u32,
    stamp: u32,
}

impl Entry {
    /// The current-bucket entry of a live bucket entry whose owner's key is `time`.
    #[inline(always)]
    fn live(pending: Pending, time: f64) -> Self {
        Entry { time, owner: pending.owner, stamp: pending.stamp }
    }
}

/// A particle's key and its stamp (bumped at every update: an entry with an older stamp is
/// superseded).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
struct Record {
    time: f64,
    stamp: u32,
}

/// A bucket entry: particle and its stamp when the entry was made. Superseded entries live at
/// most one turn of the ring (the overflow is swept every turn), far fewer than the 2³²
/// updates of one particle that would let a stamp wrap onto them.
#[derive(Clone, Copy, Debug)]
struct Pending {
    owner: u32,
    stamp: u32,
}

/// Mean keys per bucket width: the width is `WIDTH_EVENTS · (mean key ahead)/N`, and the ring
/// has about N/8 buckets ([`ring_buckets`]), so it spans about twice the mean key ahead (1.4–2.8
/// times, with the rounding to a power of two). Fewer, fuller
/// buckets keep the ring in cache (+30% at N = 10⁵ against one bucket per particle).
const WIDTH_EVENTS: f64 = 16.0;
const PARTICLES_PER_BUCKET: usize = 8;

/// Entries a bucket holds in its slot of the flat ring (four cache lines); more go to its
/// spill list. A bucket holds 16–32 entries (live and superseded) when it comes up; more
/// than 32 in at most 15% of the buckets (dense spheres).
const SLOTS_PER_BUCKET: usize = 32;

/// Buckets of the ring for `n` particles: `n/PARTICLES_PER_BUCKET` rounded to the nearest power
/// of two (at least 64), so the ring's slots take 23–45 bytes per particle (rounded up, as
/// before, they took 32–64: 54 at N = 10⁷, 27 now). The ring's size changes no event order.
fn ring_buckets(n: usize) -> usize {
    let exact = (n / PARTICLES_PER_BUCKET).max(1);
    let up = exact.next_power_of_two();
    let nearest = if up / 2 > 0 && (exact as f64) < (up as f64) / std::f64::consts::SQRT_2 { up / 2 } else { up };
    nearest.max(64)
}

#[derive(Clone, Debug)]
pub(crate) struct Calendar {
    records: Vec<Record>,
    /// The current bucket's entries in key order from `cursor` on (some superseded): the
    /// earliest live one is the earliest event. A sorted run instead of the indexed 4-ary heap
    /// it replaces: a bucket's ~16 entries are sorted once, popping is a step of the cursor,
    /// and superseding an entry costs nothing here (the heap sifted on every removal and kept
    /// every particle's index in it up to date).
    current_entries: Vec<Entry>,
    cursor: usize,
    /// The ring: bucket `b`'s first entries in `slots[b·SLOTS_PER_BUCKET..]`, its count in
    /// `filed[b]`, the entries beyond the slot in `spill[b]`. One flat array on huge pages, so
    /// that filing an entry costs one miss at an address known from the (small, cached)
    /// count, where a vector per bucket cost its header's miss, then its end's, both on small
    /// pages.
    slots: Vec<Pending>,
    filed: Vec<u32>,
    spill: Vec<Vec<Pending>>,
    overflow: Vec<Pending>,
    /// Entries for later buckets not yet filed, with their bucket: filed together when the
    /// calendar next moves on (see [`Calendar::file_staged`]).
    staged: Vec<(u64, Pending)>,
    /// Entries (live or superseded) in the ring.
    in_ring: usize,
    /// Absolute index of the current bucket.
    current: u64,
    /// The overflow is swept when `current` reaches this bucket.
    next_sweep: u64,
    inv_width: f64,
    /// Bumped whenever a bucket becomes the current one (the engine then prefetches the
    /// particles of the buckets after it).
    pub(crate) loads: u64,
}

/// The key order `(time, owner)`, without short-circuit branches.
#[inline(always)]
fn earlier(a: &Entry, b: &Entry) -> bool {
    (a.time < b.time) | ((a.time == b.time) & (a.owner < b.owner))
}

impl Calendar {
    /// Whether both calendars hold the same keys (so pop in the same order).
    pub fn same_keys(&self, other: &Self) -> bool {
        self.records.len() == other.records.len() && self.records.iter().zip(&other.records).all(|(a, b)| a.time == b.time)
    }

    /// A calendar with particle `p`'s event at `times[p]` (times ≥ 0; infinite: no event).
    pub fn new(times: &[f64]) -> Self {
        let n = times.len();
        let buckets = ring_buckets(n);
        let mut records = huge_page_vec(n);
        records.resize(n, Record { time: f64::INFINITY, stamp: 0 });
        let mut calendar = Calendar {
            records,
            current_entries: Vec::new(),
            cursor: 0,
            slots: huge_page_filled(buckets * SLOTS_PER_BUCKET, Pending { owner: NONE, stamp: 0 }),
            filed: huge_page_filled(buckets, 0),
            spill: vec![Vec::new(); buckets],
            overflow: Vec::new(),
            staged: Vec::new(),
            in_ring: 0,
            current: 0,
            next_sweep: 0,
            inv_width: 1.0,
            loads: 0,
        };
        calendar.reset(times);
        calendar
    }

    /// Replaces every key (after a time shift or a renumbering), O(N); the width follows the
    /// current spread of the keys.
    pub fn reset(&mut self, times: &[f64]) {
        debug_assert_eq!(times.len(), self.records.len());
        let (mut first, mut sum, mut count) = (f64::INFINITY, 0.0, 0usize);
        for &t in times {
            if t.is_finite() {
                first = first.min(t);
                sum += t;
                count += 1;
            }
        }
        let ahead = if count > 0 { sum / count as f64 - first } else { 0.0 };
        let width = WIDTH_EVENTS * ahead / count.max(1) as f64;
        self.inv_width = if width > 0.0 && width.is_finite() { 1.0 / width } else { 1.0 };
        self.filed.fill(0);
        for spill in &mut self.spill {
            spill.clear();
        }
        self.overflow.clear();
        self.staged.clear();
        self.current_entries.clear();
        self.cursor = 0;
        self.in_ring = 0;
        self.current = if count > 0 { self.bucket_of(first) } else { 0 };
        self.next_sweep = self.current + self.buckets() as u64;
        for (p, &time) in times.iter().enumerate() {
            self.update(p, time);
        }
        self.loads += 1;
    }

    #[inline(always)]
    fn buckets(&self) -> usize {
        self.filed.len()
    }

    /// Appends an entry to the bucket at ring index `index`.
    #[inline(always)]
    fn file(&mut self, index: usize, pending: Pending) {
        let count = self.filed[index] as usize;
        if count < SLOTS_PER_BUCKET {
            self.slots[index * SLOTS_PER_BUCKET + count] = pending;
        } else {
            self.spill[index].push(pending);
        }
        self.filed[index] += 1;
        self.in_ring += 1;
    }

    /// The `i`-th entry of the bucket at ring index `index` (`i` below its count).
    #[inline(always)]
    fn filed_entry(&self, index: usize, i: usize) -> Pending {
        if i < SLOTS_PER_BUCKET {
            self.slots[index * SLOTS_PER_BUCKET + i]
        } else {
            self.spill[index][i - SLOTS_PER_BUCKET]
        }
    }

    #[inline(always)]
    fn bucket_of(&self, time: f64) -> u64 {
        // Monotone in time (equal times share a bucket); saturates for huge times.
        (time * self.inv_width) as u64
    }

    /// The earliest event: `(time, particle)`; `(∞, 0)` when no particle has one.
    #[inline]
    pub fn top(&mut self) -> (f64, usize) {
        loop {
            while let Some(entry) = self.current_entries.get(self.cursor) {
                if self.is_live(entry) {
                    return (entry.time, entry.owner as usize);
                }
                self.cursor += 1;
            }
            if !self.advance() {
                return (f64::INFINITY, 0);
            }
        }
    }

    #[inline(always)]
    fn is_live(&self, entry: &Entry) -> bool {
        self.records[entry.owner as usize].stamp == entry.stamp
    }

    /// The owner of the next live entry after the top one in the current bucket, other than
    /// `except`, among the next few (for a hint: the likely next event once the top one is
    /// processed, `except` being the top event's partner, whose key is about to change).
    #[inline(always)]
    pub fn runner_up(&self, except: u32) -> Option<usize> {
        let after = self.current_entries.get(self.cursor + 1..)?;
        after.iter().take(4).find(|entry| entry.owner != except && self.is_live(entry)).map(|entry| entry.owner as usize)
    }

    /// The `i`-th particle filed in the bucket `ahead` buckets after the current one (some
    /// entries superseded), `None` past the end; the bucket lists change only when the
    /// calendar moves on (keys are staged until then).
    #[inline(always)]
    pub fn owner_ahead(&self, ahead: u64, i: usize) -> Option<usize> {
        let index = ((self.current + ahead) as usize) & (self.buckets() - 1);
        (i < self.filed[index] as usize).then(|| self.filed_entry(index, i).owner as usize)
    }

    /// Entries filed in the bucket `ahead` buckets after the current one.
    #[inline(always)]
    pub fn filed_ahead(&self, ahead: u64) -> usize {
        self.filed[((self.current + ahead) as usize) & (self.buckets() - 1)] as usize
    }

    /// Asks for the line an update of `p`'s key reads first.
    #[inline(always)]
    pub fn prefetch_record(&self, p: usize) {
        crate::util::prefetch(&self.records[p]);
    }

    /// The key of particle `p`.
    #[inline(always)]
    pub fn time_of(&self, p: usize) -> f64 {
        self.records[p].time
    }

    /// Sets particle `p`'s event time (≥ the current time; infinite: none).
    #[inline]
    pub fn update(&mut self, p: usize, time: f64) {
        let stamp = self.records[p].stamp.wrapping_add(1);
        self.records[p] = Record { time, stamp };
        let bucket = if time.is_finite() { self.bucket_of(time) } else { u64::MAX };
        if bucket <= self.current {
            // Rare (a key within ~16 events): into its place in the sorted run, at or after the
            // cursor since no key is earlier than the current time.
            let entry = Entry { time, owner: p as u32, stamp };
            let tail = &self.current_entries[self.cursor..];
            let at = self.cursor + tail.partition_point(|e| earlier(e, &entry));
            self.current_entries.insert(at, entry);
            return;
        }
        if bucket != u64::MAX {
            // (No event: not filed anywhere until the next update.)
            let index = (bucket as usize) & (self.buckets() - 1);
            crate::util::prefetch(&self.filed[index]);
            self.staged.push((bucket, Pending { owner: p as u32, stamp }));
        }
    }

    /// Files the staged entries into the ring (or the overflow). A key's bucket is random
    /// among ~N/8, so filing it at once costs two dependent misses once the ring outgrows the
    /// caches (the bucket's count, then its end). Staged, the count was asked for when the key was made, and
    /// the ends of all the buckets filed together are asked for at once, so their misses
    /// overlap. Only the current bucket's order matters for the pop sequence and it never
    /// holds staged keys, so the events popped do not change.
    fn file_staged(&mut self) {
        let horizon = self.current + self.buckets() as u64;
        let mask = self.buckets() - 1;
        for &(bucket, _) in &self.staged {
            if bucket < horizon {
                let index = (bucket as usize) & mask;
                let count = (self.filed[index] as usize).min(SLOTS_PER_BUCKET - 1);
                crate::util::prefetch(&self.slots[index * SLOTS_PER_BUCKET + count]);
            }
        }
        let mut staged = std::mem::take(&mut self.staged);
        for &(bucket, pending) in &staged {
            if bucket < horizon {
                self.file((bucket as usize) & mask, pending);
            } else {
                self.overflow.push(pending);
            }
        }
        staged.clear();
        self.staged = staged;
    }

    /// Moves to the next bucket holding entries (or jumps to the earliest overflow bucket);
    /// false when no particle has an event.
    fn advance(&mut self) -> bool {
        self.current_entries.clear();
        self.cursor = 0;
        self.file_staged();
        if self.in_ring == 0 {
            // Only the overflow can hold live entries: jump to its earliest bucket.
            let mut earliest = u64::MAX;
            for pending in &self.overflow {
                let record = &self.records[pending.owner as usize];
                if record.stamp == pending.stamp {
                    earliest = earliest.min(self.bucket_of(record.time));
                }
            }
            if earliest == u64::MAX {
                self.overflow.clear();
                return false;
            }
            self.current = earliest;
            self.sweep();
        } else {
            self.current += 1;
            if self.current >= self.next_sweep {
                self.sweep();
            }
        }
        let index = (self.current as usize) & (self.buckets() - 1);
        let count = self.filed[index] as usize;
        self.in_ring -= count;
        for i in 0..count {
            let pending = self.filed_entry(index, i);
            let record = self.records[pending.owner as usize];
            if record.stamp == pending.stamp {
                self.current_entries.push(Entry::live(pending, record.time));
            }
        }
        self.filed[index] = 0;
        if count > SLOTS_PER_BUCKET {
            self.spill[index].clear();
        }
        self.sort_current();
        self.loads += 1;
        true
    }

    /// Sorts the current bucket's entries by key (insertion sort: ~16 entries, most of them
    /// live, in no particular order).
    fn sort_current(&mut self) {
        let entries = &mut self.current_entries[..];
        for i in 1..entries.len() {
            let entry = entries[i];
            let mut j = i;
            while j > 0 && earlier(&entry, &entries[j - 1]) {
                entries[j] = entries[j - 1];
                j -= 1;
            }
            entries[j] = entry;
        }
    }

    /// Files the overflow entries that now fall within the ring (or into the current bucket).
    fn sweep(&mut self) {
        let horizon = self.current + self.buckets() as u64;
        let mut overflow = std::mem::take(&mut self.overflow);
        overflow.retain(|pending| {
            let p = pending.owner as usize;
            let record = self.records[p];
            if record.stamp != pending.stamp {
                return false;
            }
            let bucket = self.bucket_of(record.time);
            if bucket >= horizon {
                return true;
            }
            if bucket <= self.current {
                self.current_entries.push(Entry::live(*pending, record.time));
            } else {
                let mask = self.buckets() - 1;
                self.file((bucket as usize) & mask, *pending);
            }
            false
        });
        self.overflow = overflow;
        self.next_sweep = horizon;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The ring has a power of two of buckets within a factor √2 of N/8 (at least 64): its
    /// slots never take more than 45 bytes per particle.
    #[test]
    fn ring_buckets_are_the_nearest_power_of_two() {
        for n in [1usize, 100, 511, 1000, 13_500, 100_000, 1_000_000, 1_048_576, 1_500_000, 10_000_000] {
            let buckets = ring_buckets(n);
            assert!(buckets.is_power_of_two() && buckets >= 64, "{n}: {buckets}");
            let exact = n as f64 / PARTICLES_PER_BUCKET as f64;
            if buckets > 64 {
                assert!(buckets as f64 <= exact * std::f64::consts::SQRT_2 && buckets as f64 >= exact / std::f64::consts::SQRT_2, "{n}: {buckets}");
            }
            let bytes = (buckets * SLOTS_PER_BUCKET * std::mem::size_of::<Pending>()) as f64 / n as f64;
            assert!(n < 10_000 || bytes <= 45.3, "{n}: {bytes} bytes per particle");
        }
    }

    /// Pops `steps` events, checking each against a brute-force minimum, under updates that,
    /// like the engine's, never go before the current time: ties (a fraction `ties` of the
    /// updates on a grid of spacing `tie_step`), far keys (overflow), infinite keys, and a
    /// reset in the middle. Returns whether any bucket outgrew its slot.
    fn check_pop_order(seed: u64, ties: f64, tie_step: f64) -> bool {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let n = 1000;
        let steps = 200_000;
        let mut times: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
        let mut calendar = Calendar::new(&times);
        let mut now = 0.0;
        let mut spilled = false;
        for step in 0..steps {
            let (time, owner) = calendar.top();
            let (best_owner, best_time) = times
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.partial_cmp(b.1).unwrap().then(a.0.cmp(&b.0)))
                .map(|(i, t)| (i, *t))
                .unwrap();
            assert_eq!((time, owner), (best_time, if best_time.is_finite() { best_owner } else { 0 }), "step {step}");
            if time.is_finite() {
                now = time;
            }
            // The popped particle and a random other one get new keys at or after now.
            for p in [owner, rng.random_range(0..n)] {
                let u = rng.random::<f64>();
                times[p] = if u < 0.02 {
                    f64::INFINITY
                } else if u < 0.05 {
                    now + 1000.0 * rng.random::<f64>()
                } else if u < 0.05 + ties {
                    now + (rng.random::<f64>() * 8.0).floor() * tie_step
                } else {
                    now + rng.random::<f64>()
                };
                calendar.update(p, times[p]);
                assert_eq!(calendar.time_of(p), times[p]);
            }
            spilled |= calendar.spill.iter().any(|spill| !spill.is_empty());
            if step == steps / 2 {
                calendar.reset(&times);
            }
        }
        // Everything infinite: no event.
        for p in 0..n {
            calendar.update(p, f64::INFINITY);
        }
        assert_eq!(calendar.top().0, f64::INFINITY);
        spilled
    }

    /// The runner-up is the earliest key after the top one (skipping the excluded owner).
    #[test]
    fn runner_up_is_the_next_key() {
        let mut calendar = Calendar::new(&[0.5, 0.1, 0.3, 0.2, f64::INFINITY]);
        assert_eq!(calendar.top(), (0.1, 1));
        assert_eq!(calendar.runner_up(NONE), Some(3));
        assert_eq!(calendar.runner_up(3), Some(2));
        assert_eq!(Calendar::new(&[0.4]).runner_up(NONE), None);
    }

    #[test]
    fn pops_in_key_order_under_random_updates() {
        check_pop_order(7, 0.25, 0.001);
    }

    /// Half the keys on a grid finer than a bucket: buckets far beyond their slots, so the
    /// spill lists are filed, read and emptied.
    #[test]
    fn pops_in_key_order_when_buckets_spill() {
        assert!(check_pop_order(11, 0.5, 1e-6), "no bucket outgrew its slot: the spill path went untested");
    }
}
