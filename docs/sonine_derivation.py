"""Symbolic derivation of the first-Sonine collision moments of the Δ-model (docs/sonine.md).

Needs sympy (``pip install sympy``); the deltamix package does not. Run::

    python docs/sonine_derivation.py      # derive, check, print the polynomials (about 1.5 minutes)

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
 2. The results equal the compact forms M2, M4 of deltamix/theory/sonine.py:
    Φ^M[c²] = C w^{3/2} M2(r, b, ε), Φ^M[c⁴] = C w^{5/2} M4(r, b, ε), r = p/w, ε = e/√w.
 3. The Sonine parts computed directly with the S2 weights equal (p²/2)∂²_p Φ^M and
    (q²/2)∂²_q Φ^M (b and e fixed), from φ_M S2(c²/p) = (p²/2) ∂²_p φ_M.
 4. Those equal the compact S2i, S2j, S4i, S4j of deltamix/theory/sonine.py.
 5. Limits: with a2 = 0 the cooling rate is eq. 3.3 (a3 + a14); one component, Δ = 0: the
    factor 1 + 3a2/16 and van Noije–Ernst's a2 of the homogeneous cooling state.
 6. The second Sonine approximation (docs/sonine.md §8): h = c⁶ too, a3 parts from
    φ_M L_n = (−1)^n (p^n/n!) ∂^n_p φ_M, compact forms by homogeneity; the first-Sonine ones are
    reproduced exactly, every new part equals the direct L_n-weighted average; the 15 polynomials
    are emitted into python/deltamix/theory/_sonine_pairs.py (--write-module; otherwise checked to be
    up to date); one component, Δ = 0: ζ* ∝ 1 + 3a2/16 + a3/64 and the linear HCS (a2, a3).

    python docs/sonine_derivation.py [--write-module] [--skip-direct]     # about 1.5 minutes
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
    m = 2: B_k/(k+d) [c1² + k (ĝ·c1)²]  (∫ u^k σ̂σ̂ = B_k/(k+d)(1 + k ĝĝ): trace B_k, ĝĝ part B_{k+2});
    m = 3: B_{k+3}(ĝ·c1)³ + 3(ĝ·c1)|c1⊥|² B_{k+1}/(k+1+d)  (σ̂ = uĝ + sqrt(1−u²)n̂, n̂ uniform ⊥ ĝ:
    ⟨(n̂·c1⊥)²⟩ = |c1⊥|²/(d−1), odd powers vanish, ∫u^{k+1}(1−u²) = B_{k+1} − B_{k+3} = B_{k+1}(d−1)/(k+1+d))."""
    if m == 0:
        return B[k]
    if m == 1:
        return B[k + 1] * GC1
    if m == 2:
        return B[k] / (k + d) * (C1SQ + k * GC1**2)
    assert m == 3
    return B[k + 3] * GC1**3 + 3 * GC1 * (C1SQ - GC1**2) * B[k + 1] / (k + 1 + d)


def collision_integrand(order: int):
    """F_h for h = c^order (2, 4 or 6) after the σ̂ integral: s = G u, ω = b G u + e,
    D = c1'² − c1² = −2ω(σ̂·c1) + ω²; Δh = D (c²), 2c1²D + D² (c⁴) or 3c1⁴D + 3c1²D² + D³ (c⁶)."""
    u, sc1, c1sq = sp.symbols("u sc1 c1sq")
    omega = b * G * u + e
    D = -2 * omega * sc1 + omega**2
    dh = {2: D, 4: 2 * c1sq * D + D**2, 6: 3 * c1sq**2 * D + 3 * c1sq * D**2 + D**3}[order]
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


# The compact forms transcribed in deltamix/theory/sonine.py (r = p/w, ε = e/√w).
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


# --- the second Sonine approximation (a2 and a3; docs/sonine.md §8) -----------------------------------


def S3(x):
    """L_3^{(d/2−1)}(x): orthogonal to 1, x and x² under x ~ Gamma(d/2)."""
    return -x**3 / 6 + (d + 4) * x**2 / 4 - (d + 2) * (d + 4) * x / 8 + d * (d + 2) * (d + 4) / 48


SONINE_POLYNOMIALS = {2: S2, 3: S3}
ORDERS = (2, 4, 6)


