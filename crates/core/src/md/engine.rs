//! The event-driven engine: particles, cell grid, event prediction and processing.
//!
//! Scheme (one event per particle, after Smallenburg, Eur. Phys. J. E 45, 22 (2022)):
//!
//! * Every particle stores the earliest collision it found among its candidates (partner,
//!   time, the partner's collision counter at prediction time) and the time of its next
//!   bookkeeping event. Its calendar key is the earlier of the two. The candidates are either
//!   the particles of its `3^d` neighbour cells, the bookkeeping event being the crossing into
//!   the next cell (cheapest for disks and dilute spheres), or its neighbour list, the event
//!   being the list rebuild when it reaches the edge of its shell (dense spheres; see
//!   [`super::neighbours`]).
//! * Clocks are lazy: a particle's position is stored at its own time `t_p` and brought up to
//!   date only when it takes part in an event.
//! * A collision event whose partner's counter has changed since the prediction is stale: the
//!   particle re-predicts. Validity argument: for any pair, whichever of the two changed its
//!   trajectory last has scanned the other with both current trajectories.
//! * A cell crossing scans only the newly adjacent layer of cells when the stored collision is
//!   still valid (it is the earliest over the old neighbourhood, which the scan never truncates
//!   at the crossing time), and the whole neighbourhood otherwise.
//! * Collision prediction rejects before any square root: `b = r·v ≥ 0` (receding), the lower
//!   bound `t ≥ (r²−σ²)/(−2b)` against the best time so far, and a negative discriminant.
//!   An approaching pair found at or inside contact collides at once (never in the past).
//!   The tests are coded with the branches the candidates of each kind of scan predict best
//!   (same decisions; see [`PairTest`]).
//! * Times are re-based (all clocks and keys shifted by the current time) every few `N` events,
//!   so that `t − t_p` keeps full precision over arbitrarily long runs.

use super::calendar::Calendar;
use super::measure::{Measurements, SampleInput};
use super::neighbours::NeighbourLists;
use crate::collision::PairRule;
use crate::util::prefetch;
use std::mem::MaybeUninit;
use crate::mixture::Mixture;
use rand_xoshiro::Xoshiro256PlusPlus;
use crate::error::Error;

/// No particle.
pub(crate) const NONE: u32 = u32::MAX;

/// How the initial configuration is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// Random sequential addition below [`RANDOM_PLACEMENT_LIMIT`], lattice and melting above.
    Auto,
    /// Random sequential addition (cell-accelerated).
    Random,
    /// Hexagonal/square (2D) or FCC/simple-cubic (3D) lattice, then melting.
    Lattice,
}

impl Placement {
    pub fn code(self) -> u8 {
        match self {
            Placement::Auto => 0,
            Placement::Random => 1,
            Placement::Lattice => 2,
        }
    }

    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Placement::Auto),
            1 => Some(Placement::Random),
            2 => Some(Placement::Lattice),
            _ => None,
        }
    }
}

/// Cap on cells per particle when `cells_per_particle` is 0. More, smaller cells mean more
/// cell crossings (events) but fewer candidates per scan. Per collision the cost is about
/// `X·(e + 3^{d−1}(c + t/m)) + 2·3^d(c + t/m)`, with `X ∝ λ/ℓ` crossings (free path λ, cell
/// side ℓ), `m` cells per particle, `e` the cost of an event, `c` of a cell visit and `t` of a
/// candidate test; measured (3D, φ = 0.002, N = 10⁴) `e ≈ 160 ns`, `t ≈ 20 ns`, so even dilute
/// cells should hold fewer than one particle in 3D. Measured optimum over φ = 0.001 … 0.45 and
/// N = 10⁴ … 10⁵ (docs/md.md): `max(0.5, 20φ)` in 2D (flat within ±5% over 0.35 … 1 when
/// dilute) and `clamp(4 + 200φ, 1, 8)` in 3D. Dense systems are limited by the σ_max cell side.
pub fn auto_cells_per_particle(dim: usize, phi: f64) -> f64 {
    if dim == 2 {
        (20.0 * phi).max(0.5)
    } else {
        (4.0 + 200.0 * phi).clamp(1.0, 8.0)
    }
}

/// The branch structure of [`MdEngine::pair_test`] (one set of decisions, three codings). A
/// mispredicted branch costs more than its pipeline flush: it also keeps the processor from
/// loading the next candidates ahead, so the best coding is the one whose branches are
/// predictable for the candidates a scan sees.
pub(crate) struct PairTest;

impl PairTest {
    /// Branch on `b ≥ 0` (receding), then on the lower bound: the branch on `b` is a coin flip
    /// (half the neighbours approach), the bound rejects most approaching candidates.
    pub const BRANCHING: u8 = 0;
    /// The tests beyond contact as one condition without branches; the division and square
    /// root are always paid.
    pub const BRANCHLESS: u8 = 1;
    /// The lower bound first, which also rejects every receding pair beyond contact: one branch,
    /// rarely taken once the best time is near. Neighbour-list scans start from the rebuild
    /// time, so it is near from the first candidate on (measured, spheres φ = 0.45: +21% at
    /// N = 10³ and +26% at 10⁴ against `BRANCHING`); for cells see [`cell_pair_test`].
    pub const BOUND_FIRST: u8 = 2;
}

/// The pair test of cell scans (same decisions; see [`PairTest`]). Measured (md_smoke,
/// N = 10⁴): branchless is faster than branching for spheres on cells at every φ (+10% at
/// φ = 0.002, +7% at 0.3) and for disks below φ ≈ 0.15 (+13% at 0.002, +4% at 0.1), slower
/// for denser disks (−5% at 0.2, −6% at 0.3), where the lower bound against a nearby earliest
/// collision rejects most candidates before the square root. The bound first beats branchless
/// for dense spheres (+11% at φ = 0.25, +10% at 0.3; +28% at 0.3, N = 10⁵) but not below
/// (−4% at 0.2, −1% at 0.1, −5% at 0.002), and is within ±2% of branching for dense disks.
pub fn cell_pair_test(dim: usize, phi: f64) -> u8 {
    if dim == 3 && phi >= 0.22 {
        PairTest::BOUND_FIRST
    } else if dim == 3 || phi < 0.15 {
        PairTest::BRANCHLESS
    } else {
        PairTest::BRANCHING
    }
}

/// Neighbour-list shell (units of σ_max) when `neighbour_shell` is negative; 0 means cell
/// crossings without lists. Measured (bench/bench_md.py, N = 10⁴): lists win from moderate
/// density on; the best shell shrinks with density (the list grows as `(σ + shell)^d`, rebuilds
/// become rarer as the shell grows).
pub fn auto_neighbour_shell(dim: usize, phi: f64) -> f64 {
    if dim == 3 && phi >= 0.32 {
        0.5
    } else {
        0.0
    }
}

/// Solid fraction up to which [`Placement::Auto`] uses random sequential addition: 0.45 for
/// disks, 0.30 for spheres (below the RSA jamming limits 0.547 and 0.384).
pub const RANDOM_PLACEMENT_LIMIT: [f64; 2] = [0.45, 0.30];

/// Run parameters. Times are in the unit of the system (lengths / velocities as given).
#[derive(Clone, Debug, PartialEq)]
pub struct MdConfig {
    /// Number of particles `N ≥ 2`; species counts from [`Mixture::species_counts`].
    pub particles: usize,
    /// Seed of the random initial state.
    pub seed: u64,
    /// Initial temperature `T = Σ x_i T_i` of the Maxwellian start (all species equal).
    pub temperature: f64,
    /// Time between samples of the time series (> 0).
    pub sample_interval: f64,
    pub placement: Placement,
    /// Elastic collisions per particle run after a lattice start, before time zero.
    pub melt_collisions_per_particle: f64,
    /// g_ij(r) is accumulated every `gr_every` samples (0: never).
    pub gr_every: u64,
    /// g_ij(r) is histogrammed on `[0, gr_range · σ_max]` ...
    pub gr_range: f64,
    /// ... in `gr_bins` bins.
    pub gr_bins: usize,
    /// At most `cells_per_particle · N` cells (bounds the grid when dilute); 0 chooses
    /// [`auto_cells_per_particle`].
    pub cells_per_particle: f64,
    /// Neighbour-list shell in units of σ_max: > 0 predicts collisions from neighbour lists
    /// (see [`super::neighbours`]), 0 from the cells with cell-crossing events, < 0 chooses
    /// [`auto_neighbour_shell`]. A shell too wide for the box is narrowed to fit three cells
    /// of `σ_max + shell` per side (no lists when that leaves less than 0.05 σ_max).
    pub neighbour_shell: f64,
}

impl MdConfig {
    /// Defaults for `particles` particles: seed 0, T = 1, samples every unit of time.
    pub fn new(particles: usize) -> Self {
        MdConfig {
            particles,
            seed: 0,
            temperature: 1.0,
            sample_interval: 1.0,
            placement: Placement::Auto,
            melt_collisions_per_particle: 50.0,
            gr_every: 10,
            gr_range: 3.0,
            gr_bins: 300,
            cells_per_particle: 0.0,
            neighbour_shell: -1.0,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        let err = |m: String| Err(Error::Invalid(m));
        if self.particles < 2 || self.particles >= NONE as usize {
            return err(format!("particles: must be in [2, {}), got {}", NONE, self.particles));
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return err(format!("temperature: must be finite and > 0, got {}", self.temperature));
        }
        if !(self.sample_interval.is_finite() && self.sample_interval > 0.0) {
            return err(format!("sample_interval: must be finite and > 0, got {}", self.sample_interval));
        }
        if !(self.melt_collisions_per_particle.is_finite() && self.melt_collisions_per_particle >= 0.0) {
            return err(format!(
                "melt_collisions_per_particle: must be finite and >= 0, got {}",
                self.melt_collisions_per_particle
            ));
        }
        if !(self.gr_range.is_finite() && self.gr_range > 1.0) {
            return err(format!("gr_range: must be > 1 (units of the largest diameter), got {}", self.gr_range));
        }
        if self.gr_bins == 0 || self.gr_bins > 1_000_000 {
            return err(format!("gr_bins: must be in [1, 1000000], got {}", self.gr_bins));
        }
        if !(self.cells_per_particle.is_finite() && self.cells_per_particle >= 0.0) {
            return err(format!("cells_per_particle: must be finite and >= 0 (0: automatic), got {}", self.cells_per_particle));
        }
        if !self.neighbour_shell.is_finite() {
            return err(format!("neighbour_shell: must be finite (< 0: automatic), got {}", self.neighbour_shell));
        }
        Ok(())
    }
}

/// Everything an event on a particle reads or writes, in two adjacent cache lines (aligned to
/// 128 bytes: the hardware fetches such a pair together). The first line holds what a scan
/// reads of every neighbour (position, velocity, clock, cell link, species), the second the
/// particle's own bookkeeping; one record instead of parallel arrays means one miss, not five,
/// for a particle an event touches once the state outgrows the caches.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(128))]
pub(crate) struct Particle<const D: usize> {
    /// Position at the particle's own time `time`, inside its cell up to rounding.
    pub pos: [f64; D],
    pub vel: [f64; D],
    pub time: f64,
    /// Next particle of the same cell (`NONE` ends the list).
    pub next: u32,
    pub species: u32,
    pub prediction: Prediction,
    /// Collisions the particle has taken part in (64-bit: never wraps).
    pub counter: u64,
    /// Cell coordinates.
    pub coord: [u32; D],
    /// Previous particle of the same cell (`NONE` for the first).
    pub prev: u32,
}

impl<const D: usize> Particle<D> {
    /// A particle at `pos` with velocity `vel`, at time 0, in no cell, with no prediction.
    pub fn new(pos: [f64; D], vel: [f64; D], species: u32) -> Self {
        Particle { pos, vel, time: 0.0, next: NONE, species, prediction: Prediction::EMPTY, counter: 0, coord: [0; D], prev: NONE }
    }
}

/// A particle's predictions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Prediction {
    /// Earliest collision found in the neighbourhood (infinite when none).
    pub collision_time: f64,
    /// Time of the particle's next bookkeeping event: it leaves its cell (cell crossings) or
    /// reaches the edge of its neighbour-list shell (neighbour lists).
    pub crossing_time: f64,
    /// The partner's collision counter when the collision was predicted.
    pub partner_counter: u64,
    /// The partner, or `NONE`.
    pub partner: u32,
    /// `2·axis + (1 if moving up)`.
    pub crossing: u32,
}

