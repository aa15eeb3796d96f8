"""Symbolic derivation of the first-Sonine collision moments of the Δ-model (docs/sonine.md).

Needs sympy (``pip install sympy``); the deltamix package does not. Run::

    python docs/sonine_derivation.py      # derive, check, print the polynomials (about 2 minutes)

Notation (one species pair i–j, the dimensionless units of the paper's Sec. III):
  p = 1/θ_i, q = 1/θ_j, w = p + q        (φ_M,i ∝ exp(−c²/p))
  b = μ_ji(1+α_ij), e = 2μ_ji Δ*_ij       (c1' = c1 − (b σ̂·g + e) σ̂, eq. 1.1)
  F_h(c1, c2) = ∫dσ̂ Θ(σ̂·g)(σ̂·g)[h(c1') − h(c1)]
  Φ^M[h] = ⟨F_h⟩ over φ_M,i(c1) φ_M,j(c2),  Φ^(i)[h] = ⟨F_h S2(c1²/p)⟩,  Φ^(j)[h] = ⟨F_h S2(c2²/q)⟩.
Every average carries C_d = π^((d−1)/2)/Γ(d/2), kept as the symbol ``C``; d stays symbolic.

Steps (each asserted):
 1. σ̂ integrals (eq. a5 and its rank-1, rank-2 analogues) turn F_h into a polynomial in |g|,
    ĝ·c1 and c1²; with x = c1 − c2, y = θ_i c1 + θ_j c2 (eq. a10) the weight factorises into
    independent Gaussians; y is averaged in the frame of x, then |x| radially.
 2. The results equal the compact forms M2, M4 of deltamix/sonine.py:
    Φ^M[c²] = C w^{3/2} M2(r, b, ε), Φ^M[c⁴] = C w^{5/2} M4(r, b, ε), r = p/w, ε = e/√w.
 3. The Sonine parts computed directly with the S2 weights equal (p²/2)∂²_p Φ^M and
    (q²/2)∂²_q Φ^M (b and e fixed), from φ_M S2(c²/p) = (p²/2) ∂²_p φ_M.
 4. Those equal the compact S2i, S2j, S4i, S4j of deltamix/sonine.py.
 5. Limits: with a2 = 0 the cooling rate is eq. 3.3 (a3 + a14); one component, Δ = 0: the
    factor 1 + 3a2/16 and van Noije–Ernst's a2 of the homogeneous cooling state.
"""

from __future__ import annotations

import random

import sympy as sp

p, q, b, e, C = sp.symbols("p q b e C", positive=True)
d = sp.Symbol("d", positive=True)
r, eps = sp.symbols("r epsilon", positive=True)
G, Ypar, Yperp2 = sp.symbols("G Y_par Y_perp2")  # |x|, ỹ·x̂, |ỹ − (ỹ·x̂)x̂|²
B = {k: sp.Symbol(f"B{k}") for k in range(12)}  # B_k = ∫dσ̂ Θ(σ̂·ĝ)(σ̂·ĝ)^k, eq. a5
w = p + q

# c1 = (ỹ + p x)/w, c2 = (ỹ − q x)/w with ỹ = pq y: x has variance w/2 per component, ỹ pqw/2.
GC1 = (Ypar + p * G) / w  # ĝ·c1
C1SQ = (Ypar**2 + Yperp2 + 2 * p * G * Ypar + p**2 * G**2) / w**2
C2SQ = (Ypar**2 + Yperp2 - 2 * q * G * Ypar + q**2 * G**2) / w**2
VAR_X, VAR_Y = w / 2, p * q * w / 2


def angular(k: int, m: int):
    """∫dσ̂ Θ(σ̂·ĝ)(σ̂·ĝ)^k (σ̂·c1)^m: m = 0: B_k; m = 1: B_{k+1} ĝ·c1;
    m = 2: B_k/(k+d) [c1² + k (ĝ·c1)²]  (∫ u^k σ̂σ̂ = B_k/(k+d)(1 + k ĝĝ): trace B_k, ĝĝ part B_{k+2})."""
    if m == 0:
        return B[k]
    if m == 1:
        return B[k + 1] * GC1
    return B[k] / (k + d) * (C1SQ + k * GC1**2)


def collision_integrand(order: int):
    """F_h for h = c^order (2 or 4) after the σ̂ integral: s = G u, ω = b G u + e,
    D = c1'² − c1² = −2ω(σ̂·c1) + ω²; Δh = D (c²) or 2c1²D + D² (c⁴)."""
    u, sc1, c1sq = sp.symbols("u sc1 c1sq")
    omega = b * G * u + e
    D = -2 * omega * sc1 + omega**2
    dh = D if order == 2 else 2 * c1sq * D + D**2
    result = 0
    for (pu, pm), coefficient in sp.Poly(sp.expand(G * u * dh), u, sc1).terms():
        result += coefficient * angular(pu, pm)
    return sp.expand(result.subs(c1sq, C1SQ))


