"""Einstein–Helfand shear viscosity from MD (docs/validation.md, "Shear viscosity"): elastic hard
disks and spheres against the Enskog η of deltamix.theory.viscosity, and Δ-model steady states
against the Navier–Stokes η of the theory.

    python docs/viscosity_helfand.py [--particles N] [--collisions-per-particle C] [--seed S]
                                     [--only elastic|delta]

prints one markdown row per case: MD's η* = η/η⁰ ± its standard error (time blocks), the
theory's η*, their ratio, the ratio's signed difference from 1 in standard errors, and the
ratio η(τ)/η_E of the plain Helfand ratio at the slope's first lag (which approaches η from
below as 1 − τ_η/τ; η_EH is the slope). η⁰ is reference_viscosity(system, T) at the run's
own T, so elastic runs and Δ-model runs compare on one scale.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from deltamix import System
from deltamix.engines import md
from deltamix.theory.viscosity import shear_viscosity

TEMPERATURE = 1.0
ELASTIC = [(dim, phi) for dim in (3, 2) for phi in (0.1, 0.2, 0.3)]
# Δ-model steady states: one component, d, φ, α, Δ.
DELTA = [(2, 0.1, 0.9, 1.0), (2, 0.2, 0.9, 1.0), (3, 0.2, 0.8, 1.0)]


def row(system: System, label: str, particles: int, collisions: float, seed: int) -> str:
    start = time.time()
    simulation = md.Simulation(system, particles, seed=seed, viscosity=True)
    simulation.run(collisions=int(collisions * particles / 2))
    result = simulation.result()
    extra = result.extra
    T = extra["helfand"]["temperature"]
    elastic = system.delta_scale == 0
    theory = shear_viscosity(system, temperature=T) if elastic else shear_viscosity(system)
    star, err = extra["eta_helfand_star"], extra["eta_helfand_star_err"]
    ratio, ratio_err = star / theory.eta_star, err / theory.eta_star
    measurement = simulation.helfand(result)
    lag = extra["helfand"]["plateau_lag"]
    k = int(np.argmin(np.abs(measurement.lag_time - lag)))
    plain = measurement.eta_of_lag[k] / (theory.eta_star * (extra["eta_helfand"] / star))
    return (f"| {label} | {star:.4f} ± {err:.4f} | {theory.eta_star:.4f} | {ratio:.3f} ± {ratio_err:.3f} | "
            f"{(ratio - 1) / ratio_err:+.1f} | {plain:.3f} | {extra['helfand']['blocks']} | "
            f"{particles} × {collisions:g}, seed {seed}, {time.time() - start:.0f} s |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--particles", type=int, default=1000)
    parser.add_argument("--collisions-per-particle", type=float, default=20_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--only", choices=["elastic", "delta"])
    args = parser.parse_args()
    print("| case | MD η* (Einstein–Helfand) | theory η* | MD/theory | in errors | η(τ*)/η_theory (plain ratio) "
          "| blocks | N × C, seed, wall |")
    print("|---|---|---|---|---|---|---|---|")
    if args.only != "delta":
        for dim, phi in ELASTIC:
            system = System([1.0], [1.0], [1.0], dim=dim, phi=phi, alpha=1.0, delta=0.0)
            print(row(system, f"elastic d={dim} φ={phi}", args.particles, args.collisions_per_particle, args.seed),
                  flush=True)
    if args.only != "elastic":
        for dim, phi, alpha, delta in DELTA:
            system = System([1.0], [1.0], [1.0], dim=dim, phi=phi, alpha=alpha, delta=delta)
            print(row(system, f"Δ-model d={dim} φ={phi} α={alpha} Δ={delta}", args.particles,
                      args.collisions_per_particle, args.seed), flush=True)


if __name__ == "__main__":
    main()