impl Prediction {
    const EMPTY: Prediction =
        Prediction { collision_time: f64::INFINITY, crossing_time: f64::INFINITY, partner_counter: 0, partner: NONE, crossing: 0 };

    #[inline(always)]
    pub fn key(&self) -> f64 {
        self.collision_time.min(self.crossing_time)
    }
}

/// The cubic periodic grid of cells: `n^d` cells of side `len ≥ σ_max`, `n ≥ 3`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Grid<const D: usize> {
    pub n: usize,
    pub len: f64,
    /// First particle of each cell.
    pub head: Vec<u32>,
}

impl<const D: usize> Grid<D> {
    #[inline(always)]
    pub fn index(&self, coord: &[u32; D]) -> usize {
        let mut index = 0usize;
        for k in (0..D).rev() {
            index = index * self.n + coord[k] as usize;
        }
        index
    }

    /// Cell coordinates of a position in `[0, L)^d` (clamped against rounding).
    pub fn coord_of(&self, pos: &[f64; D]) -> [u32; D] {
        std::array::from_fn(|k| ((pos[k] / self.len).floor().max(0.0) as usize).min(self.n - 1) as u32)
    }

    /// Calls `visit(cell, shift)` for the `3^d` cells around `coord` (or only the layer at offset
    /// `layer = (axis, ±1)`), with the shift that brings a particle of that cell to the periodic
    /// image nearest `coord`.
    #[inline(always)]
    pub fn for_each_neighbour(&self, coord: &[u32; D], box_len: f64, layer: Option<(usize, i32)>, mut visit: impl FnMut(usize, &[f64; D])) {
        // Per axis: the (up to) three cell coordinates, pre-multiplied by the axis stride, and
        // their image shifts.
        let mut offsets = [[(0usize, 0.0f64); 3]; D];
        let mut counts = [3usize; D];
        let mut stride = 1usize;
        for k in 0..D {
            let c = coord[k] as usize;
            let below = if c == 0 { ((self.n - 1) * stride, -box_len) } else { ((c - 1) * stride, 0.0) };
            let here = (c * stride, 0.0);
            let above = if c + 1 == self.n { (0, box_len) } else { ((c + 1) * stride, 0.0) };
            match layer {
                Some((axis, dir)) if axis == k => {
                    offsets[k][0] = if dir > 0 { above } else { below };
                    counts[k] = 1;
                }
                _ => offsets[k] = [below, here, above],
            }
            stride *= self.n;
        }
        // Nested loops, axis 0 fastest (an odometer over the digits cost 24% of the
        // instructions of a run at φ = 0.1 spheres).
        let mut shift = [0.0; D];
        if D == 2 {
            for &(py, sy) in &offsets[1][..counts[1]] {
                shift[1] = sy;
                for &(px, sx) in &offsets[0][..counts[0]] {
                    shift[0] = sx;
                    visit(px + py, &shift);
                }
            }
        } else {
            assert!(D == 3, "cells of {D} dimensions");
            for &(pz, sz) in &offsets[2][..counts[2]] {
                shift[2] = sz;
                for &(py, sy) in &offsets[1][..counts[1]] {
                    shift[1] = sy;
                    for &(px, sx) in &offsets[0][..counts[0]] {
                        shift[0] = sx;
                        visit(pz + py + px, &shift);
                    }
                }
            }
        }
    }

    /// Calls `visit(q, particle q, shift)` for every particle of the cells of
    /// [`Grid::for_each_neighbour`], in cell order, each cell's list from its head. `INTERLEAVED`
    /// walks the lists side by side instead, one particle of each per round, asking for every
    /// next particle (and calling `ask(q)` for the caller's own data of it) a round ahead: the
    /// misses of different cells then overlap instead of queueing behind each list's
    /// unpredictable end. That pays once the state outgrows the caches and costs its
    /// bookkeeping before.
    #[inline(always)]
    pub fn walk<const INTERLEAVED: bool>(
        &self,
        particles: &[Particle<D>],
        coord: &[u32; D],
        box_len: f64,
        layer: Option<(usize, i32)>,
        mut visit: impl FnMut(u32, &Particle<D>, &[f64; D]),
        mut ask: impl FnMut(u32),
    ) {
        if !INTERLEAVED {
            // The occupied cells are gathered without a branch (whether a cell is empty is a
            // coin flip when dilute), then walked.
            let mut firsts = [MaybeUninit::<u32>::uninit(); 27];
            let mut shifts = [MaybeUninit::<[f64; D]>::uninit(); 27];
            let mut occupied = 0usize;
            self.for_each_neighbour(coord, box_len, layer, |cell, shift| {
                let q = self.head[cell];
                firsts[occupied].write(q);
                shifts[occupied].write(*shift);
                occupied += (q != NONE) as usize;
            });
            for i in 0..occupied {
                // SAFETY: the entries below `occupied` are written.
                let (mut q, shift) = unsafe { (firsts[i].assume_init(), shifts[i].assume_init()) };
                loop {
                    let particle = &particles[q as usize];
                    visit(q, particle, &shift);
                    q = particle.next;
                    if q == NONE {
                        break;
                    }
                }
            }
            return;
        }
        // At most 3^d ≤ 27 lists; left uninitialised (zeroing them cost 10% of a dilute run).
        let mut cursor = [MaybeUninit::<u32>::uninit(); 27];
        let mut shifts = [MaybeUninit::<[f64; D]>::uninit(); 27];
        let mut live = 0usize;
        self.for_each_neighbour(coord, box_len, layer, |cell, shift| {
            let q = self.head[cell];
            // Without a branch, as above (an empty cell asks for particle 0, harmlessly).
            let asked = if q == NONE { 0 } else { q };
            prefetch(&particles[asked as usize]);
            ask(asked);
            cursor[live].write(q);
            shifts[live].write(*shift);
            live += (q != NONE) as usize;
        });
        while live > 0 {
            let mut i = 0;
            while i < live {
                // SAFETY: the entries below `live` are written.
                let (q, shift) = unsafe { (cursor[i].assume_init(), shifts[i].assume_init()) };
                let particle = &particles[q as usize];
                let next = particle.next;
                visit(q, particle, &shift);
                if next == NONE {
                    live -= 1;
                    cursor[i] = cursor[live];
                    shifts[i] = shifts[live];
                } else {
                    prefetch(&particles[next as usize]);
                    ask(next);
                    cursor[i].write(next);
                    i += 1;
                }
            }
        }
    }

    /// Calls `visit(cell)` for the first cell of every row (along axis 0) of the `3^d`
    /// neighbourhood, for prefetching the heads (a row's three heads are adjacent).
    #[inline(always)]
    pub fn for_each_row_start(&self, coord: &[u32; D], mut visit: impl FnMut(usize)) {
        let n = self.n;
        let below = |c: usize| if c == 0 { n - 1 } else { c - 1 };
        let above = |c: usize| if c + 1 == n { 0 } else { c + 1 };
        let x = below(coord[0] as usize);
        if D == 2 {
            let y = coord[1] as usize;
            for yy in [below(y), y, above(y)] {
                visit(x + n * yy);
            }
        } else {
            let (y, z) = (coord[1] as usize, coord[2] as usize);
            for zz in [below(z), z, above(z)] {
                for yy in [below(y), y, above(y)] {
                    visit(x + n * (yy + n * zz));
                }
            }
        }
    }

    /// The cells of [`Grid::for_each_neighbour`] collected.
    pub fn neighbours(&self, coord: &[u32; D], box_len: f64, layer: Option<(usize, i32)>, out: &mut Vec<(u32, [f64; D])>) {
        out.clear();
        self.for_each_neighbour(coord, box_len, layer, |cell, shift| out.push((cell as u32, *shift)));
    }
}

/// What a call to [`MdEngine::run`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOutcome {
    pub collisions: u64,
    pub events: u64,
    /// True when the calendar is empty (every particle at rest): nothing more can happen.
    pub frozen: bool,
    /// True when the run stopped because too many samples per collision were taken (see
    /// [`crate::observables::oversampled`]): the gas cools with no steady state.
    pub oversampled: bool,
}


/// Event-driven MD of a Δ-model mixture of hard disks (`D = 2`) or spheres (`D = 3`).
#[derive(Clone, Debug, PartialEq)]
pub struct MdEngine<const D: usize> {
    pub(crate) mixture: Mixture,
    pub(crate) config: MdConfig,
    /// `s×s` collision rules, row-major, `rules[i*s+j]` for species i hitting j.
    pub(crate) rules: Vec<PairRule>,
    /// `σ_ij²`, row-major.
    pub(crate) sigma2: Vec<f64>,
    pub(crate) box_len: f64,
    pub(crate) particles: Vec<Particle<D>>,
    pub(crate) grid: Grid<D>,
    pub(crate) calendar: Calendar,
    /// Current time relative to `origin`.
    pub(crate) now: f64,
    /// Absolute time of the last re-basing.
    pub(crate) origin: f64,
    pub(crate) events: u64,
    pub(crate) collisions: u64,
    /// Collisions per species pair, `s×s`, upper triangle (i ≤ j).
    pub(crate) pair_collisions: Vec<u64>,
    pub(crate) rng: Xoshiro256PlusPlus,
    pub(crate) measurements: Measurements,
    /// External (user-visible, fixed) id of each internal particle index; internal indices are
    /// renumbered in cell order at every re-basing for memory locality.
    pub(crate) ids: Vec<u32>,
    /// Neighbour lists (disabled: collisions predicted from the cells, with crossing events).
    pub(crate) lists: NeighbourLists<D>,
    /// Reused buffer of a list rebuild (N entries once used; its contents mean nothing between
    /// events).
    pub(crate) scratch: Spare<u32>,
    /// The previous particle array, reused by the next renumbering.
    pub(crate) spare: Spare<Particle<D>>,
    /// Where the prefetch pipeline stands in the buckets ahead.
    pub(crate) pipeline: Pipeline,
    pub(crate) codegen: Codegen,
}

