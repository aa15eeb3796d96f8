//! Tests of the event-driven MD engine: agreement with a brute-force event-driven reference,
//! conservation laws, no overlaps, determinism, checkpoints.

use deltamix_core::collision::PairRule;
use deltamix_core::md::{Md, MdConfig, Neighbours, Placement};
use deltamix_core::mixture::Mixture;

mod common;
use common::mixture;

fn config(n: usize, seed: u64) -> MdConfig {
    let mut c = MdConfig::new(n);
    c.seed = seed;
    c.sample_interval = 0.05;
    c.gr_every = 3;
    c
}

/// The textbook O(N²) event-driven algorithm: every step, all pairs' next contact times from
/// positions all brought to the current time; advance everyone; apply the same PairRule.
struct Reference {
    dim: usize,
    box_len: f64,
    pos: Vec<f64>,
    vel: Vec<f64>,
    species: Vec<usize>,
    rules: Vec<PairRule>,
    mixture: Mixture,
    time: f64,
}

impl Reference {
    fn from(md: &Md) -> Self {
        let mixture = md.mixture().clone();
        Reference {
            dim: md.dim(),
            box_len: md.box_length(),
            pos: md.positions(),
            vel: md.velocities(),
            species: md.species_of().iter().map(|&s| s as usize).collect(),
            rules: mixture.pair_rules(),
            mixture,
            time: md.time(),
        }
    }

    fn separation(&self, a: usize, b: usize) -> (Vec<f64>, Vec<f64>) {
        let d = self.dim;
        let r = (0..d)
            .map(|k| {
                let x = self.pos[a * d + k] - self.pos[b * d + k];
                x - self.box_len * (x / self.box_len).round()
            })
            .collect();
        let v = (0..d).map(|k| self.vel[a * d + k] - self.vel[b * d + k]).collect();
        (r, v)
    }

    fn step(&mut self) {
        let n = self.species.len();
        let d = self.dim;
        let mut best = (f64::INFINITY, 0, 0);
        for a in 0..n {
            for b in a + 1..n {
                let (r, v) = self.separation(a, b);
                let rv: f64 = r.iter().zip(&v).map(|(x, y)| x * y).sum();
                if rv >= 0.0 {
                    continue;
                }
                let r2: f64 = r.iter().map(|x| x * x).sum();
                let v2: f64 = v.iter().map(|x| x * x).sum();
                let sigma = self.mixture.sigma_ij(self.species[a], self.species[b]);
                let disc = rv * rv - v2 * (r2 - sigma * sigma);
                if disc < 0.0 {
                    continue;
                }
                let t = ((-rv - disc.sqrt()) / v2).max(0.0);
                if t < best.0 {
                    best = (t, a, b);
                }
            }
        }
        let (t, a, b) = best;
        for k in 0..n * d {
            self.pos[k] += self.vel[k] * t;
        }
        self.time += t;
        let (r, _) = self.separation(a, b);
        let norm = r.iter().map(|x| x * x).sum::<f64>().sqrt();
        let rule = self.rules[self.species[a] * self.mixture.species() + self.species[b]];
        macro_rules! apply {
            ($D:expr) => {{
                let s_hat: [f64; $D] = std::array::from_fn(|k| -r[k] / norm);
                let mut v1: [f64; $D] = std::array::from_fn(|k| self.vel[a * $D + k]);
                let mut v2: [f64; $D] = std::array::from_fn(|k| self.vel[b * $D + k]);
                rule.collide(&mut v1, &mut v2, &s_hat);
                for k in 0..$D {
                    self.vel[a * $D + k] = v1[k];
                    self.vel[b * $D + k] = v2[k];
                }
            }};
        }
        if d == 2 {
            apply!(2)
        } else {
            apply!(3)
        }
    }
}

fn compare_with_reference(m: &Mixture, n: usize, collisions: u64, seed: u64) {
    compare_with_reference_shell(m, n, collisions, seed, Neighbours::Auto)
}

