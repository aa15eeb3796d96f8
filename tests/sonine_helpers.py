"""The robustness sweep of the Sonine steady states, shared by test_sonine.py (first order) and
test_sonine2.py (second order)."""

import warnings

import numpy as np
import pytest

from deltamix import theory
from deltamix.theory import sonine

from test_theory import random_system

#: What an unsolved mixture's error may say, per order: the Sonine branch was lost; at second
#: order the sweep also accepts the reason a mixture has no steady state at all (it cools or
#: heats forever, theory.why_no_steady_state).
NO_STEADY_STATE_MESSAGES = {
    1: ("first Sonine approximation has no steady state",),
    2: ("second Sonine approximation has no steady state", "forever"),
}


def steady_state_residual(system, state, order):
    """The largest |rate| of the order's moment equations at ``state``: ζ*_i and ξ*_i, and at
    second order also η*_i (all zero at a steady state)."""
    if order == 1:
        rates = sonine.moment_rates(system, state.gamma, state.T_star, state.kurtosis)
    else:
        rates = sonine.second_order_rates(system, state.gamma, state.T_star, state.kurtosis, state.a3)
    return max(float(np.max(np.abs(rate))) for rate in rates)


def random_systems(seed, count):
    """``count`` random mixtures of the robustness sweep (test_theory.random_system), seeded."""
    rng = np.random.default_rng(seed)
    return [random_system(rng) for _ in range(count)]


def check_sweep(systems, order):
    """Solves the order's steady states of ``systems`` and checks each: a solved one satisfies its
    moment equations (residual < 1e-10), ``Σ x_i γ_i = 1`` and ``γ_i, T* > 0``; a lost one says
    why. Returns how many were lost."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sonine.SonineValidityWarning)
        results = sonine.steady_states(systems, strict=False, order=order)
    failures = 0
    for system, state in zip(systems, results):
        if isinstance(state, theory.NoSteadyStateError):
            message = str(state)
            assert any(reason in message for reason in NO_STEADY_STATE_MESSAGES[order]), message
            failures += 1
            continue
        assert steady_state_residual(system, state, order) < 1e-10, system
        assert np.sum(system.fractions * state.gamma) == pytest.approx(1.0, abs=1e-13)
        assert np.all(state.gamma > 0) and state.T_star > 0
    return failures
