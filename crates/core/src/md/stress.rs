//! What a sheared run measures: the pressure tensor (kinetic and collisional parts) and the
//! species' moments of the peculiar velocity `V = v − a (y − L/2) e_x`, exact time averages
//! over each sampling window (the blocks of the error analysis), O(1) per event.
//!
//! In free flight `V_x = v_x − a y(t)` changes linearly, `V(t) = W + t U` with
//! `W = V(0) ` extrapolated to the time origin along the particle's flight and `U = −a v_y e_x`:
//! per species the sums `Σ m W Wᵀ`, `Σ m (W Uᵀ + U Wᵀ)`, `Σ m U Uᵀ` make the kinetic tensor
//! `Σ m V Vᵀ` a quadratic in `t`, and the sums of the coefficients of `|V|⁴` a quartic, so their
//! integrals over a window are exact. A collision changes the two particles' `W` and `U` (their
//! sums are updated), a crossing of the sliding boundary changes neither (`v_x − a y` is
//! continuous there; updated all the same, to rounding). The collisional part is the virial
//! `Σ r_12,α Δp_1,β` of the window's collisions (the tensor whose trace gives `Z` unsheared).
//! At every sample the sums are recomputed from all particles, so rounding never accumulates.
//!
//! Per window: the kinetic tensor `∫ Σ m V Vᵀ dt / (V_box Δt)`, the collisional tensor
//! `Σ r Δp / (V_box Δt)` (both d×d, in the system's units of pressure), and the species'
//! `T_i` and `κ_i` of the peculiar velocities, which replace the lab-frame ones in the engine's
//! time series (see [`Stress::sample`]).

use super::measure::Measurements;
use super::particle::Particle;
use crate::mixture::Mixture;
use crate::observables::SpeciesMoments;
use serde::{Deserialize, Serialize};

/// The window series of a sheared run, `n` windows, row-major.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StressSeries {
    /// Kinetic pressure tensor of each window, `n×d×d`.
    pub kinetic: Vec<f64>,
    /// Collisional pressure tensor of each window, `n×d×d`.
    pub collisional: Vec<f64>,
    /// Each window's duration, `n`.
    pub duration: Vec<f64>,
}

/// The accumulators (module doc). Tensors `d×d` per species, row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Stress {
    pub dim: usize,
    pub rate: f64,
    /// `Σ m W Wᵀ`, `Σ m (W Uᵀ + U Wᵀ)`, `Σ m U Uᵀ` per species, `s×d×d` each.
    pub t0: Vec<f64>,
    pub t1: Vec<f64>,
    pub t2: Vec<f64>,
    /// The five coefficients of `Σ |V(t)|⁴` per species, `s×5`.
    pub quartic: Vec<f64>,
    /// Time (relative to the origin) up to which the integrals run.
    pub time: f64,
    pub window_start: f64,
    /// `∫ Σ m V Vᵀ dt` per species (`s×d×d`) and `∫ Σ |V|⁴ dt` per species (`s`).
    pub integral_tensor: Vec<f64>,
    pub integral_v4: Vec<f64>,
    /// `Σ r_12,α Δp_1,β` over the window, `d×d`.
    pub virial: Vec<f64>,
    pub series: StressSeries,
}

/// `W` and `U` of a particle (module doc), at the time origin.
#[inline(always)]
fn flight<const D: usize>(p: &Particle<D>, rate: f64, box_len: f64) -> ([f64; D], [f64; D]) {
    let mut w = p.vel;
    // y extrapolated back to the origin along the flight, then V_x there.
    w[0] -= rate * (p.pos[1] - p.vel[1] * p.time - 0.5 * box_len);
    let mut u = [0.0; D];
    u[0] = -rate * p.vel[1];
    (w, u)
}

impl Stress {
    pub fn new(species: usize, dim: usize) -> Self {
        let tensor = vec![0.0; species * dim * dim];
        Stress {
            dim,
            rate: 0.0,
            t0: tensor.clone(),
            t1: tensor.clone(),
            t2: tensor.clone(),
            quartic: vec![0.0; species * 5],
            time: 0.0,
            window_start: 0.0,
            integral_tensor: tensor,
            integral_v4: vec![0.0; species],
            virial: vec![0.0; dim * dim],
            series: StressSeries::default(),
        }
    }

    /// Adds `sign ×` particle `p`'s coefficients to its species' sums.
    #[inline]
    fn account<const D: usize>(&mut self, p: &Particle<D>, mass: f64, box_len: f64, sign: f64) {
        let (w, u) = flight(p, self.rate, box_len);
        let base = p.species as usize * D * D;
        for a in 0..D {
            for b in 0..D {
                self.t0[base + a * D + b] += sign * mass * w[a] * w[b];
                self.t1[base + a * D + b] += sign * mass * (w[a] * u[b] + u[a] * w[b]);
                self.t2[base + a * D + b] += sign * mass * u[a] * u[b];
            }
        }
        let c0: f64 = w.iter().map(|x| x * x).sum();
        let c1 = 2.0 * w[0] * u[0];
        let c2 = u[0] * u[0];
        let q = &mut self.quartic[p.species as usize * 5..p.species as usize * 5 + 5];
        q[0] += sign * c0 * c0;
        q[1] += sign * 2.0 * c0 * c1;
        q[2] += sign * (c1 * c1 + 2.0 * c0 * c2);
        q[3] += sign * 2.0 * c1 * c2;
        q[4] += sign * c2 * c2;
    }

    #[inline]
    pub fn add<const D: usize>(&mut self, p: &Particle<D>, mass: f64, box_len: f64) {
        self.account(p, mass, box_len, 1.0);
    }

