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

/// Samples per collision per particle (above a floor of 10 000) beyond which DSMC and MD stop a
/// run: the time per collision has then grown without bound (a gas cooling with no steady
/// state), and sampling at a fixed time interval would take ever more samples — memory without
/// limit — for ever fewer collisions. The default intervals, a fraction of the mean free time at
/// the start, give a few per collision per particle in a steady state; a run started 100 times
/// hotter than its steady state reaches about 20.
pub const MAX_SAMPLES_PER_COLLISION: u64 = 100;

/// True when `samples` taken over `collisions` pair collisions of `particles` particles exceed
/// [`MAX_SAMPLES_PER_COLLISION`] per collision per particle plus 10 000.
pub fn oversampled(samples: u64, collisions: u64, particles: usize) -> bool {
    samples >= 10_000 + MAX_SAMPLES_PER_COLLISION * 2 * collisions / particles.max(1) as u64
}
