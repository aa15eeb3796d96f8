//! Uniform shear flow `u_x = a y` in the Lagrangian frame: the homogeneous Boltzmann equation
//! of the peculiar velocities `V = v − a y e_x`,
//!
//! ```text
//! ∂_t f − a V_y ∂f/∂V_x = J[f, f],
//! ```
//!
//! whose streaming part is the exact linear flow `dV_x/dt = −a V_y` (`V_y`, `V_z` unchanged):
//! over a time `τ`, `V ↦ L(aτ) V` with `L(c) = 1 − c e_x e_yᵀ`, and `L(c) L(c') = L(c + c')`.
//!
//! # How the engine carries it
//!
//! The streaming is the same linear map for every particle, so the engine stores
//! `W = L(−a(t − t_ref)) V` — the velocities streamed back to a *reference time* `t_ref` — which
//! only collisions change. A candidate at time `t` is tested and performed on
//! `V = L(a(t − t_ref)) W` (two multiply-adds per particle), and the collided velocities are
//! streamed back. This is the exact dynamics (no time step): `L` is a group, so a collision
//! at `t` sees exactly the velocities the continuous streaming gives, whatever `t_ref` is.
//!
//! The majorant's caps bound `|W|`, and `|g_V| = |L(aτ) g_W| ≤ λ |g_W|` with
//! `λ = ‖L(a τ_reach)‖ = c/2 + √(1 + c²/4)`, `c = a τ_reach` (the largest singular value of
//! `L`), for every candidate within `|t − t_ref| ≤ τ_reach`. So the candidate rate is `λ R̂`,
//! a candidate is accepted with `|g_V|/(λ M_ab)`, and the batch's cheap test on `W` (with
//! `C_i + C_j`) still only rejects candidates that the exact test rejects. Every pending
//! candidate is re-tested exactly at its turn, on `V`.
//!
//! `t_ref` moves forward (a *rebase*: every `W` streamed to the new reference, one pass over
//! the particles, followed by the majorant's refresh) at every refresh, at every sample (so
//! that samples, running moments and histograms read the peculiar velocities themselves),
//! and whenever the next candidate would fall a time `τ_reach` past `t_ref`; `τ_reach` is the
//! sample interval, at most [`MAX_STRAIN_BETWEEN_REBASES`]`/a`, and never below two candidate
//! spacings (so that a rebase is always followed by a candidate).
//!
//! # What is measured
//!
//! At each sample: the kinetic pressure tensor `P^k_αβ = (n/N) Σ_a m_a V_α V_β` (units of
//! `nT`, `n` the collision density: 1 at φ = 0), and the cumulative energy the collisions have
//! changed, `E_c = Σ_collisions ΔE` (the Δ-injection minus the inelastic loss, in the `V`
//! frame). The energy balance `d/dt (N/n)(d p/2) = −(N/n) a P_xy + dE_c/dt` holds exactly
//! (`d p/2` the kinetic energy per volume), so a steady state has `a P_xy = (n/N) dE_c/dt`.
//! The collisional transfer part of the stress is zero at φ = 0, the only density
//! the sheared engine accepts (see [`super::DsmcConfig::shear_rate`]).

use serde::{Deserialize, Serialize};

/// The largest strain `a τ_reach` between two rebases (unless the sample interval is shorter):
/// `λ(0.2) = 1.105`, the candidate rate's inflation it costs, against one extra pass over the
/// particles (and refresh) per `0.2/a` of time. Measured (examples/dsmc_throughput, 2D Case I,
/// N = 10⁵, a* ≈ 0.5, docs/performance.md): 0.1, 0.2 and 0.5 give 0.72, 0.78 and 0.71 of the
/// unsheared engine's rate.
pub const MAX_STRAIN_BETWEEN_REBASES: f64 = 0.2;

/// Relative margin on `λ`: the rounding of `|g_V|²` can exceed `λ²|g_W|²` by a few ulp; a
/// larger bound never biases the thinning.
const BOUND_MARGIN: f64 = 1e-9;

/// The shear state of a sheared run (part of the checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Shear {
    /// `a`, 1/time.
    pub(super) rate: f64,
    /// `t_ref`: the stored velocities are the peculiar ones streamed back to this time.
    pub(super) reference_time: f64,
    /// The longest time between rebases the set-up asks for (before the candidate spacing).
    pub(super) horizon: f64,
    /// Candidates at `t ≥ next_rebase_time` are performed only after a rebase.
    pub(super) next_rebase_time: f64,
    /// `λ ≥ ‖L(a(t − t_ref))‖` for every candidate before the next rebase.
    pub(super) bound: f64,
    /// `E_c`: the energy the collisions changed so far, `Σ ΔE` (the kinetic energy is `½ Σ m V²`).
    pub(super) collisional_energy: f64,
}

