//! The collision rule against the identities the paper states for it (eqs. 1.3–1.7).

use deltamix_core::collision::PairRule;
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn random_unit<const D: usize, R: Rng + RngExt>(rng: &mut R) -> [f64; D] {
    loop {
        let mut v = [0.0; D];
        for c in v.iter_mut() {
            *c = 2.0 * rng.random::<f64>() - 1.0;
        }
        let norm = v.iter().map(|c| c * c).sum::<f64>().sqrt();
        if norm > 0.1 && norm <= 1.0 {
            return v.map(|c| c / norm);
        }
    }
}

fn random_vector<const D: usize, R: Rng + RngExt>(rng: &mut R, scale: f64) -> [f64; D] {
    let mut v = [0.0; D];
    for c in v.iter_mut() {
        *c = scale * (2.0 * rng.random::<f64>() - 1.0);
    }
    v
}

fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

struct Case<const D: usize> {
    rule: PairRule,
    v1: [f64; D],
    v2: [f64; D],
    s_hat: [f64; D],
}

fn random_case<const D: usize, R: Rng + RngExt>(rng: &mut R) -> Case<D> {
    let mass_1 = 10f64.powf(4.0 * rng.random::<f64>() - 2.0);
    let mass_2 = 10f64.powf(4.0 * rng.random::<f64>() - 2.0);
    let alpha = 0.05 + 0.95 * rng.random::<f64>();
    let delta = 5.0 * rng.random::<f64>();
    Case {
        rule: PairRule::new(mass_1, mass_2, alpha, delta),
        v1: random_vector(rng, 3.0),
        v2: random_vector(rng, 3.0),
        s_hat: random_unit(rng),
    }
}

fn check_all<const D: usize>(seed: u64) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..20_000 {
        let c: Case<D> = random_case(&mut rng);
        let (mut v1, mut v2) = (c.v1, c.v2);
        let normal_g = c.rule.collide(&mut v1, &mut v2, &c.s_hat);
        let scale = 1.0 + c.v1.iter().chain(&c.v2).map(|x| x.abs()).fold(0.0, f64::max) + c.rule.delta;

        // ŝ·g before, as returned.
        let g_before: Vec<f64> = (0..D).map(|k| c.v1[k] - c.v2[k]).collect();
        let expected_normal: f64 = (0..D).map(|k| c.s_hat[k] * g_before[k]).sum();
        assert!((normal_g - expected_normal).abs() <= 1e-14 * scale);

        // Momentum: m1 v1 + m2 v2 unchanged.
        for k in 0..D {
            let before = c.rule.mass_1 * c.v1[k] + c.rule.mass_2 * c.v2[k];
            let after = c.rule.mass_1 * v1[k] + c.rule.mass_2 * v2[k];
            let momentum_scale = (c.rule.mass_1 + c.rule.mass_2) * scale;
            assert!((before - after).abs() <= 1e-14 * momentum_scale, "momentum {before} {after}");
        }

        // Eq. 1.4: ŝ·g' = −α ŝ·g − 2Δ; the tangential part of g unchanged (eq. 1.3).
        let g_after: [f64; D] = std::array::from_fn(|k| v1[k] - v2[k]);
        let normal_after = dot(&c.s_hat, &g_after);
        assert!((normal_after - (-c.rule.alpha * normal_g - 2.0 * c.rule.delta)).abs() <= 1e-13 * scale);
        for k in 0..D {
            let tangential_before = g_before[k] - normal_g * c.s_hat[k];
            let tangential_after = g_after[k] - normal_after * c.s_hat[k];
            assert!((tangential_before - tangential_after).abs() <= 1e-13 * scale);
        }

        // Eq. 1.5: the energy change.
        let energy = |a: &[f64; D], b: &[f64; D]| 0.5 * c.rule.mass_1 * dot(a, a) + 0.5 * c.rule.mass_2 * dot(b, b);
        let gained = energy(&v1, &v2) - energy(&c.v1, &c.v2);
        let energy_scale = (c.rule.mass_1 + c.rule.mass_2) * scale * scale;
        assert!((gained - c.rule.energy_change(normal_g)).abs() <= 1e-12 * energy_scale);

        // Approaching pairs always separate afterwards.
        if normal_g > 0.0 {
            assert!(normal_after < 0.0);
        }

        // Eqs. 1.6–1.7 invert the direct rule.
        let (mut r1, mut r2) = (v1, v2);
        c.rule.restitute(&mut r1, &mut r2, &c.s_hat);
        for k in 0..D {
            assert!((r1[k] - c.v1[k]).abs() <= 1e-11 * scale / c.rule.alpha);
            assert!((r2[k] - c.v2[k]).abs() <= 1e-11 * scale / c.rule.alpha);
        }
    }
}

#[test]
fn identities_hold_in_two_dimensions() {
    check_all::<2>(20261213);
}

#[test]
fn identities_hold_in_three_dimensions() {
    check_all::<3>(31);
}

#[test]
fn elastic_without_injection_conserves_energy_exactly() {
    let rule = PairRule::new(1.0, 10.0, 1.0, 0.0);
    assert_eq!(rule.energy_change(1.7), 0.0);
    let (mut v1, mut v2) = ([1.0, 0.5], [-0.25, 0.0]);
    let before = 0.5 * (1.0 * (1.0 + 0.25)) + 0.5 * 10.0 * 0.0625;
    rule.collide(&mut v1, &mut v2, &[1.0, 0.0]);
    let after = 0.5 * (v1[0] * v1[0] + v1[1] * v1[1]) + 5.0 * (v2[0] * v2[0] + v2[1] * v2[1]);
    assert!((before - after).abs() < 1e-15);
}

#[test]
fn swapped_rule_is_the_same_collision_seen_from_the_other_particle() {
    let rule = PairRule::new(2.0, 0.5, 0.7, 1.3);
    let (mut a1, mut a2) = ([0.3, -1.0, 0.2], [-0.4, 0.1, 0.9]);
    let (mut b2, mut b1) = (a2, a1);
    let s_hat = [0.0, 0.6, 0.8];
    rule.collide(&mut a1, &mut a2, &s_hat);
    rule.swapped().collide(&mut b2, &mut b1, &s_hat.map(|c| -c));
    for k in 0..3 {
        assert!((a1[k] - b1[k]).abs() < 1e-14 && (a2[k] - b2[k]).abs() < 1e-14);
    }
}