    #[inline]
    pub fn remove<const D: usize>(&mut self, p: &Particle<D>, mass: f64, box_len: f64) {
        self.account(p, mass, box_len, -1.0);
    }

    /// The integrals brought up to `now` (relative time).
    #[inline]
    pub fn integrate(&mut self, now: f64) {
        let (t1, t2) = (self.time, now);
        let span = |k: i32| (t2.powi(k + 1) - t1.powi(k + 1)) / (k + 1) as f64;
        let (s0, s1, s2, s3, s4) = (span(0), span(1), span(2), span(3), span(4));
        for i in 0..self.integral_tensor.len() {
            self.integral_tensor[i] += self.t0[i] * s0 + self.t1[i] * s1 + self.t2[i] * s2;
        }
        for i in 0..self.integral_v4.len() {
            let q = &self.quartic[i * 5..i * 5 + 5];
            self.integral_v4[i] += q[0] * s0 + q[1] * s1 + q[2] * s2 + q[3] * s3 + q[4] * s4;
        }
        self.time = now;
    }

    /// A collision at `now` of `before` → `after` (each pair of records at `now`), with
    /// separation `r = r_1 − r_2` and momentum `dp` received by particle 1.
    #[inline]
    pub fn collision<const D: usize>(&mut self, now: f64, before: [&Particle<D>; 2], after: [&Particle<D>; 2], masses: [f64; 2], r: &[f64; D], dp: &[f64; D], box_len: f64) {
        self.integrate(now);
        for k in 0..2 {
            self.remove(before[k], masses[k], box_len);
            self.add(after[k], masses[k], box_len);
        }
        for a in 0..D {
            for b in 0..D {
                self.virial[a * D + b] += r[a] * dp[b];
            }
        }
    }

    /// Sums recomputed from every particle, integrals zero, a window starting at `now`.
    /// Returns the peculiar moments at the instant `now`.
    pub fn reset<const D: usize>(&mut self, particles: &[Particle<D>], masses: &[f64], box_len: f64, now: f64) -> SpeciesMoments {
        self.resum(particles, masses, box_len);
        let mut moments = SpeciesMoments::new(masses.len());
        for p in particles {
            let (w, u) = flight(p, self.rate, box_len);
            let v2: f64 = (0..D).map(|k| (w[k] + now * u[k]).powi(2)).sum();
            moments.add(p.species as usize, v2);
        }
        self.integral_tensor.iter_mut().for_each(|x| *x = 0.0);
        self.integral_v4.iter_mut().for_each(|x| *x = 0.0);
        self.virial.iter_mut().for_each(|x| *x = 0.0);
        self.time = now;
        self.window_start = now;
        moments
    }

    /// The sums recomputed from every particle (the integrals kept).
    pub fn resum<const D: usize>(&mut self, particles: &[Particle<D>], masses: &[f64], box_len: f64) {
        for x in self.t0.iter_mut().chain(self.t1.iter_mut()).chain(self.t2.iter_mut()).chain(self.quartic.iter_mut()) {
            *x = 0.0;
        }
        for p in particles {
            self.add(p, masses[p.species as usize], box_len);
        }
    }

    /// Clocks re-based by `offset` (the particles' already are).
    pub fn shift_time(&mut self, offset: f64) {
        self.time -= offset;
        self.window_start -= offset;
    }

    /// Ends the window at `now`: records its tensors, and replaces the last sample of the
    /// engine's lab-frame `T_i`, `κ_i` (window and instant) and `Z` by the peculiar ones.
    pub fn sample<const D: usize>(&mut self, mixture: &Mixture, measurements: &mut Measurements, particles: &[Particle<D>], box_len: f64, now: f64) {
        let s = mixture.species();
        self.integrate(now);
        let window = now - self.window_start;
        let volume = box_len.powi(D as i32);
        let mut kinetic = vec![0.0; D * D];
        let mut mean = SpeciesMoments::new(s);
        for i in 0..s {
            let m = mixture.masses[i];
            let base = i * D * D;
            let mut trace = 0.0;
            for a in 0..D * D {
                kinetic[a] += self.integral_tensor[base + a] / (volume * window);
            }
            for a in 0..D {
                trace += self.integral_tensor[base + a * D + a];
            }
            mean.count[i] = measurements.counts[i];
            mean.sum_v2[i] = trace / m / window;
            mean.sum_v4[i] = self.integral_v4[i] / window;
        }
        let collisional: Vec<f64> = self.virial.iter().map(|x| x / (volume * window)).collect();
        let trace = |t: &[f64]| (0..D).map(|a| t[a * D + a]).sum::<f64>();
        let compressibility = (trace(&kinetic) + trace(&collisional)) / trace(&kinetic);
        self.series.kinetic.extend_from_slice(&kinetic);
        self.series.collisional.extend_from_slice(&collisional);
        self.series.duration.push(window);
        let instant = self.reset(particles, &mixture.masses, box_len, now);
        let series = &mut measurements.series;
        let replace = |values: &mut Vec<f64>, new: Vec<f64>| {
            let start = values.len() - new.len();
            values[start..].copy_from_slice(&new);
        };
        replace(&mut series.mean_temperatures, mean.partial_temperatures(&mixture.masses, D));
        replace(&mut series.mean_kurtosis, mean.kurtosis(D));
        replace(&mut series.temperatures, instant.partial_temperatures(&mixture.masses, D));
        replace(&mut series.kurtosis, instant.kurtosis(D));
        *series.compressibility.last_mut().expect("a sample was recorded") = compressibility;
    }
}
