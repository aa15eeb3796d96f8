//! Uniform shear flow in the DSMC engine against exact properties of the sheared Boltzmann
//! equation (the Lagrangian frame, peculiar velocities; crates/core/src/dsmc/shear.rs).

use deltamix_core::dsmc::{Dsmc, DsmcConfig};
use deltamix_core::mixture::Mixture;

fn binary(dim: usize, phi: f64, alpha: f64, delta: f64) -> Mixture {
    Mixture::new(dim, vec![1.0, 2.0], vec![1.0, 1.2], vec![0.5, 0.5], phi, vec![alpha; 4], vec![delta; 4], vec![1.0; 4]).unwrap()
}

fn sheared(particles: usize, seed: u64, temperatures: Vec<f64>, sample_interval: f64, rate: f64) -> DsmcConfig {
    let mut config = DsmcConfig::new(particles, seed, temperatures, sample_interval);
    config.shear_rate = rate;
    config
}

/// Sample `k`'s kinetic pressure tensor (d×d, row-major).
fn pressure(dsmc: &Dsmc, k: usize) -> Vec<f64> {
    let d2 = dsmc.dim() * dsmc.dim();
    dsmc.samples().kinetic_pressure[k * d2..(k + 1) * d2].to_vec()
}

#[test]
fn refuses_shear_it_cannot_run() {
    let dilute = binary(2, 0.0, 0.9, 1.0);
    for rate in [-1.0, f64::NAN, f64::INFINITY] {
        let error = Dsmc::new(&dilute, &sheared(100, 1, vec![1.0, 1.0], 0.1, rate)).unwrap_err().to_string();
        assert!(error.starts_with("shear_rate: must be finite and >= 0"), "{error}");
    }
    let dense = binary(2, 0.1, 0.9, 1.0);
    let error = Dsmc::new(&dense, &sheared(100, 1, vec![1.0, 1.0], 0.1, 0.5)).unwrap_err().to_string();
    assert!(error.starts_with("shear_rate:") && error.contains("phi = 0"), "{error}");
    let mut run = Dsmc::new(&dilute, &sheared(100, 1, vec![1.0, 1.0], 0.1, 0.5)).unwrap();
    let config = deltamix_core::diffusion::DiffusionConfig::default();
    assert!(run.enable_diffusion(config).unwrap_err().to_string().starts_with("diffusion:"));
    // Unsheared runs have no shear samples.
    let mut plain = Dsmc::new(&dilute, &sheared(100, 1, vec![1.0, 1.0], 0.1, 0.0)).unwrap();
    plain.advance(1000, f64::INFINITY);
    assert!(plain.samples().kinetic_pressure.is_empty() && plain.samples().collisional_energy.is_empty());
}

/// Over a strain of 1 in a time ≈ 10⁻⁴ mean free times, the collisions barely act and the
/// peculiar velocities follow the free streaming `V_x(t) = V_x(0) − a t V_y(0)` of every
/// particle: `P_xy(t) = P_xy(0) − a t P_yy(0)`, `P_xx(t) = P_xx(0) − 2at P_xy(0) + (at)² P_yy(0)`,
/// `P_yy`, `P_zz` unchanged — to within the few collisions (a fraction ≈ 10⁻⁴ of the particles
/// collide, each changing the tensor by O(T/N)).
#[test]
fn the_streaming_is_the_exact_linear_flow() {
    for dim in [2, 3] {
        let mixture = binary(dim, 0.0, 0.8, 1.0);
        let rate = 1e4;
        let interval = 1e-5;
        let mut dsmc = Dsmc::new(&mixture, &sheared(20_000, 7, vec![1.0, 1.5], interval, rate)).unwrap();
        dsmc.advance(u64::MAX, 10.5 * interval);
        assert!(dsmc.total_collisions() < 50, "{} collisions", dsmc.total_collisions());
        let p0 = pressure(&dsmc, 0);
        let d = dim;
        let scale = (0..d).map(|k| p0[k * d + k]).sum::<f64>() / d as f64;
        for k in 1..=10 {
            let strain = rate * k as f64 * interval;
            let p = pressure(&dsmc, k);
            let (xx, xy, yy) = (p0[0], p0[1], p0[d + 1]);
            let expected_xy = xy - strain * yy;
            let expected_xx = xx - 2.0 * strain * xy + strain * strain * yy;
            assert!((p[1] - expected_xy).abs() < 1e-3 * scale, "d={dim} k={k}: P_xy {} vs {expected_xy}", p[1]);
            assert!((p[d] - expected_xy).abs() < 1e-3 * scale, "P_yx symmetric");
            assert!((p[0] - expected_xx).abs() < 1e-3 * scale * (1.0 + strain * strain), "P_xx {} vs {expected_xx}", p[0]);
            assert!((p[d + 1] - yy).abs() < 1e-3 * scale, "P_yy unchanged");
        }
        // The partial temperatures are those of the peculiar velocities: T = tr P / (n d).
        let samples = dsmc.samples();
        let last = samples.len() - 1;
        let p = pressure(&dsmc, last);
        let trace: f64 = (0..d).map(|k| p[k * d + k]).sum();
        let t = &samples.partial_temperatures[2 * last..2 * last + 2];
        let mean = 0.5 * (t[0] + t[1]);
        assert!((trace / d as f64 - mean).abs() < 1e-9 * mean, "T {mean} vs tr P/d {}", trace / d as f64);
    }
}

