//! The machine's memory latency against working-set size, the yardstick for MD and DSMC
//! throughput at large N: `cargo run --release -p deltamix-core --example memory_latency`.
//!
//! A dependent chain of loads through a random cyclic permutation of 64-byte lines (each load's
//! address comes from the previous one, so no two misses overlap) over working sets of 1 MiB to
//! 512 MiB (or to the MiB given as the first argument), with a huge-page hint as the engines
//! use. Prints nanoseconds per load.

use rand::{RngExt, SeedableRng};
use std::time::Instant;

#[repr(C, align(64))]
#[derive(Clone, Copy)]
struct Line {
    next: usize,
    _pad: [usize; 7],
}

fn main() {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    println!("working set   ns per dependent load");
    let largest: usize = std::env::args().nth(1).map(|a| a.parse().expect("largest working set: a whole number of MiB")).unwrap_or(512);
    let mut mib = 1usize;
    while mib <= largest {
        let lines = mib * (1 << 20) / 64;
        let mut order: Vec<usize> = (0..lines).collect();
        for i in (1..lines).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let mut chain = Vec::with_capacity(lines);
        // Huge pages, as the engines ask for (fewer TLB misses: the latency is the caches').
        deltamix_core::util::advise_huge_pages(chain.spare_capacity_mut());
        chain.resize(lines, Line { next: 0, _pad: [0; 7] });
        for k in 0..lines {
            chain[order[k]].next = order[(k + 1) % lines];
        }
        let steps = 20_000_000usize;
        let mut at = order[0];
        let start = Instant::now();
        for _ in 0..steps {
            at = chain[at].next;
        }
        let ns = start.elapsed().as_secs_f64() * 1e9 / steps as f64;
        println!("{mib:>6} MiB   {ns:6.1}   (end {at})");
        mib *= 2;
    }
}