def sonine_part(maxwell, n: int, variable):
    """The L_n-weighted average from the Maxwellian one. With φ_M(c; p) = (πp)^{−d/2} exp(−c²/p),
    Taylor's series φ_M(c; p(1+t)) = φ_M (1+t)^{−d/2} exp(x t/(1+t)), x = c²/p, is the generating
    function of the Laguerre polynomials at −t: (p^n/n!) ∂^n_p φ_M = (−1)^n L_n^{(d/2−1)}(x) φ_M.
    The integrand does not depend on p (b and e fixed), so ⟨F L_n⟩ = (−1)^n (p^n/n!) ∂^n_p ⟨F⟩."""
    return (-1) ** n * variable**n / sp.factorial(n) * sp.diff(maxwell, variable, n)


def to_compact(expression, order: int):
    """Φ(p, q, e) is homogeneous: Φ(λp, λq, √λ e) = λ^{(order+1)/2} Φ (velocities scale as √λ), so
    Φ = C w^{(order+1)/2} P(r, b, ε) with P = Φ(r, 1 − r, ε)/C. Returns P with every coefficient of
    ε^k b^l reduced to a polynomial in r and d (asserted), and asserts Φ = C w^{(order+1)/2} P."""
    compact = sp.expand(expression.subs({p: r, q: 1 - r, e: eps}, simultaneous=True) / C)
    result = 0
    for (k, l), coefficient in sp.Poly(compact, eps, b).terms():
        reduced = sp.factor(sp.cancel(sp.together(coefficient)))
        assert sp.denom(reduced).free_symbols == set(), (order, k, l, reduced)
        result += sp.expand(reduced) * eps**k * b**l
    assert_zero(expression - from_compact(result, order), f"homogeneity of the c^{order} part", trials=4)
    return result


def from_compact(polynomial, order: int):
    """C w^{(order+1)/2} P(p/w, b, e/√w): the compact form back in p, q, e."""
    return C * w ** sp.Rational(order + 1, 2) * polynomial.subs({r: p / w, eps: e / sp.sqrt(w)}, simultaneous=True)


def compact_derivative(polynomial, order: int, n: int, variable):
    """The compact form of sonine_part(Φ, n, variable) for Φ = from_compact(polynomial, order):
    differentiate the (small) compact expression, then set w = 1 (r = p, ε = e) — exact by the
    homogeneity of p^n ∂^n_p."""
    derivative = sonine_part(from_compact(polynomial, order), n, variable)
    at_unit_w = derivative.subs({p: r, q: 1 - r, e: eps}, simultaneous=True) / C
    result = 0
    for (k, l), coefficient in sp.Poly(sp.expand(sp.simplify(at_unit_w)), eps, b).terms():
        reduced = sp.factor(sp.cancel(sp.together(coefficient)))
        assert sp.denom(reduced).free_symbols == set(), (order, n, k, l, reduced)
        result += sp.expand(reduced) * eps**k * b**l
    return result


def direct_check(integrand, polynomial, order: int, n: int, side: str, trials: int = 3):
    """The L_n-weighted average computed directly (weight L_n(c1²/p) or L_n(c2²/q) under the
    Gaussian averages of step 1) equals the derivative form, at random rational points: p, q, b,
    e and d are substituted before the average (exact rational arithmetic, much faster than the
    symbolic average of a degree-12 polynomial)."""
    rng = random.Random(f"direct {order} {n} {side}")
    for _ in range(trials):
        point = {p: sp.Rational(rng.randint(1, 40), rng.randint(1, 40)), q: sp.Rational(rng.randint(1, 40), rng.randint(1, 40)),
                 b: sp.Rational(rng.randint(1, 40), 20), e: sp.Rational(rng.randint(0, 60), 20),
                 d: rng.choice([2, 3, sp.Rational(7, 2)])}
        weight = SONINE_POLYNOMIALS[n](C1SQ / p if side == "i" else C2SQ / q)
        numeric = sp.expand((integrand * weight).subs(point))
        direct = gaussian_average(numeric).subs(point).subs(C, 1)
        expected = from_compact(polynomial, order).subs(point).subs(C, 1)
        assert abs(sp.N(direct - expected, 50)) < sp.Float("1e-40") * max(1, abs(sp.N(expected, 50))), \
            (order, n, side, point)
    print(f"  Φ^({side},{n})[c^{order}]: direct L{n}-weighted average = derivative form", flush=True)


