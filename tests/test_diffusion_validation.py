"""Elastic MD against Enskog and the published hard-sphere D (deltamix.paper.diffusion_validation,
docs/validation.md "Diffusion")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deltamix.paper import diffusion_validation as validation


def test_speedy_ratio_is_one_at_zero_density_and_vanishes_at_its_singular_density():
    """The published fit's own limits: D/D⁰ → 1 in the dilute limit, 0 at ρσ³ = 1.09."""
    assert validation.speedy_ratio(0.0) == 1.0
    assert validation.speedy_ratio(1.09 * math.pi / 6.0) == pytest.approx(0.0, abs=1e-15)


def test_yeh_hummer_correction_is_the_formula():
    """ξkT/(6πηL) with ξ = 2.837297 (Yeh & Hummer 2004), T = 1."""
    assert validation.yeh_hummer_correction(10.0, 0.5) == pytest.approx(2.837297 / (6 * math.pi * 0.5 * 10.0), rel=1e-15)


def test_enskog_order_one_is_the_dilute_value_over_chi():
    """The Enskog D* at order 1 is 1/χ (Chapman–Cowling): the D_E of the published ratios."""
    for dim in (2, 3):
        system = validation.elastic_system(dim, 0.2)
        assert validation.theory_of(dim, 0.2)["D_star1"] == pytest.approx(1.0 / system.chi[0, 0], rel=1e-12)


def test_tail_slope_is_only_for_disks():
    with pytest.raises(ValueError, match="dim"):
        validation.tail_slope(3, 0.1)
    assert validation.tail_slope(2, 0.1) > 0


def test_box_diffusion_reads_the_running_integral_at_the_first_lag_past_the_read_out():
    """The read-out picks the first lag at or past t_read, with the groups' standard error."""
    record = {"lag_time": [0.0, 1.0, 2.0, 4.0], "green_kubo": [0.0, 0.5, 0.8, 0.9],
              "green_kubo_blocks": [[0.0] * 4, [0.5] * 4, [0.7, 0.9, 0.7, 0.9], [0.9] * 4]}
    value, error, t = validation.box_diffusion(record, 1.5)
    assert (value, t) == (0.8, 2.0)
    assert error == pytest.approx(np.std([0.7, 0.9, 0.7, 0.9], ddof=1) / 2.0)
    assert all(math.isnan(x) for x in validation.box_diffusion(record, 5.0))


@pytest.mark.validation
def test_elastic_spheres_at_phi_02_agree_with_the_published_md_diffusion(tmp_path):
    """Hard spheres at φ = 0.2 (N = 250 and 1000, 5·10⁶ collisions each, seed 1): D(L) extrapolated
    to the infinite system by the straight line in 1/L through both sizes lies above the Enskog
    D_E by more than 4 standard errors (the correlated-collision enhancement) and within 4
    standard errors plus 2 % of Speedy's published fit (Mol. Phys. 62, 509 (1987)); the 2 % allow
    for the fit's own precision, which is not at hand (its coefficients are recalled,
    docs/validation.md), and were fixed before this run was made. (The Yeh–Hummer correction with
    the Enskog η overshoots at these densities, docs/validation.md: the extrapolation over sizes
    is the measured one.)"""
    records = [validation.run_one(validation.ElasticRun(3, 0.2, n, 5_000_000), tmp_path) for n in (250, 1000)]
    theory = validation.theory_of(3, 0.2)
    common = max(validation.readout_time(r) for r in records)
    (d_small, e_small, _), (d_large, e_large, _) = (validation.box_diffusion(r, common) for r in records)
    x_small, x_large = (1.0 / r["box_length"] for r in records)
    # The line through both points at 1/L = 0, and its error from the two runs' independent errors.
    w = x_small / (x_small - x_large)
    infinite = d_large * w - d_small * (w - 1.0)
    error = math.hypot(e_large * w, e_small * (w - 1.0))
    ratio, ratio_err = infinite / theory["D1"], error / theory["D1"]
    published = validation.speedy_ratio(0.2) / theory["D_star1"]
    assert ratio - 1.0 > 4 * ratio_err
    assert abs(ratio - published) < 4 * ratio_err + 0.02 * published