/// Shearing conserves the total momentum of the peculiar velocities (zero), as collisions do.
#[test]
fn momentum_stays_zero_under_shear() {
    let mixture = binary(3, 0.0, 0.7, 0.5);
    let mut dsmc = Dsmc::new(&mixture, &sheared(2000, 3, vec![1.0, 1.0], 0.2, 2.0)).unwrap();
    dsmc.advance(40_000, f64::INFINITY);
    let v = dsmc.velocities_flat();
    let scale: f64 = v.iter().map(|x| x.abs()).sum::<f64>();
    let momentum = dsmc.total_momentum();
    assert!(momentum.iter().all(|p| p.abs() < 1e-12 * scale), "{momentum:?}");
}

/// A sheared run cut into calls, and one checkpointed (inside a batch) and restored, are the
/// run never stopped, bit for bit, shear state included.
#[test]
fn a_sheared_run_resumed_from_a_checkpoint_is_the_run_never_stopped() {
    for dim in [2, 3] {
        let mixture = binary(dim, 0.0, 0.8, 1.0);
        let config = sheared(500, 11, vec![1.0, 1.0], 0.1, 1.5);
        let mut whole = Dsmc::new(&mixture, &config).unwrap();
        whole.advance(30_000, f64::INFINITY);

        let mut first = Dsmc::new(&mixture, &config).unwrap();
        first.advance(12_345, f64::INFINITY);
        assert!(first.candidates_drawn_ahead() > 0);
        let bytes = first.checkpoint("{}");
        let (mut resumed, _) = Dsmc::restore(&bytes).unwrap();
        assert!(resumed.same_state(&first));
        resumed.advance(20_000, f64::INFINITY);
        resumed.advance(30_000, f64::INFINITY);
        assert!(resumed.same_state(&whole), "d = {dim}");
        assert_eq!(resumed.samples(), whole.samples());
        assert_eq!(resumed.collisional_energy().to_bits(), whole.collisional_energy().to_bits());
    }
}

/// The energy balance of uniform shear flow, `a P_xy = (n/N) dE_c/dt` in the steady state
/// (viscous heating against the collisions' net loss), holds on average: checked here on the
/// exact integral form over the whole run, `ΔE_kin = −a (N/n) ∫P_xy dt + ΔE_c`, with the
/// integral from the samples (trapezoid rule over a fine interval).
#[test]
fn viscous_heating_balances_the_collisional_energy_change() {
    let mixture = binary(2, 0.0, 0.7, 0.0);
    let interval = 0.002;
    let mut dsmc = Dsmc::new(&mixture, &sheared(4000, 5, vec![1.0, 1.0], interval, 1.0)).unwrap();
    dsmc.advance(u64::MAX, 2000.5 * interval);
    let samples = dsmc.samples();
    let n = samples.len();
    let d = 2;
    let kinetic = |k: usize| {
        let p = pressure(&dsmc, k);
        0.5 * (p[0] + p[d + 1]) * 4000.0 // (N/n) tr P / 2, n = 1
    };
    let mut work = 0.0;
    for k in 1..n {
        let (a, b) = (pressure(&dsmc, k - 1)[1], pressure(&dsmc, k)[1]);
        work -= 1.0 * 4000.0 * 0.5 * (a + b) * interval;
    }
    let change = kinetic(n - 1) - kinetic(0);
    let collisional = samples.collisional_energy[n - 1] - samples.collisional_energy[0];
    // The heating must be a real share of the balance for the check to mean something.
    assert!(work > 0.2 * change.abs() && collisional < 0.0, "work {work}, collisional {collisional}, change {change}");
    let residual = change - work - collisional;
    // What is left is the trapezoid rule's error over intervals of ≈ 0.006 mean free times
    // (≈ 4·10⁻⁵ of the work here); a wrong sign or factor of the stress would leave ≈ 2× the work.
    assert!(residual.abs() < 1e-3 * work.abs(), "ΔE {change} vs work {work} + collisions {collisional}");
}
