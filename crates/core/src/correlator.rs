//! A multiple-tau (order-n) correlator of positions and velocities of many channels, shared by
//! both engines' diffusion measurements ([`crate::diffusion`]).
//!
//! After Ramírez, Sinha, Yeomans, Frenkel (J. Chem. Phys. 133, 154103 (2010)) and Frenkel &
//! Smit's order-n scheme: level 0 holds the last `p` samples of every channel; every `m`-th
//! value a level receives is passed on to the next level, which therefore holds values `m`
//! times further apart. A value arriving at level `k` is correlated with the `p` values before
//! it at that level: lags `j·m^k` samples, `j = 0 … p−1` at level 0 and `j = p/m … p−1` above
//! (the shorter lags are the lower levels'). Memory: `p·(2d)` numbers per channel and level,
//! `O(N log t)`; work per sample and channel `p + (p − p/m)/(m − 1)` lag evaluations, `O(1)`.
//!
//! **Decimation, not averaging.** The textbook scheme passes on the average of `m` values. For
//! the mean-square displacement that is wrong: the MSD of block-averaged positions is not the
//! MSD (for a diffusing particle it is short by `≈ 2dD·b/3` at block length `b`, a bias of a few
//! per cent at the lags where a level starts). Here every level receives the sample itself at
//! its own boundary (position and velocity at time `k·m^ℓ·Δt`), so every lag is an exact
//! average over its origins. The origins a coarse level loses are close together on the scale
//! of its lags (at least `p/m` per lag), hence strongly correlated: little information is lost.
//!
//! Per lag and group it accumulates `Σ |r(t+τ) − r(t)|²`, `Σ v(t)·v(t+τ)` and
//! `Σ v(t)·(r(t+τ) − r(t))`; the last is exactly `Σ ∫₀^τ v(t)·v(t+s) ds` (positions are the
//! integral of the velocity), the running Green–Kubo integral with no quadrature error.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The correlation sums of one level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Level {
    /// Ring buffer, per channel `points` slots of `[r (d), v (d)]`: `channels × points × 2d`.
    values: Vec<f64>,
    /// Values received so far.
    received: u64,
    /// Per lag `j` (0 … points−1) and group: the three sums, `points × groups × 3`.
    sums: Vec<f64>,
    /// Per lag: the origins counted (each counts once for every channel of a group).
    origins: Vec<u64>,
}

/// The correlator; see the module documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Correlator {
    dim: usize,
    points: usize,
    factor: usize,
    /// Group of each channel (species × block, chosen by the caller).
    group_of: Vec<u32>,
    groups: usize,
    levels: Vec<Level>,
}

/// One lag of the correlator's output.
#[derive(Clone, Debug, PartialEq)]
pub struct Lag {
    /// The lag, in samples.
    pub samples: u64,
    /// Origins averaged over (per channel).
    pub origins: u64,
    /// Per group: `Σ|Δr|²`, `Σ v(0)·v(τ)`, `Σ v(0)·Δr(τ)` over channels and origins.
    pub sums: Vec<[f64; 3]>,
}

impl Correlator {
    /// A correlator of `group_of.len()` channels in `dim` dimensions, `points` values per level
    /// (even, ≥ 2), passing every `factor`-th value on (2 ≤ factor ≤ points, dividing it).
    pub fn new(dim: usize, points: usize, factor: usize, group_of: Vec<u32>) -> Result<Self> {
        if !(1..=3).contains(&dim) {
            return Err(Error::Invalid(format!("correlator dim: must be 1, 2 or 3, got {dim}")));
        }
        if points < 2 || points % 2 != 0 || points > 1024 {
            return Err(Error::Invalid(format!("correlator points: must be even, in [2, 1024], got {points}")));
        }
        if factor < 2 || factor > points || points % factor != 0 {
            return Err(Error::Invalid(format!("correlator factor: must be in [2, points] and divide points = {points}, got {factor}")));
        }
        let groups = group_of.iter().map(|&g| g as usize + 1).max().unwrap_or(0);
        Ok(Correlator { dim, points, factor, group_of, groups, levels: Vec::new() })
    }

    pub fn channels(&self) -> usize {
        self.group_of.len()
    }

    pub fn groups(&self) -> usize {
        self.groups
    }

    /// Raises the group count to `groups` (empty groups included in the output).
    pub fn set_groups(&mut self, groups: usize) {
        assert!(self.levels.is_empty(), "groups are set before the first sample");
        self.groups = self.groups.max(groups);
    }

    /// Channels per group.
    pub fn group_sizes(&self) -> Vec<u64> {
        let mut out = vec![0; self.groups];
        for &g in &self.group_of {
            out[g as usize] += 1;
        }
        out
    }

    /// Numbers held, for the memory estimate (`8` bytes each).
    pub fn numbers_held(&self) -> usize {
        self.levels.iter().map(|l| l.values.len() + l.sums.len()).sum()
    }

