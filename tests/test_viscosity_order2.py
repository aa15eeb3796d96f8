"""The shear viscosity at the second Sonine order (deltamix.theory.viscosity, order=2;
docs/transport.md §9.4): every new collision integral against Monte Carlo quadrature of the
compiled collision rule, the exact elastic limits, and the command line."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from deltamix import System, _core
from deltamix.theory import _viscosity2_pairs
from deltamix.theory.viscosity import shear_viscosity, viscosity_parts


def solid_angle(d):
    return 2 * math.pi ** (d / 2) / math.gamma(d / 2)


def angular_constant(d):
    return math.pi ** ((d - 1) / 2) / math.gamma(d / 2)


def one_component(dim, alpha=1.0, delta=0.0, phi=0.0):
    return System(dim=dim, masses=[1.0], diameters=[1.0], fractions=[1.0], phi=phi, alpha=alpha, delta=delta)


def monte_carlo(d, mi, mj, alpha, delta, ti, tj, samples, rng, shift=0.05):
    """Per name of _viscosity2_pairs, (estimate, standard error) with the compiled rule: A^x_lk =
    ⟨Ω_d Θ(y) y [W_l(v1') − W_l(v1)] : Ψ_k(x)⟩ (W_0 = Ψ_0 = R, W_1 = R S_p, Ψ_1 = R S at x's
    species), T1_x = ⟨Ω_d Θ(y) y (m_i/m_ij) σ̂·(v1 − v1') [(σ̂·x)² − x²/d] S(x)⟩, and
    S1 = d/dc ⟨Ω_d Θ(y+c)(y+c)[W_1(v1'(c)) − W_1(v1)]:σ̂σ̂⟩ at c = 0 (central difference)."""
    p, q = ti / mi, tj / mj
    v1 = rng.normal(scale=math.sqrt(p), size=(samples, d))
    v2 = rng.normal(scale=math.sqrt(q), size=(samples, d))
    s_hat = rng.normal(size=(samples, d))
    s_hat /= np.linalg.norm(s_hat, axis=1, keepdims=True)
    y = np.sum(s_hat * (v1 - v2), axis=1)
    after, _ = _core.collide(mi, mj, alpha, delta, v1, v2, s_hat)
    flux = solid_angle(d) * np.where(y > 0, y, 0.0)
    dot = lambda a, b: np.sum(a * b, axis=1)  # noqa: E731
    sonine = lambda v, t: (d + 4) / 2 - dot(v, v) / (2 * t)  # noqa: E731

    def rr(v, x):
        return dot(v, x) ** 2 - dot(v, v) * dot(x, x) / d

    out = {}
    for kind, x, t in (("self", v1, p), ("cross", v2, q)):
        for l in range(2):
            w_after = sonine(after, p) if l else 1.0
            w_before = sonine(v1, p) if l else 1.0
            for k in range(2):
                trial = sonine(x, t) if k else 1.0
                values = flux * (rr(after, x) * w_after - rr(v1, x) * w_before) * trial
                out[f"{kind}_{l}{k}"] = (values.mean(), values.std() / math.sqrt(samples))
    transferred = (mi + mj) / mj * dot(s_hat, v1 - after)
    for kind, x, t in (("transfer1_self", v1, p), ("transfer1_cross", v2, q)):
        values = solid_angle(d) * np.where(y > 0, y, 0.0) * transferred * (dot(s_hat, x) ** 2 - dot(x, x) / d) * sonine(x, t)
        out[kind] = (values.mean(), values.std() / math.sqrt(samples))

    def weighted(c):
        moved, _ = _core.collide(mi, mj, alpha, delta, v1, v2 - c * s_hat, s_hat)
        change = ((dot(s_hat, moved) ** 2 - dot(moved, moved) / d) * sonine(moved, p)
                  - (dot(s_hat, v1) ** 2 - dot(v1, v1) / d) * sonine(v1, p))
        return solid_angle(d) * np.where(y + c > 0, y + c, 0.0) * change

    values = (weighted(shift) - weighted(-shift)) / (2 * shift)
    out["source1"] = (values.mean(), values.std() / math.sqrt(samples))
    return out


def closed_form(d, mi, mj, alpha, delta, ti, tj):
    p, q = ti / mi, tj / mj
    w = p + q
    mu_ji = mj / (mi + mj)
    r, b, eps = p / w, mu_ji * (1 + alpha), 2 * mu_ji * delta / math.sqrt(w)
    c = angular_constant(d)
    out = {k: c * w**2.5 * v for k, v in _viscosity2_pairs.collision_integrals2(d, r, b, eps).items()}
    ts, tc = _viscosity2_pairs.transfer_integrals2(d, r, 1 + alpha, 2 * delta / math.sqrt(w))
    out.update(transfer1_self=c * w**2 * ts, transfer1_cross=c * w**2 * tc)
    out["source1"] = c * w * _viscosity2_pairs.source_integrals2(d, r, b, eps)
    return out


# (m_i, m_j, α_ij, Δ_ij, T_i, T_j): unequal masses and temperatures, one with Δ dominant
PAIRS = [(1.0, 2.5, 0.55, 1.3, 0.8, 1.7), (2.5, 1.0, 0.8, 0.4, 1.7, 0.8), (1.0, 2.0, 0.2, 5.0, 0.3, 0.6)]


@pytest.mark.parametrize("dim, seed", [(2, 31), (3, 32)])
def test_second_order_integrals_agree_with_monte_carlo_of_the_collision_rule(dim, seed):
    rng = np.random.default_rng(seed)
    for pair in PAIRS:
        estimate = monte_carlo(dim, *pair, 600_000, rng)
        exact = closed_form(dim, *pair)
        for name, (value, error) in estimate.items():
            assert abs(value - exact[name]) < 4.5 * error, (pair, name, value, exact[name], error)


@pytest.mark.parametrize("dim, ratio", [(3, 205 / 202), (2, 51 / 50)])
def test_elastic_one_component_second_order_over_first(dim, ratio):
    # Chapman & Cowling: [η]_2/[η]_1 = 1 + 3/202 for hard spheres; for disks the same algebra
    # gives 1 + 1/50 (docs/viscosity2_derivation.py derives both)
    system = one_component(dim)
    first, second = (viscosity_parts(system, [1.0], order=k).eta_kinetic for k in (1, 2))
    assert second / first == pytest.approx(ratio, rel=1e-12)


def test_second_order_at_finite_density_and_in_the_delta_model():
    # Elastic, dense: the kinetic part gains the Boltzmann factor's order and the transfer terms
    # follow it; η grows, by less than the dilute 3/202 (the collisional transfer is the larger part)
    dense = one_component(3, phi=0.3)
    first, second = (shear_viscosity(dense, temperature=1.0, order=k) for k in (1, 2))
    assert 1.0 < second.eta / first.eta < 205 / 202 and second.to_dict()["eta_order"] == 2
    # Δ-model steady state, Sonine steady state (kurtosis in the source): a finite, positive η
    delta = one_component(2, alpha=0.8, delta=1.0, phi=0.1)
    result = shear_viscosity(delta, approximation="sonine", order=2)
    assert result.eta > 0 and abs(result.eta_star / shear_viscosity(delta, approximation="sonine").eta_star - 1) < 0.1
    with pytest.raises(ValueError, match="^order: must be one of 1, 2"):
        shear_viscosity(delta, order=3)


def test_cli_transport_order_2_gives_eta_at_that_order(tmp_path):
    toml = tmp_path / "gas.toml"
    one_component(3, phi=0.0).save(toml)
    done = subprocess.run([sys.executable, "-m", "deltamix.cli", "transport", str(toml), "--order", "2",
                           "--temperature", "1", "--json"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["eta_order"] == 2 and data["order"] == 2
    assert data["eta_star"] == pytest.approx(205 / 202, rel=1e-9)  # η⁰ is the first-order reference
