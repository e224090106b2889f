"""Damped-Newton shooting: the line search, the relaxation fallback, the stopping test, failure messages.

Known answers: toy period maps whose fixed point and Newton behaviour are
textbook (Newton on ``arctan`` diverges from ``|x| > 1.39``), and the real wagon
case that undamped Newton failed on (empty-wagon half model continued from
60 to 75 km/h), checked against the orbit shot from a long transient.
"""

from __future__ import annotations

import numpy as np
import pytest
from toy_models import MAP_DAMPING, PeriodMapModel

from comparison.dynamics.orbits import ROUNDING_FLOOR, continue_orbits, newton_threshold, seed_from_static, shoot_orbit
from comparison.pipeline.registry import build_model
from wagon.model import Status, kmh_to_m_s
from wagon.parameters import load_preset

#: Fixed point of the arctan toy map; the speed plays no role in it.
ATAN_ROOT = 0.3


def atan_map(y: np.ndarray, r: float) -> np.ndarray:
    """``x -> x - arctan(x - a)``: fixed point ``a``, ``F(x) = -arctan(x - a)``."""
    return np.column_stack([y[:, 0] - np.arctan(y[:, 0] - ATAN_ROOT), MAP_DAMPING * y[:, 1]])


def atan_jac(y: np.ndarray, r: float) -> np.ndarray:
    return np.array([[1.0 - 1.0 / (1.0 + (y[0] - ATAN_ROOT) ** 2), 0.0], [0.0, MAP_DAMPING]])


def expanding_map(y: np.ndarray, r: float) -> np.ndarray:
    """``x -> 1000 x``: one period from ``x = 1`` leaves wagon.model.BLOWUP_BOUND (100)."""
    return 1000.0 * y


def expanding_jac(y: np.ndarray, r: float) -> np.ndarray:
    return 1000.0 * np.eye(2)


ATAN = PeriodMapModel(atan_map, atan_jac, rest_state=(0.0, 0.0))
#: Newton on arctan from |x - a| = 3 (beyond the 1.39 cycle point) diverges: the textbook counterexample.
FAR_GUESS = np.array([ATAN_ROOT + 3.0, 0.0])


def test_undamped_newton_diverges_on_arctan_and_says_why():
    # max_backtracks=0 is plain Newton; relax_periods=0 disables the fallback.
    orbit = shoot_orbit(ATAN, 1.0, FAR_GUESS, max_backtracks=0, relax_periods=0)
    assert not orbit.converged
    assert "line search failed" in orbit.message


def test_line_search_converges_on_arctan_from_far():
    orbit = shoot_orbit(ATAN, 1.0, FAR_GUESS, relax_periods=0)
    assert orbit.converged, orbit.message
    # exact Jacobian and a map evaluated in double precision: the root to round-off
    assert orbit.poincare_state == pytest.approx([ATAN_ROOT, 0.0], abs=1e-12)
    # the map's multiplier at the root is 1 - 1/(1 + 0) = 0 and the decoupled one MAP_DAMPING
    assert np.sort(np.abs(orbit.multipliers)) == pytest.approx([0.0, MAP_DAMPING], abs=1e-12)


def test_a_blow_up_is_reported_with_a_message():
    model = PeriodMapModel(expanding_map, expanding_jac, rest_state=(1.0, 0.0))
    orbit = shoot_orbit(model, 1.0, np.array([1.0, 0.0]), relax_periods=0)
    assert not orbit.converged and orbit.status is Status.BLOWUP
    assert orbit.message.startswith("Newton iteration 0:") and "blowup" in orbit.message


def test_threshold_never_below_the_rounding_floor():
    x = np.array([0.8, -2.0, 0.0])
    assert newton_threshold(1e-10, x) == 1e-10
    assert newton_threshold(0.0, x) == pytest.approx(2.0 * ROUNDING_FLOOR)
    assert newton_threshold(0.0, np.zeros(3)) == ROUNDING_FLOOR


@pytest.mark.integration
def test_empty_wagon_half_continued_60_to_75_kmh_converges():
    """Regression: undamped Newton from the 60 km/h orbit blew up at 75 km/h (iteration 4, empty message)."""
    model = build_model("reference", load_preset("empty-wagon"), "half")
    v75 = kmh_to_m_s(75.0)
    branch = continue_orbits(model, [kmh_to_m_s(60.0), v75], locate=False)
    assert all(o.converged for o in branch.orbits), branch.message
    # Independent answer: the orbit shot from 2000 periods of simulation from static equilibrium
    # (its residual is already ~1e-12: the transient has settled, |mu_max| = 0.904 per period).
    seed, status, _ = seed_from_static(model, v75, 2000)
    assert status.ok
    settled = shoot_orbit(model, v75, seed)
    assert settled.converged
    # both converged to the default 1e-10 m residual; the orbit is isolated (|mu| < 1 everywhere),
    # so the two fixed points differ by at most ~tol / (1 - |mu_max|) ~ 1e-9
    assert branch.orbits[1].poincare_state == pytest.approx(settled.poincare_state, abs=1e-8)
    assert np.abs(branch.orbits[1].multipliers) == pytest.approx(np.abs(settled.multipliers), abs=1e-6)