/// As [`compare_with_reference`] with the given neighbour structure (cell crossings or
/// neighbour lists).
fn compare_with_reference_shell(m: &Mixture, n: usize, collisions: u64, seed: u64, neighbours: Neighbours) {
    let mut c = config(n, seed);
    c.neighbours = neighbours;
    c.placement = Placement::Random;
    c.sample_interval = 1e9;
    let mut md = Md::new(m, c).unwrap();
    let mut reference = Reference::from(&md);
    for _ in 0..collisions {
        reference.step();
    }
    md.run(collisions, f64::INFINITY, u64::MAX);
    let scale = reference.vel.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!((md.time() - reference.time).abs() < 1e-8 * reference.time, "times {} vs {}", md.time(), reference.time);
    for (a, b) in md.velocities().iter().zip(&reference.vel) {
        assert!((a - b).abs() < 1e-7 * scale, "velocity {a} vs reference {b}");
    }
    let l = md.box_length();
    for (a, b) in md.positions().iter().zip(&reference.pos) {
        let mut x = a - b;
        x -= l * (x / l).round();
        assert!(x.abs() < 1e-7, "position differs by {x}");
    }
}

#[test]
fn matches_brute_force_reference_disks_elastic() {
    compare_with_reference(&mixture(2, 0.3, &[1.0], &[1.0], 1.0, 0.0), 40, 150, 1);
}

#[test]
fn matches_brute_force_reference_dilute_disks_many_cell_crossings() {
    // Long free paths amplify round-off fast (~20× per collision): compare 35 collisions, over
    // which every particle crosses a few cells.
    compare_with_reference(&mixture(2, 0.03, &[1.0], &[1.0], 1.0, 0.0), 40, 35, 2);
}

#[test]
fn matches_brute_force_reference_delta_model_binary_disks() {
    compare_with_reference(&mixture(2, 0.2, &[1.0, 3.0], &[1.0, 0.6], 0.7, 0.4), 40, 150, 3);
}

#[test]
fn matches_brute_force_reference_delta_model_binary_spheres() {
    compare_with_reference(&mixture(3, 0.2, &[2.0, 1.0], &[0.8, 1.0], 0.8, 0.3), 60, 150, 4);
}

#[test]
fn matches_brute_force_reference_with_neighbour_lists_and_with_cell_crossings() {
    // Both prediction schemes, whatever the automatic choice, on dense and dilute systems;
    // long free paths (dilute) cross many shells.
    compare_with_reference_shell(&mixture(2, 0.3, &[1.0], &[1.0], 1.0, 0.0), 40, 150, 31, Neighbours::Lists { shell: 0.4 });
    compare_with_reference_shell(&mixture(2, 0.3, &[1.0], &[1.0], 1.0, 0.0), 40, 150, 31, Neighbours::Cells);
    compare_with_reference_shell(&mixture(2, 0.03, &[1.0], &[1.0], 1.0, 0.0), 40, 35, 32, Neighbours::Lists { shell: 1.5 });
    compare_with_reference_shell(&mixture(3, 0.2, &[2.0, 1.0], &[0.8, 1.0], 0.8, 0.3), 60, 150, 33, Neighbours::Lists { shell: 0.3 });
    compare_with_reference_shell(&mixture(3, 0.2, &[2.0, 1.0], &[0.8, 1.0], 0.8, 0.3), 60, 150, 33, Neighbours::Cells);
    compare_with_reference_shell(&mixture(3, 0.4, &[1.0], &[1.0], 1.0, 0.0), 60, 150, 34, Neighbours::Lists { shell: 0.5 });
    // 5 cells per side: most list scans are away from the box's faces (no image shifts).
    compare_with_reference_shell(&mixture(3, 0.3, &[1.0], &[1.0], 1.0, 0.0), 300, 300, 35, Neighbours::Lists { shell: 0.5 });
}

fn run_and_check_conservation(m: &Mixture, n: usize, collisions_per_particle: f64, seed: u64) -> Md {
    run_and_check_conservation_with(m, n, collisions_per_particle, seed, 0.05)
}

fn run_and_check_conservation_with(m: &Mixture, n: usize, collisions_per_particle: f64, seed: u64, sample_interval: f64) -> Md {
    run_and_check_conservation_shell(m, n, collisions_per_particle, seed, sample_interval, Neighbours::Auto)
}