/// The prefetch pipeline: whether it runs (a function of N, rebuilt with every engine) and its
/// cursors (hints only: ignored by equality and checkpoints; trajectories do not depend on
/// them, only the order of a neighbour list's entries does). Stage
/// `k` works on the bucket `AHEAD_CELLS[k]` (or `AHEAD_LISTS[k]`) after the current one, `per_event[k]` of its entries
/// per event, so that every stage is done `SPREAD` events into a bucket of ~16.
#[derive(Clone, Debug, Default)]
pub(crate) struct Pipeline {
    cursor: [usize; STAGES],
    per_event: [usize; STAGES],
    /// Whether the pipeline runs, and the cells' lists are walked interleaved
    /// ([`Grid::walk`]): only once the particle records outgrow [`LARGE_STATE_BYTES`].
    pub enabled: bool,
}

impl Pipeline {
    /// The pipeline of an engine of `particles` records of `record_bytes` each, on neighbour
    /// lists or on cells.
    pub fn new(particles: usize, record_bytes: usize, lists: bool) -> Self {
        let threshold = if lists { LARGE_STATE_BYTES_LISTS } else { LARGE_STATE_BYTES };
        Pipeline { enabled: particles * record_bytes > threshold, ..Pipeline::default() }
    }
}

impl PartialEq for Pipeline {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Which compilation of the collision searches runs (the candidate loops, about two thirds of
/// the instructions of an event): the wide one, compiled for x86-64 with AVX2 (three-operand
/// encodings: no register copies; 256-bit loads), when the processor has it, or the portable
/// one. Both do the same arithmetic in the same order (no fused multiply-add is enabled, and
/// Rust never contracts), so trajectories are bit-identical either way. Chosen per engine
/// (detected when it is built or loaded; tests run both); ignored by equality and checkpoints.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Codegen {
    pub wide: bool,
}

impl Codegen {
    /// The wide compilation where the processor supports it.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        let wide = std::is_x86_feature_detected!("avx")
            && std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("bmi1")
            && std::is_x86_feature_detected!("bmi2")
            && std::is_x86_feature_detected!("lzcnt")
            && std::is_x86_feature_detected!("popcnt");
        #[cfg(not(target_arch = "x86_64"))]
        let wide = false;
        Codegen { wide }
    }
}

impl PartialEq for Codegen {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

const STAGES: usize = 2;
/// Buckets ahead of the current one each stage works on, with cells and with neighbour lists
/// (whose second stage asks for ~15 lines per particle, which should not sit in the caches
/// long before use): measured +11% against the other choice at N = 3·10⁵ (spheres, φ = 0.45)
/// and +2% at 10⁶ (disks, φ = 0.3).
const AHEAD_CELLS: [u64; STAGES] = [3, 2];
const AHEAD_LISTS: [u64; STAGES] = [2, 1];
const SPREAD: usize = 8;

/// Particle records (bytes) beyond which the event loop prefetches ([`MdEngine::prefetch_step`],
/// a collision partner's first candidates) and walks the cells' lists interleaved
/// ([`Grid::walk`]): below, the state is in the caches and the hints only cost instructions.
/// Measured (md_smoke, median of 3 paired runs, both on against both off): N = 10³ spheres
/// φ = 0.1 ×0.83; N = 10⁴ (1.3 MB) spheres φ = 0.1 ×0.83, 0.45 (lists; since then see
/// [`LARGE_STATE_BYTES_LISTS`]) ×1.0, disks φ = 0.3 ×0.95; N = 3·10⁴ (3.8 MB) spheres φ = 0.1
/// ×1.22; N = 10⁵ ×1.5–1.8.
const LARGE_STATE_BYTES: usize = 2 << 20;

/// The same with neighbour lists, where an event reads ~12 listed records the pipeline can
/// ask for a bucket ahead: beyond the 512 KiB L2 of this project's machine. Measured in one
/// process (`examples/codegen_ab.rs`'s method: two copies of one engine on the same
/// trajectory, alternated, 16 rounds of 10 collisions per particle), pipeline on against off,
/// spheres φ = 0.45 on a slow host: N = 10³ (128 KiB) ×0.89, 3000 (384 KiB) ×0.99, 10⁴
/// (1.3 MB) ×1.22.
const LARGE_STATE_BYTES_LISTS: usize = 512 << 10;

/// A buffer kept only to be reused (its contents mean nothing): a renumbering permutes the
/// particles into it and swaps, instead of allocating (and the kernel zeroing, and backing
/// with huge pages) a fresh array every time, which cost as much system time as the
/// renumbering itself at N = 10⁶. Ignored by equality and checkpoints.
#[derive(Clone, Debug, Default)]
pub(crate) struct Spare<T>(pub Vec<T>);

impl<T> PartialEq for Spare<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<T> Spare<T> {
    /// The kept buffer emptied, or a fresh one (huge pages) if it cannot hold `n` items.
    pub fn take(&mut self, n: usize) -> Vec<T> {
        let mut buffer = std::mem::take(&mut self.0);
        if buffer.capacity() < n {
            buffer = huge_page_vec(n);
        }
        buffer.clear();
        buffer
    }
}

/// One field of four particle records in the lanes of an AVX register (lane l from `o[l]`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn gather<const D: usize>(o: &[&Particle<D>; 4], field: impl Fn(&Particle<D>) -> f64) -> std::arch::x86_64::__m256d {
    std::arch::x86_64::_mm256_set_pd(field(o[3]), field(o[2]), field(o[1]), field(o[0]))
}

/// The periodic image of a coordinate difference `x` nearest to 0 (for |x| < 3L/2).
#[inline(always)]
fn minimum_image(x: f64, box_len: f64) -> f64 {
    if x > 0.5 * box_len {
        x - box_len
    } else if x < -0.5 * box_len {
        x + box_len
    } else {
        x
    }
}

/// An empty vector with room for `n` items, backed by huge pages when large (the event loop's
/// random accesses then miss the TLB far less once the state outgrows the caches).
pub(crate) fn huge_page_vec<T>(n: usize) -> Vec<T> {
    let mut vec = Vec::with_capacity(n);
    crate::util::advise_huge_pages(vec.spare_capacity_mut());
    vec
}

/// A copy of `items` backed by huge pages when large (see [`huge_page_vec`]): arrays built
/// elsewhere (the initial placement, a checkpoint) would otherwise run the event loop on small
/// pages until, and every second renumbering after, they are swapped with a spare.
pub(crate) fn huge_page_copy<T: Copy>(items: &[T]) -> Vec<T> {
    let mut vec = huge_page_vec(items.len());
    vec.extend_from_slice(items);
    vec
}

/// `n` copies of `value`, backed by huge pages when large (see [`huge_page_vec`]).
pub(crate) fn huge_page_filled<T: Clone>(n: usize, value: T) -> Vec<T> {
    let mut vec = huge_page_vec(n);
    vec.resize(n, value);
    vec
}

/// Squared cosine between `r` and `v` at contact below which a contact is a rounding-level graze
/// and not a collision (the overlap it allows is ~1e-24 σ).
const GRAZING: f64 = 1e-24;

/// Events between time re-basings (and renumberings), in units of N (at least 1024 events).
const REBASE_EVERY_N: u64 = 8;

impl<const D: usize> MdEngine<D> {
    /// Builds the initial state (placement, Maxwellian velocities with zero total momentum,
    /// melting after a lattice start) and predicts every particle's first event.
    pub fn new(mixture: &Mixture, config: MdConfig) -> Result<Self, Error> {
        if mixture.dim != D {
            return Err(Error::Invalid(format!("dim: the mixture has dim = {}, the engine {}", mixture.dim, D)));
        }
        config.validate()?;
        if !(mixture.phi > 0.0) {
            return Err(Error::Invalid(format!("phi: MD needs a solid fraction > 0, got {}", mixture.phi)));
        }
        super::init::build(mixture, config)
    }

    /// Assembles an engine around placed particles (used by the initial-state builder).
    pub(crate) fn assemble(
        mixture: &Mixture,
        config: MdConfig,
        box_len: f64,
        grid_n: usize,
        particles: Vec<Particle<D>>,
        rng: Xoshiro256PlusPlus,
        rules: Vec<PairRule>,
    ) -> Self {
        let s = mixture.species();
        let sigma2 = (0..s * s)
            .map(|k| {
                let sigma = mixture.sigma_ij(k / s, k % s);
                sigma * sigma
            })
            .collect();
        let n = particles.len();
        let sigma_max = mixture.diameters.iter().cloned().fold(0.0, f64::max);
        let requested = if config.neighbour_shell < 0.0 { auto_neighbour_shell(D, mixture.phi) } else { config.neighbour_shell };
        // Narrowed to fit three cells of σ_max + shell per side.
        let shell = (requested * sigma_max).min(box_len / (3.0 * (1.0 + 1e-9)) - sigma_max);
        let (lists, grid_n) = if shell >= 0.05 * sigma_max {
            let sigma: Vec<f64> = (0..s * s).map(|k| mixture.sigma_ij(k / s, k % s)).collect();
            let grid_n = Self::grid_size(box_len, sigma_max + shell, n, config.cells_per_particle, mixture.phi)
                .expect("the shell was narrowed to fit three cells");
            (NeighbourLists::new(n, shell, &sigma), grid_n)
        } else {
            (NeighbourLists::none(), grid_n)
        };
        let grid = Grid { n: grid_n, len: box_len / grid_n as f64, head: huge_page_filled(grid_n.pow(D as u32), NONE) };
        let measurements = Measurements::new(mixture, &config, box_len, n);
        let pipeline = Pipeline::new(n, std::mem::size_of::<Particle<D>>(), lists.enabled());
        let mut engine = MdEngine {
            mixture: mixture.clone(),
            config,
            rules,
            sigma2,
            box_len,
            particles: huge_page_copy(&particles),
            grid,
            calendar: Calendar::new(&[]),
            now: 0.0,
            origin: 0.0,
            events: 0,
            collisions: 0,
            pair_collisions: vec![0; s * s],
            rng,
            measurements,
            ids: (0..n as u32).collect(),
            lists,
            scratch: Spare(Vec::new()),
            spare: Spare(Vec::new()),
            pipeline,
            codegen: Codegen::detect(),
        };
        for p in 0..n {
            let coord = engine.grid.coord_of(&engine.particles[p].pos);
            engine.particles[p].coord = coord;
            engine.insert_in_cell(p);
        }
        if engine.lists.enabled() {
            for p in 0..n {
                engine.lists.centre[p] = engine.particles[p].pos;
            }
        }
        engine.predict_all();
        engine.renumber_in_cell_order();
        engine.measurements.reset_energy(engine.kinetic_energy(), 0.0);
        engine
    }

    /// Number of cells per side for a box of side `box_len`: cells at least `σ_max` wide, at
    /// least 3 per side, at most `cells_per_particle · N` in all.
    pub(crate) fn grid_size(box_len: f64, sigma_max: f64, particles: usize, cells_per_particle: f64, phi: f64) -> Result<usize, Error> {
        let by_size = (box_len / (sigma_max * (1.0 + 1e-9))).floor() as usize;
        let cells_per_particle = if cells_per_particle == 0.0 { auto_cells_per_particle(D, phi) } else { cells_per_particle };
        let by_count = ((cells_per_particle * particles as f64).powf(1.0 / D as f64)).floor() as usize;
        let n = by_size.min(by_count.max(3));
        if n < 3 {
            return Err(Error::Invalid(format!(
                "particles: the box (side {box_len:.4} = {:.3} largest diameters) must hold at least 3 cells per side; use more particles",
                box_len / sigma_max
            )));
        }
        Ok(n)
    }

