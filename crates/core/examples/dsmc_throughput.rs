//! Collisions per second of the DSMC engine on one core: `cargo run --release --example
//! dsmc_throughput -- DIM PARTICLES COLLISIONS_PER_PARTICLE [SHEAR_RATE]` (the Python
//! bench/bench_dsmc.py is the reference benchmark; this one isolates the Rust engine; SHEAR_RATE,
//! default 0, shears the run: a = 3 is a* ≈ 0.5 for the 2D Case I here).

use deltamix_core::dsmc::{Dsmc, DsmcConfig};
use deltamix_core::mixture::Mixture;
use std::time::Instant;

/// CPU time of this thread in seconds (wall time is meaningless on a shared machine). Through
/// `clock_gettime`, which is exact: /proc/thread-self/schedstat only advances at scheduler
/// ticks (4 ms here), too coarse for runs of a few tens of milliseconds.
fn cpu_seconds() -> Option<f64> {
    #[cfg(target_os = "linux")]
    {
        let mut time = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: clock_gettime writes the timespec it is given.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut time) } == 0 {
            return Some(time.tv_sec as f64 + time.tv_nsec as f64 * 1e-9);
        }
    }
    None
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dim: usize = args.get(1).map_or(3, |a| a.parse().unwrap());
    let particles: usize = args.get(2).map_or(100_000, |a| a.parse().unwrap());
    let per_particle: f64 = args.get(3).map_or(20.0, |a| a.parse().unwrap());
    let shear_rate: f64 = args.get(4).map_or(0.0, |a| a.parse().unwrap());
    // Case I of the paper: m1/m2 = 1/2, σ1 = 2σ2, x1 = ½, α = 0.7, Δ_ij = 1, φ = 0.
    let mixture = Mixture::new(
        dim,
        vec![0.5, 1.0],
        vec![2.0, 1.0],
        vec![0.5, 0.5],
        0.0,
        vec![0.7; 4],
        vec![1.0; 4],
        vec![1.0; 4],
    )
    .unwrap();
    let config = DsmcConfig {
        particles,
        seed: 1,
        // The theory's steady state (deltamix.dsmc.default_initial_temperatures), so that the
        // timed part is stationary, as in bench/bench_dsmc.py.
        initial_temperatures: if dim == 2 { vec![5.98796635, 6.29289879] } else { vec![5.7243139, 5.98250232] },
        sample_interval: 1e30,
        sample_every_collisions: None,
        histogram_bins: 1,
        histogram_max_speed: 6.0,
        histogram_from_collisions: u64::MAX,
        shear_rate,
    };
    let mut dsmc = Dsmc::new(&mixture, &config).unwrap();
    // Relax first (2 collisions per particle, as in bench/bench_dsmc.py), then time.
    let warm = particles as u64;
    dsmc.advance(warm, f64::INFINITY);
    let target = warm + (particles as f64 * per_particle / 2.0) as u64;
    let (c0, k0) = (dsmc.total_collisions(), dsmc.candidates());
    let clock = Instant::now();
    let cpu_start = cpu_seconds();
    dsmc.advance(target, f64::INFINITY);
    let wall = clock.elapsed().as_secs_f64();
    let seconds = match (cpu_start, cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall,
    };
    println!("cpu {seconds:.3} s, wall {wall:.3} s");
    let done = (dsmc.total_collisions() - c0) as f64;
    println!(
        "d={dim} N={particles}: {:.3e} collisions/s, {:.1} ns/collision, acceptance {:.3}",
        done / seconds,
        1e9 * seconds / done,
        done / (dsmc.candidates() - k0) as f64
    );
    // A checksum of the final state: an optimisation that keeps the process must keep it.
    let checksum = dsmc.velocities_flat().iter().fold(0u64, |h, v| (h ^ v.to_bits()).wrapping_mul(0x100_0000_01b3));
    println!("state checksum {checksum:016x}, time {:e}", dsmc.time());
}
