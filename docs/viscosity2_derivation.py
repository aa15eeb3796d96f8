"""Symbolic derivation of the shear-viscosity collision integrals at the second Sonine order
(docs/transport.md §9.4): the trial function and weight R(v) S(v) beside R(v).

Needs sympy; the deltamix package does not. Run::

    python docs/viscosity2_derivation.py                 # derive, check the exact limits, print
    python docs/viscosity2_derivation.py --write-module  # write python/deltamix/theory/_viscosity2_pairs.py
    python docs/viscosity2_derivation.py --check-module  # assert the module holds the same polynomials

Notation of docs/viscosity_derivation.py (particle 1 of species i, partner of species j,
p = T_i/m_i, q = T_j/m_j, w = p + q, r = p/w, b = μ_ji(1+α_ij), ε = 2μ_ji Δ_ij/√w), and
``S_p(v) = (d+4)/2 − v²/(2p)`` (the Sonine polynomial S^{(1)}_{d/2+1}: orthogonal to 1 in the
weight R:R f_M). Weights ``W_0 = R``, ``W_1 = R S_p``; trial functions on particle 1's species
``Ψ_0 = R``, ``Ψ_1 = R S_p`` and on the partner's the same with ``S_q``. The integrals

    A^self_lk  = ⟨∫dσ̂ Θ(y) y [W_l(v1') − W_l(v1)] : Ψ_k(v1)⟩ = C_d w^{5/2} L^self_lk,
    A^cross_lk = ⟨∫dσ̂ Θ(y) y [W_l(v1') − W_l(v1)] : Ψ_k(v2)⟩ = C_d w^{5/2} L^cross_lk,

(``L^self_00``, ``L^cross_00`` are the first order's), the transfer integrals with the new trial
function ``T1_x = ⟨∫dσ̂ F(y)[(σ̂·x)² − x²/d] S(x)⟩ = C_d w² L_T1,x`` (x = v1 with S_p, v2 with
S_q; F = Θ(y) y (β y + δ), β = 1+α_ij, δ = 2Δ_ij/√w in units of √w), and the Enskog source of
the new weight ``S1 = ⟨∫dσ̂ σ̂·h1'·σ̂⟩ = C_d w L_S1``, ``h1(y) = Θ(y) y [W_1(v1') − W_1(v1)]``
at fixed v1, σ̂ (docs/transport.md §9.3 C with W_1 for R).

The σ̂ integrals go to degree 4 in s1 = σ̂·v1: with σ̂ = u ĝ + √(1−u²) ê, ê uniform on the
sphere ⟂ ĝ, ``⟨(ê·v⊥)²⟩ = P/(d−1)``, ``⟨(ê·v⊥)⁴⟩ = 3P²/((d−1)(d+1))`` and
``∫dσ̂ Θ(u) u^m (1−u²)^k`` from the first order's B(m). The dimension is substituted before
the averages (d = 2 and 3 apart: seconds instead of hours with d symbolic), and the units are
w = 1 (p = r, q = 1 − r, e = ε): the results are the reduced L directly.

Exact limits checked here: the first-order entries equal docs/viscosity_derivation.py's; elastic
one component, the order-2 η over the order-1 η is **205/202 = 1 + 3/202** for spheres (Chapman &
Cowling) and **51/50 = 1 + 1/50** for disks; elastic, equal temperatures, the matrix is
symmetric (A_01 = A_10: the linearised Boltzmann operator is self-adjoint).
"""

from __future__ import annotations

import argparse
import importlib.util
import pickle
import random
from pathlib import Path

import sympy as sp

_HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("diffusion_derivation", _HERE / "diffusion_derivation.py")
dd = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dd)

d, p, q, b, e = dd.d, dd.p, dd.q, dd.b, dd.e
G, Ypar, P, u, R, C_d = dd.G, dd.Ypar, dd.P, dd.u, dd.R, dd.C_d
r, eps = sp.symbols("r epsilon", positive=True)
beta, delta = sp.symbols("beta delta", positive=True)
s1 = sp.Symbol("s1")

MODULE = _HERE.parent / "python" / "deltamix" / "theory" / "_viscosity2_pairs.py"
ENTRIES = [f"{kind}_{l}{k}" for kind in ("self", "cross") for l in range(2) for k in range(2)] + [
    "transfer1_self", "transfer1_cross", "source1", "source0", "transfer0_self", "transfer0_cross"]


