//! The Δ-model collision rule (Brito, Soto & Garzó, eqs. 1.1–1.2), the only copy in deltamix.
//!
//! Particle 1 of species i meets particle 2 of species j; `ŝ` is the unit vector from 1 to 2 and
//! `g = v1 − v2`; the pair approaches when `ŝ·g > 0`. Then
//!
//! ```text
//! v1' = v1 − μ_ji (1+α_ij)(ŝ·g) ŝ − 2 μ_ji Δ_ij ŝ
//! v2' = v2 + μ_ij (1+α_ij)(ŝ·g) ŝ + 2 μ_ij Δ_ij ŝ,      μ_ij = m_i/(m_i+m_j)
//! ```
//!
//! so that `ŝ·g' = −α_ij ŝ·g − 2Δ_ij` (eq. 1.4) and momentum is conserved.

/// The collision rule of one species pair (i, j), with its coefficients precomputed so that
/// a collision costs one dot product and two scaled vector updates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairRule {
    /// `μ_ji (1+α_ij)`: normal kick of particle 1 per unit of `ŝ·g`.
    pub kick_1: f64,
    /// `2 μ_ji Δ_ij`: energy-injection kick of particle 1.
    pub inject_1: f64,
    /// `μ_ij (1+α_ij)`.
    pub kick_2: f64,
    /// `2 μ_ij Δ_ij`.
    pub inject_2: f64,
    /// `α_ij`.
    pub alpha: f64,
    /// `Δ_ij`.
    pub delta: f64,
    /// `m_i`, `m_j`.
    pub mass_1: f64,
    pub mass_2: f64,
}

impl PairRule {
    /// The rule for a particle of mass `mass_1` (species i) hitting one of mass `mass_2`
    /// (species j) with restitution `alpha` ∈ (0, 1] and injection velocity `delta` ≥ 0.
    pub fn new(mass_1: f64, mass_2: f64, alpha: f64, delta: f64) -> Self {
        let total = mass_1 + mass_2;
        let mu_21 = mass_2 / total; // μ_ji
        let mu_12 = mass_1 / total; // μ_ij
        PairRule {
            kick_1: mu_21 * (1.0 + alpha),
            inject_1: 2.0 * mu_21 * delta,
            kick_2: mu_12 * (1.0 + alpha),
            inject_2: 2.0 * mu_12 * delta,
            alpha,
            delta,
            mass_1,
            mass_2,
        }
    }

    /// The same pair seen from the other particle: (j, i).
    pub fn swapped(&self) -> Self {
        PairRule::new(self.mass_2, self.mass_1, self.alpha, self.delta)
    }

    /// Applies the direct collision (eqs. 1.1–1.2) in place and returns `ŝ·g` before it.
    ///
    /// `s_hat` must be a unit vector pointing from particle 1 to particle 2. The rule is applied
    /// whatever the sign of `ŝ·g`: deciding whether a pair collides is the engine's job.
    #[inline(always)]
    pub fn collide<const D: usize>(&self, v1: &mut [f64; D], v2: &mut [f64; D], s_hat: &[f64; D]) -> f64 {
        let mut normal_g = 0.0;
        for k in 0..D {
            normal_g += s_hat[k] * (v1[k] - v2[k]);
        }
        self.collide_with_normal_g(v1, v2, s_hat, normal_g);
        normal_g
    }

    /// [`PairRule::collide`] when `normal_g = ŝ·(v1 − v2)` is already known (the DSMC engine
    /// draws `ŝ` at a given angle to `g`, so it knows `ŝ·g` before `ŝ`, off the dependency
    /// chain): the same update with that value.
    #[inline(always)]
    pub fn collide_with_normal_g<const D: usize>(
        &self,
        v1: &mut [f64; D],
        v2: &mut [f64; D],
        s_hat: &[f64; D],
        normal_g: f64,
    ) {
        let change_1 = self.kick_1 * normal_g + self.inject_1;
        let change_2 = self.kick_2 * normal_g + self.inject_2;
        for k in 0..D {
            v1[k] -= change_1 * s_hat[k];
            v2[k] += change_2 * s_hat[k];
        }
    }

    /// The restituting collision (eqs. 1.6–1.7): the pre-collisional velocities that the direct
    /// rule maps onto `(v1, v2)` with the same `ŝ`. Its inverse for any input.
    #[inline]
    pub fn restitute<const D: usize>(&self, v1: &mut [f64; D], v2: &mut [f64; D], s_hat: &[f64; D]) {
        let mut normal_g = 0.0;
        for k in 0..D {
            normal_g += s_hat[k] * (v1[k] - v2[k]);
        }
        let inverse_alpha = 1.0 / self.alpha;
        let total = self.mass_1 + self.mass_2;
        let mu_21 = self.mass_2 / total;
        let mu_12 = self.mass_1 / total;
        let change_1 = mu_21 * ((1.0 + inverse_alpha) * normal_g + 2.0 * self.delta * inverse_alpha);
        let change_2 = mu_12 * ((1.0 + inverse_alpha) * normal_g + 2.0 * self.delta * inverse_alpha);
        for k in 0..D {
            v1[k] -= change_1 * s_hat[k];
            v2[k] += change_2 * s_hat[k];
        }
    }

    /// The change of kinetic energy of eq. 1.5 for a collision with normal relative velocity
    /// `normal_g = ŝ·g`: `2 m_ij [Δ² + α Δ (ŝ·g) − (1−α²)/4 (ŝ·g)²]`.
    pub fn energy_change(&self, normal_g: f64) -> f64 {
        let reduced_mass = self.mass_1 * self.mass_2 / (self.mass_1 + self.mass_2);
        2.0 * reduced_mass
            * (self.delta * self.delta + self.alpha * self.delta * normal_g
                - 0.25 * (1.0 - self.alpha * self.alpha) * normal_g * normal_g)
    }
}