#: Name of each compact polynomial of the second Sonine approximation: for h = c^order, the
#: Maxwellian part M{order}, and the parts multiplying a{n}_i (own, "i") and a{n}_j (partner, "j").
def second_order_names():
    names = []
    for order in ORDERS:
        names.append((f"M{order}", order, 0, None))
        for n in (2, 3):
            names += [(f"A{n}i{order}", order, n, "i"), (f"A{n}j{order}", order, n, "j")]
    return names


def derive_second_order(direct_checks: bool = True):
    """Every pair polynomial of the second Sonine approximation, in compact form, with checks:
    the first-Sonine ones equal the transcribed COMPACT forms exactly; the a3 parts of h = c², c⁴
    and the a2 part of h = c⁶ equal the averages computed directly with the L_n weights; all are
    homogeneous as assumed by to_compact."""
    compact = {}
    for order in ORDERS:
        integrand = collision_integrand(order)
        maxwell = sp.expand(gaussian_average(integrand))
        compact[f"M{order}"] = to_compact(maxwell, order)
        for n in (2, 3):
            for side, variable in (("i", p), ("j", q)):
                compact[f"A{n}{side}{order}"] = compact_derivative(compact[f"M{order}"], order, n, variable)
                if direct_checks and not (n == 2 and order < 6):  # (first-Sonine parts: derive())
                    direct_check(integrand, compact[f"A{n}{side}{order}"], order, n, side)
        print(f"h = c^{order}: Maxwellian part, a2 and a3 parts derived", flush=True)
    # The first-Sonine forms are the same polynomials (so with a3 = 0 the new theory is the old one).
    for new, old in (("M2", "M2"), ("A2i2", "S2i"), ("A2j2", "S2j"), ("M4", "M4"), ("A2i4", "S4i"), ("A2j4", "S4j")):
        assert sp.expand(compact[new] - COMPACT[old]) == 0, (new, old)
    print("a3 = 0: the c² and c⁴ polynomials are exactly the first-Sonine ones (M2, S2i, S2j, M4, S4i, S4j)")
    return compact


def check_second_order_limits(compact):
    """One component, Δ = 0 (p = q: r = 1/2, b = (1+α)/2, ε = 0): the cooling rate's a3 factor and
    the linear homogeneous cooling state (a2, a3). Returns the HCS (a2, a3) as functions of α, d."""
    alpha, a2, a3 = sp.symbols("alpha a2 a3")
    one = {r: sp.Rational(1, 2), b: (1 + alpha) / 2, eps: 0}
    total = {}
    for order in ORDERS:
        total[order] = [sp.factor(compact[f"M{order}"].subs(one))] + [
            sp.factor((compact[f"A{n}i{order}"] + compact[f"A{n}j{order}"]).subs(one)) for n in (2, 3)]
    m2, s2, s3 = total[2]
    assert sp.simplify(s2 / m2 - sp.Rational(3, 16)) == 0 and sp.simplify(s3 / m2 - sp.Rational(1, 64)) == 0
    print("one component, Δ = 0: ζ* ∝ (1 − α²)(1 + 3a2/16 + a3/64)")
    # HCS: ∫c^{2n}J = −nζ⟨c^{2n}⟩, ⟨c⁴⟩ ∝ 1 + a2, ⟨c⁶⟩ ∝ 1 + 3a2 − a3; in the compact units (w = 2
    # is common to all) ∫c^{2n}J ∝ 2^n·poly, ζ ∝ −(2/d)·poly2. Linear in (a2, a3).
    mu = {order: total[order][0] + a2 * total[order][1] + a3 * total[order][2] for order in ORDERS}
    four = sp.expand(2 * mu[4] - (d + 2) * (mu[2] + a2 * total[2][0]))
    six = sp.expand(4 * mu[6] - sp.Rational(3, 2) * (d + 2) * (d + 4) * (mu[2] + (3 * a2 - a3) * total[2][0]))
    solution = sp.solve([four, six], [a2, a3], dict=True)[0]
    return sp.factor(solution[a2]), sp.factor(solution[a3]), total


