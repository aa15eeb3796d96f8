//! The event calendar: an indexed 4-ary min-heap holding exactly one entry per particle.
//!
//! Each particle owns one slot whose key is the time of its earliest predicted event. Keys are
//! ordered by `(time, particle)`, a total order, so the sequence of events popped is a function
//! of the keys alone: a calendar rebuilt from saved keys pops in the same order as the original.
//! `top` is O(1), `update` O(log₄ N); four children share one 64-byte cache line.

/// One heap entry: event time and the particle that owns it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct Entry {
    pub time: f64,
    pub owner: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Calendar {
    /// The heap, `heap[0]` is the earliest event.
    pub heap: Vec<Entry>,
    /// `slot[p]`: index in `heap` of particle `p`'s entry.
    pub slot: Vec<u32>,
}

#[inline(always)]
fn earlier(a: &Entry, b: &Entry) -> bool {
    a.time < b.time || (a.time == b.time && a.owner < b.owner)
}

impl Calendar {
    /// A calendar with particle `p`'s event at `times[p]`.
    pub fn new(times: &[f64]) -> Self {
        let heap = times.iter().enumerate().map(|(p, &time)| Entry { time, owner: p as u32 }).collect();
        let mut calendar = Calendar { heap, slot: vec![0; times.len()] };
        calendar.rebuild();
        calendar
    }

    /// Restores the heap property from scratch (after keys were shifted together), O(N).
    pub fn rebuild(&mut self) {
        let n = self.heap.len();
        if n > 1 {
            for node in (0..=(n - 2) / 4).rev() {
                self.sift_down(node);
            }
        }
        for (index, entry) in self.heap.iter().enumerate() {
            self.slot[entry.owner as usize] = index as u32;
        }
    }

    /// The earliest event: `(time, particle)`.
    #[inline(always)]
    pub fn top(&self) -> (f64, usize) {
        let entry = self.heap[0];
        (entry.time, entry.owner as usize)
    }

    /// The key of particle `p`.
    #[inline(always)]
    pub fn time_of(&self, p: usize) -> f64 {
        self.heap[self.slot[p] as usize].time
    }

    /// Sets particle `p`'s event time.
    #[inline]
    pub fn update(&mut self, p: usize, time: f64) {
        let index = self.slot[p] as usize;
        let old = self.heap[index].time;
        self.heap[index].time = time;
        if time < old {
            self.sift_up(index);
        } else {
            self.sift_down(index);
        }
    }

    /// Subtracts `offset` from every key (time re-basing) and re-establishes the order.
    pub fn shift(&mut self, offset: f64) {
        for entry in &mut self.heap {
            entry.time -= offset;
        }
        self.rebuild();
    }

    #[inline]
    fn sift_up(&mut self, mut index: usize) {
        let entry = self.heap[index];
        while index > 0 {
            let parent = (index - 1) / 4;
            let above = self.heap[parent];
            if !earlier(&entry, &above) {
                break;
            }
            self.heap[index] = above;
            self.slot[above.owner as usize] = index as u32;
            index = parent;
        }
        self.heap[index] = entry;
        self.slot[entry.owner as usize] = index as u32;
    }

    #[inline]
    fn sift_down(&mut self, mut index: usize) {
        let n = self.heap.len();
        let entry = self.heap[index];
        loop {
            let first = 4 * index + 1;
            if first >= n {
                break;
            }
            let last = (first + 4).min(n);
            let mut best = first;
            for child in first + 1..last {
                if earlier(&self.heap[child], &self.heap[best]) {
                    best = child;
                }
            }
            if !earlier(&self.heap[best], &entry) {
                break;
            }
            let below = self.heap[best];
            self.heap[index] = below;
            self.slot[below.owner as usize] = index as u32;
            index = best;
        }
        self.heap[index] = entry;
        self.slot[entry.owner as usize] = index as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn pops_in_key_order_under_random_updates() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let n = 1000;
        let mut times: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
        let mut calendar = Calendar::new(&times);
        for _ in 0..20000 {
            let p = rng.random_range(0..n);
            // Integer-valued keys force many ties, which the (time, owner) order must break.
            times[p] = (rng.random::<f64>() * 50.0).floor();
            calendar.update(p, times[p]);
            let (time, owner) = calendar.top();
            let (best_owner, best_time) = times
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.partial_cmp(b.1).unwrap().then(a.0.cmp(&b.0)))
                .map(|(i, t)| (i, *t))
                .unwrap();
            assert_eq!((time, owner), (best_time, best_owner));
            assert_eq!(calendar.time_of(p), times[p]);
        }
    }
}
