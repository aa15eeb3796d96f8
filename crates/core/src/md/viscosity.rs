//! The shear viscosity of the unsheared, homogeneous state by Einstein–Helfand: the mean-square
//! increment of the Helfand moments `G_ab(t) = V ∫₀ᵗ P_ab dt'` of the traceless pressure tensor,
//! `η = lim ⟨[G(t₀+t) − G(t₀)]²⟩ / (2 V T t)`.
//!
//! **Exact for hard particles.** `V P_ab = Σ_p m v_a v_b + Σ_collisions r_12,a Δp_1,b δ(t − t_c)`
//! (`r_12 = r_1 − r_2` the minimum-image contact vector, `Δp_1` the momentum particle 1
//! received, Δ-kick included: the same collisional virial as the pressure in
//! [`super::measure`]). Between events the kinetic sums `Σ m v_a v_b` are constant, so their
//! integral grows by `sum × (t − t_last)`; a collision changes them by the two particles'
//! change and adds its impulsive term `r_12,a Δp_1,b` to the moment. Nothing is sampled or
//! interpolated: the moment at a sample is exact (rounding aside; the kinetic sums are
//! recomputed from every particle at each sample so that it never accumulates).
//!
//! **Channels.** The independent traceless components, which an isotropic fluid correlates alike:
//! the off-diagonal `xy` (2D) or `xy, xz, yz` (3D), then the half-differences `(P_xx − P_yy)/2`
//! (2D) or `(P_xx − P_yy)/2, (P_yy − P_zz)/2, (P_zz − P_xx)/2` (3D). The estimate that uses the
//! whole traceless tensor (Daivis & Evans, J. Chem. Phys. 100, 541 (1994)) weights them
//! `2, 2` (2D, over 4) and `2, 2, 2, 4/3, 4/3, 4/3` (3D, over 10); the Python side applies them.
//!
//! **Correlator.** The moments feed a one-dimensional [`Correlator`] (each channel its own group)
//! every `every` engine samples: `Σ ΔG²` at log-spaced lags over every origin. Its `velocity`
//! slot carries the kinetic stress `Σ m v_a v_b` at the sample (not needed by η; its
//! autocorrelation is the kinetic part's).
//!
//! **Snapshots for the errors and the transient.** Cumulative copies of the correlator's `Σ ΔG²`
//! and origin counts are kept at correlator-sample counts that are multiples of a stride that
//! doubles whenever more than [`MAX_SNAPSHOTS`] are held (as the pair histograms' snapshots):
//! the differences of two snapshots are the sums over the pairs whose later end falls between
//! them, so that the analysis can drop the start-up transient and form time blocks for the
//! standard error, identically however the run was cut.

use super::engine::MdEngine;
use super::particle::Particle;
use crate::correlator::{Correlator, Lag};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Snapshots kept at most (then thinned to every other one).
pub const MAX_SNAPSHOTS: usize = 64;
/// Default values per correlator level: lags `0 … 15`, then `8 … 15 × 2^ℓ` (at most 1/8 apart).
pub const DEFAULT_POINTS: usize = 16;
/// Default decimation between levels.
pub const DEFAULT_FACTOR: usize = 2;

/// The settings of the Einstein–Helfand measurement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViscosityConfig {
    /// The correlator takes every `every`-th engine sample (≥ 1).
    pub every: u64,
    /// Values per correlator level (even).
    pub points: usize,
    /// Decimation between levels (divides `points`).
    pub factor: usize,
}

impl Default for ViscosityConfig {
    fn default() -> Self {
        ViscosityConfig { every: 1, points: DEFAULT_POINTS, factor: DEFAULT_FACTOR }
    }
}

impl ViscosityConfig {
    pub fn validate(&self) -> Result<()> {
        if self.every == 0 {
            return Err(Error::Invalid("viscosity every: must be >= 1 engine samples".into()));
        }
        Correlator::new(1, self.points, self.factor, vec![]).map(|_| ())
    }
}