/// Runs, then checks momentum (and elastic energy) conservation, no overlap and the engine's
/// invariants (with neighbour lists: every overlapping-shell pair listed, symmetrically).
fn run_and_check_conservation_shell(m: &Mixture, n: usize, collisions_per_particle: f64, seed: u64, sample_interval: f64, neighbours: Neighbours) -> Md {
    let mut c = config(n, seed);
    c.sample_interval = sample_interval;
    c.neighbours = neighbours;
    let mut md = Md::new(m, c).unwrap();
    let energy = md.kinetic_energy();
    let momentum_scale: f64 = {
        let v = md.velocities();
        let species = md.species_of();
        let d = md.dim();
        (0..n).map(|p| m.masses[species[p] as usize] * (0..d).map(|k| v[p * d + k].powi(2)).sum::<f64>().sqrt()).sum()
    };
    let initial_momentum = md.momentum();
    assert!(initial_momentum.iter().all(|p| p.abs() < 1e-12 * momentum_scale), "initial momentum {initial_momentum:?}");
    let target = (collisions_per_particle * n as f64 / 2.0) as u64;
    let outcome = md.run(target, f64::INFINITY, u64::MAX);
    assert_eq!(outcome.collisions, target);
    // Momentum: conserved by the rule to round-off (each collision adds ~1e-16 relative noise).
    let momentum = md.momentum();
    assert!(momentum.iter().all(|p| p.abs() < 1e-10 * momentum_scale), "momentum drifted to {momentum:?}");
    if m.alpha.iter().all(|&a| a == 1.0) && m.delta.iter().all(|&d| d == 0.0) {
        let drift = (md.kinetic_energy() - energy).abs() / energy;
        assert!(drift < 1e-10, "elastic energy drift {drift:e}");
    }
    let (ratio, i, j) = md.min_distance_ratio();
    assert!(ratio >= 1.0 - 1e-9, "particles {i} and {j} overlap: |r|/σ = {ratio}");
    md.check_invariants().unwrap();
    md
}

#[test]
fn elastic_disks_conserve_energy_and_momentum_without_overlaps() {
    run_and_check_conservation(&mixture(2, 0.3, &[1.0], &[1.0], 1.0, 0.0), 1000, 400.0, 11);
}

#[test]
fn elastic_spheres_conserve_energy_and_momentum_without_overlaps() {
    run_and_check_conservation(&mixture(3, 0.3, &[1.0], &[1.0], 1.0, 0.0), 1000, 200.0, 12);
}

#[test]
fn elastic_binary_mass_ratio_ten_conserves_energy() {
    run_and_check_conservation(&mixture(2, 0.2, &[10.0, 1.0], &[1.0, 1.0], 1.0, 0.0), 800, 200.0, 13);
}

#[test]
fn dense_delta_model_disks_never_overlap() {
    // φ = 0.5 is above the random-placement limit: a pushed start and melting.
    let m = mixture(2, 0.5, &[1.0, 1.0], &[1.0, 1.0], 0.7, 0.5);
    let md = run_and_check_conservation(&m, 1000, 2000.0, 14);
    assert!(md.measurements().series.time.len() > 10);
}

#[test]
fn neighbour_lists_conserve_and_never_overlap_in_both_dimensions() {
    run_and_check_conservation_shell(&mixture(2, 0.5, &[1.0, 1.0], &[1.0, 1.0], 0.7, 0.5), 1000, 1000.0, 41, 0.05, Neighbours::Lists { shell: 0.5 });
    run_and_check_conservation_shell(&mixture(2, 0.3, &[1.0], &[1.0], 1.0, 0.0), 1000, 200.0, 42, 0.05, Neighbours::Lists { shell: 0.3 });
    run_and_check_conservation_shell(&mixture(3, 0.3, &[1.0, 2.0], &[1.0, 1.3], 1.0, 0.0), 800, 200.0, 43, 0.05, Neighbours::Lists { shell: 0.6 });
    run_and_check_conservation_shell(&mixture(3, 0.05, &[1.0], &[1.0], 0.8, 0.4), 500, 50.0, 44, 0.5, Neighbours::Lists { shell: 2.0 });
}

#[test]
fn dense_spheres_from_a_pushed_start_never_overlap() {
    run_and_check_conservation(&mixture(3, 0.45, &[1.0], &[1.0], 0.9, 0.2), 500, 300.0, 15);
}

#[test]
fn dilute_grid_stays_bounded() {
    // φ = 1e-4: cells of the smallest admissible size would be ~10^4 per particle.
    let m = mixture(2, 1e-4, &[1.0], &[1.0], 0.8, 0.3);
    let md = run_and_check_conservation_with(&m, 500, 20.0, 16, 500.0);
    assert!(md.box_length() > 100.0);
}

