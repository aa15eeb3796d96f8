"""Symbolic derivation of the first-Sonine collision moments of the Δ-model (docs/sonine.md).

Needs sympy (``pip install sympy``); the package itself does not. Run::

    python docs/sonine_derivation.py            # derive, check, print the closed forms
    python docs/sonine_derivation.py --python   # print them as numpy code (sonine.py's kernels)

Notation (one species pair i–j, dimensionless units of the paper's Sec. III):
  a = θ_i, b = θ_j              Gaussian widths, φ_M,i ∝ exp(−a c²)
  mu = μ_ji = m_j/(m_i+m_j)      beta = 1 + α_ij      delta = 2Δ*_ij
  F_h(c1, c2) = ∫dσ̂ Θ(σ̂·g)(σ̂·g)[h(c1') − h(c1)],  c1' = c1 − mu ω σ̂,  ω = beta(σ̂·g) + delta
  Φ^M[h](a, b) = ⟨F_h⟩ over independent Maxwellians of widths a, b (probability densities)
  Φ^(i)[h] = ⟨F_h S2(a c1²)⟩, Φ^(j)[h] = ⟨F_h S2(b c2²)⟩ .
Every average carries the factor C_d = π^((d−1)/2)/Γ(d/2), kept as the symbol ``C``.

Route: the σ̂ integrals reduce F_h to a polynomial in g = |g|, ĝ·c1, c1² and c2² (B_k, eq. a5);
with x = c1 − c2, y = a c1 + b c2 (eq. a10) the Maxwellian weight factorises into independent
Gaussians in x (variance (a+b)/(2ab) per component) and y (variance (a+b)/2 per component); the
y-average is done in the frame of x (y_∥, |y_⊥|²), then the radial x-average. The Sonine terms
are computed twice: directly (weights S2) and through the identity
φ_M S2(θc²) = (θ²/2 ∂²_θ + θ ∂_θ) φ_M, which must agree.
"""

from __future__ import annotations

import sys

import sympy as sp

a, b, mu, beta, delta, C = sp.symbols("a b mu beta delta C", positive=True)
d = sp.Symbol("d", positive=True)
G, Ypar, Yperp2 = sp.symbols("G Y_par Y_perp2")  # |x|, y·x̂, |y − (y·x̂)x̂|²
Bsym = {k: sp.Symbol(f"B{k}") for k in range(0, 12)}

#: ∫dσ̂ Θ(σ̂·ĝ) (σ̂·ĝ)^k = π^((d−1)/2) Γ((k+1)/2)/Γ((k+d)/2)   (eq. a5)


def angular(u_power: int, c1_power: int):
    """∫dσ̂ Θ(σ̂·ĝ)(σ̂·ĝ)^k (σ̂·c1)^m for m = 0, 1, 2, in terms of the symbols B_k, ĝ·c1 and c1².

    m = 1: B_{k+1} ĝ·c1 (only the ĝ component survives);
    m = 2: ∫ u^k σ̂_a σ̂_b = B_k/(k+d) [δ_ab + k ĝ_a ĝ_b]  (trace B_k, ĝĝ-projection B_{k+2}).
    """
    k = u_power
    if c1_power == 0:
        return Bsym[k]
    if c1_power == 1:
        return Bsym[k + 1] * GC1
    if c1_power == 2:
        return Bsym[k] / (k + d) * (C1SQ + k * GC1**2)
    raise ValueError(c1_power)


# c1 and c2 in the (x, y) frame: c1 = (y + b x)/(a+b), c2 = (y − a x)/(a+b).
S = a + b
GC1 = (Ypar + b * G) / S  # ĝ·c1
C1SQ = (Ypar**2 + Yperp2 + 2 * b * G * Ypar + b**2 * G**2) / S**2  # c1²
C2SQ = (Ypar**2 + Yperp2 - 2 * a * G * Ypar + a**2 * G**2) / S**2  # c2²
VAR_X = S / (2 * a * b)  # per-component variance of x = g
VAR_Y = S / 2  # per-component variance of y


def sonine_s2(x):
    """S2(x) = x²/2 − (d+2)x/2 + d(d+2)/8."""
    return x**2 / 2 - (d + 2) * x / 2 + d * (d + 2) / 8


def collision_integrand(h_order: int):
    """∫dσ̂ Θ(s) s [h(c1') − h(c1)] for h = c^2 or c^4, as a polynomial in G, ĝ·c1, c1², B_k.

    With s = G u and D ≡ c1'² − c1² = −2 mu ω (σ̂·c1) + mu² ω²:
      h = c²:  Δh = D;    h = c⁴:  Δh = 2 c1² D + D².
    Expanded in powers of u and (σ̂·c1), each monomial G^p u^k (σ̂·c1)^m → G^p angular(k, m).
    """
    u, sc1 = sp.symbols("u sc1")
    omega = beta * G * u + delta
    D = -2 * mu * omega * sc1 + mu**2 * omega**2
    c1sq = sp.Symbol("c1sq")
    dh = D if h_order == 2 else 2 * c1sq * D + D**2
    integrand = sp.expand(G * u * dh)
    result = 0
    for (pu, pm), coefficient in sp.Poly(integrand, u, sc1).terms():
        result += coefficient * angular(pu, pm)
    return sp.expand(result.subs(c1sq, C1SQ))


