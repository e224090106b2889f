"""Issue 4 on the real wagon: shooting over the speed range, Floquet vs linear modes, engines agree,
the transient is not called quasi-periodic, and the empty wagon with large irregularity is chaotic.

Independent answers: the paper preset's quarter model with paper kinematics is
linear with closed contacts, so its Floquet multipliers are ``exp(lambda T)`` of
the linear modes' eigenvalues (``linear_modes()``, a separate computation);
the two engines integrate the same equations independently.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from comparison.dynamics import orbits
from comparison.dynamics.bifurcation import DEFAULT_SETTLE_TOL, brute_force
from comparison.dynamics.lyapunov import mle_benettin
from comparison.dynamics.regimes import DEFAULT_ABS_SIZE_FLOOR, brute_force_ranges, classify_brute_force
from comparison.pipeline.registry import build_model
from wagon.model import kmh_to_m_s
from wagon.parameters import load_preset

PAPER = load_preset("paper")
LARGE = load_preset("empty-wagon-large-irregularity")


@pytest.mark.integration
def test_paper_quarter_orbits_converge_40_to_300_kmh_with_multipliers_of_the_linear_modes():
    model = build_model("reference", PAPER, "quarter")
    lam = model.linear_modes().eigenvalues
    speeds = np.arange(40.0, 300.0 + 1e-9, 20.0)
    branch = orbits.continue_orbits(model, [kmh_to_m_s(v) for v in speeds], locate=False)
    assert all(o.converged for o in branch.orbits), branch.message
    assert branch.bifurcations == ()
    for o in branch.orbits:
        expected = np.sort(np.exp(lam.real * o.period_s))[::-1]
        got = np.sort(np.abs(o.multipliers))[::-1][::2]  # one of each conjugate pair
        # RK4 at h <= 1e-4 s: the stiff, heavily damped wheelset modes (|mu| ~ 1e-3) carry a relative error
        # ~1e-3 of exp(lambda T) (measured at most 1.2e-3 over 40-300 km/h); the car-body modes ~1e-9
        assert got == pytest.approx(expected, rel=2e-3, abs=1e-8)  # abs: |mu| ~ 1e-9 at 40 km/h
        assert got[0] == pytest.approx(expected[0], abs=1e-8)
        # the slowest decay -zeta omega of the 0.219 Hz car-body mode (docs/model.md §4.3, paper preset): -0.003515 1/s
        assert o.mle_per_s == pytest.approx(float(np.max(lam.real)), rel=1e-4)


@pytest.mark.integration
def test_short_transient_on_paper_is_an_unsettled_transient_not_a_torus():
    model = build_model("reference", PAPER, "quarter")
    v = kmh_to_m_s(100.0)
    short = brute_force(model, v, None, transient_periods=100, n_samples=30, samples_per_period=32, mode="fixed")
    lyap = mle_benettin(model, v, transient_periods=100, n_periods=300, n_blocks=6)
    regime = classify_brute_force(short, lyap)
    # the points spread (the 0.22/0.56 Hz car-body modes decay over ~1000 s) ...
    assert regime.n_clusters > 1
    # ... but the exponent is negative: Benettin's finite-time estimate lies below the orbit's -0.0035 1/s
    assert lyap.mle_per_s < -1e-3
    assert regime.regime == "unresolved" and "unsettled transient" in regime.message


@pytest.mark.integration
def test_large_irregularity_is_chaotic_at_170_kmh_and_periodic_at_100_kmh():
    model = build_model("reference", LARGE, "quarter")
    inside = mle_benettin(model, kmh_to_m_s(170.0), transient_periods=200, n_periods=500, n_blocks=5)
    outside = mle_benettin(model, kmh_to_m_s(100.0), transient_periods=200, n_periods=500, n_blocks=5)
    # measured (300 + 1000 periods): +5.82 +- 0.16 1/s at 170 km/h, -0.210 +- 0.004 at 100 km/h
    assert inside.mle_per_s > 3.0 * inside.uncertainty_per_s + 1.0
    assert outside.mle_per_s < 0.0
    # no period-1 orbit with contact loss inside the chaotic range is found by shooting from a transient,
    # while at 100 km/h it is (|mu_max| = 0.921, contact closed)
    o = orbits.shoot_orbit(model, kmh_to_m_s(100.0), orbits.seed_from_static(model, kmh_to_m_s(100.0), 20)[0])
    assert o.converged and o.stable
    assert o.mle_per_s == pytest.approx(outside.mle_per_s, abs=5.0 * outside.uncertainty_per_s)


@pytest.mark.slow
def test_exudyn_floquet_and_benettin_agree_with_the_reference():
    v = kmh_to_m_s(100.0)
    ref = build_model("reference", PAPER, "quarter", kinematics="exact")
    exu = build_model("exudyn", PAPER, "quarter")
    seed = orbits.seed_from_static(ref, v, 20)[0]
    a = orbits.shoot_orbit(ref, v, seed, monodromy="fd-central")
    b = orbits.shoot_orbit(exu, v, seed, monodromy="fd-central")
    t = orbits.shoot_orbit(ref, v, seed, monodromy="tangent")
    assert a.converged and b.converged and t.converged
    # engine error (same FD step): measured 1e-8 in |mu_max|; method error (FD vs tangent): 2e-9
    assert abs(abs(b.multipliers[0]) - abs(a.multipliers[0])) < 1e-7
    assert abs(abs(a.multipliers[0]) - abs(t.multipliers[0])) < 1e-7
    assert b.mle_per_s == pytest.approx(t.mle_per_s, rel=1e-4)
    chaotic = mle_benettin(build_model("exudyn", LARGE, "quarter"), kmh_to_m_s(170.0), transient_periods=200,
                           n_periods=500, n_blocks=5)
    assert chaotic.mle_per_s > 3.0 * chaotic.uncertainty_per_s + 1.0
    assert math.isfinite(chaotic.mle_per_s)


@pytest.mark.integration
def test_settled_diagram_does_not_take_a_decaying_transient_for_period_p():
    """Paper quarter model at 85 km/h: the car-body pitch transient rotates by 0.219 Hz x T = 0.100
    per forcing period, so its Poincare points nearly repeat every 10 periods while still decaying
    (time constant 285 s). The settled brute force must go on to the period-1 orbit (measured before
    the distinct-points rule: "settled" with p = 10 after ~1300 periods). Since every coordinate must
    repeat to 1e-4 of its own range, the car-body pitch (half-range 5.7 urad on the orbit) settles after
    ~8500 periods (measured); the cap leaves room above that."""
    m = build_model("reference", load_preset("paper"), "quarter")
    res = brute_force(m, 85 / 3.6, mode="settled", transient_periods=200, n_samples=12, samples_per_period=16,
                      settle_chunk_periods=50, max_transient_periods=12000)
    assert res.settled and res.settled_period == 1, (res.settled, res.settled_period, res.transient_periods)
    # ... and the classifier, in the same normalised measure, reads the settled column as period-1
    assert classify_brute_force(res).period == 1


@pytest.mark.integration
def test_settled_means_every_coordinate_settled_and_classifies():
    """Paper quarter model at 200 km/h (issue 13): with a full-state Euclidean size (dominated by the
    wheelset velocities) the column was 'settled' after 3300 periods while the car-body Poincare points
    still spread over 0.8 (bounce) and 2.0 (pitch) of their own half-ranges, and the classifier called
    it 'unresolved'. In the one per-coordinate measure the settled column repeats to 1e-4 of every
    coordinate's range and is period-1."""
    m = build_model("reference", load_preset("paper"), "quarter")
    res = brute_force(m, 200 / 3.6, mode="settled", transient_periods=200, n_samples=12, samples_per_period=16,
                      settle_chunk_periods=100, max_transient_periods=30000)
    assert res.settled and res.settled_period == 1, (res.settled, res.transient_periods, res.residual)
    q = res.samples[:, : m.n_dof]
    spread = 0.5 * (q.max(axis=0) - q.min(axis=0))
    # settle_tol bounds each coordinate's distance between consecutive points (relative to its range),
    # so by the triangle inequality its half-spread over n points is at most (n - 1) / 2 times that
    bound = 0.5 * (q.shape[0] - 1) * DEFAULT_SETTLE_TOL * np.maximum(brute_force_ranges(res), DEFAULT_ABS_SIZE_FLOOR)
    assert np.all(spread <= bound), spread / bound
    regime = classify_brute_force(res)
    assert (regime.regime, regime.period) == ("periodic", 1)