#[test]
fn inelastic_delta_model_pairs_separate_after_collision() {
    // ŝ·g' = −α ŝ·g − 2Δ < 0 for an approaching pair; checked on the rule as the engine uses it.
    let rule = PairRule::new(1.0, 2.0, 0.5, 0.3);
    let s_hat = [0.6, 0.8];
    let (mut v1, mut v2) = ([1.0, 0.5], [-0.2, 0.1]);
    let before = rule.collide(&mut v1, &mut v2, &s_hat);
    let after = s_hat[0] * (v1[0] - v2[0]) + s_hat[1] * (v1[1] - v2[1]);
    assert!(before > 0.0);
    assert!((after - (-0.5 * before - 0.6)).abs() < 1e-14);
}

#[test]
fn identical_seeds_give_identical_runs_and_chunking_changes_nothing() {
    let m = mixture(2, 0.25, &[1.0, 2.0], &[1.0, 1.4], 0.8, 0.5);
    let mut one = Md::new(&m, config(600, 5)).unwrap();
    let mut chunked = Md::new(&m, config(600, 5)).unwrap();
    assert!(one.same_state(&chunked));
    one.run(60_000, f64::INFINITY, u64::MAX);
    while chunked.collisions() < 60_000 {
        chunked.run(60_000 - chunked.collisions(), f64::INFINITY, 777);
    }
    assert!(one.same_state(&chunked));
    let other = Md::new(&m, config(600, 6)).unwrap();
    assert_ne!(other.positions(), Md::new(&m, config(600, 5)).unwrap().positions());
}

#[test]
fn timed_runs_stop_at_the_requested_time() {
    let m = mixture(3, 0.2, &[1.0], &[1.0], 0.9, 0.3);
    let mut md = Md::new(&m, config(400, 8)).unwrap();
    md.run(u64::MAX, 2.5, u64::MAX);
    assert_eq!(md.time(), 2.5);
    let samples = md.measurements().series.time.len();
    assert_eq!(samples, 50, "samples every 0.05 up to t = 2.5");
    md.check_invariants().unwrap();
}

#[test]
fn checkpoint_round_trip_is_exact_and_resumes_bit_identically() {
    let m = mixture(2, 0.3, &[1.0, 2.0], &[1.0, 0.8], 0.7, 1.0);
    let mut md = Md::new(&m, config(500, 21)).unwrap();
    md.run(30_000, f64::INFINITY, u64::MAX);
    let bytes = md.checkpoint("{\"seed\": 21}");
    let (mut restored, metadata) = Md::restore(&bytes).unwrap();
    assert_eq!(metadata, "{\"seed\": 21}");
    assert!(restored.same_state(&md));
    assert_eq!(restored.checkpoint("{\"seed\": 21}"), bytes);
    md.run(30_000, f64::INFINITY, u64::MAX);
    restored.run(30_000, f64::INFINITY, u64::MAX);
    assert!(restored.same_state(&md));
    // 3D as well.
    let m3 = mixture(3, 0.3, &[1.0], &[1.0], 0.9, 0.5);
    let mut md3 = Md::new(&m3, config(400, 22)).unwrap();
    md3.run(10_000, f64::INFINITY, u64::MAX);
    let (mut restored3, _) = Md::restore(&md3.checkpoint("")).unwrap();
    md3.run(10_000, f64::INFINITY, u64::MAX);
    restored3.run(10_000, f64::INFINITY, u64::MAX);
    assert!(restored3.same_state(&md3));
    // Both prediction schemes, in both dimensions.
    for (dim, phi, neighbours) in [
        (2, 0.4, Neighbours::Lists { shell: 0.5 }),
        (2, 0.4, Neighbours::Cells),
        (3, 0.45, Neighbours::Lists { shell: 0.5 }),
        (3, 0.45, Neighbours::Cells),
    ] {
        let m = mixture(dim, phi, &[1.0, 3.0], &[1.0, 1.2], 0.8, 0.3);
        let mut c = config(500, 23);
        c.neighbours = neighbours;
        let mut md = Md::new(&m, c).unwrap();
        md.run(20_000, f64::INFINITY, u64::MAX);
        let bytes = md.checkpoint("");
        let (mut restored, _) = Md::restore(&bytes).unwrap();
        assert!(restored.same_state(&md));
        assert_eq!(restored.checkpoint(""), bytes);
        md.run(20_000, f64::INFINITY, u64::MAX);
        restored.run(20_000, f64::INFINITY, u64::MAX);
        assert!(restored.same_state(&md), "d = {dim}, {neighbours:?}");
    }
}