/// `V ↦ L(c) V`: `V_x −= c V_y`.
#[inline(always)]
pub(super) fn stream<const D: usize>(v: &mut [f64; D], strain: f64) {
    v[0] -= strain * v[1];
}

/// `‖L(c)‖₂ = |c|/2 + √(1 + c²/4)`.
pub(super) fn stretch(strain: f64) -> f64 {
    let half = 0.5 * strain.abs();
    half + (1.0 + half * half).sqrt()
}

impl Shear {
    /// The state at time 0 of a run sheared at `rate > 0`, sampled every `sample_interval` (or
    /// on a collision schedule, `None`).
    pub(super) fn new(rate: f64, sample_interval: Option<f64>) -> Self {
        let longest = MAX_STRAIN_BETWEEN_REBASES / rate;
        let horizon = sample_interval.map_or(longest, |dt| dt.min(longest));
        Shear { rate, reference_time: 0.0, horizon, next_rebase_time: 0.0, bound: 1.0, collisional_energy: 0.0 }
    }

    /// The strain `a (t − t_ref)` of a candidate at time `t`.
    #[inline(always)]
    pub(super) fn strain(&self, t: f64) -> f64 {
        self.rate * (t - self.reference_time)
    }

    /// Streams every stored velocity to the new reference time `at`.
    pub(super) fn rebase<const D: usize>(&mut self, velocities: &mut [[f64; D]], at: f64) {
        let strain = self.strain(at);
        if strain != 0.0 {
            for v in velocities.iter_mut() {
                stream(v, strain);
            }
        }
        self.reference_time = at;
    }

    /// After a rebase and the majorant's refresh (candidate rate `rate`, unsheared, the engine
    /// at `engine_time ≤ t_ref`): the reach of this reference, `λ`, and the sheared rate.
    pub(super) fn bound_rate(&mut self, engine_time: f64, rate: &mut f64, inverse_rate: &mut f64) {
        // Candidates come after engine_time (≥ t_ref − reach) and before t_ref + reach.
        let reach = self.horizon.max(self.reference_time - engine_time).max(2.0 * *inverse_rate);
        self.next_rebase_time = self.reference_time + reach;
        self.bound = stretch(self.rate * reach) * (1.0 + BOUND_MARGIN);
        self.scale_rate(rate, inverse_rate);
    }

    /// The unsheared candidate rate (fresh from `set_kinds`) raised by `λ`.
    #[inline]
    pub(super) fn scale_rate(&self, rate: &mut f64, inverse_rate: &mut f64) {
        *rate *= self.bound;
        *inverse_rate = 1.0 / *rate;
    }

    /// Whether a decoded state is one a run of rate `rate` can be in.
    pub(super) fn is_consistent(&self, rate: f64) -> bool {
        let finite = [self.reference_time, self.horizon, self.next_rebase_time, self.bound, self.collisional_energy]
            .iter()
            .all(|x| x.is_finite());
        finite
            && self.rate.to_bits() == rate.to_bits()
            && self.horizon > 0.0
            && self.bound >= 1.0
            && self.next_rebase_time >= self.reference_time
    }
}

/// `P^k = (n/N) Σ_a m_a V_a V_aᵀ`, flat d×d row-major, of the particles grouped by species
/// (`counts[i]` of mass `masses[i]`).
pub(super) fn kinetic_pressure<const D: usize>(velocities: &[[f64; D]], counts: &[usize], masses: &[f64], density: f64) -> Vec<f64> {
    let mut tensor = vec![0.0; D * D];
    let mut start = 0;
    for (&count, &mass) in counts.iter().zip(masses) {
        let mut species = [[0.0; D]; D];
        for v in &velocities[start..start + count] {
            for (alpha, row) in species.iter_mut().enumerate() {
                for (beta, entry) in row.iter_mut().enumerate() {
                    *entry += v[alpha] * v[beta];
                }
            }
        }
        for (alpha, row) in species.iter().enumerate() {
            for (beta, entry) in row.iter().enumerate() {
                tensor[alpha * D + beta] += mass * entry;
            }
        }
        start += count;
    }
    let scale = density / velocities.len() as f64;
    tensor.iter_mut().for_each(|x| *x *= scale);
    tensor
}

impl<const D: usize> super::engine::DsmcEngine<D> {
    /// The velocities at the time of the last event: the peculiar ones under shear (the stored
    /// ones streamed from `t_ref`), the stored ones otherwise.
    pub(super) fn peculiar_velocities(&self) -> Vec<[f64; D]> {
        let mut velocities = self.velocities.clone();
        if let Some(shear) = &self.shear {
            let strain = shear.strain(self.time);
            velocities.iter_mut().for_each(|v| stream(v, strain));
        }
        velocities
    }
}