    /// Predicts every particle's events from scratch and builds the calendar.
    pub(crate) fn predict_all(&mut self) {
        let n = self.particles.len();
        for p in 0..n {
            self.particles[p].time = self.now;
        }
        if self.lists.enabled() {
            for p in 0..n {
                self.collect_list(p);
            }
        }
        for p in 0..n {
            self.particles[p].prediction = Prediction::EMPTY;
            self.predict_move(p);
            self.predict_collision_full(p);
        }
        let keys: Vec<f64> = self.particles.iter().map(|e| e.prediction.key()).collect();
        self.calendar = Calendar::new(&keys);
    }

    // -- cells ---------------------------------------------------------------------------------

    #[inline]
    fn insert_in_cell(&mut self, p: usize) {
        let cell = self.grid.index(&self.particles[p].coord);
        let first = self.grid.head[cell];
        self.particles[p].next = first;
        if first != NONE {
            self.particles[first as usize].prev = p as u32;
        }
        self.particles[p].prev = NONE;
        self.grid.head[cell] = p as u32;
    }

    #[inline]
    fn remove_from_cell(&mut self, p: usize) {
        let prev = self.particles[p].prev;
        let next = self.particles[p].next;
        if prev == NONE {
            let cell = self.grid.index(&self.particles[p].coord);
            self.grid.head[cell] = next;
        } else {
            self.particles[prev as usize].next = next;
        }
        if next != NONE {
            self.particles[next as usize].prev = prev;
        }
    }

    // -- prediction ----------------------------------------------------------------------------

    /// Brings particle `p` to the current time.
    #[inline(always)]
    fn advance(&mut self, p: usize) {
        let particle = &mut self.particles[p];
        let dt = self.now - particle.time;
        for k in 0..D {
            particle.pos[k] += particle.vel[k] * dt;
        }
        particle.time = self.now;
    }

    /// Time of `p`'s (up to date) next bookkeeping event: its list rebuild or cell crossing.
    #[inline]
    fn predict_move(&mut self, p: usize) {
        if self.lists.enabled() {
            self.predict_rebuild(p);
        } else {
            self.predict_crossing(p);
        }
    }

    /// Time at which `p` (up to date) reaches the edge of its shell, `|x + v t − c| = shell/2`,
    /// never before now.
    #[inline]
    fn predict_rebuild(&mut self, p: usize) {
        let particle = &self.particles[p];
        let centre = &self.lists.centre[p];
        let (mut a, mut b, mut c) = (0.0, 0.0, -self.lists.half_shell2);
        for k in 0..D {
            let d = particle.pos[k] - centre[k];
            a += particle.vel[k] * particle.vel[k];
            b += d * particle.vel[k];
            c += d * d;
        }
        let t = if c >= 0.0 {
            0.0
        } else if a == 0.0 {
            f64::INFINITY
        } else {
            // The positive root of a t² + 2b t + c = 0 (c < 0), without cancellation.
            let root = (b * b - a * c).sqrt();
            if b > 0.0 {
                -c / (b + root)
            } else {
                (root - b) / a
            }
        };
        self.particles[p].prediction.crossing_time = self.now + t;
    }

    /// Time at which `p` (up to date) leaves its cell, never before now.
    #[inline]
    fn predict_crossing(&mut self, p: usize) {
        let particle = &self.particles[p];
        let coord = &self.particles[p].coord;
        let mut best = f64::INFINITY;
        let mut code = 0u32;
        // Selects, not branches: the sign of each velocity component is a coin flip.
        for k in 0..D {
            let v = particle.vel[k];
            let c = coord[k] as usize;
            let up = v > 0.0;
            let face = c + up as usize;
            let boundary = if face == self.grid.n { self.box_len } else { face as f64 * self.grid.len };
            let t = (boundary - particle.pos[k]) / v;
            let t = if v == 0.0 { f64::INFINITY } else { t };
            let earlier = t < best;
            best = if earlier { t } else { best };
            code = if earlier { 2 * k as u32 + up as u32 } else { code };
        }
        let prediction = &mut self.particles[p].prediction;
        prediction.crossing_time = self.now + best.max(0.0);
        prediction.crossing = code;
    }

    /// The contact test of `p` against `q` at separation `r = r_p − r_q` and relative velocity
    /// `v = v_p − v_q`: improves `(best, partner)` (relative time) when they touch earlier.
    /// Rejects before any square root: receding (`b = r·v ≥ 0`), the lower bound
    /// `t ≥ (r² − σ²)/(−2b)` against `best`, a negative discriminant. An approaching pair at or
    /// inside contact collides at once (unless the approach is tangential to rounding, which
    /// would not separate it); ties at time 0 go to the lower index.
    ///
    /// The three `TEST`s make exactly the same decisions from the same arithmetic and differ
    /// only in their branches ([`PairTest`]).
    #[inline(always)]
    fn pair_test<const TEST: u8>(r: &[f64; D], v: &[f64; D], sigma2: f64, q: u32, best: &mut f64, partner: &mut u32) {
        if TEST == PairTest::BRANCHLESS {
            let (mut b, mut r2, mut v2) = (0.0, 0.0, 0.0);
            for k in 0..D {
                b += r[k] * v[k];
                r2 += r[k] * r[k];
                v2 += v[k] * v[k];
            }
            let gap = r2 - sigma2;
            if gap <= 0.0 {
                if b < 0.0 && b * b > GRAZING * r2 * v2 && (0.0 < *best || (0.0 == *best && q < *partner)) {
                    *best = 0.0;
                    *partner = q;
                }
                return;
            }
            let discriminant = b * b - v2 * gap;
            let t = gap / (-b + discriminant.max(0.0).sqrt());
            let earlier = (t < *best) | ((t == *best) & (q < *partner));
            let hit = (b < 0.0) & (gap < -2.0 * b * *best) & (discriminant > GRAZING * sigma2 * v2) & earlier;
            if hit {
                *best = t;
                *partner = q;
            }
            return;
        }
        let mut b = 0.0;
        let mut r2 = 0.0;
        let gap;
        if TEST == PairTest::BOUND_FIRST {
            for k in 0..D {
                b += r[k] * v[k];
                r2 += r[k] * r[k];
            }
            gap = r2 - sigma2;
            // Beyond contact the lower bound decides alone: with best ≥ 0, `−2b·best` is
            // positive (or +∞) only when the pair approaches (b < 0), and ≤ 0 or NaN otherwise.
            if !(gap < -2.0 * b * *best || gap <= 0.0) {
                return;
            }
        } else {
            for k in 0..D {
                b += r[k] * v[k];
            }
            if b >= 0.0 {
                return;
            }
            for k in 0..D {
                r2 += r[k] * r[k];
            }
            gap = r2 - sigma2;
            if !(gap <= 0.0 || gap < -2.0 * b * *best) {
                return;
            }
        }
        let mut v2 = 0.0;
        for k in 0..D {
            v2 += v[k] * v[k];
        }
        if gap <= 0.0 {
            if b < 0.0 && b * b > GRAZING * r2 * v2 && (0.0 < *best || (0.0 == *best && q < *partner)) {
                *best = 0.0;
                *partner = q;
            }
            return;
        }
        let discriminant = b * b - v2 * gap;
        // discriminant = (r·v)² at contact: a contact whose normal velocity is at rounding
        // level is no collision.
        if discriminant > GRAZING * sigma2 * v2 {
            let t = gap / (-b + discriminant.sqrt());
            if t < *best || (t == *best && q < *partner) {
                *best = t;
                *partner = q;
            }
        }
    }

    /// Scans the given cells for the earliest collision of `p` (up to date) before `best`
    /// (relative time). Returns the improved `(best, partner)`.
    #[inline]
    fn scan(&self, p: usize, layer: Option<(usize, i32)>, best: f64, partner: u32) -> (f64, u32) {
        const BRANCHING: u8 = PairTest::BRANCHING;
        const BRANCHLESS: u8 = PairTest::BRANCHLESS;
        const BOUND_FIRST: u8 = PairTest::BOUND_FIRST;
        match (cell_pair_test(D, self.mixture.phi), self.pipeline.enabled) {
            (BRANCHLESS, true) => self.scan_cells::<BRANCHLESS, true>(p, layer, best, partner),
            (BRANCHLESS, false) => self.scan_cells::<BRANCHLESS, false>(p, layer, best, partner),
            (BOUND_FIRST, true) => self.scan_cells::<BOUND_FIRST, true>(p, layer, best, partner),
            (BOUND_FIRST, false) => self.scan_cells::<BOUND_FIRST, false>(p, layer, best, partner),
            (_, true) => self.scan_cells::<BRANCHING, true>(p, layer, best, partner),
            (_, false) => self.scan_cells::<BRANCHING, false>(p, layer, best, partner),
        }
    }

