//! Neighbour lists with a shell (after Smallenburg, Eur. Phys. J. E 45, 22 (2022)).
//!
//! Each particle owns a sphere (disk) of radius `σ/2 + shell/2` around a fixed *centre*, its
//! position at its last list rebuild, and stays inside it: it rebuilds (new centre = current
//! position) when its displacement from the centre reaches `shell/2`. Two particles can touch
//! only if their spheres overlap, `|c_p − c_q| < σ_pq + shell`, and exactly those pairs are
//! listed — symmetrically, in both lists. Collisions are then predicted against the list only
//! and the cell grid (holding particles by centre) is used only to rebuild lists: no cell
//! crossings at all.
//!
//! Validity: a pair that becomes listed is scanned by the particle that rebuilt, with both
//! current trajectories; a pair that stops being listed cannot touch before one of the two
//! rebuilds again (their spheres no longer overlap), and a rebuild changes no trajectory, so
//! no counter moves and every stored prediction stays valid.
//!
//! Lists live in one flat array, `capacity` slots per particle; a list that overflows grows
//! every list's capacity by half (rare: capacities settle after the first rebuilds).

use crate::util::{huge_page_filled, NONE};

#[derive(Clone, Debug)]
pub(crate) struct NeighbourLists<const D: usize> {
    /// Shell width (absolute length); the displacement allowed from the centre is half of it.
    pub shell: f64,
    /// `(shell/2)²` shrunk by a relative 1e-9, so that rounding never lets a particle leave its
    /// sphere unnoticed.
    pub half_shell2: f64,
    /// `(σ_ij + shell)²`, `s×s` row-major: the pair is listed when the centres are closer.
    pub cutoff2: Vec<f64>,
    /// Centre of each particle's sphere, in `[0, L)^d`.
    pub centre: Vec<[f64; D]>,
    /// Slots per particle in `entries`.
    pub capacity: usize,
    /// `entries[p·capacity .. p·capacity + len[p]]`: the neighbours of `p`.
    pub entries: Vec<u32>,
    pub len: Vec<u32>,
}

impl<const D: usize> NeighbourLists<D> {
    /// Empty lists for `n` particles with diameters `sigma_ij` (row-major `s×s`).
    pub fn new(n: usize, shell: f64, sigma: &[f64]) -> Self {
        let half = 0.5 * shell * (1.0 - 1e-9);
        NeighbourLists {
            shell,
            half_shell2: half * half,
            cutoff2: sigma.iter().map(|&s| (s + shell) * (s + shell)).collect(),
            centre: huge_page_filled(n, [0.0; D]),
            capacity: 16,
            entries: huge_page_filled(16 * n, NONE),
            len: huge_page_filled(n, 0),
        }
    }

    /// No lists: the engine runs on cell crossings.
    pub fn none() -> Self {
        NeighbourLists {
            shell: 0.0,
            half_shell2: 0.0,
            cutoff2: Vec::new(),
            centre: Vec::new(),
            capacity: 0,
            entries: Vec::new(),
            len: Vec::new(),
        }
    }

    /// Whether both hold the same lists.
    pub fn same_state(&self, other: &Self) -> bool {
        self.shell == other.shell
            && self.half_shell2 == other.half_shell2
            && self.cutoff2 == other.cutoff2
            && self.centre == other.centre
            && self.capacity == other.capacity
            && self.entries == other.entries
            && self.len == other.len
    }

    #[inline(always)]
    pub fn enabled(&self) -> bool {
        self.shell > 0.0
    }

    #[inline(always)]
    pub fn of(&self, p: usize) -> &[u32] {
        let start = p * self.capacity;
        &self.entries[start..start + self.len[p] as usize]
    }

    /// Appends `q` to `p`'s list.
    #[inline]
    pub fn push(&mut self, p: usize, q: u32) {
        if self.len[p] as usize == self.capacity {
            self.grow();
        }
        self.entries[p * self.capacity + self.len[p] as usize] = q;
        self.len[p] += 1;
    }

    /// Removes `q` from `p`'s list (order of the rest: the last entry takes its place).
    #[inline]
    pub fn remove(&mut self, p: usize, q: u32) {
        let start = p * self.capacity;
        let last = start + self.len[p] as usize - 1;
        let at = self.entries[start..=last].iter().position(|&x| x == q).expect("neighbour lists are symmetric") + start;
        self.entries[at] = self.entries[last];
        self.entries[last] = NONE;
        self.len[p] -= 1;
    }

    /// Grows every list's capacity by half (rounded up to a multiple of 8 slots: 16, 24, 40,
    /// …), in place (the array grown, then the blocks moved up from the last): no second copy
    /// of the lists at the peak. By half, not doubled: spheres at φ = 0.45 list ~10 and at most
    /// ~20 neighbours, so 24 slots hold them where doubling made 32 (32 bytes per particle).
    fn grow(&mut self) {
        let old = self.capacity;
        let capacity = (old + old / 2).div_ceil(8) * 8;
        let n = self.len.len();
        self.entries.resize(capacity * n, NONE);
        for p in (1..n).rev() {
            self.entries.copy_within(p * old..(p + 1) * old, p * capacity);
            self.entries[p * capacity + old..(p + 1) * capacity].fill(NONE);
        }
        self.entries[old..capacity].fill(NONE);
        self.capacity = capacity;
    }

    /// Renumbers particles: new index `k` is old particle `order[k]`, `new_of` the inverse.
    /// In place (entries mapped, then the per-particle blocks permuted cycle by cycle): no
    /// second copy of the lists, which at φ = 0.45 (32 slots per particle) would be 156 bytes
    /// per particle at the peak.
    pub fn renumber(&mut self, order: &[u32], new_of: &[u32]) {
        if !self.enabled() {
            return;
        }
        debug_assert_eq!(order.len(), new_of.len());
        let cap = self.capacity;
        for p in 0..self.len.len() {
            let start = p * cap;
            for slot in &mut self.entries[start..start + self.len[p] as usize] {
                *slot = new_of[*slot as usize];
            }
        }
        let mut target = new_of.to_vec();
        for i in 0..target.len() {
            loop {
                let j = target[i] as usize;
                if j == i {
                    break;
                }
                let (low, high) = (i.min(j), i.max(j));
                let (head, tail) = self.entries.split_at_mut(high * cap);
                head[low * cap..(low + 1) * cap].swap_with_slice(&mut tail[..cap]);
                self.len.swap(i, j);
                self.centre.swap(i, j);
                target.swap(i, j);
            }
        }
    }
}