    /// Feeds one sample: `values` holds `[r (d), v (d)]` per channel, `channels × 2d`.
    pub fn feed(&mut self, values: &[f64]) {
        debug_assert_eq!(values.len(), self.channels() * 2 * self.dim);
        let mut level = 0;
        loop {
            if level == self.levels.len() {
                let c = self.channels();
                self.levels.push(Level {
                    values: vec![0.0; c * self.points * 2 * self.dim],
                    received: 0,
                    sums: vec![0.0; self.points * self.groups * 3],
                    origins: vec![0; self.points],
                });
            }
            let passes_on = self.receive(level, values);
            if !passes_on {
                break;
            }
            level += 1;
        }
    }

    /// Level `level` receives `values`: stored, correlated with its earlier values. Returns
    /// whether the next level receives it too.
    fn receive(&mut self, level: usize, values: &[f64]) -> bool {
        match self.dim {
            2 => self.receive_in::<2>(level, values),
            3 => self.receive_in::<3>(level, values),
            1 => self.receive_in::<1>(level, values),
            d => panic!("correlator: dimension {d} not supported"),
        }
    }

    /// [`Self::receive`] for dimension `D` (known at compile time: the lag loop unrolls).
    fn receive_in<const D: usize>(&mut self, level: usize, values: &[f64]) -> bool {
        let (p, groups) = (self.points, self.groups);
        let first_lag = if level == 0 { 0 } else { p / self.factor };
        let l = &mut self.levels[level];
        // Level ℓ receives the samples k·m^ℓ − 1 (k ≥ 1). Lags available: up to the values
        // received before this one.
        let slot = (l.received % p as u64) as usize;
        let last_lag = (l.received as usize).min(p - 1);
        let sums = &mut l.sums[..];
        for ((ring, new), &g) in l.values.chunks_exact_mut(p * 2 * D).zip(values.chunks_exact(2 * D)).zip(&self.group_of) {
            let new: &[f64; 6] = &{
                let mut a = [0.0; 6];
                a[..2 * D].copy_from_slice(new);
                a
            };
            ring[slot * 2 * D..(slot + 1) * 2 * D].copy_from_slice(&new[..2 * D]);
            let g = g as usize;
            // Lag 0 (level 0 only): Δr = 0, so only v·v is summed (the same sums as the general
            // loop gives, without its work: one lag in nine per sample and channel).
            let mut first = first_lag;
            if first == 0 {
                let mut vv = 0.0;
                for k in 0..D {
                    vv += new[D + k] * new[D + k];
                }
                sums[g * 3 + 1] += vv;
                first = 1;
            }
            for j in first..=last_lag {
                let old_slot = if slot >= j { slot - j } else { slot + p - j };
                let old = &ring[old_slot * 2 * D..(old_slot + 1) * 2 * D];
                let (mut msd, mut vv, mut vr) = (0.0, 0.0, 0.0);
                for k in 0..D {
                    let dr = new[k] - old[k];
                    msd += dr * dr;
                    vv += old[D + k] * new[D + k];
                    vr += old[D + k] * dr;
                }
                let at = (j * groups + g) * 3;
                let sum = &mut sums[at..at + 3];
                sum[0] += msd;
                sum[1] += vv;
                sum[2] += vr;
            }
        }
        for j in first_lag..=last_lag {
            l.origins[j] += 1;
        }
        l.received += 1;
        l.received % self.factor as u64 == 0
    }

    /// The lags with at least one origin, shortest first: level 0's `0 … p−1`, then each level's
    /// `p/m … p−1` times `m^level`.
    pub fn lags(&self) -> Vec<Lag> {
        let mut out = Vec::new();
        let mut scale = 1u64;
        for (level, l) in self.levels.iter().enumerate() {
            let first = if level == 0 { 0 } else { self.points / self.factor };
            for j in first..self.points {
                if l.origins[j] == 0 {
                    continue;
                }
                let sums = (0..self.groups)
                    .map(|g| {
                        let s = &l.sums[(j * self.groups + g) * 3..(j * self.groups + g) * 3 + 3];
                        [s[0], s[1], s[2]]
                    })
                    .collect();
                out.push(Lag { samples: j as u64 * scale, origins: l.origins[j], sums });
            }
            scale *= self.factor as u64;
        }
        out
    }

