//! The exact majorant of one species (see the module documentation): its cap `C_i`, the
//! tail list of the particles faster than the cap, their excess sum `E_i` with its frozen
//! bound `Ê_i`; the bookkeeping after a collision, and the drawing of excess candidates.

use super::random::{draw_index, index_and_fraction, unit_fraction};
use super::squared;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};


/// Refreshes of the majorant happen every this many collisions per particle (an O(N) pass).
pub(super) const REFRESH_COLLISIONS_PER_PARTICLE: u64 = 8;
/// Fraction of a species' particles (at most) above its cap at a refresh: a larger tail raises
/// the acceptance but costs tail bookkeeping and unpredictable re-tests; 2% is the fastest
/// measured (N = 10⁵: 4–6% faster than 5%, 18% faster than 10%, 1% and 3% within 1%).
pub(super) const TAIL_FRACTION: f64 = 0.02;
/// Marks a particle that is not in its species' tail list.
pub(super) const NOT_IN_TAIL: u32 = u32::MAX;
/// Headroom of the frozen bounds `Ê_i` over the excess sums and of `ê_max` over the
/// largest excess (set at refreshes, and whenever outgrown).
pub(super) const EXCESS_HEADROOM: f64 = 1.25;
/// Relative offset `ε/C` added to every tail particle's excess.
pub(super) const EXCESS_EPSILON: f64 = 1.0 / 1_073_741_824.0;
/// `v²` histogram resolution for choosing caps: the top 13 bits of the f64 (a factor
/// `2^{1/4}` in `v²`).
pub(super) const CAP_CLASS_SHIFT: u32 = 50;
pub(super) const CAP_CLASSES: usize = 1 << 13;

/// The majorant bookkeeping of one species.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct SpeciesMajorant {
    /// Its particles occupy `start..start + count`.
    pub(super) start: usize,
    pub(super) count: usize,
    /// Cap `C_i` and `C_i²`.
    pub(super) cap: f64,
    pub(super) cap2: f64,
    /// `c_i = Σ_j κ_ij N_j`.
    pub(super) coefficient: f64,
    /// `E_i = Σ_a e_a`, its frozen bound `Ê_i`, and `ê_max ≥ max_a e_a`.
    pub(super) excess_sum: f64,
    pub(super) excess_bound: f64,
    pub(super) excess_max: f64,
    /// The particles with `|v| > C_i`.
    pub(super) tail: Vec<u32>,
}

impl SpeciesMajorant {
    /// `e = |v| − C + ε` for `|v| > C` (a tail particle), else 0, from `v²`. The `ε = 2⁻³⁰ C`
    /// only enlarges the majorant (still exact) and keeps every tail particle's excess
    /// positive, so that drawing from the tail always terminates.
    #[inline(always)]
    pub(super) fn excess_of(&self, speed_squared: f64) -> f64 {
        if speed_squared > self.cap2 {
            (speed_squared.sqrt() - self.cap).max(0.0) + self.cap * EXCESS_EPSILON
        } else {
            0.0
        }
    }