def rising(z, n: int):
    return sp.prod([z + k for k in range(n)]) if n > 0 else sp.Integer(1)


def gaussian_average(expression):
    """⟨·⟩ of a polynomial in G, Y_par, Y_perp2 whose monomials carry one B_k each:
    ⟨Y_par^{2n}⟩ = VAR_Y^n (2n−1)!!, ⟨Y_perp2^l⟩ = VAR_Y^l Π_{k<l}(d−1+2k),
    B_k ⟨G^n⟩ = C Γ((k+1)/2) (2 VAR_X)^{n/2} Γ((d+n)/2)/Γ((d+k)/2)   (n − k even)."""
    total = 0
    symbols = [G, Ypar, Yperp2] + list(B.values())
    for monomial, coefficient in sp.Poly(sp.expand(expression), *symbols).terms():
        n, m, l = monomial[:3]
        assert sum(monomial[3:]) == 1
        k = monomial[3:].index(1)
        if m % 2:
            continue
        y_average = VAR_Y ** (m // 2) * sp.factorial2(m - 1) * VAR_Y**l * sp.prod([d - 1 + 2 * j for j in range(l)])
        assert (n - k) % 2 == 0
        half = (n - k) // 2
        ratio = rising((d + k) / 2, half) if half >= 0 else 1 / rising((d + n) / 2, -half)
        total += coefficient * y_average * C * sp.gamma(sp.Rational(k + 1, 2)) * (2 * VAR_X) ** sp.Rational(n, 2) * ratio
    return total


def S2(x):
    return x**2 / 2 - (d + 2) * x / 2 + d * (d + 2) / 8


# The compact forms transcribed in deltamix/sonine.py (r = p/w, ε = e/√w).
ROOT_PI = sp.sqrt(sp.pi)
COMPACT = {
    "M2": b * (b - 2 * r) + eps**2 + ROOT_PI * eps * (b - r),
    "S2i": r**2 * (b * (3 * b + 2 * r - 8) - eps**2) / 8,
    "S2j": (1 - r) ** 2 * (b * (3 * b + 2 * r) - eps**2) / 8,
    "M4": b * (b - 2 * r) * (2 * b**2 - 4 * b * r + (d + 2) * r + r**2)
    + eps**2 * (6 * b**2 - 12 * b * r + (d + 2) * r + 3 * r**2) + eps**4
    + ROOT_PI * eps * (b - r) * (3 * b**2 - 6 * b * r + (d + 2) * r + 2 * eps**2),
    "S4i": r**2 / 8 * (
        b * (30 * b**3 - (96 + 24 * r) * b**2 + (96 + 12 * d + (78 + 3 * d) * r - 9 * r**2) * b
             - (32 + 16 * d + (80 + 16 * d) * r - (28 + 2 * d) * r**2 + 6 * r**3))
        + 8 * ROOT_PI * eps * (b - 1) * (3 * b**2 - 6 * b + d + 2)
        + eps**2 * (18 * b**2 + 12 * b * r - 48 * b + 32 + 4 * d - (26 + d) * r + 9 * r**2) - eps**4),
    "S4j": (1 - r) ** 2 / 8 * (
        b * (30 * b**3 - 24 * r * b**2 + 3 * (d + 2) * r * b - 9 * r**2 * b + 2 * (d + 2) * r**2 - 6 * r**3)
        + 24 * ROOT_PI * eps * b**3 + eps**2 * (18 * b**2 + 12 * b * r - (d + 2) * r + 9 * r**2) - eps**4),
}


def dimensional(name: str, order: int):
    """C w^{order/2+1/2}·compact, back in p, q, e."""
    power = sp.Rational(3, 2) if order == 2 else sp.Rational(5, 2)
    return C * w**power * COMPACT[name].subs({r: p / w, eps: e / sp.sqrt(w)})


def assert_zero(expression, label: str, trials: int = 6):
    """Exact zero test at random rational points (d included: 2, 3 and a non-integer)."""
    rng = random.Random(label)
    for _ in range(trials):
        point = {p: sp.Rational(rng.randint(1, 40), rng.randint(1, 40)), q: sp.Rational(rng.randint(1, 40), rng.randint(1, 40)),
                 b: sp.Rational(rng.randint(1, 40), 20), e: sp.Rational(rng.randint(0, 60), 20),
                 d: rng.choice([2, 3, sp.Rational(7, 2)]), C: 1}
        assert abs(sp.N(expression.subs(point), 50)) < sp.Float("1e-40"), (label, point)


def derive():
    for order in (2, 4):
        integrand = collision_integrand(order)
        maxwell = sp.expand(gaussian_average(integrand))
        assert_zero(maxwell - dimensional(f"M{order}", order), f"M{order}")
        direct_i = gaussian_average(integrand * S2(C1SQ / p))
        direct_j = gaussian_average(integrand * S2(C2SQ / q))
        via_i = p**2 / 2 * sp.diff(maxwell, p, 2)
        via_j = q**2 / 2 * sp.diff(maxwell, q, 2)
        assert_zero(direct_i - via_i, f"Φ^(i)[c^{order}] direct vs derivative")
        assert_zero(direct_j - via_j, f"Φ^(j)[c^{order}] direct vs derivative")
        assert_zero(via_i - dimensional(f"S{order}i", order), f"S{order}i")
        assert_zero(via_j - dimensional(f"S{order}j", order), f"S{order}j")
        print(f"h = c^{order}: Maxwellian part and both Sonine parts verified")


def check_limits():
    theta_i, theta_j, mu, alpha, dstar, a2 = sp.symbols("theta_i theta_j mu alpha Deltastar a2", positive=True)
    C_d = sp.pi ** ((d - 1) / 2) / sp.gamma(d / 2)
    ij = theta_i / theta_j
    substitution = {p: 1 / theta_i, q: 1 / theta_j, b: mu * (1 + alpha), e: 2 * mu * dstar, C: C_d}
    zeta = -(2 * theta_i / d) * dimensional("M2", 2).subs(substitution)
    a3 = 4 * sp.pi ** ((d - 1) / 2) / (d * sp.gamma(d / 2)) * mu * (1 + alpha) / sp.sqrt(theta_i) * sp.sqrt(1 + ij) * (
        1 - mu * (1 + alpha) * (1 + ij) / 2)
    a14 = -4 * sp.pi ** (d / 2) / (d * sp.gamma(d / 2)) * mu * dstar * (
        2 * mu * dstar / ROOT_PI * sp.sqrt(theta_i) * sp.sqrt(1 + ij) - 1 + mu * (1 + alpha) * (1 + ij))
    for _ in range(5):
        point = {theta_i: sp.Rational(random.randint(1, 30), 7), theta_j: sp.Rational(random.randint(1, 30), 7),
                 mu: sp.Rational(random.randint(1, 9), 10), alpha: sp.Rational(random.randint(1, 10), 10),
                 dstar: sp.Rational(random.randint(0, 30), 10), d: random.choice([2, 3])}
        assert abs(sp.N((zeta - a3 - a14).subs(point), 40)) < 1e-30
    print("a2 = 0: the cooling rate is eq. 3.3 (a3 + a14)")
    # One component, Δ = 0: p = q = 1, b = (1+α)/2, e = 0; both Sonine parts carry the same a2.
    one = {p: 1, q: 1, b: (1 + alpha) / 2, e: 0}
    m2 = sp.simplify(dimensional("M2", 2).subs(one))
    s2 = sp.simplify((dimensional("S2i", 2) + dimensional("S2j", 2)).subs(one))
    assert sp.simplify(s2 / m2 - sp.Rational(3, 16)) == 0
    print("one component, Δ = 0: ζ* ∝ (1 − α²)(1 + 3a2/16)")
    m4 = sp.simplify(dimensional("M4", 4).subs(one))
    s4 = sp.simplify((dimensional("S4i", 4) + dimensional("S4j", 4)).subs(one))
    # HCS: ∫c⁴J = −2ζ⟨c⁴⟩ with ζ = −(2/d)∫c²J and ⟨c⁴⟩ = d(d+2)(1+a2)/4, linear in a2.
    hcs = sp.solve(sp.expand(m4 + a2 * s4 - (d + 2) * (m2 + a2 * (m2 + s2))), a2)[0]
    van_noije_ernst = 16 * (1 - alpha) * (1 - 2 * alpha**2) / (9 + 24 * d - alpha * (41 - 8 * d) + 30 * alpha**2 * (1 - alpha))
    assert sp.simplify(hcs - van_noije_ernst) == 0
    print("one component, Δ = 0: the HCS a2 is van Noije–Ernst's 16(1−α)(1−2α²)/(9+24d−α(41−8d)+30α²(1−α))")


def main():
    derive()
    check_limits()
    print("\nCompact pair polynomials (deltamix/sonine.py, docs/sonine.md):")
    for name, expression in COMPACT.items():
        print(f"  {name} = {sp.collect(sp.expand(expression), [eps, b])}")


if __name__ == "__main__":
    main()