    /// Checks a restored correlator's shapes.
    pub(crate) fn check(&self) -> Result<()> {
        let c = self.channels();
        let bad = |what: &str| Err(Error::Checkpoint(format!("checkpoint: the correlator's {what} has the wrong size")));
        if self.points < 2 || self.factor < 2 || self.points % self.factor != 0 {
            return bad("parameters");
        }
        if self.group_of.iter().any(|&g| g as usize >= self.groups) {
            return bad("groups");
        }
        for l in &self.levels {
            if l.values.len() != c * self.points * 2 * self.dim
                || l.sums.len() != self.points * self.groups * 3
                || l.origins.len() != self.points
            {
                return bad("levels");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `n` samples of one channel in 1D at positions `x(k)`, velocities `v(k)`.
    fn run(n: usize, points: usize, factor: usize, x: impl Fn(f64) -> f64, v: impl Fn(f64) -> f64) -> Correlator {
        let mut c = Correlator::new(1, points, factor, vec![0]).unwrap();
        for k in 0..n {
            let t = k as f64;
            c.feed(&[x(t), v(t)]);
        }
        c
    }

    #[test]
    fn constant_velocity_gives_ballistic_msd_exactly() {
        let v = 0.75;
        let c = run(1000, 8, 2, |t| 3.0 + v * t, |_| v);
        let lags = c.lags();
        assert!(lags.len() > 20);
        for lag in &lags {
            let tau = lag.samples as f64;
            let o = lag.origins as f64;
            assert!((lag.sums[0][0] / o - v * v * tau * tau).abs() <= 1e-9 * (1.0 + v * v * tau * tau));
            assert!((lag.sums[0][1] / o - v * v).abs() < 1e-12);
            assert!((lag.sums[0][2] / o - v * v * tau).abs() <= 1e-9 * (1.0 + tau));
        }
    }

    #[test]
    fn lags_origins_and_sums_are_the_exact_ones() {
        // Level ℓ holds the samples m^ℓ−1, 2m^ℓ−1, … (every m-th value of the level below,
        // the m-th first): lag j·m^ℓ averages over exactly those
        // origins; with x = t², v = t the sums are checked by brute force.
        let (n, p, m) = (1000usize, 8usize, 2usize);
        let c = run(n, p, m, |t| t * t, |t| t);
        let mut expected = Vec::new();
        let (mut scale, mut level) = (1usize, 0);
        while scale <= n {
            let first = if level == 0 { 0 } else { p / m };
            for j in first..p {
                let tau = j * scale;
                let (mut origins, mut msd, mut vv) = (0u64, 0.0, 0.0);
                let mut t0 = scale - 1;
                while t0 + tau < n {
                    let (a, b) = (t0 as f64, (t0 + tau) as f64);
                    origins += 1;
                    msd += (b * b - a * a).powi(2);
                    vv += a * b;
                    t0 += scale;
                }
                if origins > 0 {
                    expected.push((tau as u64, origins, msd, vv));
                }
            }
            scale *= m;
            level += 1;
        }
        let got = c.lags();
        assert_eq!(got.len(), expected.len());
        for (lag, (tau, origins, msd, vv)) in got.iter().zip(expected) {
            assert_eq!((lag.samples, lag.origins), (tau, origins));
            assert!((lag.sums[0][0] - msd).abs() <= 1e-12 * msd.max(1.0), "lag {tau}");
            assert!((lag.sums[0][1] - vv).abs() <= 1e-12 * vv.max(1.0), "lag {tau}");
        }
    }

    #[test]
    fn random_walk_msd_is_linear_and_vacf_is_a_delta() {
        // Unit steps ±1 between samples: MSD(τ) = τ exactly in expectation; with the "velocity"
        // the next step, v(t)·v(t+τ) averages to δ_τ0 and v(t)·Δr(τ) to 1 for τ ≥ 1.
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let channels = 200;
        let mut c = Correlator::new(1, 16, 2, vec![0; channels]).unwrap();
        let mut x = vec![0.0; channels];
        let mut step: Vec<f64> = (0..channels).map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 }).collect();
        let mut buffer = vec![0.0; 2 * channels];
        for _ in 0..4096 {
            for i in 0..channels {
                buffer[2 * i] = x[i];
                buffer[2 * i + 1] = step[i];
                x[i] += step[i];
                step[i] = if rng.random::<bool>() { 1.0 } else { -1.0 };
            }
            c.feed(&buffer);
        }
        for lag in c.lags() {
            let tau = lag.samples as f64;
            let count = (lag.origins * channels as u64) as f64;
            let msd = lag.sums[0][0] / count;
            // Var |Δr|² = 2τ² for a walk of τ steps; origins overlap, so allow the
            // independent-window count (run/τ per channel) only: 5 σ of that.
            let windows = (4096.0 / tau.max(1.0)).max(1.0) * channels as f64;
            let sigma = (2.0f64).sqrt() * tau / windows.sqrt();
            assert!((msd - tau).abs() < 5.0 * sigma + 1e-12, "lag {tau}: msd {msd}");
            let vacf = lag.sums[0][1] / count;
            let expected = if lag.samples == 0 { 1.0 } else { 0.0 };
            assert!((vacf - expected).abs() < 5.0 / count.sqrt() + 1e-12, "lag {tau}: vacf {vacf}");
        }
    }

    #[test]
    fn groups_are_summed_apart() {
        let mut c = Correlator::new(2, 4, 2, vec![0, 1]).unwrap();
        for k in 0..10 {
            let t = k as f64;
            c.feed(&[t, 0.0, 1.0, 0.0, 0.0, 2.0 * t, 0.0, 2.0]);
        }
        let lag = c.lags().into_iter().find(|l| l.samples == 1).unwrap();
        let o = lag.origins as f64;
        assert_eq!(lag.sums[0][0] / o, 1.0);
        assert_eq!(lag.sums[1][0] / o, 4.0);
        assert_eq!(lag.sums[1][1] / o, 4.0);
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(Correlator::new(2, 7, 2, vec![0]).is_err());
        assert!(Correlator::new(2, 8, 3, vec![0]).is_err());
        assert!(Correlator::new(2, 8, 1, vec![0]).is_err());
    }
}