    #[inline(never)]
    fn scan_cells<const TEST: u8, const INTERLEAVED: bool>(
        &self,
        p: usize,
        layer: Option<(usize, i32)>,
        best: f64,
        partner: u32,
    ) -> (f64, u32) {
        #[cfg(target_arch = "x86_64")]
        if self.codegen.wide {
            // SAFETY: `wide` only where the processor has the features (`Codegen::detect`).
            return unsafe { self.scan_cells_wide::<TEST, INTERLEAVED>(p, layer, best, partner) };
        }
        self.scan_cells_portable::<TEST, INTERLEAVED>(p, layer, best, partner)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,avx2,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn scan_cells_wide<const TEST: u8, const INTERLEAVED: bool>(
        &self,
        p: usize,
        layer: Option<(usize, i32)>,
        best: f64,
        partner: u32,
    ) -> (f64, u32) {
        self.scan_cells_portable::<TEST, INTERLEAVED>(p, layer, best, partner)
    }

    #[inline(always)]
    fn scan_cells_portable<const TEST: u8, const INTERLEAVED: bool>(
        &self,
        p: usize,
        layer: Option<(usize, i32)>,
        mut best: f64,
        mut partner: u32,
    ) -> (f64, u32) {
        let me = self.particles[p];
        let row = me.species as usize * self.mixture.species();
        let visit = |q: u32, other: &Particle<D>, shift: &[f64; D]| {
            if q as usize != p {
                let dt = self.now - other.time;
                let mut r = [0.0; D];
                let mut v = [0.0; D];
                for k in 0..D {
                    r[k] = me.pos[k] - (other.pos[k] + other.vel[k] * dt) - shift[k];
                    v[k] = me.vel[k] - other.vel[k];
                }
                Self::pair_test::<TEST>(&r, &v, self.sigma2[row + other.species as usize], q, &mut best, &mut partner);
            }
        };
        self.grid.walk::<INTERLEAVED>(&self.particles, &me.coord, self.box_len, layer, visit, |_| {});
        (best, partner)
    }

    /// Scans `p`'s (up to date) neighbour list for its earliest collision. Positions stay
    /// within half a shell of centres in `[0, L)`, so one image shift finds the nearest image.
    #[inline]
    fn scan_list(&self, p: usize) -> (f64, u32) {
        // Listed centres are in the cells next to `p`'s: away from the box's faces, with at
        // least 4 cells per side, every separation is below one cell + shell < L/2, where the
        // image shift changes nothing (same numbers, 1/3 fewer instructions per candidate).
        let n = self.grid.n as u32;
        let interior = n >= 4 && self.particles[p].coord.iter().all(|&c| c >= 1 && c + 2 <= n);
        #[cfg(target_arch = "x86_64")]
        if self.codegen.wide {
            // SAFETY: `wide` only where the processor has the features (`Codegen::detect`).
            return unsafe {
                if interior {
                    self.scan_list_wide::<false>(p)
                } else {
                    self.scan_list_wide::<true>(p)
                }
            };
        }
        if interior {
            self.scan_list_with::<false>(p)
        } else {
            self.scan_list_with::<true>(p)
        }
    }

    /// Separation `r = r_p − r_q` (nearest image if `IMAGES`), relative velocity and `σ_pq²`
    /// of `p` (up to date, its record `me`) and its listed `q`.
    #[inline(always)]
    fn list_candidate<const IMAGES: bool>(&self, me: &Particle<D>, q: u32, sigma2_row: &[f64]) -> ([f64; D], [f64; D], f64) {
        debug_assert!((q as usize) < self.particles.len());
        // SAFETY: list entries are particle indices (so built, validated when a checkpoint
        // is loaded, checked by `check_lists`); the bounds checks cost two
        // compare-and-branch pairs per candidate in the hottest loop.
        let other = unsafe { self.particles.get_unchecked(q as usize) };
        debug_assert!((other.species as usize) < sigma2_row.len());
        // SAFETY: species are below `s` (so built, validated when a checkpoint is loaded).
        let sigma2 = unsafe { *sigma2_row.get_unchecked(other.species as usize) };
        let dt = self.now - other.time;
        let mut r = [0.0; D];
        let mut v = [0.0; D];
        for k in 0..D {
            let x = me.pos[k] - (other.pos[k] + other.vel[k] * dt);
            r[k] = if IMAGES { minimum_image(x, self.box_len) } else { x };
            v[k] = me.vel[k] - other.vel[k];
        }
        (r, v, sigma2)
    }

    /// The search starts from `p`'s (already predicted) rebuild time, after Smallenburg's
    /// EDMD: a collision after it is never used (the rebuild predicts afresh), and the lower
    /// bound of [`MdEngine::pair_test`] then rejects most candidates before any division.
    #[inline(always)]
    fn scan_list_with<const IMAGES: bool>(&self, p: usize) -> (f64, u32) {
        let me = self.particles[p];
        let s = self.mixture.species();
        let row = me.species as usize * s;
        let (mut best, mut partner) = (me.prediction.crossing_time - self.now, NONE);
        let sigma2_row = &self.sigma2[row..row + s];
        for &q in self.lists.of(p) {
            let (r, v, sigma2) = self.list_candidate::<IMAGES>(&me, q, sigma2_row);
            Self::pair_test::<{ PairTest::BOUND_FIRST }>(&r, &v, sigma2, q, &mut best, &mut partner);
        }
        (best, partner)
    }

    /// [`MdEngine::scan_list_with`] with the pair test's bound evaluated for four candidates
    /// at once, in the lanes of AVX registers: the same operations in the same order per lane
    /// (so the same numbers). The few candidates that pass it are tested one by one, in list
    /// order, with the best so far; the bound was evaluated with the best at the start of the
    /// group, which is no earlier, and passes every candidate the later best would.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,avx2,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn scan_list_wide<const IMAGES: bool>(&self, p: usize) -> (f64, u32) {
        use std::arch::x86_64::*;
        let me = self.particles[p];
        let s = self.mixture.species();
        let row = me.species as usize * s;
        let (mut best, mut partner) = (me.prediction.crossing_time - self.now, NONE);
        let sigma2_row = &self.sigma2[row..row + s];
        let list = self.lists.of(p);
        let mut groups = list.chunks_exact(4);
        let now = _mm256_set1_pd(self.now);
        let half = _mm256_set1_pd(0.5 * self.box_len);
        let minus_half = _mm256_set1_pd(-0.5 * self.box_len);
        let box_len = _mm256_set1_pd(self.box_len);
        let zero = _mm256_setzero_pd();
        for group in &mut groups {
            // SAFETY: list entries are particle indices and species below `s` (see
            // `list_candidate`).
            let o: [&Particle<D>; 4] = std::array::from_fn(|l| self.particles.get_unchecked(group[l] as usize));
            let dt = _mm256_sub_pd(now, gather(&o, |e| e.time));
            let (mut b, mut r2) = (zero, zero);
            let mut separation = [zero; D];
            let mut velocity = [zero; D];
            for k in 0..D {
                let vel = gather(&o, |e| e.vel[k]);
                let mut x = _mm256_sub_pd(_mm256_set1_pd(me.pos[k]), _mm256_add_pd(gather(&o, |e| e.pos[k]), _mm256_mul_pd(vel, dt)));
                if IMAGES {
                    // minimum_image: x − L above L/2, x + L below −L/2 (exclusive).
                    let below = _mm256_cmp_pd::<_CMP_LT_OQ>(x, minus_half);
                    let above = _mm256_cmp_pd::<_CMP_GT_OQ>(x, half);
                    x = _mm256_blendv_pd(x, _mm256_add_pd(x, box_len), below);
                    x = _mm256_blendv_pd(x, _mm256_sub_pd(x, box_len), above);
                }
                let v = _mm256_sub_pd(_mm256_set1_pd(me.vel[k]), vel);
                separation[k] = x;
                velocity[k] = v;
                b = _mm256_add_pd(b, _mm256_mul_pd(x, v));
                r2 = _mm256_add_pd(r2, _mm256_mul_pd(x, x));
            }
            let sigma2 = gather(&o, |e| *sigma2_row.get_unchecked(e.species as usize));
            let gap = _mm256_sub_pd(r2, sigma2);
            let lower = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(-2.0), b), _mm256_set1_pd(best));
            let pass = _mm256_or_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(gap, lower), _mm256_cmp_pd::<_CMP_LE_OQ>(gap, zero));
            let mut lanes = _mm256_movemask_pd(pass) as u32;
            if lanes != 0 {
                // About one candidate in five passes: its lanes are read back, not recomputed.
                let mut r = [[0.0; 4]; D];
                let mut v = [[0.0; 4]; D];
                let mut sigma2_lanes = [0.0; 4];
                for k in 0..D {
                    _mm256_storeu_pd(r[k].as_mut_ptr(), separation[k]);
                    _mm256_storeu_pd(v[k].as_mut_ptr(), velocity[k]);
                }
                _mm256_storeu_pd(sigma2_lanes.as_mut_ptr(), sigma2);
                while lanes != 0 {
                    let l = lanes.trailing_zeros() as usize;
                    lanes &= lanes - 1;
                    let (r, v) = (std::array::from_fn(|k| r[k][l]), std::array::from_fn(|k| v[k][l]));
                    Self::pair_test::<{ PairTest::BOUND_FIRST }>(&r, &v, sigma2_lanes[l], group[l], &mut best, &mut partner);
                }
            }
        }
        for &q in groups.remainder() {
            let (r, v, sigma2) = self.list_candidate::<IMAGES>(&me, q, sigma2_row);
            Self::pair_test::<{ PairTest::BOUND_FIRST }>(&r, &v, sigma2, q, &mut best, &mut partner);
        }
        (best, partner)
    }

    /// Fills `p`'s (empty) list with every particle whose sphere overlaps `p`'s (centres
    /// closer than `σ_pq + shell`), from the cells around `p`'s centre; one-sided (the caller
    /// keeps the lists symmetric).
    fn collect_list(&mut self, p: usize) {
        #[cfg(target_arch = "x86_64")]
        if self.codegen.wide {
            // SAFETY: `wide` only where the processor has the features (`Codegen::detect`).
            return unsafe { self.collect_list_wide(p) };
        }
        self.collect_list_portable(p)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,avx2,bmi1,bmi2,lzcnt,popcnt")]
    unsafe fn collect_list_wide(&mut self, p: usize) {
        self.collect_list_portable(p)
    }

    #[inline(always)]
    fn collect_list_portable(&mut self, p: usize) {
        // Every candidate is written and the count advanced only for a listed one: no branch on
        // the distance (about one candidate in six is listed, a branch mispredicted often).
        let mut found = std::mem::take(&mut self.scratch.0);
        found.resize(self.particles.len(), NONE);
        let mut count = 0;
        let centre = self.lists.centre[p];
        let s = self.mixture.species();
        let row = self.particles[p].species as usize * s;
        let visit = |q: u32, other: &Particle<D>, shift: &[f64; D]| {
            let c = &self.lists.centre[q as usize];
            let mut d2 = 0.0;
            for k in 0..D {
                let x = centre[k] - c[k] - shift[k];
                d2 += x * x;
            }
            found[count] = q;
            count += ((d2 < self.lists.cutoff2[row + other.species as usize]) & (q as usize != p)) as usize;
        };
        let coord = &self.particles[p].coord;
        if self.pipeline.enabled {
            let ask = |q: u32| prefetch(&self.lists.centre[q as usize]);
            self.grid.walk::<true>(&self.particles, coord, self.box_len, None, visit, ask);
        } else {
            self.grid.walk::<false>(&self.particles, coord, self.box_len, None, visit, |_| {});
        }
        for &q in &found[..count] {
            self.lists.push(p, q);
        }
        self.scratch.0 = found;
    }

    /// `p` (up to date) reached the edge of its shell: new centre at its position (wrapped
    /// into the box), new cell, new list (kept symmetric), new predictions. Its trajectory and
    /// counter do not change, so other particles' predictions stay valid.
    fn rebuild(&mut self, p: usize) {
        let particle = &mut self.particles[p];
        for k in 0..D {
            let x = &mut particle.pos[k];
            if *x < 0.0 {
                *x += self.box_len;
                if *x >= self.box_len {
                    *x = 0.0;
                }
            } else if *x >= self.box_len {
                *x -= self.box_len;
            }
        }
        self.lists.centre[p] = particle.pos;
        let start = p * self.lists.capacity;
        for i in 0..self.lists.len[p] as usize {
            let q = self.lists.entries[start + i] as usize;
            self.lists.remove(q, p as u32);
        }
        self.lists.len[p] = 0;
        self.remove_from_cell(p);
        self.particles[p].coord = self.grid.coord_of(&self.lists.centre[p]);
        self.insert_in_cell(p);
        self.collect_list(p);
        for i in 0..self.lists.len[p] as usize {
            let q = self.lists.entries[p * self.lists.capacity + i] as usize;
            self.lists.push(q, p as u32);
        }
        self.predict_rebuild(p);
        self.predict_collision_full(p);
    }

    /// Stores the collision found by a scan.
    #[inline]
    fn store_collision(&mut self, p: usize, best: f64, partner: u32) {
        let counter = if partner == NONE { 0 } else { self.particles[partner as usize].counter };
        let prediction = &mut self.particles[p].prediction;
        prediction.partner = partner;
        prediction.partner_counter = counter;
        prediction.collision_time = if partner == NONE { f64::INFINITY } else { self.now + best };
    }

    /// Earliest collision of `p` (up to date) over its whole neighbourhood.
    fn predict_collision_full(&mut self, p: usize) {
        let (best, partner) = if self.lists.enabled() { self.scan_list(p) } else { self.scan(p, None, f64::INFINITY, NONE) };
        self.store_collision(p, best, partner);
    }

    #[inline(always)]
    fn prediction_valid(&self, p: usize) -> bool {
        let prediction = &self.particles[p].prediction;
        prediction.partner == NONE || self.particles[prediction.partner as usize].counter == prediction.partner_counter
    }

    // -- events ----------------------------------------------------------------------------------

    /// Moves `p` (up to date) into the next cell along its predicted crossing.
    fn cross(&mut self, p: usize) {
        let (next, layer) = self.crossing_layer(p);
        let axis = layer.0;
        self.remove_from_cell(p);
        // Through a face of the box: the position moves to the periodic image in the new cell.
        let c = self.particles[p].coord[axis] as usize;
        if layer.1 > 0 && c + 1 == self.grid.n {
            self.particles[p].pos[axis] -= self.box_len;
        } else if layer.1 < 0 && c == 0 {
            self.particles[p].pos[axis] += self.box_len;
        }
        self.particles[p].coord = next;
        self.insert_in_cell(p);
        self.predict_crossing(p);
        if self.prediction_valid(p) {
            let stored = &self.particles[p].prediction;
            let (best0, partner0) = (stored.collision_time - self.now, stored.partner);
            let (best, partner) = self.scan(p, Some(layer), best0, partner0);
            if partner != partner0 {
                self.store_collision(p, best, partner);
            }
        } else {
            self.predict_collision_full(p);
        }
    }

    /// The collision of `a` (particle 1) with `b` (particle 2), both up to date.
    fn collide(&mut self, a: usize, b: usize) {
        let (pa, pb) = (self.particles[a], self.particles[b]);
        let mut r = [0.0; D];
        let mut r2 = 0.0;
        for k in 0..D {
            // Minimum image (|x| < 3L/2 always: both particles are in the box up to rounding).
            let x = minimum_image(pa.pos[k] - pb.pos[k], self.box_len);
            r[k] = x;
            r2 += x * x;
        }
        let distance = r2.sqrt();
        // ŝ points from particle 1 to particle 2: ŝ = (r_2 − r_1)/|r_2 − r_1|.
        let s_hat: [f64; D] = std::array::from_fn(|k| -r[k] / distance);
        let s = self.mixture.species();
        let (ia, ib) = (pa.species as usize, pb.species as usize);
        let rule = self.rules[ia * s + ib];
        let mut normal_g = 0.0;
        for k in 0..D {
            normal_g += s_hat[k] * (pa.vel[k] - pb.vel[k]);
        }
        // A pair predicted to collide approaches (r·g < 0); a non-approaching one can only be a
        // grazing contact lost to rounding and is left alone.
        if normal_g > 0.0 {
            let (mut va, mut vb) = (pa.vel, pb.vel);
            rule.collide(&mut va, &mut vb, &s_hat);
            let mut virial = 0.0;
            let mut energy_change = 0.0;
            for k in 0..D {
                virial += r[k] * (va[k] - pa.vel[k]);
                energy_change += rule.mass_1 * (va[k] * va[k] - pa.vel[k] * pa.vel[k])
                    + rule.mass_2 * (vb[k] * vb[k] - pb.vel[k] * pb.vel[k]);
            }
            self.particles[a].vel = va;
            self.particles[b].vel = vb;
            self.measurements.collision(self.now, rule.mass_1 * virial, 0.5 * energy_change);
            self.collisions += 1;
            let (lo, hi) = if ia <= ib { (ia, ib) } else { (ib, ia) };
            self.pair_collisions[lo * s + hi] += 1;
        }
        self.particles[a].counter += 1;
        self.particles[b].counter += 1;
    }

    /// Processes the calendar's top event (of particle `p`, at the current time).
    #[inline]
    fn process(&mut self, p: usize) {
        let prediction = self.particles[p].prediction;
        self.advance(p);
        if prediction.partner != NONE && prediction.collision_time <= prediction.crossing_time {
            let q = prediction.partner as usize;
            if self.particles[q].counter != prediction.partner_counter {
                self.predict_collision_full(p);
                self.calendar.update(p, self.particles[p].prediction.key());
                return;
            }
            self.advance(q);
            self.collide(p, q);
            if self.pipeline.enabled && !self.lists.enabled() {
                // `q`'s first candidates are asked for while `p` scans (their neighbourhoods
                // overlap only in part): +3% at N = 10⁶.
                self.grid.for_each_neighbour(&self.particles[q].coord, self.box_len, None, |cell, _| {
                    let first = self.grid.head[cell];
                    prefetch(&self.particles[if first == NONE { q } else { first as usize }]);
                });
            }
            if self.pipeline.enabled && self.lists.enabled() {
                // The same with lists: `q`'s listed particles (its list's line was asked for a
                // bucket ahead): spheres φ = 0.45 ×1.07–1.18 at N = 10⁵, ×1.07 at 10⁶.
                for &r in self.lists.of(q) {
                    prefetch(&self.particles[r as usize]);
                }
            }
            for x in [p, q] {
                self.predict_move(x);
                self.predict_collision_full(x);
                self.calendar.update(x, self.particles[x].prediction.key());
            }
        } else {
            if self.lists.enabled() {
                self.rebuild(p);
            } else {
                self.cross(p);
            }
            self.calendar.update(p, self.particles[p].prediction.key());
        }
    }

    /// Shifts every clock and key by the current time so that the current time becomes 0.
    pub(crate) fn rebase(&mut self) {
        let now = self.now;
        if now == 0.0 {
            return;
        }
        for p in 0..self.particles.len() {
            self.advance(p);
            self.particles[p].time = 0.0;
            let prediction = &mut self.particles[p].prediction;
            prediction.collision_time -= now;
            prediction.crossing_time -= now;
        }
        self.measurements.shift_time(now);
        self.origin += now;
        self.now = 0.0;
        self.renumber_in_cell_order();
    }

    /// Renumbers the particles internally in the order of their cells (and of the cell lists),
    /// so that the particles a scan visits lie close together in memory. Every index-valued
    /// field is mapped; `ids` keeps the user-visible numbering.
    pub(crate) fn renumber_in_cell_order(&mut self) {
        let n = self.particles.len();
        let mut order = Vec::with_capacity(n);
        for cell in 0..self.grid.head.len() {
            let mut q = self.grid.head[cell];
            while q != NONE {
                order.push(q);
                q = self.particles[q as usize].next;
            }
        }
        debug_assert_eq!(order.len(), n);
        let mut new_of = vec![0u32; n];
        for (k, &old) in order.iter().enumerate() {
            new_of[old as usize] = k as u32;
        }
        self.lists.renumber(&order, &new_of);
        let map = |q: u32| if q == NONE { NONE } else { new_of[q as usize] };
        let mut particles = self.spare.take(n);
        let mut ids = Vec::with_capacity(n);
        for &old in &order {
            let o = old as usize;
            let mut particle = self.particles[o];
            particle.next = map(particle.next);
            particle.prev = map(particle.prev);
            particle.prediction.partner = map(particle.prediction.partner);
            particles.push(particle);
            ids.push(self.ids[o]);
        }
        for head in &mut self.grid.head {
            *head = map(*head);
        }
        self.spare.0 = std::mem::replace(&mut self.particles, particles);
        self.ids = ids;
        // Equal keys are ordered by owner: the calendar is rebuilt under the new numbering (and
        // after a re-basing, from the shifted keys).
        let keys: Vec<f64> = self.particles.iter().map(|e| e.prediction.key()).collect();
        self.calendar.reset(&keys);
    }

    /// Runs until `max_collisions` more collisions have happened, or the absolute time reaches
    /// `until` (samples due at or before it are taken; the clock then stands at `until`), or
    /// `max_events` events were processed, whichever comes first. Stops only between events, so
    /// a run split into several calls is identical to one call.
    pub fn run(&mut self, max_collisions: u64, until: f64, max_events: u64) -> RunOutcome {
        let target = self.collisions.saturating_add(max_collisions);
        let (start_collisions, start_events) = (self.collisions, self.events);
        let rebase_every = (REBASE_EVERY_N * self.particles.len() as u64).max(1024);
        // The next multiple of `rebase_every` (a comparison per event, not a division).
        let mut next_rebase = (self.events / rebase_every + 1) * rebase_every;
        let mut frozen = false;
        let mut oversampled = false;
        let mut seen_loads = u64::MAX;
        loop {
            if self.collisions >= target || self.events - start_events >= max_events {
                break;
            }
            let stop = until - self.origin;
            let (time, p) = self.calendar.top();
            if self.pipeline.enabled {
                if self.calendar.loads != seen_loads {
                    seen_loads = self.calendar.loads;
                    let ahead = self.pipeline_ahead();
                    for k in 0..STAGES {
                        self.pipeline.cursor[k] = 0;
                        self.pipeline.per_event[k] = self.calendar.filed_ahead(ahead[k]).div_ceil(SPREAD);
                    }
                }
                self.prefetch_step();
                if !self.lists.enabled() {
                    if let Some(next) = self.calendar.runner_up(self.particles[p].prediction.partner) {
                        self.prefetch_scan(next);
                    }
                }
            }
            if time == f64::INFINITY && stop == f64::INFINITY {
                // Nothing can ever happen (all particles at rest) and no time limit: stop.
                frozen = true;
                break;
            }
            let sample_time = self.measurements.next_sample_time(self.origin);
            if sample_time <= time && sample_time <= stop {
                if crate::observables::oversampled(self.measurements.taken, self.collisions, self.particles.len()) {
                    oversampled = true;
                    break;
                }
                self.now = sample_time;
                self.take_sample();
                continue;
            }
            if time > stop {
                if stop.is_finite() && stop > self.now {
                    self.now = stop;
                }
                frozen = time == f64::INFINITY;
                break;
            }
            if time == f64::INFINITY {
                frozen = true;
                break;
            }
            self.now = time;
            self.process(p);
            self.events += 1;
            if self.events == next_rebase {
                self.rebase();
                next_rebase += rebase_every;
            }
        }
        RunOutcome { collisions: self.collisions - start_collisions, events: self.events - start_events, frozen, oversampled }
    }

    /// Prefetching (hints only: never changes a result), a pipeline over the calendar's
    /// buckets (of ~16 events each): the particles filed three buckets ahead (two with
    /// neighbour lists) get their records asked for; one bucket later (their records arrived
    /// meanwhile) their partners' records and the cell heads of their neighbourhood, or their
    /// listed particles (for a crossing: the partner's counter and the heads of the layer it
    /// will scan). Once the state outgrows the caches this overlaps the misses of the coming
    /// events instead of taking them one by one; it runs only then ([`LARGE_STATE_BYTES`]).
    /// Each stage is spread over the first `SPREAD` events of a bucket rather than issued in
    /// one burst when the bucket is loaded (+5–15% at N = 10⁵ and 10⁶).
    /// A third stage (the first particle of every neighbouring cell, one bucket ahead) cost
    /// more than it saved: −15% at N = 10⁴, −3% at 10⁵, +2% at 10⁶; asked for one event
    /// ahead instead, for the likely next event only ([`MdEngine::prefetch_scan`]), the same
    /// loads gain 2–16%.
    #[inline]
    fn prefetch_step(&mut self) {
        for k in 0..STAGES {
            let ahead = self.pipeline_ahead()[k];
            let start = self.pipeline.cursor[k];
            let end = start + self.pipeline.per_event[k];
            for i in start..end {
                match self.calendar.owner_ahead(ahead, i) {
                    Some(p) => self.prefetch_stage(k, p),
                    None => break,
                }
            }
            self.pipeline.cursor[k] = end;
        }
    }

    #[inline(always)]
    fn pipeline_ahead(&self) -> [u64; STAGES] {
        if self.lists.enabled() {
            AHEAD_LISTS
        } else {
            AHEAD_CELLS
        }
    }

    #[inline(always)]
    fn prefetch_stage(&self, stage: usize, p: usize) {
        match stage {
            0 => {
                self.calendar.prefetch_record(p);
                self.prefetch_particle(p);
                if self.lists.enabled() {
                    prefetch(&self.lists.len[p]);
                    prefetch(&self.lists.entries[p * self.lists.capacity]);
                }
            }
            _ => {
                let prediction = &self.particles[p].prediction;
                let q = prediction.partner;
                let collision = prediction.collision_time <= prediction.crossing_time;
                if q != NONE {
                    if collision {
                        self.prefetch_particle(q as usize);
                        self.calendar.prefetch_record(q as usize);
                        if self.lists.enabled() {
                            prefetch(&self.lists.len[q as usize]);
                            prefetch(&self.lists.entries[q as usize * self.lists.capacity]);
                        }
                    } else {
                        // The partner's counter, read to keep the prediction across the crossing.
                        self.prefetch_second_line(q as usize);
                    }
                }
                if self.lists.enabled() {
                    for &q in self.lists.of(p) {
                        prefetch(&self.particles[q as usize]);
                    }
                } else {
                    let coord = &self.particles[p].coord;
                    self.grid.for_each_row_start(coord, |cell| prefetch(&self.grid.head[cell]));
                    if !collision {
                        // A crossing scans the layer beyond the next cell, outside these rows
                        // (+9% at N = 10⁶ for dilute disks, neutral at φ = 0.1 and 0.3).
                        let (next, layer) = self.crossing_layer(p);
                        self.grid.for_each_neighbour(&next, self.box_len, Some(layer), |cell, _| prefetch(&self.grid.head[cell]));
                    }
                }
            }
        }
    }

    /// The first particle of every occupied cell that `p`'s coming event will scan (the heads
    /// were asked for a bucket ahead), asked for one event ahead: the likely next event is
    /// known, and its scan's first loads then overlap the current event.
    #[inline(always)]
    fn prefetch_scan(&self, p: usize) {
        let particle = &self.particles[p];
        let prediction = &particle.prediction;
        let ask = |cell: usize, _: &[f64; D]| {
            let first = self.grid.head[cell];
            prefetch(&self.particles[if first == NONE { p } else { first as usize }]);
        };
        if prediction.collision_time <= prediction.crossing_time {
            self.grid.for_each_neighbour(&particle.coord, self.box_len, None, ask);
        } else {
            let (next, layer) = self.crossing_layer(p);
            self.grid.for_each_neighbour(&next, self.box_len, Some(layer), ask);
            // The cell lists the crossing relinks: its neighbours in the old cell, the new
            // cell's first particle (their links are on the records' second lines too).
            let or_self = |q: u32| if q == NONE { p } else { q as usize };
            prefetch(&self.particles[or_self(particle.prev)]);
            self.prefetch_second_line(or_self(particle.next));
            self.prefetch_second_line(or_self(self.grid.head[self.grid.index(&next)]));
        }
    }

    /// For `p`'s predicted crossing: the cell it will enter and the layer `(axis, ±1)` of that
    /// cell's neighbourhood its scan will read (as [`MdEngine::cross`] scans it).
    #[inline(always)]
    fn crossing_layer(&self, p: usize) -> ([u32; D], (usize, i32)) {
        let particle = &self.particles[p];
        let code = particle.prediction.crossing;
        let (axis, dir) = ((code / 2) as usize, if code % 2 == 1 { 1 } else { -1 });
        let mut next = particle.coord;
        let c = next[axis] as usize;
        next[axis] = if dir > 0 { (c + 1) % self.grid.n } else { (c + self.grid.n - 1) % self.grid.n } as u32;
        (next, (axis, dir))
    }

    /// Both lines of `p`'s record.
    #[inline(always)]
    fn prefetch_particle(&self, p: usize) {
        prefetch(&self.particles[p]);
        self.prefetch_second_line(p);
    }

    /// The second line of `p`'s record (prediction, counter, cell coordinates, back link).
    #[inline(always)]
    fn prefetch_second_line(&self, p: usize) {
        prefetch((&self.particles[p] as *const Particle<D> as *const u8).wrapping_add(64));
    }

    fn take_sample(&mut self) {
        let input = SampleInput {
            particles: &self.particles,
            now: self.now,
            origin: self.origin,
            box_len: self.box_len,
            pair_collisions: &self.pair_collisions,
        };
        self.measurements.sample(&self.mixture, input);
    }

    // -- observation (read-only) -----------------------------------------------------------

    /// Absolute time.
    pub fn time(&self) -> f64 {
        self.origin + self.now
    }

    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    pub fn events(&self) -> u64 {
        self.events
    }

    pub fn box_length(&self) -> f64 {
        self.box_len
    }

    pub fn mixture(&self) -> &Mixture {
        &self.mixture
    }

    pub fn config(&self) -> &MdConfig {
        &self.config
    }

    pub fn measurements(&self) -> &Measurements {
        &self.measurements
    }

    /// Cumulative collisions per species pair, `s×s` row-major, upper triangle.
    pub fn pair_collisions(&self) -> &[u64] {
        &self.pair_collisions
    }

    /// Positions at the current time, wrapped into `[0, L)^d`, flat `N·d`, by particle id.
    pub fn positions(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.particles.len() * D];
        for (particle, &id) in self.particles.iter().zip(&self.ids) {
            let dt = self.now - particle.time;
            for k in 0..D {
                let mut x = particle.pos[k] + particle.vel[k] * dt;
                x -= self.box_len * (x / self.box_len).floor();
                if x >= self.box_len {
                    x -= self.box_len;
                }
                out[id as usize * D + k] = x;
            }
        }
        out
    }

    /// Velocities, flat `N·d`, by particle id.
    pub fn velocities(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.particles.len() * D];
        for (particle, &id) in self.particles.iter().zip(&self.ids) {
            out[id as usize * D..(id as usize + 1) * D].copy_from_slice(&particle.vel);
        }
        out
    }

    /// Species of each particle, by id.
    pub fn species_of(&self) -> Vec<u32> {
        let mut out = vec![0; self.particles.len()];
        for (particle, &id) in self.particles.iter().zip(&self.ids) {
            out[id as usize] = particle.species;
        }
        out
    }

    /// `Σ ½ m v²`.
    pub fn kinetic_energy(&self) -> f64 {
        self.particles
            .iter()
            .map(|p| 0.5 * self.mixture.masses[p.species as usize] * p.vel.iter().map(|v| v * v).sum::<f64>())
            .sum()
    }

    /// `Σ m v`.
    pub fn momentum(&self) -> [f64; D] {
        let mut total = [0.0; D];
        for p in &self.particles {
            let m = self.mixture.masses[p.species as usize];
            for k in 0..D {
                total[k] += m * p.vel[k];
            }
        }
        total
    }

    /// `min over pairs of |r_ij|/σ_ij` at the current time (pairs within one cell), with the pair.
    pub fn min_distance_ratio(&self) -> (f64, usize, usize) {
        let positions: Vec<f64> = self
            .particles
            .iter()
            .flat_map(|p| {
                let dt = self.now - p.time;
                (0..D).map(move |k| p.pos[k] + p.vel[k] * dt)
            })
            .collect();
        let s = self.mixture.species();
        let mut best = (f64::INFINITY, 0, 0);
        let mut cells = Vec::new();
        for p in 0..self.particles.len() {
            self.grid.neighbours(&self.particles[p].coord, self.box_len, None, &mut cells);
            for (cell, _) in &cells {
                let mut q = self.grid.head[*cell as usize];
                while q != NONE {
                    let qi = q as usize;
                    if qi > p {
                        let mut r2 = 0.0;
                        for k in 0..D {
                            let mut x = positions[p * D + k] - positions[qi * D + k];
                            x -= self.box_len * (x / self.box_len).round();
                            r2 += x * x;
                        }
                        let sigma2 = self.sigma2[self.particles[p].species as usize * s + self.particles[qi].species as usize];
                        let ratio = (r2 / sigma2).sqrt();
                        if ratio < best.0 {
                            best = (ratio, self.ids[p] as usize, self.ids[qi] as usize);
                        }
                    }
                    q = self.particles[qi].next;
                }
            }
        }
        best
    }

    /// Checks the engine's invariants (cell membership, calendar keys, clocks); for tests.
    pub fn check_invariants(&self) -> Result<(), String> {
        let n = self.particles.len();
        let mut seen = vec![false; n];
        for cell in 0..self.grid.head.len() {
            let mut q = self.grid.head[cell];
            let mut prev = NONE;
            while q != NONE {
                let qi = q as usize;
                if seen[qi] {
                    return Err(format!("particle {qi} appears twice in the cell lists"));
                }
                seen[qi] = true;
                if self.grid.index(&self.particles[qi].coord) != cell {
                    return Err(format!("particle {qi} listed in cell {cell} but its coordinates say otherwise"));
                }
                if self.particles[qi].prev != prev {
                    return Err(format!("particle {qi}: broken back link"));
                }
                prev = q;
                q = self.particles[qi].next;
            }
        }
        if let Some(missing) = seen.iter().position(|s| !s) {
            return Err(format!("particle {missing} is in no cell"));
        }
        let tolerance = 1e-9 * self.grid.len;
        for p in 0..n {
            let particle = &self.particles[p];
            if particle.time > self.now {
                return Err(format!("particle {p}'s clock is ahead of the current time"));
            }
            let dt = self.now - particle.time;
            // With lists the cell holds the particle's centre, and the particle stays within
            // half a shell of it.
            let mut displacement2 = 0.0;
            for k in 0..D {
                let x = particle.pos[k] + particle.vel[k] * dt;
                let (x, in_cell) = if self.lists.enabled() { (self.lists.centre[p][k], x - self.lists.centre[p][k]) } else { (x, 0.0) };
                displacement2 += in_cell * in_cell;
                let c = self.particles[p].coord[k] as f64;
                if x < c * self.grid.len - tolerance || x > (c + 1.0) * self.grid.len + tolerance {
                    return Err(format!("particle {p} is outside its cell along axis {k}"));
                }
            }
            if self.lists.enabled() && displacement2.sqrt() > 0.5 * self.lists.shell * (1.0 + 1e-9) {
                return Err(format!("particle {p} left its neighbour-list shell"));
            }
            if self.calendar.time_of(p) != self.particles[p].prediction.key() {
                return Err(format!("particle {p}: calendar key differs from its prediction"));
            }
            if self.particles[p].prediction.key() < self.now {
                return Err(format!("particle {p}: event predicted in the past"));
            }
        }
        if self.lists.enabled() {
            self.check_lists()?;
        }
        Ok(())
    }

    /// The lists hold exactly the pairs whose spheres overlap, symmetrically (brute force).
    fn check_lists(&self) -> Result<(), String> {
        let n = self.particles.len();
        let s = self.mixture.species();
        for p in 0..n {
            for &q in self.lists.of(p) {
                if q as usize == p || !self.lists.of(q as usize).contains(&(p as u32)) {
                    return Err(format!("particle {p}: neighbour {q} not listed symmetrically"));
                }
            }
            for q in 0..n {
                if q == p {
                    continue;
                }
                let mut d2 = 0.0;
                for k in 0..D {
                    let mut x = self.lists.centre[p][k] - self.lists.centre[q][k];
                    x -= self.box_len * (x / self.box_len).round();
                    d2 += x * x;
                }
                let cutoff2 = self.lists.cutoff2[self.particles[p].species as usize * s + self.particles[q].species as usize];
                let listed = self.lists.of(p).contains(&(q as u32));
                // Pairs at the cutoff to rounding may go either way.
                if listed != (d2 < cutoff2) && (d2 - cutoff2).abs() > 1e-9 * cutoff2 {
                    return Err(format!("particles {p} and {q}: listed = {listed} with centre distance² {d2} vs cutoff² {cutoff2}"));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    type PairTestFn<const D: usize> = fn(&[f64; D], &[f64; D], f64, u32, &mut f64, &mut u32);

    /// The three codings of the pair test, named.
    fn pair_test_codings<const D: usize>() -> [(&'static str, PairTestFn<D>); 3] {
        [
            ("branching", MdEngine::<D>::pair_test::<{ PairTest::BRANCHING }>),
            ("branchless", MdEngine::<D>::pair_test::<{ PairTest::BRANCHLESS }>),
            ("bound first", MdEngine::<D>::pair_test::<{ PairTest::BOUND_FIRST }>),
        ]
    }

    /// The branch-free and bound-first pair tests make exactly the decisions of the branching
    /// one (the engine picks one by density and kind of scan, and trajectories must not depend
    /// on the pick): random pairs
    /// near contact, approaching and receding, overlapping, grazing, and tangential to
    /// rounding, against infinite, finite and zero best times with tied partners.
    fn pair_test_codings_decide_alike<const D: usize>(seed: u64) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut hits = 0;
        for case in 0..200_000 {
            let sigma2 = 0.25 + rng.random::<f64>();
            let scale = 3.0 * rng.random::<f64>();
            let mut r: [f64; D] = std::array::from_fn(|_| scale * (2.0 * rng.random::<f64>() - 1.0));
            let mut v: [f64; D] = std::array::from_fn(|_| 2.0 * rng.random::<f64>() - 1.0);
            match case % 5 {
                // Exactly tangential velocity (b = 0) and at rest.
                0 => {
                    v[0] = 0.0;
                    r[1..].iter_mut().for_each(|x| *x = 0.0);
                }
                1 => v = [0.0; D],
                _ => {}
            }
            let best0 = match case % 4 {
                0 => f64::INFINITY,
                1 => 0.0,
                _ => 5.0 * rng.random::<f64>(),
            };
            let partner0 = if best0.is_finite() { rng.random_range(0..10u32) } else { NONE };
            let q = rng.random_range(0..10u32);
            let (mut best_a, mut partner_a) = (best0, partner0);
            MdEngine::<D>::pair_test::<{ PairTest::BRANCHING }>(&r, &v, sigma2, q, &mut best_a, &mut partner_a);
            for (name, test) in &pair_test_codings::<D>()[1..] {
                let (mut best_b, mut partner_b) = (best0, partner0);
                test(&r, &v, sigma2, q, &mut best_b, &mut partner_b);
                assert_eq!((best_a.to_bits(), partner_a), (best_b.to_bits(), partner_b), "{name}, case {case}: r {r:?} v {v:?}");
            }
            hits += (partner_a != partner0) as usize;
        }
        // The cases exercise the hit branch, not only rejections.
        assert!(hits > 10_000, "only {hits} hits");
    }

    #[test]
    fn pair_test_codings_decide_alike_disks() {
        pair_test_codings_decide_alike::<2>(1);
    }

    #[test]
    fn pair_test_codings_decide_alike_spheres() {
        pair_test_codings_decide_alike::<3>(2);
    }

    /// A tie at a positive time goes to the lower index, in every coding of the pair test: the
    /// earliest collision found does not depend on the order of the candidates (the interleaved
    /// and the cell-by-cell walks visit them in different orders).
    fn positive_time_ties_go_to_the_lower_index<const D: usize>(seed: u64) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut ties = 0;
        while ties < 20_000 {
            let sigma2 = 0.25 + rng.random::<f64>();
            let r: [f64; D] = std::array::from_fn(|_| 3.0 * (2.0 * rng.random::<f64>() - 1.0));
            let v: [f64; D] = std::array::from_fn(|_| 2.0 * rng.random::<f64>() - 1.0);
            let q = rng.random_range(1..1000u32);
            let (mut t, mut found) = (f64::INFINITY, NONE);
            MdEngine::<D>::pair_test::<{ PairTest::BRANCHING }>(&r, &v, sigma2, q, &mut t, &mut found);
            if found != q || t == 0.0 {
                continue;
            }
            ties += 1;
            for (_, test) in pair_test_codings::<D>() {
                let (mut best, mut partner) = (t, q + 1);
                test(&r, &v, sigma2, q, &mut best, &mut partner);
                assert_eq!((best.to_bits(), partner), (t.to_bits(), q), "lower index loses the tie: r {r:?} v {v:?}");
                let (mut best, mut partner) = (t, q - 1);
                test(&r, &v, sigma2, q, &mut best, &mut partner);
                assert_eq!((best.to_bits(), partner), (t.to_bits(), q - 1), "higher index wins the tie: r {r:?} v {v:?}");
            }
        }
    }

    #[test]
    fn positive_time_ties_go_to_the_lower_index_disks() {
        positive_time_ties_go_to_the_lower_index::<2>(3);
    }

    #[test]
    fn positive_time_ties_go_to_the_lower_index_spheres() {
        positive_time_ties_go_to_the_lower_index::<3>(4);
    }

    /// The interleaved walk of the cells' lists (used once the state outgrows the caches) gives
    /// the trajectory of the cell-by-cell walk, bit for bit: cells with several particles
    /// (dilute), dense cells, spheres on cells and on neighbour lists (list rebuilds collect
    /// their candidates with the same walk), a Δ-model mixture.
    #[test]
    fn interleaved_walks_give_the_same_trajectory() {
        let cases: [(usize, f64, f64); 5] = [(2, 0.02, -1.0), (2, 0.3, -1.0), (3, 0.1, -1.0), (3, 0.33, -1.0), (3, 0.2, 0.4)];
        for (dim, phi, shell) in cases {
            let mixture = Mixture::new(dim, vec![1.0, 2.0], vec![1.0, 0.9], vec![0.5, 0.5], phi, vec![0.8; 4], vec![0.3; 4], vec![1.0; 4]).unwrap();
            let mut config = MdConfig::new(600);
            config.seed = 11;
            config.neighbour_shell = shell;
            config.sample_interval = 1e9;
            macro_rules! compare {
                ($D:expr) => {{
                    let mut walked = MdEngine::<$D>::new(&mixture, config.clone()).unwrap();
                    let mut interleaved = walked.clone();
                    walked.pipeline.enabled = false;
                    interleaved.pipeline.enabled = true;
                    assert_eq!(walked.lists.enabled(), shell != 0.0 && (shell > 0.0 || phi >= 0.32) && dim == 3);
                    for _ in 0..5 {
                        walked.run(2000, f64::INFINITY, u64::MAX);
                        interleaved.run(2000, f64::INFINITY, u64::MAX);
                        // Whole engines compare equal on cells; with lists the order of a
                        // list's entries follows the walk, so compare the state itself.
                        let state = |e: &MdEngine<$D>| (e.positions(), e.velocities(), e.time(), e.collisions(), e.events(), e.measurements().clone());
                        assert!(state(&walked) == state(&interleaved), "d = {dim}, phi = {phi}: trajectories differ after {} collisions", walked.collisions());
                        assert!(walked.lists.enabled() || walked == interleaved);
                    }
                    assert_eq!(walked.collisions(), 10_000);
                }};
            }
            if dim == 2 {
                compare!(2)
            } else {
                compare!(3)
            }
        }
    }

    /// The wide and the portable compilations of the searches ([`Codegen`]) run the same
    /// arithmetic: the same trajectory to the last bit, on cells (every pair test coding), with
    /// lists, with and without the interleaved walks, Δ-model and elastic.
    #[test]
    fn wide_and_portable_searches_give_the_same_trajectory() {
        if !Codegen::detect().wide {
            eprintln!("no AVX2 on this processor: only the portable compilation can run");
            return;
        }
        // Disks dilute (branch-free pair test) and from 0.15 (branching), spheres on cells below
        // 0.22 (branch-free) and above (bound first), spheres on lists (bound first, four
        // lanes); small boxes, so that many scans take the image path.
        let cases: [(usize, f64, f64, f64); 6] =
            [(2, 0.02, 0.0, 0.3), (2, 0.3, 0.0, 0.0), (2, 0.5, 0.0, 0.3), (3, 0.1, 0.0, 0.0), (3, 0.3, 0.0, 0.3), (3, 0.4, -1.0, 0.3)];
        for (dim, phi, shell, delta) in cases {
            let alpha = if delta > 0.0 { 0.8 } else { 1.0 };
            let mixture =
                Mixture::new(dim, vec![1.0, 2.0], vec![1.0, 0.9], vec![0.5, 0.5], phi, vec![alpha; 4], vec![delta; 4], vec![1.0; 4]).unwrap();
            let mut config = MdConfig::new(800);
            config.seed = 5;
            config.neighbour_shell = shell;
            config.sample_interval = 1e9;
            macro_rules! compare {
                ($D:expr) => {{
                    let reference = MdEngine::<$D>::new(&mixture, config.clone()).unwrap();
                    for interleaved in [false, true] {
                        let mut portable = reference.clone();
                        portable.codegen.wide = false;
                        portable.pipeline.enabled = interleaved;
                        let mut wide = reference.clone();
                        wide.codegen.wide = true;
                        wide.pipeline.enabled = interleaved;
                        for _ in 0..4 {
                            portable.run(2000, f64::INFINITY, u64::MAX);
                            wide.run(2000, f64::INFINITY, u64::MAX);
                            // Equality covers every particle record, list and calendar entry
                            // bit for bit (floats by value: no NaN in an engine's state).
                            assert!(portable == wide, "d = {dim}, phi = {phi}: trajectories differ after {} collisions", wide.collisions());
                        }
                        assert_eq!(wide.collisions(), 8000);
                    }
                }};
            }
            if dim == 2 {
                compare!(2)
            } else {
                compare!(3)
            }
        }
    }
}