/// Cumulative correlator sums at one moment of the measurement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViscositySnapshot {
    /// Engine samples seen when it was taken (the series' length then, counted from the start
    /// of the measurement).
    pub engine_samples: u64,
    /// Correlator samples fed.
    pub samples: u64,
    /// Lags (in correlator samples) present so far.
    pub lag_samples: Vec<u64>,
    /// Origins per lag.
    pub origins: Vec<u64>,
    /// `Σ ΔG²` per lag and channel, `lags × channels`.
    pub sums: Vec<f64>,
}

/// The measurement's state; see the module documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Viscosity {
    pub config: ViscosityConfig,
    dim: usize,
    /// Time between the correlator's samples.
    pub interval: f64,
    /// Kinetic sums `Σ m v_a v_b` now, per channel.
    kinetic: Vec<f64>,
    /// Helfand moments up to `time`, per channel.
    moment: Vec<f64>,
    /// Engine time (relative to its origin) up to which `moment` runs.
    time: f64,
    /// Engine samples seen.
    seen: u64,
    /// Engine samples in the series when the measurement started.
    pub started_at_sample: u64,
    correlator: Correlator,
    snapshots: Vec<ViscositySnapshot>,
    stride: u64,
}

/// Channels in `dim` dimensions.
pub fn channels(dim: usize) -> usize {
    if dim == 2 {
        2
    } else {
        6
    }
}

/// The traceless components of a symmetric tensor given as its products `t(a, b)`, in the
/// channel order of the module documentation.
#[inline(always)]
fn components<const D: usize>(t: impl Fn(usize, usize) -> f64) -> [f64; 6] {
    if D == 2 {
        [t(0, 1), 0.5 * (t(0, 0) - t(1, 1)), 0.0, 0.0, 0.0, 0.0]
    } else {
        let (xx, yy, zz) = (t(0, 0), t(1, 1), t(2, 2));
        [t(0, 1), t(0, 2), t(1, 2), 0.5 * (xx - yy), 0.5 * (yy - zz), 0.5 * (zz - xx)]
    }
}

impl Viscosity {
    /// Starts at engine time `now` with the particles' kinetic sums; `engine_interval` is the
    /// engine's sampling interval, `engine_samples` the samples it has taken so far.
    pub(crate) fn new<const D: usize>(
        config: ViscosityConfig,
        particles: &[Particle<D>],
        masses: &[f64],
        engine_interval: f64,
        engine_samples: u64,
        now: f64,
    ) -> Result<Self> {
        config.validate()?;
        let c = channels(D);
        let correlator = Correlator::new(1, config.points, config.factor, (0..c as u32).collect())?;
        let mut viscosity = Viscosity {
            config,
            dim: D,
            interval: engine_interval * config.every as f64,
            kinetic: vec![0.0; c],
            moment: vec![0.0; c],
            time: now,
            seen: 0,
            started_at_sample: engine_samples,
            correlator,
            snapshots: Vec::new(),
            stride: 1,
        };
        viscosity.recompute_kinetic(particles, masses);
        Ok(viscosity)
    }

    fn recompute_kinetic<const D: usize>(&mut self, particles: &[Particle<D>], masses: &[f64]) {
        let mut sums = [0.0; 6];
        for p in particles {
            let m = masses[p.species as usize];
            let v = &p.vel;
            let c = components::<D>(|a, b| m * v[a] * v[b]);
            for k in 0..6 {
                sums[k] += c[k];
            }
        }
        let n = self.kinetic.len();
        self.kinetic.copy_from_slice(&sums[..n]);
    }

    /// The moments brought to engine time `now`.
    #[inline(always)]
    fn advance(&mut self, now: f64) {
        let dt = now - self.time;
        for (g, k) in self.moment.iter_mut().zip(&self.kinetic) {
            *g += k * dt;
        }
        self.time = now;
    }

