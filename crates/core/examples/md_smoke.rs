//! Quick engine timing without Python: `cargo run --release -p deltamix-core --example md_smoke -- D PHI N C [DELTA] [CELLS_PER_PARTICLE] [NEIGHBOUR_SHELL] [WARMUP]`
//! runs WARMUP·N collisions of warm-up (default 1; dense starts are lattices, which take some 20
//! collisions per particle to melt), then C·N collisions, and prints collisions per CPU-second,
//! events per collision, the energy drift (elastic), the closest pair and the invariants.
//! CELLS_PER_PARTICLE and NEIGHBOUR_SHELL are `auto` (the default) or a number; a shell of 0
//! means cell crossings.

use deltamix_core::md::{CellRule, Md, MdConfig, Neighbours};
use deltamix_core::mixture::Mixture;
use std::time::Instant;

/// CPU seconds of this process (all threads, user and system: page faults and zeroing of
/// fresh memory are part of the cost), at the clock's resolution (ns on Linux).
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dim: usize = args.get(1).map(|a| a.parse().unwrap()).unwrap_or(2);
    let phi: f64 = args.get(2).map(|a| a.parse().unwrap()).unwrap_or(0.3);
    let n: usize = args.get(3).map(|a| a.parse().unwrap()).unwrap_or(10000);
    let cpp: f64 = args.get(4).map(|a| a.parse().unwrap()).unwrap_or(10.0);
    let delta: f64 = args.get(5).map(|a| a.parse().unwrap()).unwrap_or(0.0);
    let alpha = if delta > 0.0 { 0.9 } else { 1.0 };
    let number = |i: usize| args.get(i).filter(|a| a.as_str() != "auto").map(|a| a.parse::<f64>().unwrap());
    let cells = number(6).map_or(CellRule::Auto, CellRule::PerParticle);
    let neighbours = match number(7) {
        None => Neighbours::Auto,
        Some(shell) if shell == 0.0 => Neighbours::Cells,
        Some(shell) => Neighbours::Lists { shell },
    };
    let warmup: f64 = args.get(8).map(|a| a.parse().unwrap()).unwrap_or(1.0);
    let mixture = Mixture::new(dim, vec![1.0], vec![1.0], vec![1.0], phi, vec![alpha], vec![delta], vec![1.0]).unwrap();
    let mut config = MdConfig::new(n);
    config.sample_interval = 1e9;
    config.cells = cells;
    config.neighbours = neighbours;
    let start = Instant::now();
    let mut md = Md::new(&mixture, config).unwrap();
    let init = start.elapsed().as_secs_f64();
    let e0 = md.kinetic_energy();
    md.run((warmup * n as f64) as u64, f64::INFINITY, u64::MAX);
    let cpu = cpu_seconds();
    let start = Instant::now();
    let target = (cpp * n as f64) as u64;
    let out = md.run(target, f64::INFINITY, u64::MAX);
    let _wall = start.elapsed().as_secs_f64();
    let dt = cpu_seconds() - cpu;
    let (ratio, _, _) = md.min_distance_ratio();
    println!(
        "d={dim} phi={phi} N={n}: init {init:.2}s, {:.4} M coll/s, events/coll {:.2}, dE/E {:.2e}, min r/sigma {:.12}, invariants {}",
        out.collisions as f64 / dt / 1e6,
        out.events as f64 / out.collisions as f64,
        (md.kinetic_energy() - e0) / e0,
        ratio,
        // The invariant check compares neighbour lists with all pairs: O(N²).
        if n <= 20_000 { format!("{:?}", md.check_invariants()) } else { "not checked (N > 20000)".to_string() }
    );
}
