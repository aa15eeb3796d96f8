//! Side-by-side timing of the two compilations of the collision searches, in one process:
//! `cargo run --release -p deltamix-core --example codegen_ab -- D PHI N [ROUNDS] [CHUNK]`.
//!
//! Builds one engine (elastic monodisperse, as `md_smoke`), melts it for 20 collisions per
//! particle, and clones it: one copy runs the wide compilation (AVX2 encodings), the other the
//! portable one. Both follow the same trajectory bit for bit (checked at the end), so every
//! round times exactly the same events on each, back to back (order alternating between rounds)
//! within a fraction of a second: slow and fast phases of a shared host, which last seconds,
//! fall on both alike. Prints collisions per CPU-second of each and the median of the
//! per-round ratios wide / portable.

use deltamix_core::md::{Md, MdConfig};
use deltamix_core::mixture::Mixture;

fn cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

fn timed(md: &mut Md, collisions: u64) -> f64 {
    let start = cpu_seconds();
    let out = md.run(collisions, f64::INFINITY, u64::MAX);
    assert_eq!(out.collisions, collisions);
    out.collisions as f64 / (cpu_seconds() - start) / 1e6
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, default: &str| args.get(i).map(String::as_str).unwrap_or(default).to_string();
    let dim: usize = arg(1, "3").parse().expect("D: 2 or 3");
    let phi: f64 = arg(2, "0.45").parse().expect("PHI: a solid fraction");
    let n: usize = arg(3, "10000").parse().expect("N: a number of particles");
    let rounds: usize = arg(4, "20").parse().expect("ROUNDS: a count");
    let chunk: f64 = arg(5, "3").parse().expect("CHUNK: collisions per particle per timing");
    let mixture = Mixture::new(dim, vec![1.0], vec![1.0], vec![1.0], phi, vec![1.0], vec![0.0], vec![1.0]).unwrap();
    let mut config = MdConfig::new(n);
    config.sample_interval = 1e9;
    let mut portable = Md::new(&mixture, config).unwrap();
    portable.run(20 * n as u64, f64::INFINITY, u64::MAX);
    let mut wide = portable.clone();
    if !wide.use_wide_codegen(true) {
        println!("this processor lacks AVX2: only the portable compilation runs");
        return;
    }
    portable.use_wide_codegen(false);
    let collisions = (chunk * n as f64) as u64;
    let (mut rates_wide, mut rates_portable, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds {
        let (w, p) = if round % 2 == 0 {
            let w = timed(&mut wide, collisions);
            (w, timed(&mut portable, collisions))
        } else {
            let p = timed(&mut portable, collisions);
            (timed(&mut wide, collisions), p)
        };
        rates_wide.push(w);
        rates_portable.push(p);
        ratios.push(w / p);
    }
    let identical = wide.positions() == portable.positions() && wide.velocities() == portable.velocities() && wide.time() == portable.time();
    println!(
        "d={dim} phi={phi} N={n}: wide {:.4} M coll/s, portable {:.4} M coll/s (medians of {rounds} rounds of {collisions} collisions), wide/portable median {:.3} (range {:.3}-{:.3}), trajectories identical: {identical}",
        median(&mut rates_wide),
        median(&mut rates_portable),
        median(&mut ratios.clone()),
        ratios.iter().cloned().fold(f64::INFINITY, f64::min),
        ratios.iter().cloned().fold(0.0, f64::max),
    );
}
