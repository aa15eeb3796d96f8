//! Direct simulation Monte Carlo of the spatially homogeneous Enskog equation of a Δ-model
//! mixture (Brito, Soto & Garzó, eqs. 2.1 and 1.9a with homogeneous `χ_ij`), for any number of
//! species `s` and `d ∈ {2, 3}`.
//!
//! # What is simulated
//!
//! `N` particles, `N_i` of species `i` (from [`Mixture::species_counts`]), stand for a
//! homogeneous gas of number density `n` in a volume `V = N/n`. A particle of species `i` with
//! velocity `v₁` collides with the particles of species `j` at the Enskog rate
//!
//! ```text
//! ω_ij(v₁) = n_j χ_ij σ_ij^{d−1} ∫dv₂ f_j(v₂)/n_j ∫dŝ (ŝ·g) Θ(ŝ·g) = n_j χ_ij σ_ij^{d−1} B_1 ⟨|g|⟩_j,
//! B_1 = π^{(d−1)/2} / Γ((d+1)/2)      (2 for disks, π for spheres),
//! ```
//!
//! `n_j = n N_j/N`, and a collision applies [`PairRule::collide`] with `ŝ` drawn from the
//! density `(ŝ·ĝ)Θ(ŝ·ĝ)/B_1` ([`random::collision_normal`]; in d = 3 from hemisphere points
//! drawn ahead, [`random::HemispherePoints`] and [`random::normal_about`]). In the particle system each
//! pair `(a, b)`, `a ∈ i`, `b ∈ j`, collides at the rate `κ_ij |g_ab|` with
//!
//! ```text
//! κ_ij = χ_ij σ_ij^{d−1} B_1 n/N   (i ≠ j),     κ_ii = χ_ii σ_ii^{d−1} B_1 (n/N) N_i/(N_i − 1),
//! ```
//!
//! the `N_i/(N_i−1)` making each particle's collision frequency equal the Enskog `ω_ij`
//! exactly at any `N` (`κ_ii = 0` when `N_i = 1`).
//!
//! **Density and time unit.** `n` is the mixture's number density `φ / Σ x_i v_d σ_i^d`
//! ([`Mixture::number_density`]); in the Boltzmann limit `φ = 0`, where that density is
//! formally zero, the engine uses `n = 1` (see [`collision_density`]). Time is physical time in
//! the units of the system (lengths in the unit of the diameters, velocities in the unit of
//! `Δ_ij`), the unit in which the theory writes `dT_i/dt = −ν ζ*_i T_i` with
//! `ν = n σ̄^{d−1} v_th` — the same `n`, so DSMC and theory transients can be overlaid.
//!
//! # The exact majorant scheme
//!
//! Each species has a *cap* speed `C_i` (reset at every refresh to the speed below which all
//! but about 2% of its particles lie); `e_a = (|v_a| − C_i)₊` is particle `a`'s excess over
//! it, and the few particles with `e_a > 0` form the species' *tail* list. Since
//! `|g_ab| ≤ |v_a| + |v_b|`,
//!
//! ```text
//! M_ab = C_i + C_j + e_a + e_b  ≥  |g_ab|     exactly, for every pair, at all times,
//! ```
//!
//! so the process in which every pair has *candidate* events at the rate `κ_ij M_ab`
//! dominates the collision process, and accepting each candidate with probability
//! `|g_ab|/M_ab` (thinning) yields exactly the Enskog collision process — no estimated
//! `g_max`, nothing to correct when a particle speeds up. The candidates are the
//! superposition of
//!
//! - *bulk* candidates: a species pair `i ≤ j` with the weight
//!   `w_ij = κ_ij N_i N_j (C_i + C_j)` (`κ_ii N_i² C_i` for `i = j`), then `a ∈ i` and `b ∈ j`
//!   independently uniform (for `i = j`, `a = b` is a candidate with `g = 0`, never accepted);
//! - *excess* candidates: a species `i` with weight `c_i E_i`, `E_i = Σ_{a∈i} e_a`,
//!   `c_i = Σ_j κ_ij N_j`; `a` from the tail with probability `e_a/E_i` (uniform member,
//!   accepted with `e_a/e_max,i`); `j` with probability `κ_ij N_j/c_i`; `b ∈ j` uniform.
//!
//! Summing both, pair `(a, b)` has candidates at the rate `κ_ij M_ab`. The bulk weights only
//! change at refreshes; `E_i`, which changes with every collision of a tail particle, enters
//! the selection through a frozen upper bound `Ê_i ≥ E_i` (raised whenever outgrown) and an
//! extra acceptance factor `E_i/Ê_i`. So the candidate rate `R̂ = Σ w_ij + Σ c_i Ê_i` is
//! constant between refreshes, time advances by `1/R̂` per candidate (deterministic
//! increments), and drawing a candidate never waits for the previous collision's result.
//! The acceptance is about 0.32 for Maxwellians in d = 2 (0.36 in d = 3), against ≈ 0.2 for
//! a single bound `g_max = 2 max|v|`.
//!
//! Refreshes (caps, tail lists, sums and `R̂` recomputed from the particles) happen every 8
//! collisions per particle, at points fixed by the run itself.
//!
//! Candidates are drawn and tested 64 at a time, with the bulk bound `C_i + C_j`, against the
//! velocities before any of them is performed, then performed in order; one whose particles
//! collided earlier in its batch (found through a table of the batch's particles, see
//! `Batch::stamps`), that involves a tail particle, or that is an excess candidate, is tested
//! with its exact bound from the current state at its turn (a candidate the bulk bound
//! rejects, `M_ab` rejects too). Since a candidate's acceptance depends only on its own two
//! velocities and on quantities frozen for the batch, this is exactly the sequential process,
//! without waiting for mispredicted branches or memory between candidates (debug builds assert
//! it).
//!
//! # Reproducibility and memory
//!
//! Single-threaded, one Xoshiro256++ stream per run (seeded with SplitMix64 from the seed;
//! the dynamics use the stream after a long jump, independent of how many words the initial
//! state drew), and only correctly rounded IEEE operations: a seed gives the same run, bit for
//! bit, on every machine, and cutting a run into several [`Dsmc::advance`] calls never changes
//! it. Uniform variates have 32 to 64 random bits (indices are exactly uniform). Memory:
//! `8d + 4` bytes per particle (28 in d = 3): the velocity and the place in the tail list.
//! Particles are stored grouped by species, so the species needs no storage.
//!
//! # Measurements
//!
//! At the fixed time interval `sample_interval` (from `t = 0`): `T_i` and `κ_i` via
//! [`SpeciesMoments`], and the cumulative collision counts per species pair. From
//! `histogram_from_collisions` collisions on, every sample also adds the speeds `c = |v|/v_th,i`
//! (`v_th,i = √(2T_i/m_i)` of that sample) to per-species histograms.