#[test]
fn corrupt_checkpoints_are_refused() {
    let m = mixture(2, 0.3, &[1.0], &[1.0], 1.0, 0.0);
    let md = Md::new(&m, config(200, 1)).unwrap();
    let bytes = md.checkpoint("");
    assert!(Md::restore(&bytes[..bytes.len() - 3]).is_err());
    assert!(Md::restore(b"not a checkpoint").is_err());
    let mut extended = bytes.clone();
    extended.push(0);
    assert!(Md::restore(&extended).is_err());
}

#[test]
fn initial_state_is_maxwellian_at_the_requested_temperature_with_zero_momentum() {
    let m = mixture(3, 0.1, &[1.0, 5.0], &[1.0, 1.0], 1.0, 0.0);
    let mut c = config(20_000, 3);
    c.temperature = 2.5;
    let md = Md::new(&m, c).unwrap();
    let v = md.velocities();
    let species = md.species_of();
    let twice_energy: f64 = (0..20_000).map(|p| m.masses[species[p] as usize] * (0..3).map(|k| v[p * 3 + k].powi(2)).sum::<f64>()).sum();
    assert!((twice_energy / (3.0 * 20_000.0) - 2.5).abs() < 1e-12);
    // Per species ⟨v_x⁴⟩/⟨v_x²⟩² = 3 for a Gaussian: standard error ≈ sqrt(96/n) ≈ 0.1 for n = 10^4.
    for kind in 0..2u32 {
        let xs: Vec<f64> = (0..20_000).filter(|&p| species[p] == kind).map(|p| v[p * 3]).collect();
        let m2 = xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
        let m4 = xs.iter().map(|x| x.powi(4)).sum::<f64>() / xs.len() as f64;
        let ratio = m4 / (m2 * m2);
        assert!((ratio - 3.0).abs() < 0.35, "species {kind}: <v^4>/<v^2>^2 = {ratio}");
        let temperature = m.masses[kind as usize] * m2;
        assert!((temperature - 2.5).abs() < 0.1, "species {kind}: T = {temperature}");
    }
}

#[test]
fn boxes_too_small_for_three_cells_are_refused() {
    let m = mixture(3, 0.4, &[1.0], &[1.0], 1.0, 0.0);
    let error = Md::new(&m, config(10, 0)).unwrap_err();
    assert!(error.to_string().starts_with("particles:"), "{}", error.to_string());
}

/// The long robustness check: 10^8 collisions of Δ-model disks at φ = 0.5 and no pair
/// closer than σ(1 − 10⁻⁹). Minutes; run with `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn validation_hundred_million_collisions_at_phi_half_never_overlap() {
    let m = mixture(2, 0.5, &[1.0, 1.0], &[1.0, 1.0], 0.7, 0.5);
    let mut c = config(10_000, 99);
    c.sample_interval = 1.0;
    c.gr_every = 0;
    let mut md = Md::new(&m, c).unwrap();
    md.run(100_000_000, f64::INFINITY, u64::MAX);
    let (ratio, i, j) = md.min_distance_ratio();
    assert!(ratio >= 1.0 - 1e-9, "particles {i} and {j}: |r|/σ = {ratio}");
    md.check_invariants().unwrap();
}


/// The same check for dense spheres, which run on neighbour lists by default: 10^8 collisions
/// of Δ-model spheres at φ = 0.45, no pair closer than σ(1 − 10⁻⁹), lists complete.
#[test]
#[ignore]
fn validation_hundred_million_collisions_of_dense_spheres_on_neighbour_lists_never_overlap() {
    let m = mixture(3, 0.45, &[1.0, 1.0], &[1.0, 1.0], 0.7, 0.5);
    let mut c = config(10_000, 98);
    c.sample_interval = 1.0;
    c.gr_every = 0;
    c.neighbours = Neighbours::Lists { shell: 0.5 };
    let mut md = Md::new(&m, c).unwrap();
    md.run(100_000_000, f64::INFINITY, u64::MAX);
    let (ratio, i, j) = md.min_distance_ratio();
    assert!(ratio >= 1.0 - 1e-9, "particles {i} and {j}: |r|/σ = {ratio}");
    md.check_invariants().unwrap();
}