    /// A collision at `now`: contact vector `r` (= r_1 − r_2), masses, velocities before
    /// (`a0`, `b0`) and after (`a1`, `b1`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn collision<const D: usize>(
        &mut self,
        now: f64,
        r: &[f64; D],
        m1: f64,
        m2: f64,
        a0: &[f64; D],
        b0: &[f64; D],
        a1: &[f64; D],
        b1: &[f64; D],
    ) {
        self.advance(now);
        // Impulsive part: r_12,a Δp_1,b (symmetric: Δp_1 is along the contact normal).
        let impulse = components::<D>(|a, b| r[a] * m1 * (a1[b] - a0[b]));
        let kinetic = components::<D>(|a, b| {
            m1 * (a1[a] * a1[b] - a0[a] * a0[b]) + m2 * (b1[a] * b1[b] - b0[a] * b0[b])
        });
        for k in 0..self.moment.len() {
            self.moment[k] += impulse[k];
            self.kinetic[k] += kinetic[k];
        }
    }

    /// The engine's clock is shifted back by `by` (re-basing).
    pub(crate) fn shift_time(&mut self, by: f64) {
        self.time -= by;
    }

    /// At an engine sample at time `now`.
    pub(crate) fn sample<const D: usize>(&mut self, particles: &[Particle<D>], masses: &[f64], now: f64) {
        self.seen += 1;
        self.advance(now);
        self.recompute_kinetic(particles, masses);
        if self.seen % self.config.every != 0 {
            return;
        }
        let values: Vec<f64> = self.moment.iter().zip(&self.kinetic).flat_map(|(&g, &k)| [g, k]).collect();
        self.correlator.feed(&values);
        let fed = self.seen / self.config.every;
        if fed % self.stride == 0 {
            let lags = self.correlator.lags();
            self.snapshots.push(snapshot(self.seen, fed, &lags));
            if self.snapshots.len() > MAX_SNAPSHOTS {
                let doubled = 2 * self.stride;
                self.snapshots.retain(|s| s.samples % doubled == 0);
                self.stride = doubled;
            }
        }
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The correlator's lags now (`sums[channel][0]` is `Σ ΔG²`).
    pub fn lags(&self) -> Vec<Lag> {
        self.correlator.lags()
    }

    /// The cumulative snapshots, oldest first.
    pub fn snapshots(&self) -> &[ViscositySnapshot] {
        &self.snapshots
    }

    /// Engine samples seen since the start.
    pub fn engine_samples(&self) -> u64 {
        self.seen
    }

    /// Checks a restored state.
    pub(crate) fn check(&self, dim: usize) -> Result<()> {
        let c = channels(dim);
        let bad = || Err(Error::Checkpoint("checkpoint: the viscosity state has the wrong size".into()));
        if self.dim != dim || self.kinetic.len() != c || self.moment.len() != c || self.correlator.channels() != c || self.stride == 0 {
            return bad();
        }
        for s in &self.snapshots {
            if s.origins.len() != s.lag_samples.len() || s.sums.len() != s.lag_samples.len() * c {
                return bad();
            }
        }
        self.correlator.check()
    }
}

fn snapshot(engine_samples: u64, samples: u64, lags: &[Lag]) -> ViscositySnapshot {
    ViscositySnapshot {
        engine_samples,
        samples,
        lag_samples: lags.iter().map(|l| l.samples).collect(),
        origins: lags.iter().map(|l| l.origins).collect(),
        sums: lags.iter().flat_map(|l| l.sums.iter().map(|s| s[0])).collect(),
    }
}

impl<const D: usize> MdEngine<D> {
    /// Switches the Einstein–Helfand measurement on from now (moments start at zero), replacing
    /// any earlier one.
    pub fn enable_viscosity(&mut self, config: ViscosityConfig) -> Result<()> {
        if self.shear.is_some() {
            // The unsheared route to η (issue 21): under shear η is −P_xy/a (super::stress).
            return Err(crate::error::Error::Invalid(
                "viscosity: the Einstein–Helfand measurement is of the unsheared state; under shear (shear_rate > 0) η is -P_xy/a".into(),
            ));
        }
        let viscosity = Viscosity::new::<D>(
            config,
            &self.particles,
            &self.mixture.masses,
            self.measurements.interval,
            self.measurements.taken,
            self.now,
        )?;
        self.viscosity = Some(Box::new(viscosity));
        Ok(())
    }

    pub fn viscosity(&self) -> Option<&Viscosity> {
        self.viscosity.as_deref()
    }

    /// At an engine sample (the clock at the sample time).
    pub(super) fn sample_viscosity(&mut self) {
        if let Some(viscosity) = self.viscosity.as_deref_mut() {
            viscosity.sample(&self.particles, &self.mixture.masses, self.now);
        }
    }
}