use crate::collision::PairRule;
use crate::mixture::Mixture;
use crate::observables::SpeciesMoments;
use crate::util::{advise_huge_pages, prefetch};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use crate::error::Error;

pub mod random;

use random::{
    collision_normal, index_and_fraction, normal_about, standard_normal_pair, uniform_index_32, unit_fraction,
    HemispherePoints,
};

/// `B_1 = ∫dŝ (ŝ·ĝ)Θ(ŝ·ĝ) = π^{(d−1)/2}/Γ((d+1)/2)`: 2 for d = 2, π for d = 3.
pub fn b1(dim: usize) -> f64 {
    if dim == 2 {
        2.0
    } else {
        std::f64::consts::PI
    }
}

/// The number density `n` the collision rates use: [`Mixture::number_density`] for `φ > 0`,
/// and `n = 1` in the Boltzmann limit `φ = 0` (where the Enskog density is formally zero; the
/// theory's `ν = n σ̄^{d−1} v_th` uses the same convention).
pub fn collision_density(mixture: &Mixture) -> f64 {
    if mixture.phi > 0.0 {
        mixture.number_density()
    } else {
        1.0
    }
}

/// How a DSMC run is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct DsmcConfig {
    /// Total number of particles `2 ≤ N < 2³²`; species counts from
    /// [`Mixture::species_counts`], each at least 1.
    pub particles: usize,
    pub seed: u64,
    /// Initial partial temperatures `T_i > 0` (Maxwellians), one per species.
    pub initial_temperatures: Vec<f64>,
    /// Time between samples, `> 0` (first sample at `t = 0`).
    pub sample_interval: f64,
    /// Speed histograms: `bins` bins of `c = |v|/v_th,i` on `[0, max_speed)`.
    pub histogram_bins: usize,
    pub histogram_max_speed: f64,
    /// Samples taken once this many collisions are done contribute to the histograms.
    pub histogram_from_collisions: u64,
}

/// Why [`Dsmc::advance`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The requested total number of collisions is reached.
    Collisions,
    /// The requested time is reached (no event beyond it was performed).
    Time,
    /// The candidate rate vanished or stopped being finite (e.g. every velocity underflowed in
    /// an undriven cooling gas): nothing more can happen.
    Stalled,
    /// Too many samples per collision have piled up since the samples were last taken (see
    /// [`crate::observables::oversampled`]): the gas cools with no steady state.
    Oversampled,
}


/// The time series measured so far (row-major flat arrays).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Samples {
    /// Sample times, shape (n,).
    pub time: Vec<f64>,
    /// `T_i = m_i⟨v²⟩_i/d`, shape (n, s).
    pub partial_temperatures: Vec<f64>,
    /// `κ_i = d⟨v⁴⟩_i/((d+2)⟨v²⟩_i²) − 1`, shape (n, s).
    pub kurtosis: Vec<f64>,
    /// Cumulative collisions per species pair, shape (n, s, s), upper triangle (i ≤ j) filled.
    pub collisions: Vec<u64>,
}

impl Samples {
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

/// Per-species histograms of `c = |v|/v_th,i`.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedHistograms {
    /// Bin edges, shape (bins + 1,), from 0 to `max_speed`.
    pub edges: Vec<f64>,
    /// Counts, shape (s, bins).
    pub counts: Vec<u64>,
    /// Speeds at or beyond `max_speed`, per species.
    pub overflow: Vec<u64>,
    /// Number of samples accumulated.
    pub samples: u64,
}

/// Refreshes of the majorant happen every this many collisions per particle (an O(N) pass).
const REFRESH_COLLISIONS_PER_PARTICLE: u64 = 8;
/// Fraction of a species' particles (at most) above its cap at a refresh. A larger tail raises
/// the acceptance (5%: 0.35 in d = 2, 0.40 in d = 3; 2%: 0.32, 0.36) but costs more in tail
/// bookkeeping, excess candidates and re-tests, whose branches are unpredictable: measured
/// (N = 10⁵, docs/dsmc.md), 2% is 6% (d = 3) and 4% (d = 2) faster than 5%; 1% and 3% are
/// within 1% of 2%, 10% is 18% slower.
const TAIL_FRACTION: f64 = 0.02;
/// Marks a particle that is not in its species' tail list.
const NOT_IN_TAIL: u32 = u32::MAX;
/// Headroom of the frozen bounds `Ê_i` over the excess sums and of `ê_max` over the
/// largest excess (set at refreshes, and whenever outgrown).
const EXCESS_HEADROOM: f64 = 1.25;
/// Relative offset `ε/C` added to every tail particle's excess.
const EXCESS_EPSILON: f64 = 1.0 / 1_073_741_824.0;
/// `v²` histogram resolution for choosing caps: the top 13 bits of the f64 (a factor
/// `2^{1/4}` in `v²`).
const CAP_CLASS_SHIFT: u32 = 50;
const CAP_CLASSES: usize = 1 << 13;

/// What a candidate is: a bulk pair of species (i ≤ j), or an excess candidate of species i;
/// with the data the event loop needs for it in one place, and its column of the alias table.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Kind {
    i: usize,
    j: usize,
    excess: bool,
    /// Particle ranges of species i and j.
    start_i: usize,
    count_i: u32,
    start_j: usize,
    count_j: u32,
    /// Caps `C_i`, `C_j`, their squares, and the bulk bound `C_i + C_j`.
    cap_i: f64,
    cap_j: f64,
    cap2_i: f64,
    cap2_j: f64,
    cap_sum: f64,
    /// Alias table column: keep this kind with probability `keep`, else take kind `alias`.
    keep: f64,
    alias: usize,
}

/// A column of the alias table in the form the event loop uses: draw the column from the top
/// 32 bits of a word times the number of columns, keep its own kind (`choices[1]`) if the low
/// 32 bits of that product are below `threshold` (= ⌊keep·2³²⌋, an integer test), else take
/// its alias (`choices[0]`). The two kinds' draw data sit in the column itself, so that a
/// draw needs one table load, not a column and then a kind.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
struct Column {
    threshold: u64,
    choices: [DrawKind; 2],
}

