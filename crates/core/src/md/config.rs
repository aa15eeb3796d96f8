//! The run parameters of the MD engine, their defaults (here, once: [`MdConfig::new`]) and the
//! automatic choices the engine makes from the dimension and the solid fraction.

use super::predict::{cell_pair_test, PairTest, LIST_PAIR_TEST};
use crate::error::Error;
use crate::util::NONE;
use serde::{Deserialize, Serialize};

/// How the initial configuration is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Placement {
    /// Random sequential addition up to [`RANDOM_PLACEMENT_LIMIT`], pushed apart (then melted) above.
    Auto,
    /// Random sequential addition (cell-accelerated).
    Random,
    /// Hexagonal/square (2D) or FCC/simple-cubic (3D) lattice, then melting.
    Lattice,
    /// Uniform random positions with the overlaps pushed apart (`super::init`), then melting:
    /// O(N) up to the fluid's densities, where random sequential addition slows down and jams.
    Pushed,
}

impl Placement {
    pub fn name(self) -> &'static str {
        match self {
            Placement::Auto => "auto",
            Placement::Random => "random",
            Placement::Lattice => "lattice",
            Placement::Pushed => "pushed",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(Placement::Auto),
            "random" => Some(Placement::Random),
            "lattice" => Some(Placement::Lattice),
            "pushed" => Some(Placement::Pushed),
            _ => None,
        }
    }

    /// The placement [`Placement::Auto`] stands for at solid fraction `phi` (the others as is).
    pub fn resolve(self, dim: usize, phi: f64) -> Placement {
        match self {
            Placement::Auto if phi > RANDOM_PLACEMENT_LIMIT[dim - 2] => Placement::Pushed,
            Placement::Auto => Placement::Random,
            other => other,
        }
    }
}

/// Solid fraction up to which [`Placement::Auto`] uses random sequential addition (pushed
/// apart above): 0.30 for disks, 0.20 for spheres, where the two cost about the same
/// (bench/bench_md_setup.py); random sequential addition slows down towards its jamming
/// limits 0.547 and 0.384 (spheres at φ = 0.3: six times the pushed start's cost, N = 10⁵).
pub const RANDOM_PLACEMENT_LIMIT: [f64; 2] = [0.30, 0.20];

/// Which candidates a collision search scans, and the bookkeeping event that goes with them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Neighbours {
    /// [`auto_neighbour_shell`]: lists for dense spheres, cells otherwise.
    Auto,
    /// The particles of the `3^d` neighbour cells; the bookkeeping event is the crossing into
    /// the next cell.
    Cells,
    /// Neighbour lists with a shell of `shell` (> 0, units of σ_max; see
    /// [`super::neighbours`]); the bookkeeping event is the list rebuild. A shell too wide for
    /// the box is narrowed to fit three cells of `σ_max + shell` per side (cells when that
    /// leaves less than 0.05 σ_max).
    Lists { shell: f64 },
}

impl Neighbours {
    /// The shell requested, in units of σ_max (0: cells).
    pub fn shell(self, dim: usize, phi: f64) -> f64 {
        match self {
            Neighbours::Auto => auto_neighbour_shell(dim, phi),
            Neighbours::Cells => 0.0,
            Neighbours::Lists { shell } => shell,
        }
    }
}

/// How many cells the grid may have (cells are at least σ_max wide, and σ_max + shell with
/// neighbour lists, at least 3 per side).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum CellRule {
    /// At most [`auto_cells_per_particle`]`· N` cells.
    Auto,
    /// At most `x · N` cells (x > 0).
    PerParticle(f64),
}

impl CellRule {
    /// The bound on cells per particle.
    pub fn per_particle(self, dim: usize, phi: f64) -> f64 {
        match self {
            CellRule::Auto => auto_cells_per_particle(dim, phi),
            CellRule::PerParticle(x) => x,
        }
    }
}

