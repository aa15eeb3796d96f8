//! Tests of the engine's internals: the codings of the pair test decide alike, and the
//! interleaved walks and the wide compilation give the trajectories of the plain ones.

use super::config::{MdConfig, Neighbours};
use super::engine::MdEngine;
use super::predict::{Codegen, BOUND_FIRST, BRANCHING, BRANCHLESS};
use crate::mixture::Mixture;
use crate::util::NONE;
use rand::{RngExt, SeedableRng};

type PairTestFn<const D: usize> = fn(&[f64; D], &[f64; D], f64, u32, &mut f64, &mut u32);

/// The three codings of the pair test, named.
fn pair_test_codings<const D: usize>() -> [(&'static str, PairTestFn<D>); 3] {
    [
        ("branching", MdEngine::<D>::pair_test::<BRANCHING>),
        ("branchless", MdEngine::<D>::pair_test::<BRANCHLESS>),
        ("bound first", MdEngine::<D>::pair_test::<BOUND_FIRST>),
    ]
}

/// The branch-free and bound-first pair tests make exactly the decisions of the branching
/// one (the engine picks one by density and kind of scan, and trajectories must not depend
/// on the pick): random pairs
/// near contact, approaching and receding, overlapping, grazing, and tangential to
/// rounding, against infinite, finite and zero best times with tied partners.
fn pair_test_codings_decide_alike<const D: usize>(seed: u64) {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut hits = 0;
    for case in 0..200_000 {
        let sigma2 = 0.25 + rng.random::<f64>();
        let scale = 3.0 * rng.random::<f64>();
        let mut r: [f64; D] = std::array::from_fn(|_| scale * (2.0 * rng.random::<f64>() - 1.0));
        let mut v: [f64; D] = std::array::from_fn(|_| 2.0 * rng.random::<f64>() - 1.0);
        match case % 5 {
            // Exactly tangential velocity (b = 0) and at rest.
            0 => {
                v[0] = 0.0;
                r[1..].iter_mut().for_each(|x| *x = 0.0);
            }
            1 => v = [0.0; D],
            _ => {}
        }
        let best0 = match case % 4 {
            0 => f64::INFINITY,
            1 => 0.0,
            _ => 5.0 * rng.random::<f64>(),
        };
        let partner0 = if best0.is_finite() { rng.random_range(0..10u32) } else { NONE };
        let q = rng.random_range(0..10u32);
        let (mut best_a, mut partner_a) = (best0, partner0);
        MdEngine::<D>::pair_test::<BRANCHING>(&r, &v, sigma2, q, &mut best_a, &mut partner_a);
        for (name, test) in &pair_test_codings::<D>()[1..] {
            let (mut best_b, mut partner_b) = (best0, partner0);
            test(&r, &v, sigma2, q, &mut best_b, &mut partner_b);
            assert_eq!((best_a.to_bits(), partner_a), (best_b.to_bits(), partner_b), "{name}, case {case}: r {r:?} v {v:?}");
        }
        hits += (partner_a != partner0) as usize;
    }
    // The cases exercise the hit branch, not only rejections.
    assert!(hits > 10_000, "only {hits} hits");
}

#[test]
fn pair_test_codings_decide_alike_disks() {
    pair_test_codings_decide_alike::<2>(1);
}

#[test]
fn pair_test_codings_decide_alike_spheres() {
    pair_test_codings_decide_alike::<3>(2);
}

/// A tie at a positive time goes to the lower index, in every coding of the pair test: the
/// earliest collision found does not depend on the order of the candidates (the interleaved
/// and the cell-by-cell walks visit them in different orders).
fn positive_time_ties_go_to_the_lower_index<const D: usize>(seed: u64) {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut ties = 0;
    while ties < 20_000 {
        let sigma2 = 0.25 + rng.random::<f64>();
        let r: [f64; D] = std::array::from_fn(|_| 3.0 * (2.0 * rng.random::<f64>() - 1.0));
        let v: [f64; D] = std::array::from_fn(|_| 2.0 * rng.random::<f64>() - 1.0);
        let q = rng.random_range(1..1000u32);
        let (mut t, mut found) = (f64::INFINITY, NONE);
        MdEngine::<D>::pair_test::<BRANCHING>(&r, &v, sigma2, q, &mut t, &mut found);
        if found != q || t == 0.0 {
            continue;
        }
        ties += 1;
        for (_, test) in pair_test_codings::<D>() {
            let (mut best, mut partner) = (t, q + 1);
            test(&r, &v, sigma2, q, &mut best, &mut partner);
            assert_eq!((best.to_bits(), partner), (t.to_bits(), q), "lower index loses the tie: r {r:?} v {v:?}");
            let (mut best, mut partner) = (t, q - 1);
            test(&r, &v, sigma2, q, &mut best, &mut partner);
            assert_eq!((best.to_bits(), partner), (t.to_bits(), q - 1), "higher index wins the tie: r {r:?} v {v:?}");
        }
    }
}

#[test]
fn positive_time_ties_go_to_the_lower_index_disks() {
    positive_time_ties_go_to_the_lower_index::<2>(3);
}

#[test]
fn positive_time_ties_go_to_the_lower_index_spheres() {
    positive_time_ties_go_to_the_lower_index::<3>(4);
}

/// The interleaved walk of the cells' lists (used once the state outgrows the caches) gives
/// the trajectory of the cell-by-cell walk, bit for bit: cells with several particles
/// (dilute), dense cells, spheres on cells and on neighbour lists (list rebuilds collect
/// their candidates with the same walk), a Δ-model mixture.
#[test]
fn interleaved_walks_give_the_same_trajectory() {
    let cases: [(usize, f64, Neighbours); 5] = [
        (2, 0.02, Neighbours::Auto),
        (2, 0.3, Neighbours::Auto),
        (3, 0.1, Neighbours::Auto),
        (3, 0.33, Neighbours::Auto),
        (3, 0.2, Neighbours::Lists { shell: 0.4 }),
    ];
    for (dim, phi, neighbours) in cases {
        let mixture = Mixture::new(dim, vec![1.0, 2.0], vec![1.0, 0.9], vec![0.5, 0.5], phi, vec![0.8; 4], vec![0.3; 4], vec![1.0; 4]).unwrap();
        let mut config = MdConfig::new(600);
        config.seed = 11;
        config.neighbours = neighbours;
        config.sample_interval = 1e9;
        macro_rules! compare {
            ($D:expr) => {{
                let mut walked = MdEngine::<$D>::new(&mixture, config.clone()).unwrap();
                let mut interleaved = walked.clone();
                walked.pipeline.enabled = false;
                interleaved.pipeline.enabled = true;
                assert_eq!(walked.lists.enabled(), neighbours.shell(dim, phi) > 0.0 && dim == 3);
                for _ in 0..5 {
                    walked.run(2000, f64::INFINITY, u64::MAX);
                    interleaved.run(2000, f64::INFINITY, u64::MAX);
                    // Whole states compare equal on cells; with lists the order of a list's
                    // entries follows the walk, so compare the trajectory.
                    let state = |e: &MdEngine<$D>| (e.positions(), e.velocities(), e.time(), e.collisions(), e.events(), e.measurements().clone());
                    assert!(state(&walked) == state(&interleaved), "d = {dim}, phi = {phi}: trajectories differ after {} collisions", walked.collisions());
                    assert!(walked.lists.enabled() || walked.same_state(&interleaved));
                }
                assert_eq!(walked.collisions(), 10_000);
            }};
        }
        if dim == 2 {
            compare!(2)
        } else {
            compare!(3)
        }
    }
}

/// The wide and the portable compilations of the searches ([`Codegen`]) run the same
/// arithmetic: the same trajectory to the last bit, on cells (every pair test coding), with
/// lists, with and without the interleaved walks, Δ-model and elastic.
#[test]
fn wide_and_portable_searches_give_the_same_trajectory() {
    if !Codegen::detect().wide {
        eprintln!("no AVX2 on this processor: only the portable compilation can run");
        return;
    }
    // Disks dilute (branch-free pair test) and from 0.15 (branching), spheres on cells below
    // 0.22 (branch-free) and above (bound first), spheres on lists (bound first, four
    // lanes); small boxes, so that many scans take the image path.
    let cases: [(usize, f64, Neighbours, f64); 6] = [
        (2, 0.02, Neighbours::Cells, 0.3),
        (2, 0.3, Neighbours::Cells, 0.0),
        (2, 0.5, Neighbours::Cells, 0.3),
        (3, 0.1, Neighbours::Cells, 0.0),
        (3, 0.3, Neighbours::Cells, 0.3),
        (3, 0.4, Neighbours::Auto, 0.3),
    ];
    for (dim, phi, neighbours, delta) in cases {
        let alpha = if delta > 0.0 { 0.8 } else { 1.0 };
        let mixture =
            Mixture::new(dim, vec![1.0, 2.0], vec![1.0, 0.9], vec![0.5, 0.5], phi, vec![alpha; 4], vec![delta; 4], vec![1.0; 4]).unwrap();
        let mut config = MdConfig::new(800);
        config.seed = 5;
        config.neighbours = neighbours;
        config.sample_interval = 1e9;
        macro_rules! compare {
            ($D:expr) => {{
                let reference = MdEngine::<$D>::new(&mixture, config.clone()).unwrap();
                for interleaved in [false, true] {
                    let mut portable = reference.clone();
                    portable.codegen.wide = false;
                    portable.pipeline.enabled = interleaved;
                    let mut wide = reference.clone();
                    wide.codegen.wide = true;
                    wide.pipeline.enabled = interleaved;
                    for _ in 0..4 {
                        portable.run(2000, f64::INFINITY, u64::MAX);
                        wide.run(2000, f64::INFINITY, u64::MAX);
                        // The state covers every particle record, list and calendar key
                        // bit for bit (floats by value: no NaN in an engine's state).
                        assert!(portable.same_state(&wide), "d = {dim}, phi = {phi}: trajectories differ after {} collisions", wide.collisions());
                    }
                    assert_eq!(wide.collisions(), 8000);
                }
            }};
        }
        if dim == 2 {
            compare!(2)
        } else {
            compare!(3)
        }
    }
}