    /// Recomputes the cap (the `v²` class below which all but `TAIL_FRACTION` of the species
    /// lie; its upper edge is `C_i²`), the tail list and the excess sum and bounds from the
    /// velocities. `class_counts` (`CAP_CLASSES` zeros) is scratch, left zero.
    pub(super) fn reset<const D: usize>(&mut self, velocities: &[[f64; D]], tail_position: &mut [u32], class_counts: &mut [u32]) {
        let m = self;
        let range = m.start..m.start + m.count;
        let (mut lowest, mut highest) = (usize::MAX, 0usize);
        for v in &velocities[range.clone()] {
            let k = (squared(v).to_bits() >> CAP_CLASS_SHIFT) as usize;
            class_counts[k] += 1;
            lowest = lowest.min(k);
            highest = highest.max(k);
        }
        let tail_limit = (TAIL_FRACTION * m.count as f64) as u32;
        let (mut cap_class, mut above) = (highest, 0u32);
        while cap_class > lowest && above + class_counts[cap_class] <= tail_limit {
            above += class_counts[cap_class];
            cap_class -= 1;
        }
        for k in lowest..=highest {
            class_counts[k] = 0;
        }
        m.cap2 = f64::from_bits(((cap_class as u64) + 1) << CAP_CLASS_SHIFT);
        m.cap = m.cap2.sqrt();
        // C² as the square of the rounded C, so that v² > C² ⇔ |v| > C up to one ulp.
        m.cap2 = m.cap * m.cap;
        m.tail.clear();
        let (mut sum, mut largest) = (0.0, 0.0f64);
        for a in range {
            let v2 = squared(&velocities[a]);
            if v2 > m.cap2 {
                let e = m.excess_of(v2);
                sum += e;
                largest = largest.max(e);
                tail_position[a] = m.tail.len() as u32;
                m.tail.push(a as u32);
            } else {
                tail_position[a] = NOT_IN_TAIL;
            }
        }
        m.excess_sum = sum;
        m.excess_bound = sum * EXCESS_HEADROOM;
        m.excess_max = largest * EXCESS_HEADROOM;
    }
}

/// Updates the tail bookkeeping of particle `a` of species `m` whose `v²` went from `old2`
/// to `new2`; returns whether the frozen bounds were outgrown (and raised).
#[inline(never)]
pub(super) fn update_tail(m: &mut SpeciesMajorant, tail_position: &mut [u32], a: usize, old2: f64, new2: f64) -> bool {
    let (was_tail, is_tail) = (old2 > m.cap2, new2 > m.cap2);
    if !(was_tail || is_tail) {
        return false;
    }
    if was_tail != is_tail {
        if is_tail {
            tail_position[a] = m.tail.len() as u32;
            m.tail.push(a as u32);
        } else {
            let position = tail_position[a] as usize;
            let last = m.tail.pop().expect("a tail particle is in the tail list") as usize;
            if last != a {
                m.tail[position] = last as u32;
                tail_position[last] = position as u32;
            }
            tail_position[a] = NOT_IN_TAIL;
        }
    }
    let new_excess = m.excess_of(new2);
    m.excess_sum = if m.tail.is_empty() { 0.0 } else { (m.excess_sum + new_excess - m.excess_of(old2)).max(0.0) };
    let mut raised = false;
    if new_excess > m.excess_max {
        m.excess_max = new_excess * EXCESS_HEADROOM;
    }
    if m.excess_sum > m.excess_bound {
        m.excess_bound = m.excess_sum * EXCESS_HEADROOM;
        raised = true;
    }
    raised
}

/// Draws an excess candidate of species `i`: `a` from its tail with probability `e_a/E_i`,
/// the partner species `j` with probability `κ_ij N_j / c_i`, `b ∈ j` uniform. Returns
/// `(a, b, j, E_i/Ê_i)`, or `None` when `E_i = 0`.
#[inline(never)]
pub(super) fn excess_candidate<const D: usize>(
    i: usize,
    majorants: &[SpeciesMajorant],
    partner_cumulative: &[f64],
    velocities: &[[f64; D]],
    rng: &mut Xoshiro256PlusPlus,
    tried: &mut u64,
) -> Option<(usize, usize, usize, f64)> {
    let m = &majorants[i];
    if !(m.excess_sum > 0.0) {
        return None;
    }
    let a = loop {
        let (k, f) = index_and_fraction(rng.next_u64(), m.tail.len() as u64);
        let a = m.tail[k] as usize;
        *tried += 1;
        if f * m.excess_max < m.excess_of(squared(&velocities[a])) {
            break a;
        }
    };
    let s = majorants.len();
    let u = unit_fraction(rng.next_u64());
    let j: usize = partner_cumulative[i * s..i * s + s - 1].iter().map(|&edge| (u >= edge) as usize).sum();
    let mj = &majorants[j];
    let first = (rng.next_u64() >> 32) as u32;
    let b = mj.start + draw_index(rng, first, mj.count as u32);
    Some((a, b, j, m.excess_sum / m.excess_bound))
}