def derive(dim: int) -> dict:
    """Every integral of the module docstring in dimension ``dim``, reduced (over C_d, w = 1)."""
    sub = {p: r, q: 1 - r, d: dim, e: eps}
    gamma_ratio = sp.gamma(sp.Rational(dim + 1, 2)) / sp.gamma(sp.Rational(dim, 2))
    a = (p * G / (p + q) + Ypar).subs(sub)
    v1sq = a**2 + P

    def sigma_integral(poly):
        expr = sp.expand(poly)
        moments = {0: 1, 2: P / (dim - 1), 4: 3 * P**2 / ((dim - 1) * (dim + 1))}
        out = 0
        for (ku, ks), coeff in sp.Poly(expr, u, s1).terms():
            for j in range(0, ks + 1, 2):
                m = ku + ks - j
                angular = {0: dd.B(m), 2: dd.B(m) - dd.B(m + 2), 4: dd.B(m) - 2 * dd.B(m + 2) + dd.B(m + 4)}[j]
                out += coeff * sp.binomial(ks, j) * a ** (ks - j) * moments[j] * angular.subs(d, dim)
        return sp.expand(out)

    def average(integrand):
        value = dd.gaussian_average(sigma_integral(sp.expand(integrand))).subs(sub)
        return sp.expand(sp.expand(value).subs(R, gamma_ratio) / C_d)

    y = G * u
    omega = b * y + eps
    sp_ = lambda xsq: sp.Rational(dim + 4, 2) - xsq / (2 * r)  # noqa: E731  S_p
    sq_ = lambda xsq: sp.Rational(dim + 4, 2) - xsq / (2 * (1 - r))  # noqa: E731  S_q
    v1p_sq = v1sq - 2 * omega * s1 + omega**2
    v2sq = v1sq - 2 * G * a + G**2

    def rr(vx, vsq, xsq):
        return vx**2 - vsq * xsq / dim

    out = {}
    for kind, (v1x, sx, xsq, s_x) in {"self": (v1sq, s1, v1sq, sp_), "cross": (v1sq - G * a, s1 - G * u, v2sq, sq_)}.items():
        before, after = rr(v1x, v1sq, xsq), rr(v1x - omega * sx, v1p_sq, xsq)
        for l, (w_after, w_before) in enumerate(((1, 1), (sp_(v1p_sq), sp_(v1sq)))):
            for k, trial in enumerate((1, s_x(xsq))):
                out[f"{kind}_{l}{k}"] = average(y * (after * w_after - before * w_before) * trial)
    flux = y * (beta * y + delta)
    for k, (trial_self, trial_cross) in enumerate(((1, 1), (sp_(v1sq), sq_(v2sq)))):
        out[f"transfer{k}_self"] = average(flux * (s1**2 - v1sq / dim) * trial_self)
        out[f"transfer{k}_cross"] = average(flux * ((s1 - G * u) ** 2 - v2sq / dim) * trial_cross)
    # σ̂·h_l'·σ̂ with d/dy at fixed v1, σ̂ (ω = b y + ε): d/dy of R(v1'):σ̂σ̂ is −2b(1−1/d)(s1−ω),
    # of S_p(v1') it is b(s1−ω)/p.
    rs_after, rs_before = (s1 - omega) ** 2 - v1p_sq / dim, s1**2 - v1sq / dim
    d_rs = -2 * b * (1 - sp.Rational(1, dim)) * (s1 - omega)
    out["source0"] = average(rs_after - rs_before + y * d_rs)
    out["source1"] = average(rs_after * sp_(v1p_sq) - rs_before * sp_(v1sq)
                             + y * (d_rs * sp_(v1p_sq) + rs_after * b * (s1 - omega) / r))
    return out


def check(out: dict, dim: int) -> None:
    """The exact limits of the module docstring (AssertionError otherwise)."""
    spec = importlib.util.spec_from_file_location("_viscosity_pairs", _HERE.parent / "python" / "deltamix" / "theory" / "_viscosity_pairs.py")
    first = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(first)
    rng = random.Random(dim)
    for _ in range(5):
        x = (rng.uniform(0.05, 0.95), rng.uniform(0.1, 2.0), rng.uniform(0, 3))
        ls, lc = first.collision_integrals(float(dim), *x)
        ts, tc = first.transfer_integrals(float(dim), *x)
        src = first.source_integrals(float(dim), *x)
        values = {r: x[0], b: x[1], eps: x[2], beta: x[1], delta: x[2]}
        for name, expected in (("self_00", ls), ("cross_00", lc), ("transfer0_self", ts), ("transfer0_cross", tc),
                               ("source0", src)):
            got = float(out[name].subs(values))
            assert abs(got - expected) <= 1e-10 * (1 + abs(expected)), (dim, name, got, expected)
    elastic = {b: 1, eps: 0, r: sp.Rational(1, 2)}
    A = sp.Matrix(2, 2, lambda l, k: sp.nsimplify(sp.simplify((out[f"self_{l}{k}"] + out[f"cross_{l}{k}"]).subs(elastic))))
    assert sp.simplify(A[0, 1] - A[1, 0]) == 0, A
    ratio = sp.nsimplify(sp.simplify(A[0, 0] * A[1, 1] / (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0])))
    expected = {3: sp.Rational(205, 202), 2: sp.Rational(51, 50)}[dim]
    assert ratio == expected, (dim, ratio)
    print(f"d = {dim}: first-order entries as docs/viscosity_derivation.py; elastic matrix {A.tolist()} (over C_d), "
          f"symmetric; [η]_2/[η]_1 = {ratio} = 1 + {ratio - 1}")


