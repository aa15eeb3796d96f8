//! A mixture as the engines need it: species properties, the symmetric pair matrices and the
//! contact values of the pair correlation. Validation of user input with field names and
//! allowed ranges is done once, in `deltamix.System` (Python); this type only refuses states
//! in which an engine could not run, with a message naming what is wrong.

use crate::collision::PairRule;
use crate::error::Error;
use serde::{Deserialize, Serialize};

/// An `s`-component Δ-model mixture in `dim` dimensions.
///
/// Matrices are `s×s`, row-major, symmetric. `chi` holds the contact values `χ_ij` the Enskog
/// collision frequencies use (all ones in the Boltzmann limit); MD ignores it.
/// Checkpoints save it field by field (serde) and check it again on restore ([`Mixture::validated`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mixture {
    pub dim: usize,
    pub masses: Vec<f64>,
    pub diameters: Vec<f64>,
    pub fractions: Vec<f64>,
    pub phi: f64,
    pub alpha: Vec<f64>,
    pub delta: Vec<f64>,
    pub chi: Vec<f64>,
}

impl Mixture {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dim: usize,
        masses: Vec<f64>,
        diameters: Vec<f64>,
        fractions: Vec<f64>,
        phi: f64,
        alpha: Vec<f64>,
        delta: Vec<f64>,
        chi: Vec<f64>,
    ) -> Result<Self, Error> {
        let s = masses.len();
        let err = |m: String| Err(Error::Invalid(m));
        if dim != 2 && dim != 3 {
            return err(format!("dim: must be 2 or 3, got {dim}"));
        }
        if s == 0 {
            return err("species: at least one species is required".into());
        }
        if diameters.len() != s || fractions.len() != s {
            return err(format!(
                "species: masses, diameters and fractions must have the same length ({s}, {}, {})",
                diameters.len(),
                fractions.len()
            ));
        }
        for (name, values) in [("mass", &masses), ("diameter", &diameters), ("fraction", &fractions)] {
            if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return err(format!("species.{name}: must be finite and > 0, got {v}"));
            }
        }
        if !(phi.is_finite() && phi >= 0.0 && phi < 1.0) {
            return err(format!("phi: must be in [0, 1), got {phi}"));
        }
        for (name, matrix) in [("alpha", &alpha), ("delta", &delta), ("chi", &chi)] {
            if matrix.len() != s * s {
                return err(format!("{name}: must have {} entries (s×s), got {}", s * s, matrix.len()));
            }
            for i in 0..s {
                for j in 0..s {
                    if matrix[i * s + j] != matrix[j * s + i] {
                        return err(format!("{name}: must be symmetric, [{i}][{j}] != [{j}][{i}]"));
                    }
                }
            }
        }
        if let Some(a) = alpha.iter().find(|a| !(**a > 0.0 && **a <= 1.0)) {
            return err(format!("alpha: must be in (0, 1], got {a}"));
        }
        if let Some(d) = delta.iter().find(|d| !(d.is_finite() && **d >= 0.0)) {
            return err(format!("delta: must be finite and >= 0, got {d}"));
        }
        if let Some(c) = chi.iter().find(|c| !(c.is_finite() && **c > 0.0)) {
            return err(format!("chi: must be finite and > 0, got {c}"));
        }
        Ok(Mixture { dim, masses, diameters, fractions, phi, alpha, delta, chi })
    }

    /// Number of species `s`.
    /// The same mixture, checked as [`Mixture::new`] checks one (for a decoded checkpoint).
    pub fn validated(self) -> Result<Self, Error> {
        Mixture::new(self.dim, self.masses, self.diameters, self.fractions, self.phi, self.alpha, self.delta, self.chi)
    }

    pub fn species(&self) -> usize {
        self.masses.len()
    }

    /// `σ_ij = (σ_i + σ_j)/2`.
    pub fn sigma_ij(&self, i: usize, j: usize) -> f64 {
        0.5 * (self.diameters[i] + self.diameters[j])
    }

    pub fn alpha_ij(&self, i: usize, j: usize) -> f64 {
        self.alpha[i * self.species() + j]
    }

    pub fn delta_ij(&self, i: usize, j: usize) -> f64 {
        self.delta[i * self.species() + j]
    }

    pub fn chi_ij(&self, i: usize, j: usize) -> f64 {
        self.chi[i * self.species() + j]
    }

    /// The collision rule of a particle of species `i` hitting one of species `j`.
    pub fn pair_rule(&self, i: usize, j: usize) -> PairRule {
        PairRule::new(self.masses[i], self.masses[j], self.alpha_ij(i, j), self.delta_ij(i, j))
    }

    /// All `s×s` pair rules, row-major, for table look-up in hot loops.
    pub fn pair_rules(&self) -> Vec<PairRule> {
        let s = self.species();
        (0..s * s).map(|k| self.pair_rule(k / s, k % s)).collect()
    }

    /// Volume of the unit-diameter particle: `π/4` (disk) or `π/6` (sphere).
    pub fn unit_volume(&self) -> f64 {
        if self.dim == 2 { std::f64::consts::PI / 4.0 } else { std::f64::consts::PI / 6.0 }
    }

    /// Total number density `n` giving the solid fraction `φ = Σ_i v_d n_i σ_i^d`.
    pub fn number_density(&self) -> f64 {
        let mean_volume: f64 = self
            .fractions
            .iter()
            .zip(&self.diameters)
            .map(|(x, sigma)| x * self.unit_volume() * sigma.powi(self.dim as i32))
            .sum();
        self.phi / mean_volume
    }

    /// Plain (not mole-weighted) averages `m̄ = Σ m_i / s` and `σ̄ = Σ σ_i / s`.
    pub fn mean_mass(&self) -> f64 {
        self.masses.iter().sum::<f64>() / self.species() as f64
    }

    pub fn mean_diameter(&self) -> f64 {
        self.diameters.iter().sum::<f64>() / self.species() as f64
    }

    /// Species counts for `n` particles: `round(x_i n)` with the remainder given to the species
    /// whose rounding lost most, so that the counts sum to `n`.
    pub fn species_counts(&self, n: usize) -> Vec<usize> {
        let total: f64 = self.fractions.iter().sum();
        let exact: Vec<f64> = self.fractions.iter().map(|x| x / total * n as f64).collect();
        let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
        let mut remainder = n - counts.iter().sum::<usize>();
        let mut order: Vec<usize> = (0..counts.len()).collect();
        order.sort_by(|&a, &b| {
            let fa = exact[a] - exact[a].floor();
            let fb = exact[b] - exact[b].floor();
            fb.partial_cmp(&fa).unwrap().then(a.cmp(&b))
        });
        for &k in order.iter().cycle() {
            if remainder == 0 {
                break;
            }
            counts[k] += 1;
            remainder -= 1;
        }
        counts
    }
}