/// What drawing a candidate of a kind needs: its index in `kinds`, the particle ranges of its
/// species i and j with the rejection thresholds `2³² mod count` of Lemire's exactly uniform
/// index (precomputed: no division when drawing), and the bulk bound `C_i + C_j`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
struct DrawKind {
    cap_sum: f64,
    index: u32,
    start_i: u32,
    count_i: u32,
    start_j: u32,
    count_j: u32,
    reject_i: u32,
    reject_j: u32,
    excess: bool,
}

impl DrawKind {
    fn of(kinds: &[Kind], index: usize) -> Self {
        let kind = &kinds[index];
        DrawKind {
            cap_sum: kind.cap_sum,
            index: index as u32,
            start_i: kind.start_i as u32,
            count_i: kind.count_i,
            start_j: kind.start_j as u32,
            count_j: kind.count_j,
            reject_i: lemire_threshold(kind.count_i),
            reject_j: lemire_threshold(kind.count_j),
            excess: kind.excess,
        }
    }
}

impl Kind {
    fn new(i: usize, j: usize, excess: bool) -> Self {
        Kind {
            i,
            j,
            excess,
            start_i: 0,
            count_i: 0,
            start_j: 0,
            count_j: 0,
            cap_i: 0.0,
            cap_j: 0.0,
            cap2_i: 0.0,
            cap2_j: 0.0,
            cap_sum: 0.0,
            keep: 1.0,
            alias: 0,
        }
    }
}

/// Candidates drawn per batch (at most 64: the batch's bit masks are `u64`).
const BATCH: usize = 64;
/// Marks the particle slots of an excess candidate, drawn only when its turn comes.
const UNDRAWN: u32 = u32::MAX;

/// A batch of candidates drawn ahead (see [`DsmcEngine::events`]).
#[derive(Clone, Debug)]
struct Batch {
    /// Candidates `next..len` are still to be performed; `drawn`: drawn but not yet tested.
    len: usize,
    next: usize,
    drawn: bool,
    kind: [u16; BATCH],
    a: [u32; BATCH],
    b: [u32; BATCH],
    fraction: [f64; BATCH],
    /// `fraction × (C_i + C_j)`: the acceptance threshold of the bulk bound.
    threshold: [f64; BATCH],
    /// Event times, by repeated addition of `1/R̂`.
    time: [f64; BATCH],
    /// Candidates that may collide, and those among them to re-evaluate from the current
    /// state when their turn comes.
    pending: u64,
    careful: u64,
    /// Per bucket of particles (index mod [`STAMP_BUCKETS`]), the tag `generation·64 + q` of
    /// the last candidate q of a batch that drew a particle of that bucket: a collision
    /// whose particles' buckets carry no tag of this batch beyond its own position cannot
    /// concern a later candidate, and needs no scan of the batch. Older tags only cause
    /// needless scans, so the table is never cleared.
    stamps: Vec<u16>,
    /// `generation·64` of this batch (wrapping: 2¹⁰ generations).
    tag_base: u16,
    /// Debug builds: the particles collided since the fill.
    #[cfg(debug_assertions)]
    collided: Vec<u32>,
}

/// Buckets of [`Batch::stamps`] (2¹³, 16 KiB a batch: with 128 slots a batch, about 3% of the
/// collisions scan it).
const STAMP_BUCKETS: usize = 1 << 13;