HEADER = '''"""Collision integrals of the shear-viscosity problem at the second Sonine order — GENERATED by
docs/viscosity2_derivation.py (`python docs/viscosity2_derivation.py --write-module`); do not edit
by hand.

Notation of _viscosity_pairs (r = p/w, b = μ_ji(1+α_ij), ε = 2μ_ji Δ_ij/√w; β = 1+α_ij and
ε' = 2Δ_ij/√w for the transfer integrals), d = 2 or 3. ``collision_integrals2`` gives L^self_lk,
L^cross_lk (l: weight R, R S_p; k: trial R, R S), ``A = C_d w^{5/2} L``; ``transfer_integrals2``
gives L_T1,self, L_T1,cross (``C_d w² L``); ``source_integrals2`` L_S1 (``C_d w L``);
docs/transport.md §9.4.
"""

import math

_ROOT_PI = math.sqrt(math.pi)
_ROOT_2 = math.sqrt(2.0)
_PI = math.pi
'''


def _code(expr) -> str:
    code = sp.pycode(sp.expand(expr)).replace("math.sqrt(2)", "_ROOT_2").replace("math.sqrt(math.pi)", "_ROOT_PI")
    return code.replace("math.pi", "_PI").replace("epsilon", "eps")


def module_text(per_dim: dict) -> str:
    body = [HEADER]
    for name, args, keys, doc in (
            ("collision_integrals2", "r, b, eps", [k for k in ENTRIES if k.startswith(("self", "cross"))],
             "dict name → L (names self_lk, cross_lk), elementwise over arrays r, b, eps"),
            ("transfer_integrals2", "r, beta, eps", ["transfer1_self", "transfer1_cross"],
             "(L_T1,self, L_T1,cross), elementwise; β = 1+α_ij, ε = 2Δ_ij/√w"),
            ("source_integrals2", "r, b, eps", ["source1"], "L_S1, elementwise")):
        body += ["", "", f"def {name}(d, {args}):", f'    """{doc}; d = 2 or 3."""']
        for dim in (2, 3):
            body.append(f"    if d == {dim}:")
            for key in keys:
                expr = per_dim[dim][key].subs({beta: b, delta: eps}) if name == "transfer_integrals2" else per_dim[dim][key]
                if name == "transfer_integrals2":
                    expr = expr.subs(b, sp.Symbol("beta"))
                body.append(f"        {key} = {_code(expr)}")
            if name == "collision_integrals2":
                body.append("        return {" + ", ".join(f'"{k}": {k}' for k in keys) + "}")
            elif name == "transfer_integrals2":
                body.append("        return (transfer1_self, transfer1_cross)")
            else:
                body.append("        return source1")
        body.append(f'    raise ValueError(f"d: must be 2 or 3, got {{d}}")')
    return "\n".join(body) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check-module", action="store_true")
    parser.add_argument("--write-module", action="store_true", help=f"write {MODULE}")
    parser.add_argument("--cache", help="pickle of the derived integrals (read if it exists, else written)")
    args = parser.parse_args(argv)
    if args.cache and Path(args.cache).exists():
        with open(args.cache, "rb") as handle:
            per_dim = pickle.load(handle)
    else:
        per_dim = {dim: derive(dim) for dim in (2, 3)}
        if args.cache:
            with open(args.cache, "wb") as handle:
                pickle.dump(per_dim, handle)
    for dim in (2, 3):
        check(per_dim[dim], dim)
    if args.write_module:
        MODULE.write_text(module_text(per_dim))
        print(f"wrote {MODULE}")
    if args.check_module or args.write_module:
        spec = importlib.util.spec_from_file_location("_viscosity2_pairs", MODULE)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        rng = random.Random(5)
        for _ in range(10):
            for dim in (2, 3):
                x = (rng.uniform(0.05, 0.95), rng.uniform(0.1, 2.0), rng.uniform(0, 3))
                values = {r: x[0], b: x[1], eps: x[2], beta: x[1], delta: x[2]}
                got = module.collision_integrals2(dim, *x)
                got.update(dict(zip(("transfer1_self", "transfer1_cross"), module.transfer_integrals2(dim, *x))))
                got["source1"] = module.source_integrals2(dim, *x)
                for key, value in got.items():
                    expected = float(per_dim[dim][key].subs(values))
                    assert abs(value - expected) <= 1e-10 * (1 + abs(expected)), (dim, key, value, expected)
        print(f"{MODULE.relative_to(_HERE.parent)}: ok")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
