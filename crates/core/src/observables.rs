//! Per-species velocity moments, shared by every engine so that `T_i` and `κ_i` mean the same
//! thing everywhere:
//!
//! ```text
//! T_i = m_i ⟨v²⟩_i / d,   κ_i = d ⟨v⁴⟩_i / ((d+2) ⟨v²⟩_i²) − 1
//! ```
//!
//! (κ_i is zero for a Maxwellian; for d = 2 it is the paper's `⟨v⁴⟩/2⟨v²⟩² − 1`.)

/// Sums of `v²` and `v⁴` per species over a set of particles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpeciesMoments {
    pub count: Vec<u64>,
    pub sum_v2: Vec<f64>,
    pub sum_v4: Vec<f64>,
}

impl SpeciesMoments {
    pub fn new(species: usize) -> Self {
        SpeciesMoments { count: vec![0; species], sum_v2: vec![0.0; species], sum_v4: vec![0.0; species] }
    }

    /// Moments of velocities stored flat (`dim` components per particle) with their species.
    pub fn from_flat(velocities: &[f64], species_of: &[u32], dim: usize, species: usize) -> Self {
        let mut moments = SpeciesMoments::new(species);
        for (p, &kind) in species_of.iter().enumerate() {
            let v = &velocities[p * dim..(p + 1) * dim];
            moments.add(kind as usize, v.iter().map(|c| c * c).sum());
        }
        moments
    }

    #[inline(always)]
    pub fn add(&mut self, kind: usize, speed_squared: f64) {
        self.count[kind] += 1;
        self.sum_v2[kind] += speed_squared;
        self.sum_v4[kind] += speed_squared * speed_squared;
    }

    /// `T_i = m_i ⟨v²⟩_i / d` for each species (NaN for an empty species).
    pub fn partial_temperatures(&self, masses: &[f64], dim: usize) -> Vec<f64> {
        (0..self.count.len())
            .map(|i| masses[i] * self.sum_v2[i] / self.count[i] as f64 / dim as f64)
            .collect()
    }

    /// `κ_i = d ⟨v⁴⟩_i / ((d+2) ⟨v²⟩_i²) − 1` for each species.
    pub fn kurtosis(&self, dim: usize) -> Vec<f64> {
        let d = dim as f64;
        (0..self.count.len())
            .map(|i| {
                let n = self.count[i] as f64;
                let v2 = self.sum_v2[i] / n;
                let v4 = self.sum_v4[i] / n;
                d * v4 / ((d + 2.0) * v2 * v2) - 1.0
            })
            .collect()
    }

    /// `T = Σ x_i T_i` with `x_i` the measured number fractions.
    pub fn temperature(&self, masses: &[f64], dim: usize) -> f64 {
        let total: u64 = self.count.iter().sum();
        let partial = self.partial_temperatures(masses, dim);
        (0..self.count.len()).map(|i| self.count[i] as f64 / total as f64 * partial[i]).sum()
    }
}
