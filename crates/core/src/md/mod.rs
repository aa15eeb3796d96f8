//! Event-driven molecular dynamics of Δ-model hard disks (d = 2) and spheres (d = 3).
//!
//! `N` particles of `s` species in a periodic square/cubic box of side `L = (N/n)^{1/d}`, with
//! `n` the number density of the mixture's solid fraction φ ([`Mixture::number_density`]).
//! Particles fly freely between contacts; at every contact the pair's [`PairRule`]
//! (eqs. 1.1–1.2, the one copy in [`crate::collision`]) is applied with `ŝ` the unit vector
//! from particle 1 to particle 2. In the elastic limit (α = 1, Δ = 0) this is an ordinary
//! hard-particle EDMD: energy and momentum are conserved to round-off.
//!
//! See [`engine`] for the algorithm (the event loop; prediction in `predict`, the cell grid in
//! `grid`, prefetching in `prefetch`), [`config`] for the run parameters and their defaults,
//! [`measure`] for what is measured, [`checkpoint`] for the saved state. [`Md`] hides the
//! dimension behind one type for the bindings.
//!
//! [`Mixture::number_density`]: crate::mixture::Mixture::number_density
//! [`PairRule`]: crate::collision::PairRule

mod calendar;
pub mod checkpoint;
pub mod config;
mod diffusion;
pub mod viscosity;
pub mod engine;
mod grid;
pub mod init;
mod invariants;
pub mod measure;
mod neighbours;
mod particle;
mod predict;
mod prefetch;
mod shear;
pub mod stress;
#[cfg(test)]
mod tests;

pub use config::{
    auto_cells_per_particle, auto_choices, auto_neighbour_shell, AutoChoices, CellRule, MdConfig, Neighbours, Placement,
    RANDOM_PLACEMENT_LIMIT,
};
pub use engine::{MdEngine, RunOutcome};
pub use init::{MeltStop, Preparation, Stage, CRYSTAL_ORDER_BOUND};
pub use measure::{pair_type, HistogramSnapshot, Measurements, PairHistograms, Series};
pub use predict::{cell_pair_test, PairTest, LIST_PAIR_TEST};
pub use stress::StressSeries;

use crate::error::{Error, Result};
use crate::mixture::Mixture;

/// An MD simulation of either dimension.
#[derive(Clone, Debug)]
pub enum Md {
    Disks(Box<MdEngine<2>>),
    Spheres(Box<MdEngine<3>>),
}

macro_rules! dispatch {
    ($self:expr, $engine:ident => $body:expr) => {
        match $self {
            Md::Disks($engine) => $body,
            Md::Spheres($engine) => $body,
        }
    };
}

impl Md {
    /// A new simulation of `mixture` (its `dim` chooses disks or spheres).
    pub fn new(mixture: &Mixture, config: MdConfig) -> Result<Md> {
        match mixture.dim {
            2 => Ok(Md::Disks(Box::new(MdEngine::<2>::new(mixture, config)?))),
            3 => Ok(Md::Spheres(Box::new(MdEngine::<3>::new(mixture, config)?))),
            d => Err(Error::Invalid(format!("dim: must be 2 or 3, got {d}"))),
        }
    }

    /// [`Md::new`], with what the preparation of the initial state did and cost, calling
    /// `progress(stage, fraction done)` as it goes.
    pub fn prepared(mixture: &Mixture, config: MdConfig, progress: init::Progress<'_>) -> Result<(Md, Preparation)> {
        match mixture.dim {
            2 => MdEngine::<2>::prepared(mixture, config, progress).map(|(e, p)| (Md::Disks(Box::new(e)), p)),
            3 => MdEngine::<3>::prepared(mixture, config, progress).map(|(e, p)| (Md::Spheres(Box::new(e)), p)),
            d => Err(Error::Invalid(format!("dim: must be 2 or 3, got {d}"))),
        }
    }

    /// The complete state in the crate's checkpoint container, with the caller's `metadata`
    /// (opaque here: the Python layer keeps its JSON header there).
    pub fn checkpoint(&self, metadata: &str) -> Vec<u8> {
        dispatch!(self, e => e.checkpoint(metadata))
    }

    /// Restores a simulation saved with [`Md::checkpoint`], with its metadata.
    pub fn restore(bytes: &[u8]) -> Result<(Md, String)> {
        let (state, metadata): (checkpoint::SavedState, String) = crate::checkpoint::load(checkpoint::KIND, bytes)?;
        let md = match state.dim() {
            2 => Md::Disks(Box::new(state.into_engine::<2>()?)),
            3 => Md::Spheres(Box::new(state.into_engine::<3>()?)),
            d => return Err(Error::Checkpoint(format!("checkpoint: unsupported dimension {d}"))),
        };
        Ok((md, metadata))
    }