/// The bound on cells per particle of [`CellRule::Auto`]: `max(0.5, 20φ)` for disks,
/// `clamp(4 + 200φ, 1, 8)` for spheres. More, smaller cells mean more cell crossings (events)
/// but fewer candidates per scan. Per collision the cost is about
/// `X·(e + 3^{d−1}(c + t/m)) + 2·3^d(c + t/m)`, with `X ∝ λ/ℓ` crossings (free path λ, cell
/// side ℓ), `m` cells per particle, `e` the cost of an event, `c` of a cell visit and `t` of a
/// candidate test; an event costs some eight candidate tests, so even dilute cells should hold
/// fewer than one sphere. The two formulas are fits to the measured optimum over
/// φ = 0.001 … 0.45 and N = 10⁴ … 10⁵ (docs/performance.md); dense systems are limited by the
/// σ_max cell side instead.
pub fn auto_cells_per_particle(dim: usize, phi: f64) -> f64 {
    if dim == 2 {
        (20.0 * phi).max(0.5)
    } else {
        (4.0 + 200.0 * phi).clamp(1.0, 8.0)
    }
}

/// The neighbour-list shell of [`Neighbours::Auto`] (units of σ_max; 0: cells): 0.5 for
/// spheres at φ ≥ 0.32, where lists are faster than cells (bench/bench_md.py); the list
/// grows as `(σ + shell)^d` and rebuilds become rarer as the shell grows, so the best shell
/// shrinks with density.
pub fn auto_neighbour_shell(dim: usize, phi: f64) -> f64 {
    if dim == 3 && phi >= 0.32 {
        0.5
    } else {
        0.0
    }
}

/// What the engine chooses by itself at dimension `dim` and solid fraction `phi` (before a
/// shell is narrowed to fit a small box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoChoices {
    /// [`auto_cells_per_particle`].
    pub cells_per_particle: f64,
    /// [`auto_neighbour_shell`] (0: cells).
    pub neighbour_shell: f64,
    /// The coding of the pair test in cell scans ([`cell_pair_test`]).
    pub cell_pair_test: PairTest,
    /// The coding of the pair test in neighbour-list scans.
    pub list_pair_test: PairTest,
    /// What [`Placement::Auto`] does.
    pub placement: Placement,
    /// [`RANDOM_PLACEMENT_LIMIT`] of the dimension.
    pub random_placement_limit: f64,
}

/// The automatic choices at `dim` (2 or 3) and `phi`.
pub fn auto_choices(dim: usize, phi: f64) -> Result<AutoChoices, Error> {
    if dim != 2 && dim != 3 {
        return Err(Error::Invalid(format!("dim: must be 2 or 3, got {dim}")));
    }
    Ok(AutoChoices {
        cells_per_particle: auto_cells_per_particle(dim, phi),
        neighbour_shell: auto_neighbour_shell(dim, phi),
        cell_pair_test: cell_pair_test(dim, phi),
        list_pair_test: LIST_PAIR_TEST,
        placement: Placement::Auto.resolve(dim, phi),
        random_placement_limit: RANDOM_PLACEMENT_LIMIT[dim - 2],
    })
}