impl Batch {
    fn new() -> Self {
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
    fn may_be_later(&self, particle: u32, k: usize) -> bool {
        // SAFETY: the bucket is below STAMP_BUCKETS, the table's length.
        let stamp = unsafe { *self.stamps.get_unchecked(particle as usize % STAMP_BUCKETS) };
        // Position of the stamp in this batch (≥ 64 if of another generation), beyond k.
        let position = stamp.wrapping_sub(self.tag_base);
        position < BATCH as u16 && position > k as u16
    }

    /// Voids the candidates not yet performed, and those drawn ahead.
    fn discard(&mut self) {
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
    fn draw<const D: usize>(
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
    fn test<const D: usize>(&mut self, velocities: &[[f64; D]]) {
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
    fn touched(&mut self, k: usize, a: u32, b: u32) {
        if self.may_be_later(a, k) || self.may_be_later(b, k) {
            self.touched_scan(k, a, b);
        }
    }

    #[inline(never)]
    fn touched_scan(&mut self, k: usize, a: u32, b: u32) {
        let mut hit = 0u64;
        for q in k + 1..self.len {
            let (x, y) = (self.a[q], self.b[q]);
            hit |= (((x == a) | (x == b) | (y == a) | (y == b)) as u64) << q;
        }
        self.pending |= hit;
        self.careful |= hit;
    }
}

/// The majorant bookkeeping of one species.
#[derive(Clone, Debug)]
struct SpeciesMajorant {
    /// Its particles occupy `start..start + count`.
    start: usize,
    count: usize,
    /// Cap `C_i` and `C_i²`.
    cap: f64,
    cap2: f64,
    /// `c_i = Σ_j κ_ij N_j`.
    coefficient: f64,
    /// `E_i = Σ_a e_a`, its frozen bound `Ê_i`, and `ê_max ≥ max_a e_a`.
    excess_sum: f64,
    excess_bound: f64,
    excess_max: f64,
    /// The particles with `|v| > C_i`.
    tail: Vec<u32>,
}

impl SpeciesMajorant {
    /// `e = |v| − C + ε` for `|v| > C` (a tail particle), else 0, from `v²`. The `ε = 2⁻³⁰ C`
    /// only enlarges the majorant (still exact) and keeps every tail particle's excess
    /// positive, so that drawing from the tail always terminates.
    #[inline(always)]
    fn excess_of(&self, speed_squared: f64) -> f64 {
        if speed_squared > self.cap2 {
            (speed_squared.sqrt() - self.cap).max(0.0) + self.cap * EXCESS_EPSILON
        } else {
            0.0
        }
    }
}

/// The engine for one dimension. Use it through [`Dsmc`].
#[derive(Clone, Debug)]
pub struct DsmcEngine<const D: usize> {
    masses: Vec<f64>,
    /// `rules[i*s + j]`: particle 1 of species i hits particle 2 of species j.
    rules: Vec<PairRule>,
    velocities: Vec<[f64; D]>,
    /// Place of each particle in its species' tail list, or `NOT_IN_TAIL`.
    tail_position: Vec<u32>,
    majorants: Vec<SpeciesMajorant>,
    /// `κ_ij`, s×s row-major.
    kappa: Vec<f64>,
    /// Candidate kinds (bulk pairs i ≤ j, then excess per species) with Walker's alias table
    /// over their weights, and the weights.
    kinds: Vec<Kind>,
    columns: Vec<Column>,
    kind_weights: Vec<f64>,
    /// Row i: cumulative `κ_ij N_j / c_i` over j (entries after the last nonzero are +∞).
    partner_cumulative: Vec<f64>,
    /// Scratch: `v²` class counts for choosing caps.
    class_counts: Vec<u32>,
    /// `R̂` and its inverse.
    rate: f64,
    inverse_rate: f64,
    time: f64,
    /// Collisions per species pair, upper triangle of s×s.
    collisions: Vec<u64>,
    total_collisions: u64,
    candidates: u64,
    trials: u64,
    /// Collision count at which the next periodic refresh is due.
    next_refresh: u64,
    sample_interval: f64,
    /// Index of the next sample and its time `next_sample × sample_interval`.
    next_sample: u64,
    next_sample_time: f64,
    samples: Samples,
    /// Collisions done when the samples were last taken.
    collisions_at_take: u64,
    histogram_bins: usize,
    histogram_max_speed: f64,
    histogram_from_collisions: u64,
    histogram_counts: Vec<u64>,
    histogram_overflow: Vec<u64>,
    histogram_samples: u64,
    density: f64,
    /// The candidates being performed, and the next batch, drawn ahead so that its particles'
    /// cache lines arrive while this one is performed.
    /// (Boxed: swapping them swaps two pointers.)
    batch: Box<Batch>,
    ahead: Box<Batch>,
    /// d = 3: the cosine-weighted hemisphere points of the next collisions' `ŝ`, drawn ahead.
    hemisphere: HemispherePoints,
    rng: Xoshiro256PlusPlus,
}

#[inline(always)]
fn difference<const D: usize>(a: &[f64; D], b: &[f64; D]) -> [f64; D] {
    std::array::from_fn(|k| a[k] - b[k])
}

/// Asks for the cache lines of particle `a`'s velocity (both, when it straddles two: in d = 3,
/// one velocity in four does).
#[inline(always)]
fn prefetch_particle<const D: usize>(velocities: &[[f64; D]], a: usize) {
    let first = velocities.as_ptr().wrapping_add(a);
    prefetch(first);
    if D == 3 {
        prefetch((first as *const u8).wrapping_add(std::mem::size_of::<[f64; D]>() - 1));
    }
}

/// Sets the candidate kinds from the majorant: their hot data, weights (bulk `w_ij`, then
/// excess `c_i Ê_i`) and alias table; `R̂ = Σ weights` and `1/R̂`.
fn set_kinds(
    kinds: &mut [Kind],
    columns: &mut [Column],
    weights: &mut [f64],
    majorants: &[SpeciesMajorant],
    kappa: &[f64],
    rate: &mut f64,
    inverse_rate: &mut f64,
) {
    let s = majorants.len();
    let mut total = 0.0;
    for (k, kind) in kinds.iter_mut().enumerate() {
        let (mi, mj) = (&majorants[kind.i], &majorants[kind.j]);
        (kind.start_i, kind.count_i, kind.cap_i, kind.cap2_i) = (mi.start, mi.count as u32, mi.cap, mi.cap2);
        (kind.start_j, kind.count_j, kind.cap_j, kind.cap2_j) = (mj.start, mj.count as u32, mj.cap, mj.cap2);
        kind.cap_sum = mi.cap + mj.cap;
        weights[k] = if kind.excess {
            mi.coefficient * mi.excess_bound
        } else if kind.i == kind.j {
            kappa[kind.i * s + kind.i] * (mi.count * mi.count) as f64 * mi.cap
        } else {
            kappa[kind.i * s + kind.j] * (mi.count * mj.count) as f64 * (mi.cap + mj.cap)
        };
        total += weights[k];
    }
    *rate = total;
    *inverse_rate = 1.0 / total;
    let mut keep = vec![0.0; kinds.len()];
    let mut alias = vec![0; kinds.len()];
    build_alias(weights, &mut keep, &mut alias);
    for (k, kind) in kinds.iter_mut().enumerate() {
        (kind.keep, kind.alias) = (keep[k], alias[k]);
    }
    for (k, column) in columns.iter_mut().enumerate() {
        *column = Column {
            threshold: (keep[k] * 4_294_967_296.0) as u64,
            choices: [DrawKind::of(kinds, alias[k]), DrawKind::of(kinds, k)],
        };
    }
}

/// Walker's alias table (Vose's construction) for sampling `k` with probability
/// `weights[k] / Σ weights`: draw a column uniformly, keep it with probability `keep[k]`,
/// else take `alias[k]`. Columns of zero weight are never returned.
fn build_alias(weights: &[f64], keep: &mut [f64], alias: &mut [usize]) {
    let count = weights.len();
    let total: f64 = weights.iter().sum();
    let mut scaled: Vec<f64> = weights.iter().map(|w| w * count as f64 / total).collect();
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..count).partition(|&k| scaled[k] < 1.0);
    for k in 0..count {
        alias[k] = k;
    }
    while let (Some(&l), Some(&g)) = (small.last(), large.last()) {
        small.pop();
        keep[l] = scaled[l];
        alias[l] = g;
        scaled[g] -= 1.0 - scaled[l];
        if scaled[g] < 1.0 {
            large.pop();
            small.push(g);
        }
    }
    // What is left has scaled weight 1 up to rounding: keep it always, unless it has none.
    for k in large.into_iter().chain(small) {
        keep[k] = if weights[k] > 0.0 { 1.0 } else { 0.0 };
        if weights[k] <= 0.0 {
            alias[k] = (0..count).find(|&c| weights[c] > 0.0).unwrap_or(k);
        }
    }
}

/// Updates the tail bookkeeping of particle `a` of species `m` whose `v²` went from `old2`
/// to `new2`; returns whether the frozen bounds were outgrown (and raised).
#[inline(never)]
fn update_tail(m: &mut SpeciesMajorant, tail_position: &mut [u32], a: usize, old2: f64, new2: f64) -> bool {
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
fn excess_candidate<const D: usize>(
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

/// `2³² mod n`: Lemire's multiply-shift `⌊word·n/2³²⌋` is exactly uniform on `0..n` when
/// the words whose low product half is below this are rejected (0 for n = 0).
fn lemire_threshold(n: u32) -> u32 {
    if n == 0 {
        0
    } else {
        n.wrapping_neg() % n
    }
}

/// [`draw_index`] with its rejection threshold precomputed (`lemire_threshold(n)`): the same
/// index from the same words.
#[inline(always)]
fn draw_index_below(rng: &mut Xoshiro256PlusPlus, first: u32, n: u32, threshold: u32) -> usize {
    debug_assert_eq!(threshold, lemire_threshold(n));
    let mut word = first;
    loop {
        let product = word as u64 * n as u64;
        if product as u32 >= threshold {
            return (product >> 32) as usize;
        }
        word = (rng.next_u64() >> 32) as u32;
    }
}

/// A uniform index in `0..n` (exactly), from the 32-bit halves of fresh words as needed.
#[inline(always)]
fn draw_index(rng: &mut Xoshiro256PlusPlus, first: u32, n: u32) -> usize {
    let mut word = first;
    loop {
        if let Some(k) = uniform_index_32(word, n) {
            return k as usize;
        }
        word = (rng.next_u64() >> 32) as u32;
    }
}

impl<const D: usize> DsmcEngine<D> {
    /// Validates the set-up and draws the initial state.
    fn new(mixture: &Mixture, config: &DsmcConfig) -> Result<Self, Error> {
        let s = mixture.species();
        let err = |m: String| Err(Error::Invalid(m));
        if mixture.dim != D {
            return err(format!("dim: the engine is {D}-dimensional but the mixture has dim = {}", mixture.dim));
        }
        if config.particles < 2 {
            return err(format!("particles: must be >= 2, got {}", config.particles));
        }
        if config.particles >= u32::MAX as usize {
            return err(format!("particles: must be < {}, got {}", u32::MAX, config.particles));
        }
        let counts = mixture.species_counts(config.particles);
        if let Some(i) = counts.iter().position(|&c| c == 0) {
            return err(format!(
                "particles: {} particles leave species {i} (fraction {}) empty; each species needs at least one",
                config.particles, mixture.fractions[i]
            ));
        }
        if config.initial_temperatures.len() != s {
            return err(format!(
                "initial_temperatures: must have one value per species ({s}), got {}",
                config.initial_temperatures.len()
            ));
        }
        if let Some(t) = config.initial_temperatures.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return err(format!("initial_temperatures: must be finite and > 0, got {t}"));
        }
        if !(config.sample_interval.is_finite() && config.sample_interval > 0.0) {
            return err(format!("sample_interval: must be finite and > 0, got {}", config.sample_interval));
        }
        if config.histogram_bins == 0 {
            return err("histogram_bins: must be >= 1, got 0".into());
        }
        if !(config.histogram_max_speed.is_finite() && config.histogram_max_speed > 0.0) {
            return err(format!("histogram_max_speed: must be finite and > 0, got {}", config.histogram_max_speed));
        }

        let n = config.particles;
        let density = collision_density(mixture);
        let b_1 = b1(D);
        let mut kappa = vec![0.0; s * s];
        for i in 0..s {
            for j in 0..s {
                let self_correction = if i != j {
                    1.0
                } else if counts[i] >= 2 {
                    counts[i] as f64 / (counts[i] - 1) as f64
                } else {
                    0.0
                };
                kappa[i * s + j] = mixture.chi_ij(i, j) * mixture.sigma_ij(i, j).powi(D as i32 - 1) * b_1 * density
                    / n as f64
                    * self_correction;
            }
        }
        let mut partner_cumulative = vec![f64::INFINITY; s * s];
        let mut majorants = Vec::with_capacity(s);
        let mut start = 0;
        for i in 0..s {
            let weights: Vec<f64> = (0..s).map(|j| kappa[i * s + j] * counts[j] as f64).collect();
            let coefficient: f64 = weights.iter().sum();
            let last = (0..s).rev().find(|&j| weights[j] > 0.0).unwrap_or(0);
            let mut running = 0.0;
            for j in 0..last {
                running += weights[j];
                partner_cumulative[i * s + j] = running / coefficient;
            }
            majorants.push(SpeciesMajorant {
                start,
                count: counts[i],
                cap: 0.0,
                cap2: 0.0,
                coefficient,
                excess_sum: 0.0,
                excess_bound: 0.0,
                excess_max: 0.0,
                tail: Vec::new(),
            });
            start += counts[i];
        }
        let mut kinds = Vec::new();
        for i in 0..s {
            for j in i..s {
                kinds.push(Kind::new(i, j, false));
            }
        }
        for i in 0..s {
            kinds.push(Kind::new(i, i, true));
        }

        // Initial Maxwellians, then the common centre-of-mass velocity removed.
        let mut init_rng = Xoshiro256PlusPlus::seed_from_u64(config.seed);
        let mut rng = init_rng.clone();
        rng.long_jump();
        let mut velocities = vec![[0.0; D]; n];
        advise_huge_pages(&mut velocities);
        let mut spare: Option<f64> = None;
        for (i, m) in majorants.iter().enumerate() {
            let scale = (config.initial_temperatures[i] / mixture.masses[i]).sqrt();
            for v in &mut velocities[m.start..m.start + m.count] {
                for c in v.iter_mut() {
                    let z = match spare.take() {
                        Some(z) => z,
                        None => {
                            let (a, b) = standard_normal_pair(&mut init_rng);
                            spare = Some(b);
                            a
                        }
                    };
                    *c = scale * z;
                }
            }
        }
        let mut momentum = [0.0; D];
        let mut total_mass = 0.0;
        for (i, m) in majorants.iter().enumerate() {
            for v in &velocities[m.start..m.start + m.count] {
                for k in 0..D {
                    momentum[k] += mixture.masses[i] * v[k];
                }
            }
            total_mass += mixture.masses[i] * m.count as f64;
        }
        let centre = momentum.map(|p| p / total_mass);
        for v in velocities.iter_mut() {
            for k in 0..D {
                v[k] -= centre[k];
            }
        }

        let mut tail_position = Vec::with_capacity(n);
        advise_huge_pages(tail_position.spare_capacity_mut());
        tail_position.resize(n, NOT_IN_TAIL);
        let mut engine = DsmcEngine {
            masses: mixture.masses.clone(),
            rules: mixture.pair_rules(),
            velocities,
            tail_position,
            majorants,
            kappa,
            kind_weights: vec![0.0; kinds.len()],
            columns: vec![Column::default(); kinds.len()],
            kinds,
            partner_cumulative,
            class_counts: vec![0; CAP_CLASSES],
            rate: 0.0,
            inverse_rate: 0.0,
            time: 0.0,
            collisions: vec![0; s * s],
            total_collisions: 0,
            candidates: 0,
            trials: 0,
            next_refresh: 0,
            sample_interval: config.sample_interval,
            next_sample: 0,
            next_sample_time: 0.0,
            collisions_at_take: 0,
            samples: Samples::default(),
            histogram_bins: config.histogram_bins,
            histogram_max_speed: config.histogram_max_speed,
            histogram_from_collisions: config.histogram_from_collisions,
            histogram_counts: vec![0; s * config.histogram_bins],
            histogram_overflow: vec![0; s],
            histogram_samples: 0,
            density,
            batch: Box::new(Batch::new()),
            ahead: Box::new(Batch::new()),
            hemisphere: HemispherePoints::default(),
            rng,
        };
        engine.refresh();
        Ok(engine)
    }

    fn species(&self) -> usize {
        self.majorants.len()
    }

    fn range(&self, i: usize) -> std::ops::Range<usize> {
        let m = &self.majorants[i];
        m.start..m.start + m.count
    }

    /// Recomputes the majorant from the particles: caps (the `v²` class below which all but
    /// `TAIL_FRACTION` of the species lie; its upper edge is `C_i²`), tail lists, excess sums
    /// and bounds, candidate weights and `R̂`. Schedules the next periodic refresh.
    fn refresh(&mut self) {
        for m in self.majorants.iter_mut() {
            let range = m.start..m.start + m.count;
            let (mut lowest, mut highest) = (usize::MAX, 0usize);
            for v in &self.velocities[range.clone()] {
                let k = (squared(v).to_bits() >> CAP_CLASS_SHIFT) as usize;
                self.class_counts[k] += 1;
                lowest = lowest.min(k);
                highest = highest.max(k);
            }
            let tail_limit = (TAIL_FRACTION * m.count as f64) as u32;
            let (mut cap_class, mut above) = (highest, 0u32);
            while cap_class > lowest && above + self.class_counts[cap_class] <= tail_limit {
                above += self.class_counts[cap_class];
                cap_class -= 1;
            }
            for k in lowest..=highest {
                self.class_counts[k] = 0;
            }
            m.cap2 = f64::from_bits(((cap_class as u64) + 1) << CAP_CLASS_SHIFT);
            m.cap = m.cap2.sqrt();
            // C² as the square of the rounded C, so that v² > C² ⇔ |v| > C up to one ulp.
            m.cap2 = m.cap * m.cap;
            m.tail.clear();
            let (mut sum, mut largest) = (0.0, 0.0f64);
            for a in range {
                let v2 = squared(&self.velocities[a]);
                if v2 > m.cap2 {
                    let e = m.excess_of(v2);
                    sum += e;
                    largest = largest.max(e);
                    self.tail_position[a] = m.tail.len() as u32;
                    m.tail.push(a as u32);
                } else {
                    self.tail_position[a] = NOT_IN_TAIL;
                }
            }
            m.excess_sum = sum;
            m.excess_bound = sum * EXCESS_HEADROOM;
            m.excess_max = largest * EXCESS_HEADROOM;
        }
        set_kinds(
            &mut self.kinds,
            &mut self.columns,
            &mut self.kind_weights,
            &self.majorants,
            &self.kappa,
            &mut self.rate,
            &mut self.inverse_rate,
        );
        self.next_refresh = self.total_collisions + REFRESH_COLLISIONS_PER_PARTICLE * self.velocities.len() as u64 / 2;
        // The caps and weights changed: candidates drawn before are void.
        self.batch.discard();
        self.ahead.discard();
    }

    fn moments(&self) -> SpeciesMoments {
        let mut moments = SpeciesMoments::new(self.species());
        for i in 0..self.species() {
            for v in &self.velocities[self.range(i)] {
                moments.add(i, squared(v));
            }
        }
        moments
    }

    /// Records a sample of the current state at time `next_sample × sample_interval`.
    fn sample(&mut self) {
        let s = self.species();
        let sample_time = self.next_sample_time;
        let moments = self.moments();
        let temperatures = moments.partial_temperatures(&self.masses, D);
        self.samples.time.push(sample_time);
        self.samples.partial_temperatures.extend_from_slice(&temperatures);
        self.samples.kurtosis.extend(moments.kurtosis(D));
        self.samples.collisions.extend_from_slice(&self.collisions);
        if self.total_collisions >= self.histogram_from_collisions {
            let bins = self.histogram_bins;
            let width = self.histogram_max_speed / bins as f64;
            for i in 0..s {
                let thermal_speed = (2.0 * temperatures[i] / self.masses[i]).sqrt();
                let scale = 1.0 / (thermal_speed * width);
                let range = self.range(i);
                let row = &mut self.histogram_counts[i * bins..(i + 1) * bins];
                for v in &self.velocities[range] {
                    let bin = squared(v).sqrt() * scale;
                    if bin < bins as f64 {
                        row[bin as usize] += 1;
                    } else {
                        self.histogram_overflow[i] += 1;
                    }
                }
            }
            self.histogram_samples += 1;
        }
        self.next_sample += 1;
        self.next_sample_time = self.next_sample as f64 * self.sample_interval;
    }

    /// Time of the next candidate event.
    fn next_event_time(&self) -> f64 {
        if self.batch.next < self.batch.len {
            self.batch.time[self.batch.next]
        } else {
            self.time + self.inverse_rate
        }
    }

    /// Runs until `collision_limit` collisions have been done in total, or until the next event
    /// would happen after `time_limit`, whichever comes first, taking the samples that fall
    /// in between. Returning and calling again continues the very same run (the pending
    /// candidates are part of the state).
    fn advance(&mut self, collision_limit: u64, time_limit: f64) -> Stop {
        loop {
            if self.total_collisions >= collision_limit {
                return Stop::Collisions;
            }
            if !(self.rate > 0.0 && self.rate.is_finite()) {
                return Stop::Stalled;
            }
            let event_time = self.next_event_time();
            if self.next_sample_time <= event_time && self.next_sample_time <= time_limit {
                let collisions = self.total_collisions - self.collisions_at_take;
                if crate::observables::oversampled(self.samples.time.len() as u64, collisions, self.velocities.len()) {
                    return Stop::Oversampled;
                }
                self.sample();
                continue;
            }
            if event_time > time_limit {
                return Stop::Time;
            }
            if self.total_collisions >= self.next_refresh {
                self.refresh();
                continue;
            }
            self.events(collision_limit.min(self.next_refresh), self.next_sample_time, time_limit);
        }
    }

    /// The event loop proper: candidates while fewer than `collision_limit` collisions are
    /// done, and the event time stays below `sample_time` and at or below `time_limit`.
    ///
    /// Candidates are drawn [`BATCH`] at a time ([`Batch`]): their kinds, particles and
    /// acceptance fractions first, then — from the velocities before any of them is performed
    /// — whether each would be accepted. They are then performed in order; a candidate whose
    /// particles took part in an earlier collision of the batch, or that involves a tail
    /// particle or is an excess candidate, is re-evaluated from the current state when its
    /// turn comes. This is exactly the sequential process (a candidate's acceptance depends
    /// only on its own two velocities and on quantities frozen for the batch), but the
    /// random draws, memory loads and acceptance tests of a batch run without waiting for each
    /// other or for mispredicted branches.
    fn events(&mut self, collision_limit: u64, sample_time: f64, time_limit: f64) {
        let DsmcEngine {
            rules,
            velocities,
            tail_position,
            majorants,
            kappa,
            kinds,
            columns,
            kind_weights,
            partner_cumulative,
            rate,
            inverse_rate,
            time,
            collisions,
            total_collisions,
            candidates,
            trials,
            batch,
            ahead,
            hemisphere,
            rng: engine_rng,
            ..
        } = self;
        let s = majorants.len();
        let velocities = &mut velocities[..];
        let tail_position = &mut tail_position[..];
        let rules = &rules[..];
        let kappa = &kappa[..];
        let kinds = &mut kinds[..];
        let columns = &mut columns[..];
        let kind_weights = &mut kind_weights[..];
        let partner_cumulative = &partner_cumulative[..];
        let collisions = &mut collisions[..];
        // A local copy of the generator, so that its state stays in registers.
        let mut generator = engine_rng.clone();
        let rng = &mut generator;
        let (mut now, mut r, mut inverse_r) = (*time, *rate, *inverse_rate);
        let (mut done, mut drawn, mut tried) = (*total_collisions, *candidates, *trials);

        // The first candidate of the batch whose time is at or past the stop.
        let stop_of = |batch: &Batch| {
            batch.time[..batch.len].partition_point(|&t| t < sample_time && t <= time_limit)
        };
        let mut stop = stop_of(batch);
        while done < collision_limit {
            if batch.next == batch.len {
                if !ahead.drawn {
                    ahead.draw(kinds, columns, velocities, now, inverse_r, rng);
                }
                std::mem::swap(batch, ahead);
                batch.test(velocities);
                ahead.draw(kinds, columns, velocities, batch.time[BATCH - 1], inverse_r, rng);
                stop = stop_of(batch);
            }
            // The next candidate that may collide; the ones before it are rejected.
            let remaining = batch.pending & (u64::MAX << batch.next);
            let k = if remaining == 0 { batch.len } else { remaining.trailing_zeros() as usize };
            if k >= stop {
                drawn += (stop - batch.next) as u64;
                if stop > batch.next {
                    now = batch.time[stop - 1];
                }
                batch.next = stop;
                break;
            }
            let last = k.min(batch.len - 1);
            // Debug builds check the batching: every candidate decided by the batch's own test
            // (skipped ones, and k if not careful) involves particles untouched since the fill.
            #[cfg(debug_assertions)]
            for q in batch.next..=last {
                if batch.a[q] != UNDRAWN && (q < k || batch.careful & (1 << q) == 0) {
                    assert!(
                        !batch.collided.contains(&batch.a[q]) && !batch.collided.contains(&batch.b[q]),
                        "candidate {q} of the batch was decided on stale velocities"
                    );
                }
            }
            drawn += (last + 1 - batch.next) as u64;
            now = batch.time[last];
            batch.next = last + 1;
            if k == batch.len {
                continue;
            }
            let bit = 1u64 << k;
            batch.pending &= !bit;

            debug_assert!((batch.kind[k] as usize) < kinds.len());
            // SAFETY: the batch's kinds are indices of `kinds` (Batch::draw).
            let kind = unsafe { kinds.get_unchecked(batch.kind[k] as usize) };
            let i = kind.i;
            let careful = batch.careful & bit != 0;
            // The particles, the partner species and, for the thinning, E_i/Ê_i (1 for bulk).
            let (a, b, j, thinning) = if careful && kind.excess {
                match excess_candidate(i, majorants, partner_cumulative, velocities, rng, &mut tried) {
                    Some(candidate) => candidate,
                    None => continue, // E_i = 0: the candidate is thinned away
                }
            } else {
                (batch.a[k] as usize, batch.b[k] as usize, kind.j, 1.0)
            };
            debug_assert!(a < velocities.len() && b < velocities.len() && i < s && j < s);
            // SAFETY: a and b are particles of species i and j, inside the particle array; i and
            // j are species.
            let (mut v1, mut v2) = unsafe { (*velocities.get_unchecked(a), *velocities.get_unchecked(b)) };
            let (mi, mj) = unsafe { (majorants.get_unchecked(i), majorants.get_unchecked(j)) };
            let (old_a2, old_b2) = (squared(&v1), squared(&v2));
            let (cap2_i, cap2_j) = (mi.cap2, mj.cap2);
            // The batch's test accepted the candidate with the bound C_i + C_j from the
            // current velocities; that is its exact bound unless a particle is in a tail.
            if careful || old_a2 > cap2_i || old_b2 > cap2_j {
                let bound = mi.cap + mj.cap + mi.excess_of(old_a2) + mj.excess_of(old_b2);
                let threshold = batch.fraction[k] * bound;
                // Thinning: accept with (E_i/Ê_i for excess candidates) × |g|/M_ab, in
                // squares (a = b gives g = 0: rejected).
                if threshold * threshold >= squared(&difference(&v1, &v2)) * thinning * thinning {
                    continue;
                }
            }

            // A collision, with ŝ of density (ŝ·ĝ)Θ(ŝ·ĝ)/B_1.
            let g = difference(&v1, &v2);
            let g_norm = squared(&g).sqrt();
            // SAFETY: i·s + j < s² = rules.len().
            let rule = unsafe { rules.get_unchecked(i * s + j) };
            if D == 3 {
                // ŝ = z ĝ + x e₁ + y e₂ has ŝ·g = z|g|, known before ŝ itself.
                let point = hemisphere.take(rng);
                let s_hat = normal_about(&g, g_norm, point);
                rule.collide_with_normal_g(&mut v1, &mut v2, &s_hat, point[2] * g_norm);
            } else {
                rule.collide(&mut v1, &mut v2, &collision_normal(&g, g_norm, rng));
            }
            // SAFETY: as above.
            unsafe {
                *velocities.get_unchecked_mut(a) = v1;
                *velocities.get_unchecked_mut(b) = v2;
            }
            batch.touched(k, a as u32, b as u32);
            #[cfg(debug_assertions)]
            batch.collided.extend([a as u32, b as u32]);
            let (new_a2, new_b2) = (squared(&v1), squared(&v2));
            // One branch for the tail bookkeeping of both particles (one in five collisions).
            let raised = if (old_a2 > cap2_i) | (new_a2 > cap2_i) | (old_b2 > cap2_j) | (new_b2 > cap2_j) {
                let raised_i = update_tail(&mut majorants[i], tail_position, a, old_a2, new_a2);
                update_tail(&mut majorants[j], tail_position, b, old_b2, new_b2) | raised_i
            } else {
                false
            };
            // SAFETY: i·s + j and j·s + i are below s².
            unsafe { *collisions.get_unchecked_mut(i.min(j) * s + i.max(j)) += 1 };
            done += 1;
            if raised {
                // New weights: the candidates drawn with the old ones are void.
                set_kinds(kinds, columns, kind_weights, majorants, kappa, &mut r, &mut inverse_r);
                batch.discard();
                ahead.discard();
                stop = 0;
                if !(r > 0.0 && r.is_finite()) {
                    break; // advance() reports the stall
                }
            }
        }
        (*time, *rate, *inverse_rate) = (now, r, inverse_r);
        (*total_collisions, *candidates, *trials) = (done, drawn, tried);
        *engine_rng = generator;
    }

    fn total_momentum(&self) -> Vec<f64> {
        let mut momentum = vec![0.0; D];
        for i in 0..self.species() {
            for v in &self.velocities[self.range(i)] {
                for k in 0..D {
                    momentum[k] += self.masses[i] * v[k];
                }
            }
        }
        momentum
    }
}

#[inline(always)]
fn squared<const D: usize>(v: &[f64; D]) -> f64 {
    let mut sum = 0.0;
    for c in v {
        sum += c * c;
    }
    sum
}

/// A DSMC run in 2 or 3 dimensions (see the module documentation for the method).
#[derive(Clone, Debug)]
pub enum Dsmc {
    Two(DsmcEngine<2>),
    Three(DsmcEngine<3>),
}

macro_rules! both {
    ($self:expr, $engine:ident => $body:expr) => {
        match $self {
            Dsmc::Two($engine) => $body,
            Dsmc::Three($engine) => $body,
        }
    };
}

impl Dsmc {
    /// Builds the initial state: Maxwellians at `config.initial_temperatures`, total momentum zero.
    pub fn new(mixture: &Mixture, config: &DsmcConfig) -> Result<Self, Error> {
        match mixture.dim {
            2 => Ok(Dsmc::Two(DsmcEngine::new(mixture, config)?)),
            3 => Ok(Dsmc::Three(DsmcEngine::new(mixture, config)?)),
            d => Err(Error::Invalid(format!("dim: must be 2 or 3, got {d}"))),
        }
    }

    /// Runs until `collision_limit` collisions in total are done or the next event would fall
    /// after `time_limit` (use `f64::INFINITY` for none). Samples falling in the interval are
    /// recorded. Cutting a run into several calls gives the same run as one call.
    pub fn advance(&mut self, collision_limit: u64, time_limit: f64) -> Stop {
        both!(self, e => e.advance(collision_limit, time_limit))
    }

    pub fn dim(&self) -> usize {
        match self {
            Dsmc::Two(_) => 2,
            Dsmc::Three(_) => 3,
        }
    }

    pub fn species(&self) -> usize {
        both!(self, e => e.species())
    }

    pub fn particles(&self) -> usize {
        both!(self, e => e.velocities.len())
    }

    /// Particles per species `N_i`.
    pub fn species_counts(&self) -> Vec<usize> {
        both!(self, e => e.majorants.iter().map(|m| m.count).collect())
    }

    /// Current time (that of the last majorant event).
    pub fn time(&self) -> f64 {
        both!(self, e => e.time)
    }

    pub fn total_collisions(&self) -> u64 {
        both!(self, e => e.total_collisions)
    }

    /// Collisions per species pair, s×s row-major, upper triangle (i ≤ j).
    pub fn collisions(&self) -> Vec<u64> {
        both!(self, e => e.collisions.clone())
    }

    /// Majorant events so far (accepted or not); `collisions / candidates` is the acceptance.
    /// Tail particles drawn while selecting excess candidates (diagnostic of the selection cost).
    pub fn selection_trials(&self) -> u64 {
        both!(self, e => e.trials)
    }

    pub fn candidates(&self) -> u64 {
        both!(self, e => e.candidates)
    }

    /// The density `n` the rates use ([`collision_density`]).
    pub fn density(&self) -> f64 {
        both!(self, e => e.density)
    }

    /// Velocities, flat (N·d), particles grouped by species in order.
    pub fn velocities_flat(&self) -> Vec<f64> {
        both!(self, e => e.velocities.iter().flatten().copied().collect())
    }

    /// The species of each particle, in the order of [`Dsmc::velocities_flat`].
    pub fn species_of(&self) -> Vec<u32> {
        both!(self, e => {
            let mut out = Vec::with_capacity(e.velocities.len());
            for (i, m) in e.majorants.iter().enumerate() {
                out.extend(std::iter::repeat_n(i as u32, m.count));
            }
            out
        })
    }

    /// `Σ_a m_a v_a`, length d.
    pub fn total_momentum(&self) -> Vec<f64> {
        both!(self, e => e.total_momentum())
    }

    /// Moments of the current state.
    pub fn moments(&self) -> SpeciesMoments {
        both!(self, e => e.moments())
    }

    pub fn samples(&self) -> &Samples {
        both!(self, e => &e.samples)
    }

    /// Hands over the samples recorded so far and starts a new list.
    pub fn take_samples(&mut self) -> Samples {
        both!(self, e => {
            e.collisions_at_take = e.total_collisions;
            std::mem::take(&mut e.samples)
        })
    }

    pub fn speed_histograms(&self) -> SpeedHistograms {
        both!(self, e => {
            let width = e.histogram_max_speed / e.histogram_bins as f64;
            SpeedHistograms {
                edges: (0..=e.histogram_bins).map(|k| k as f64 * width).collect(),
                counts: e.histogram_counts.clone(),
                overflow: e.histogram_overflow.clone(),
                samples: e.histogram_samples,
            }
        })
    }

    /// Bytes of state per particle: velocity and tail-list position.
    pub fn bytes_per_particle(&self) -> usize {
        self.dim() * std::mem::size_of::<f64>() + std::mem::size_of::<u32>()
    }
}