    /// Whether both are in the same state, bit for bit ([`MdEngine::same_state`]).
    pub fn same_state(&self, other: &Md) -> bool {
        match (self, other) {
            (Md::Disks(a), Md::Disks(b)) => a.same_state(b),
            (Md::Spheres(a), Md::Spheres(b)) => a.same_state(b),
            _ => false,
        }
    }

    pub fn dim(&self) -> usize {
        match self {
            Md::Disks(_) => 2,
            Md::Spheres(_) => 3,
        }
    }

    /// See [`MdEngine::run`].
    pub fn run(&mut self, max_collisions: u64, until: f64, max_events: u64) -> RunOutcome {
        dispatch!(self, e => e.run(max_collisions, until, max_events))
    }

    /// Selects the compilation of the collision searches (wide: AVX2 encodings; see the
    /// engine's `Codegen`): trajectories are identical either way, only the speed differs.
    /// Returns whether the wide one now runs (false where the processor lacks the features).
    /// For side-by-side benchmarks (`examples/codegen_ab.rs`).
    #[doc(hidden)]
    pub fn use_wide_codegen(&mut self, wide: bool) -> bool {
        let supported = predict::Codegen::detect().wide;
        dispatch!(self, e => e.codegen.wide = wide && supported);
        wide && supported
    }

    /// Switches the self-diffusion measurement on ([`MdEngine::enable_diffusion`]).
    pub fn enable_diffusion(&mut self, config: crate::diffusion::DiffusionConfig) -> Result<()> {
        dispatch!(self, e => e.enable_diffusion(config))
    }
    pub fn diffusion(&self) -> Option<&crate::diffusion::Diffusion> {
        dispatch!(self, e => e.diffusion())
    }
    /// Switches the Einstein–Helfand viscosity measurement on ([`MdEngine::enable_viscosity`]).
    pub fn enable_viscosity(&mut self, config: viscosity::ViscosityConfig) -> Result<()> {
        dispatch!(self, e => e.enable_viscosity(config))
    }
    pub fn viscosity(&self) -> Option<&viscosity::Viscosity> {
        dispatch!(self, e => e.viscosity())
    }
    pub fn time(&self) -> f64 {
        dispatch!(self, e => e.time())
    }
    pub fn collisions(&self) -> u64 {
        dispatch!(self, e => e.collisions())
    }
    pub fn events(&self) -> u64 {
        dispatch!(self, e => e.events())
    }
    pub fn box_length(&self) -> f64 {
        dispatch!(self, e => e.box_length())
    }
    pub fn particles(&self) -> usize {
        dispatch!(self, e => e.config().particles)
    }
    pub fn mixture(&self) -> &Mixture {
        dispatch!(self, e => e.mixture())
    }
    pub fn config(&self) -> &MdConfig {
        dispatch!(self, e => e.config())
    }
    pub fn measurements(&self) -> &Measurements {
        dispatch!(self, e => e.measurements())
    }
    pub fn pair_collisions(&self) -> &[u64] {
        dispatch!(self, e => e.pair_collisions())
    }
    /// Positions at the current time in `[0, L)^d`, flat `N·d`.
    pub fn positions(&self) -> Vec<f64> {
        dispatch!(self, e => e.positions())
    }
    /// Velocities, flat `N·d`.
    pub fn velocities(&self) -> Vec<f64> {
        dispatch!(self, e => e.velocities())
    }
    pub fn species_of(&self) -> Vec<u32> {
        dispatch!(self, e => e.species_of())
    }
    pub fn kinetic_energy(&self) -> f64 {
        dispatch!(self, e => e.kinetic_energy())
    }
    pub fn momentum(&self) -> Vec<f64> {
        dispatch!(self, e => e.momentum().to_vec())
    }
    /// `(min |r_ij|/σ_ij, i, j)` over all pairs at the current time.
    pub fn min_distance_ratio(&self) -> (f64, usize, usize) {
        dispatch!(self, e => e.min_distance_ratio())
    }
    pub fn check_invariants(&self) -> std::result::Result<(), String> {
        dispatch!(self, e => e.check_invariants())
    }
    /// The shear rate of the Lees–Edwards boundaries (0: unsheared).
    pub fn shear_rate(&self) -> f64 {
        dispatch!(self, e => e.shear_rate())
    }
    /// The x offset `δ ∈ [0, L)` of the images one box up (0 unsheared).
    pub fn shear_offset(&self) -> f64 {
        dispatch!(self, e => e.shear_offset())
    }
    /// The pressure tensor's window series of a sheared run.
    pub fn stress_series(&self) -> Option<&StressSeries> {
        dispatch!(self, e => e.stress_series())
    }
    /// `Σ m V` with the peculiar velocities `V = v − a (y − L/2) e_x`.
    pub fn peculiar_momentum(&self) -> Vec<f64> {
        dispatch!(self, e => e.peculiar_momentum().to_vec())
    }
}