/// Run parameters. Times are in the unit of the system (lengths / velocities as given).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MdConfig {
    /// Number of particles `N ≥ 2`; species counts from [`crate::mixture::Mixture::species_counts`].
    pub particles: usize,
    /// Seed of the random initial state.
    pub seed: u64,
    /// Initial temperature `T = Σ x_i T_i` of the Maxwellian start (all species equal).
    pub temperature: f64,
    /// Time between samples of the time series (> 0).
    pub sample_interval: f64,
    /// `Some(K)`: a sample every `K ≥ 1` collisions instead (taken just after the K-th), a
    /// schedule that follows a gas whose collision rate changes without bound (the homogeneous
    /// cooling state: a fixed time interval would take ever more samples per collision);
    /// `sample_interval` is then unused. `None`: every `sample_interval`.
    pub sample_every_collisions: Option<u64>,
    pub placement: Placement,
    /// Elastic collisions per particle run after a lattice or pushed start, before time zero;
    /// `None`: until the fluid is there (`super::init::melt`: the collision frequency on its
    /// plateau and the lattice's order gone), at most `melt_cap_collisions_per_particle`.
    pub melt_collisions_per_particle: Option<f64>,
    /// The most elastic collisions per particle a measured melt runs.
    pub melt_cap_collisions_per_particle: f64,
    /// The full-range g_ij(r) is accumulated every `gr_every` samples (0: never, the default:
    /// it costs more than the event loop; asked for by `--gij`).
    pub gr_every: u64,
    /// g_ij(r) is histogrammed on `[0, gr_range · σ_max]` ...
    pub gr_range: f64,
    /// ... in `gr_bins` bins.
    pub gr_bins: usize,
    /// The positional observable `S(k_min)` is taken every `position_every` samples (0: never).
    pub position_every: u64,
    /// The bound on the number of cells.
    pub cells: CellRule,
    /// Cells or neighbour lists.
    pub neighbours: Neighbours,
    /// The shear rate `a ≥ 0` of Lees–Edwards boundaries (`super::shear`; 0: unsheared). Under
    /// shear the candidates are the cells' ([`Neighbours::Auto`] means cells).
    pub shear_rate: f64,
}

impl MdConfig {
    /// The defaults, for `particles` particles (the one place they are written).
    pub fn new(particles: usize) -> Self {
        MdConfig {
            particles,
            seed: 0,
            temperature: 1.0,
            sample_interval: 1.0,
            sample_every_collisions: None,
            placement: Placement::Auto,
            melt_collisions_per_particle: None,
            melt_cap_collisions_per_particle: 200.0,
            gr_every: 0,
            gr_range: 3.0,
            gr_bins: 300,
            position_every: 10,
            cells: CellRule::Auto,
            neighbours: Neighbours::Auto,
            shear_rate: 0.0,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), Error> {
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
        if self.sample_every_collisions == Some(0) {
            return err("sample_every_collisions: must be >= 1 (or None: every sample_interval), got 0".into());
        }
        if let Some(melt) = self.melt_collisions_per_particle {
            if !(melt.is_finite() && melt >= 0.0) {
                return err(format!("melt_collisions_per_particle: must be finite and >= 0 (or measured), got {melt}"));
            }
        }
        if !(self.melt_cap_collisions_per_particle.is_finite() && self.melt_cap_collisions_per_particle > 0.0) {
            return err(format!(
                "melt_cap_collisions_per_particle: must be finite and > 0, got {}",
                self.melt_cap_collisions_per_particle
            ));
        }
        if !(self.gr_range.is_finite() && self.gr_range > 1.0) {
            return err(format!("gr_range: must be > 1 (units of the largest diameter), got {}", self.gr_range));
        }
        if self.gr_bins == 0 || self.gr_bins > 1_000_000 {
            return err(format!("gr_bins: must be in [1, 1000000], got {}", self.gr_bins));
        }
        if let CellRule::PerParticle(x) = self.cells {
            if !(x.is_finite() && x > 0.0) {
                return err(format!("cells_per_particle: must be finite and > 0 (or automatic), got {x}"));
            }
        }
        if let Neighbours::Lists { shell } = self.neighbours {
            if !(shell.is_finite() && shell > 0.0) {
                return err(format!("neighbour_shell: must be finite and > 0 for neighbour lists, got {shell}"));
            }
        }
        if !(self.shear_rate.is_finite() && self.shear_rate >= 0.0) {
            return err(format!("shear_rate: must be finite and >= 0 (0: unsheared), got {}", self.shear_rate));
        }
        if self.shear_rate > 0.0 && matches!(self.neighbours, Neighbours::Lists { .. }) {
            return err("neighbour_shell: neighbour lists are not available under shear (shear_rate > 0); use cells".into());
        }
        Ok(())
    }
}