def python_source(compact) -> str:
    """The generated module python/deltamix/theory/_sonine_pairs.py: every polynomial as Horner forms in
    ε and b with coefficients polynomial in r and d (numpy elementwise)."""
    lines = [
        '"""Pair polynomials of the second Sonine approximation — GENERATED by docs/sonine_derivation.py',
        "(`python docs/sonine_derivation.py --write-module`); do not edit by hand.",
        "",
        "For a pair (i, j): r = p_i/(p_i+p_j), b = μ_ji(1+α_ij), ε = 2μ_ji Δ*_ij/sqrt(p_i+p_j). For h = c^n",
        "(n = 2, 4, 6) the pair collision moment Φ_ij[h] is C_d w^{(n+1)/2} [Mn + Σ_k (a_k,i Aki n + a_k,j Akj n)]",
        "(k = 2, 3: the Sonine coefficients a2 and a3 of species i and of its partner j); docs/sonine.md §8.",
        '"""',
        "",
        "import math",
        "",
        "_ROOT_PI = math.sqrt(math.pi)",
        "",
        "#: The order of the polynomials returned by :func:`pair_polynomials`.",
        f"NAMES = {tuple(name for name, *_ in second_order_names())!r}",
        "",
        "",
        "def pair_polynomials(d, r, b, eps):",
        '    """The 15 pair polynomials of NAMES, elementwise over arrays r, b, eps; d = 2 or 3 (any d > 1)."""',
    ]
    degree = max(sp.Poly(sp.expand(compact[name]), eps, b).total_degree() for name, *_ in second_order_names())
    lines.append(f"    e = [1.0, eps] + [None] * {degree - 1}")
    lines.append(f"    g = [1.0, b] + [None] * {degree - 1}")
    lines.append(f"    for k in range(2, {degree + 1}):")
    lines.append("        e[k], g[k] = e[k - 1] * eps, g[k - 1] * b")
    for name, *_ in second_order_names():
        expression = sp.expand(compact[name])
        by_power = sp.Poly(expression, eps, b)
        terms = []
        for (k, l), coefficient in sorted(by_power.terms()):
            coefficient = sp.expand(coefficient)
            root_pi = coefficient.coeff(sp.sqrt(sp.pi))
            if root_pi != 0:
                assert sp.expand(coefficient - root_pi * sp.sqrt(sp.pi)) == 0
                coefficient, prefix = root_pi, "_ROOT_PI * "
            else:
                prefix = ""
            polynomial = sp.horner(sp.expand(coefficient), wrt=r)
            factors = "".join(f" * {v}[{n}]" for v, n in (("e", k), ("g", l)) if n > 0)
            terms.append(f"{prefix}({sp.pycode(polynomial)}){factors}")
        body = "\n        + ".join(terms)
        lines.append(f"    {name.lower()} = (\n        {body}\n    )")
    lines.append("    return (" + ", ".join(name.lower() for name, *_ in second_order_names()) + ")")
    return "\n".join(lines) + "\n"


def main(argv=None):
    import argparse
    from pathlib import Path

    parser = argparse.ArgumentParser(description="derive and check the Sonine collision moments")
    parser.add_argument("--write-module", action="store_true",
                        help="(re)write python/deltamix/theory/_sonine_pairs.py from the derived polynomials")
    parser.add_argument("--skip-direct", action="store_true", help="skip the slow direct L_n-weighted checks")
    args = parser.parse_args(argv)
    derive()
    check_limits()
    compact = derive_second_order(direct_checks=not args.skip_direct)
    hcs_a2, hcs_a3, _ = check_second_order_limits(compact)
    print(f"one component, Δ = 0, linear HCS: a2 = {hcs_a2}\n  a3 = {hcs_a3}")
    source = python_source(compact)
    package = Path(__file__).resolve().parent.parent / "python" / "deltamix"
    # The generated module lives beside the Sonine theory, in deltamix/theory/ (before the layout of
    # issue 17, in deltamix/ itself).
    target = (package / "theory" if (package / "theory").is_dir() else package) / "_sonine_pairs.py"
    if args.write_module:
        target.write_text(source)
        print(f"wrote {target}")
    elif not target.exists() or target.read_text() != source:
        raise SystemExit(f"{target} is not what this derivation generates: run with --write-module")
    else:
        print(f"{target} is up to date")
    print("\nCompact pair polynomials (deltamix/theory/sonine.py, docs/sonine.md):")
    for name, expression in COMPACT.items():
        print(f"  {name} = {sp.collect(sp.expand(expression), [eps, b])}")


if __name__ == "__main__":
    main()
