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
    """Hard spheres at φ = 0.2, N = 500 (1.5·10⁷ collisions, seed 1): the engine's D (the MSD
    slope) lies above the Enskog D_E = D⁰/χ by more than 4 standard errors (the
    correlated-collision enhancement) and equals Speedy's published fit D/D⁰ (Mol. Phys. 62, 509
    (1987)) within 4. N = 500 because the published value is one of a finite system: the MD D grows
    with N here by 3.4 % from N = 250 to 1000 (docs/validation.md), and the fit lies between the
    two, as it should if it summarises the N ≈ 500 runs of its time (that N is recalled, not
    looked up; so are the fit's coefficients)."""
    record = validation.run_one(validation.ElasticRun(3, 0.2, 500, 15_000_000), tmp_path)
    theory = validation.theory_of(3, 0.2)
    ratio, ratio_err = record["D"] / theory["D1"], record["D_err"] / theory["D1"]
    published = validation.speedy_ratio(0.2) / theory["D_star1"]
    assert ratio - 1.0 > 4 * ratio_err
    assert abs(ratio - published) < 4 * ratio_err