def rising(z, n: int):
    out = sp.Integer(1)
    for r in range(n):
        out *= z + r
    return out


def gaussian_average(expression):
    """Average a polynomial in G, Y_par, Y_perp2 (each monomial carrying exactly one B_k) over the
    Maxwellian pair. Returns C·(...) with C = π^((d−1)/2)/Γ(d/2).

    ⟨Y_par^{2n}⟩ = VAR_Y^n (2n−1)!!,  ⟨Y_perp2^l⟩ = VAR_Y^l Π_{r<l}(d−1+2r),
    B_k ⟨G^n⟩ = π^((d−1)/2)Γ((k+1)/2)/Γ((k+d)/2) · (2 VAR_X)^{n/2} Γ((d+n)/2)/Γ(d/2)
             = C Γ((k+1)/2) (2VAR_X)^{n/2} Γ((d+n)/2)/Γ((d+k)/2),  n − k even.
    """
    expression = sp.expand(expression)
    total = 0
    symbols = [G, Ypar, Yperp2] + [Bsym[k] for k in Bsym]
    for monomial, coefficient in sp.Poly(expression, *symbols).terms():
        n, m, l = monomial[:3]
        bpowers = monomial[3:]
        assert sum(bpowers) == 1, "every term must carry one angular factor"
        k = bpowers.index(1)
        if m % 2:
            continue
        y_average = VAR_Y ** (m // 2) * sp.factorial2(m - 1) * VAR_Y**l * sp.prod(
            [d - 1 + 2 * r for r in range(l)]
        )
        assert (n - k) % 2 == 0, (n, k)
        half = (n - k) // 2
        ratio = rising((d + k) / 2, half) if half >= 0 else 1 / rising((d + n) / 2, -half)
        x_average = C * sp.gamma(sp.Rational(k + 1, 2)) * (2 * VAR_X) ** sp.Rational(n, 2) * ratio
        total += coefficient * y_average * x_average
    return total


def theta_operator(expression, theta):
    """(θ²/2 ∂²_θ + θ ∂_θ): turns a Maxwellian average into its S2(θc²)-weighted average."""
    return theta**2 / 2 * sp.diff(expression, theta, 2) + theta * sp.diff(expression, theta)


def derive():
    results = {}
    for order in (2, 4):
        integrand = collision_integrand(order)
        maxwell = sp.simplify(gaussian_average(integrand))
        direct_i = gaussian_average(integrand * sonine_s2(a * C1SQ))
        direct_j = gaussian_average(integrand * sonine_s2(b * C2SQ))
        via_i = theta_operator(maxwell, a)
        via_j = theta_operator(maxwell, b)
        for label, direct, via in (("i", direct_i, via_i), ("j", direct_j, via_j)):
            difference = sp.simplify(sp.expand(direct - via))
            assert difference == 0, f"Φ^({label})[c^{order}]: direct and θ-derivative routes differ: {difference}"
        results[order] = (maxwell, sp.simplify(via_i), sp.simplify(via_j))
    return results


def check_against_eq_3_3(maxwell_2):
    """ζ_ij(a2=0) = −(2a/d) K Φ^M[c²] must equal the paper's a3 + a14 (K = x_j χ_ij (σ_ij/σ̄)^{d−1})."""
    theta_ij = a / b
    delta_star = delta / 2
    C_true = sp.pi ** ((d - 1) / 2) / sp.gamma(d / 2)
    a3 = 4 * sp.pi ** ((d - 1) / 2) / (d * sp.gamma(d / 2)) * mu * beta * a ** sp.Rational(-1, 2) * sp.sqrt(
        1 + theta_ij
    ) * (1 - mu * beta * (1 + theta_ij) / 2)
    a14 = -4 * sp.pi ** (d / 2) / (d * sp.gamma(d / 2)) * mu * delta_star * (
        2 * mu * delta_star / sp.sqrt(sp.pi) * sp.sqrt(a) * sp.sqrt(1 + theta_ij) - 1 + mu * beta * (1 + theta_ij)
    )
    mine = -(2 * a / d) * maxwell_2.subs(C, C_true)
    difference = sp.simplify(sp.expand(mine - a3 - a14))
    assert difference == 0, difference
    return True


def main():
    results = derive()
    check_against_eq_3_3(results[2][0])
    names = {2: "second", 4: "fourth"}
    for order, (maxwell, sonine_i, sonine_j) in results.items():
        print(f"# ---- h = c^{order} ({names[order]} moment) ----")
        for label, expression in (("Phi_M", maxwell), ("Phi_i", sonine_i), ("Phi_j", sonine_j)):
            collected = sp.collect(sp.expand(expression / C), [delta, mu, beta], evaluate=True)
            if "--python" in sys.argv:
                print(f"{label}_{order} = C * ({sp.pycode(collected)})")
            else:
                print(f"{label}[c^{order}] / C =")
                sp.pprint(sp.collect(sp.expand(expression / C), delta, evaluate=False), use_unicode=True)
    print("# checks passed: direct Sonine averages == θ-derivative identity; a2=0 second moment == eq. 3.3")


if __name__ == "__main__":
    main()
