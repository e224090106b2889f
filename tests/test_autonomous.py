"""Known-answer tests of the autonomous analyses (comparison/dynamics/autonomous.py) on tests/hopf_model.py.

The normal form ``r' = mu r + r^3 - r^5``, ``theta' = omega``, ``mu = (V - 50) / 10``, ``omega = 4 pi`` has:
eigenvalues ``mu +- i omega`` at the origin (a subcritical Hopf point at V = 50, 2 Hz); cycles
``r^2 = (1 -+ sqrt(1 + 4 mu)) / 2`` (inner unstable, outer stable) meeting at the fold ``mu = -1/4`` (V = 47.5,
``r^2 = 1/2``); period 0.5 s for every cycle; nontrivial multiplier ``exp(T (mu + 3 r^2 - 5 r^4))``. Its RK4 (step
1/2048 s) is accurate to ~1e-11 in a cycle's radius and 6e-12 s in its period (measured), so the tolerances below
are those of the analyses: Newton's (1e-12 asked), the monodromy's finite differences (~1e-8 in a multiplier), the
peak-to-peak's sampling (256 samples, parabola-refined: ~1e-8 relative).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hopf_model import HopfNormalForm, HopfNormalFormTangent, LinearFlutter, TwistedCycle

from comparison.dynamics import autonomous as au
from comparison.dynamics.results import result_from_dict
from wagon.model import AutonomousModel, JacobianModel, Status, TangentModel

MODEL = HopfNormalForm()
TANGENT = HopfNormalFormTangent()
FLUTTER = LinearFlutter()
V_HOPF, V_FOLD, PERIOD = 50.0, 47.5, 0.5
#: Newton tolerance asked of the cycles below (SI): the radius then follows to ~1e-11 (RK4's error dominates).
TOL = 1e-12
#: Accuracy asserted of a cycle's radius and period (measured <= 1.3e-9 in r at the fold, where Newton's residual is
#: amplified by 1 / |mu - 1|, and <= 6e-12 s in T).
R_TOL, T_TOL = 1e-8, 1e-9
#: Accuracy asserted of a nontrivial multiplier by central differences of the flow (measured <= 7e-10) and of the
#: trivial one's distance from 1 (measured <= 1e-8).
MU_FD_TOL, TRIVIAL_FD_TOL = 1e-7, 1e-7
#: The fold's speed from the branch (measured 1.5e-10 m/s off: the Newton tolerance over the bordered Jacobian).
FOLD_TOL = 1e-8


def _radius(state: np.ndarray) -> float:
    return float(np.hypot(state[0], state[1]))


def _roundtrip(result):
    back = result_from_dict(json.loads(json.dumps(result.to_dict(), allow_nan=False)))
    assert type(back) is type(result) and back == result
    return back


@pytest.fixture(scope="module")
def hopf() -> au.HopfPoint:
    return au.hopf_point(MODEL, 40.0, 60.0)


@pytest.fixture(scope="module")
def branch(hopf) -> au.CycleBranch:
    """The whole branch from the Hopf point: inner cycles down to the fold, outer cycles up to 52 m/s."""
    start = au.cycle_from_hopf(MODEL, hopf, 0.1, tol=TOL)
    return au.continue_cycles(MODEL, start, ds=0.05, n_points=200, v_min=40.0, v_max=52.0, hopf=hopf, tol=TOL)


def test_toys_implement_the_protocols():
    assert isinstance(MODEL, AutonomousModel) and isinstance(MODEL, JacobianModel)
    assert not isinstance(MODEL, TangentModel) and isinstance(TANGENT, TangentModel)
    assert isinstance(FLUTTER, AutonomousModel) and not isinstance(FLUTTER, JacobianModel)
    assert isinstance(TwistedCycle(), AutonomousModel)


# --------------------------------------------------------------------------- linear stability


@pytest.mark.parametrize("method", ["exact", "fd-central"])
def test_root_locus_is_mu_plus_minus_i_omega(method):
    speeds = np.array([45.0, 48.0, 50.0, 53.0])
    locus = au.root_locus(MODEL, speeds, method=method)
    mu = (speeds - V_HOPF) / 10.0
    expected = np.column_stack([mu + 1j * MODEL.omega, mu - 1j * MODEL.omega])  # sorted: Re, then Im decreasing
    assert locus.status.ok and locus.jacobian_method == method
    # exact: round-off; differences of the field at h = 1e-7: truncation ~h^2 and round-off ~1e-16 |f| / h
    assert np.max(np.abs(locus.eigenvalues - expected)) < (1e-12 if method == "exact" else 1e-8)
    assert locus.max_real == pytest.approx(mu, abs=1e-8)
    assert locus.frequency_hz == pytest.approx(np.full(4, 2.0), rel=1e-10)
    _roundtrip(locus)


def test_difference_jacobian_matches_the_exact_one_off_equilibrium():
    rng = np.random.default_rng(7)
    for y in rng.uniform(-1.2, 1.2, size=(5, 2)):
        exact, used, _ = au.state_jacobian(MODEL, y, 48.7)
        fd, used_fd, step = au.state_jacobian(MODEL, y, 48.7, method="fd-central")
        assert (used, used_fd, step) == ("exact", "fd-central", au.JACOBIAN_FD_REL_STEP)
        # central differences at h ~ 1e-7: truncation h^2 f''' / 6 ~ 1e-13, round-off eps |f| / h ~ 1e-9 |f|
        assert np.max(np.abs(fd - exact)) < 1e-7 * np.max(np.abs(exact))
    with pytest.raises(TypeError, match="no vector_field_jacobian"):
        au.state_jacobian(FLUTTER, np.zeros(2), 50.0, method="exact")


def test_hopf_point_of_the_normal_form(hopf):
    assert hopf.status.ok and hopf.jacobian_method == "exact"
    assert hopf.speed == pytest.approx(V_HOPF, abs=1e-8)
    assert hopf.frequency_hz == pytest.approx(2.0, rel=1e-12)
    assert hopf.angular_frequency == pytest.approx(MODEL.omega, rel=1e-12)
    assert hopf.period_s == pytest.approx(PERIOD, rel=1e-12)
    assert abs(hopf.eigenvalue_re) < 1e-9
    assert hopf.crossing_rate == pytest.approx(0.1, rel=1e-8)  # d mu / dV = 1 / S
    # J = [[mu, -w], [w, mu]]: the eigenvector of +i w is (1, -i), its largest component scaled to 1
    assert hopf.eigenvector == pytest.approx(np.array([1.0, -1.0j]), abs=1e-12)
    assert hopf.equilibrium == pytest.approx(np.zeros(2))
    _roundtrip(hopf)


def test_hopf_point_by_differences_of_a_linear_flutter():
    h = au.hopf_point(FLUTTER, 40.0, 60.0)
    assert h.status.ok and h.jacobian_method == "fd-central"
    assert h.speed == pytest.approx(FLUTTER.critical_speed, abs=1e-8)
    assert h.frequency_hz == pytest.approx(1.5, rel=1e-9)
    # Re lambda = -c / 2 = k (V - V_c) / 2
    assert h.crossing_rate == pytest.approx(FLUTTER.damping_slope / 2.0, rel=1e-6)


def test_a_bracket_without_a_crossing_is_a_status():
    h = au.hopf_point(MODEL, 40.0, 45.0)
    assert h.status is Status.SOLVER_FAILURE and "no complex pair crosses" in h.message
    assert math.isnan(h.speed) and h.max_real_low < 0.0 and h.max_real_high < 0.0
    _roundtrip(h)
    with pytest.raises(ValueError, match="v_low < v_high"):
        au.hopf_point(MODEL, 60.0, 40.0)


def test_wavelengths():
    # the hunting mode's wavelength V / f: 50 m/s over 2 Hz
    assert au.kinematic_wavelength(MODEL, 50.0) == pytest.approx(25.0, rel=1e-12)
    c = FLUTTER.damping(45.0)
    f = math.sqrt(FLUTTER.omega0**2 - c**2 / 4.0) / (2.0 * math.pi)
    assert au.kinematic_wavelength(FLUTTER, 45.0) == pytest.approx(45.0 / f, rel=1e-9)
    # Klingel: 2 pi sqrt(l r0 / lambda)
    assert au.klingel_wavelength(0.45, 0.75, 0.2) == pytest.approx(2.0 * math.pi * math.sqrt(0.75 * 0.45 / 0.2))
    with pytest.raises(ValueError, match="conicity"):
        au.klingel_wavelength(0.45, 0.75, 0.0)


# --------------------------------------------------------------------------- shooting


#: Both cycles where they coexist (between the fold and the Hopf point), the outer one above V_H.
CYCLES = [(48.0, "inner"), (48.0, "outer"), (49.0, "inner"), (49.0, "outer"), (49.9, "outer"), (51.0, "outer")]


@pytest.mark.parametrize(("speed", "which"), CYCLES, ids=[f"{v}-{w}" for v, w in CYCLES])
def test_shooting_finds_the_known_cycles(speed, which):
    radii = MODEL.cycle_radii(speed)
    outer = which == "outer"
    r = radii[-1] if outer else radii[0]
    cycle = au.shoot_cycle(MODEL, speed, np.array([1.05 * r, 0.03]), 0.52, tol=TOL)
    assert cycle.status.ok, cycle.message
    assert _radius(cycle.state) == pytest.approx(r, abs=R_TOL)
    assert cycle.period_s == pytest.approx(PERIOD, abs=T_TOL)
    assert cycle.phase_condition == "poincare" and cycle.monodromy_method == "fd-central"
    (mu,) = cycle.nontrivial_multipliers
    assert mu.real == pytest.approx(MODEL.multiplier(r, speed), abs=MU_FD_TOL) and abs(mu.imag) < MU_FD_TOL
    assert cycle.trivial_error < TRIVIAL_FD_TOL
    assert cycle.trivial_multiplier == pytest.approx(1.0, abs=TRIVIAL_FD_TOL)
    # the trivial multiplier is among all of M's, never dropped
    assert np.min(np.abs(cycle.multipliers - cycle.trivial_multiplier)) == 0.0
    assert cycle.stable is outer and cycle.n_unstable == (0 if outer else 1)
    # a circle: both coordinates swing over the diameter
    assert cycle.peak_to_peak == pytest.approx(np.full(2, 2.0 * r), rel=1e-6)


def test_shooting_with_the_exact_tangent_flow():
    speed = 49.0
    r = MODEL.cycle_radii(speed)[1]
    cycle = au.shoot_cycle(TANGENT, speed, np.array([0.9, 0.1]), 0.45, tol=TOL)
    assert cycle.status.ok and cycle.monodromy_method == "tangent" and cycle.fd_rel_step == 0.0
    assert _radius(cycle.state) == pytest.approx(r, abs=R_TOL)
    # the tangent flow is the exact derivative of the RK4 map: multipliers to its accuracy, trivial to round-off
    assert cycle.nontrivial_multipliers[0] == pytest.approx(MODEL.multiplier(r, speed), abs=1e-9)
    assert cycle.trivial_error < 1e-12
    assert cycle.iterations <= 8


def test_extremum_phase_condition_starts_the_cycle_at_a_peak():
    speed = 49.0
    r = MODEL.cycle_radii(speed)[1]
    cycle = au.shoot_cycle(MODEL, speed, np.array([0.9, 0.1]), 0.45, phase_index=0, tol=TOL)
    assert cycle.status.ok and cycle.phase_condition == "extremum:toy_u"
    # x' = 0 on the circle: y = x (mu + r^2 - r^4) / omega = 0, x at its maximum r
    assert cycle.state == pytest.approx(np.array([r, 0.0]), abs=R_TOL)


def test_failed_newton_is_a_status():
    too_few = au.shoot_cycle(MODEL, 49.0, np.array([0.9, 0.1]), 0.45, max_iter=1)
    assert too_few.status is Status.SOLVER_FAILURE and "no convergence in 1 Newton iterations" in too_few.message
    assert not too_few.converged and not too_few.stable and np.all(np.isnan(too_few.multipliers))
    _roundtrip(too_few)
    # below the fold there is no cycle at all
    none = au.shoot_cycle(MODEL, 45.0, np.array([0.8, 0.0]), 0.5)
    assert none.status is Status.SOLVER_FAILURE and none.message
    # the extremum condition of y holds at the origin too: Newton can land on the equilibrium, which is no cycle
    point = au.shoot_cycle(MODEL, 49.0, np.array([0.9, 0.1]), 0.45, phase_index=1)
    assert point.status is Status.SOLVER_FAILURE and "equilibrium" in point.message
    blowup = au.shoot_cycle(MODEL, 49.0, np.array([50.0, 0.0]), 0.5)
    assert blowup.status is Status.BLOWUP
    equilibrium = au.shoot_cycle(MODEL, 49.0, np.zeros(2), 0.5)
    assert equilibrium.status is Status.SOLVER_FAILURE and "f(x0) = 0" in equilibrium.message


def test_invalid_input_is_refused_before_integrating():
    with pytest.raises(ValueError, match="x0: expected 2 state components"):
        au.shoot_cycle(MODEL, 49.0, np.zeros(3), 0.5)
    with pytest.raises(ValueError, match="period_guess"):
        au.shoot_cycle(MODEL, 49.0, np.array([0.9, 0.0]), -0.5)
    with pytest.raises(ValueError, match="phase_index"):
        au.shoot_cycle(MODEL, 49.0, np.array([0.9, 0.0]), 0.5, phase_index=2)
    with pytest.raises(ValueError, match="monodromy method"):
        au.shoot_cycle(MODEL, 49.0, np.array([0.9, 0.0]), 0.5, monodromy="magic")


def test_cycle_from_simulation_shoots_the_attractor():
    r = MODEL.cycle_radii(49.0)[1]
    cycle = au.cycle_from_simulation(MODEL, 49.0, np.array([0.5, 0.0]), 20.0, record_s=5.0, tol=TOL)
    assert cycle.status.ok and cycle.stable
    assert _radius(cycle.state) == pytest.approx(r, abs=R_TOL)
    assert cycle.period_s == pytest.approx(PERIOD, abs=T_TOL)
    # inside the inner cycle the motion dies: nothing to shoot
    dead = au.cycle_from_simulation(MODEL, 48.5, np.array([0.2, 0.0]), 200.0, record_s=5.0)
    assert not dead.status.ok


def test_cycle_from_hopf_solves_for_the_speed_of_a_small_cycle(hopf):
    a = 0.1
    x0, T = au.cycle_guess_from_hopf(hopf, a)
    assert x0 == pytest.approx(np.array([a, 0.0])) and T == pytest.approx(PERIOD)
    cycle = au.cycle_from_hopf(MODEL, hopf, a, tol=TOL)
    assert cycle.status.ok
    # on the inner branch: mu = -r^2 + r^4 at r = a (subcritical: below V_H, unstable)
    assert cycle.speed == pytest.approx(MODEL.speed_of_mu(-(a**2) + a**4), abs=1e-8)
    assert _radius(cycle.state) == pytest.approx(a, abs=R_TOL)
    assert not cycle.stable and cycle.nontrivial_multipliers[0].real > 1.0


# --------------------------------------------------------------------------- continuation


def _check_points_on_the_known_branch(branch: au.CycleBranch) -> None:
    for c in branch.cycles:
        inner, outer = MODEL.cycle_radii(c.speed) if c.speed < V_HOPF else (math.nan, MODEL.cycle_radii(c.speed)[-1])
        r = _radius(c.state)
        assert r == pytest.approx(outer if c.stable else inner, abs=1e-7), (c.speed, r, c.stable)
        assert c.period_s == pytest.approx(PERIOD, abs=T_TOL)
        assert c.nontrivial_multipliers[0].real == pytest.approx(MODEL.multiplier(r, c.speed), abs=MU_FD_TOL)
        assert c.trivial_error < TRIVIAL_FD_TOL


def test_continuation_from_the_hopf_point_passes_the_fold(branch):
    assert branch.status.ok and branch.stop_reason == "v_max", branch.message
    assert branch.hopf_speed == pytest.approx(V_HOPF, abs=1e-8) and branch.direction == -1
    _check_points_on_the_known_branch(branch)
    (fold,) = branch.bifurcations
    assert fold.kind == "fold" and fold.converged and fold.status.ok
    assert fold.speed == pytest.approx(V_FOLD, abs=FOLD_TOL)
    assert fold.speed_error < FOLD_TOL
    assert _radius(fold.state) ** 2 == pytest.approx(0.5, abs=1e-6)
    assert fold.multiplier == pytest.approx(1.0, abs=1e-6)
    # unstable inner cycles before the turn, stable outer ones after it
    assert fold.stability_changed and not fold.stable_before and fold.stable_after
    stable = branch.stable
    assert not stable[: fold.index_after].any() and stable[fold.index_after:].all()
    # dV/ds changes sign once, at the fold
    signs = np.sign(branch.dv_ds)
    assert np.count_nonzero(np.diff(signs)) == 1 and signs[fold.index_before] != signs[fold.index_after]
    assert au.nonlinear_critical_speed(branch) == pytest.approx(V_FOLD, abs=FOLD_TOL)
    assert np.all(np.diff(branch.arclength) > 0.0) and branch.cycles[-1].speed <= 52.0
    _roundtrip(branch)
    _roundtrip(fold)


def test_continuation_from_the_outer_cycle_turns_onto_the_inner_one():
    start = au.shoot_cycle(MODEL, 49.0, np.array([0.9, 0.0]), 0.5, tol=TOL)
    branch = au.continue_cycles(MODEL, start, ds=0.05, n_points=200, v_min=40.0, v_max=49.9, direction=-1, tol=TOL)
    assert branch.status.ok and branch.stop_reason == "v_max" and branch.direction == -1
    _check_points_on_the_known_branch(branch)
    (fold,) = branch.folds
    assert fold.speed == pytest.approx(V_FOLD, abs=FOLD_TOL)
    assert fold.stability_changed and fold.stable_before and not fold.stable_after
    # without the Hopf point, V_NL is the lowest fold
    assert math.isnan(branch.hopf_speed) and au.nonlinear_critical_speed(branch) == fold.speed
    # the branch ends near the Hopf point on small inner cycles
    assert _radius(branch.cycles[-1].state) < 0.2


def test_supercritical_hopf_has_no_fold_and_v_nl_is_v_l():
    model = HopfNormalForm(cubic=-1.0, quintic=0.0)  # r' = mu r - r^3: stable cycles r^2 = mu above V_H
    hopf = au.hopf_point(model, 40.0, 60.0)
    start = au.cycle_from_hopf(model, hopf, 0.1, tol=TOL)
    assert start.speed == pytest.approx(model.speed_of_mu(0.01), abs=1e-8) and start.stable
    branch = au.continue_cycles(model, start, ds=0.05, n_points=40, v_min=40.0, v_max=55.0, hopf=hopf, tol=TOL)
    assert branch.status.ok and branch.direction == 1 and branch.stable.all() and not branch.bifurcations
    for c in branch.cycles:
        assert _radius(c.state) == pytest.approx(math.sqrt(model.mu(c.speed)), abs=R_TOL)
    assert au.nonlinear_critical_speed(branch) == pytest.approx(V_HOPF, abs=1e-8)


@pytest.mark.parametrize(("twist", "kind"), [("half", "period_doubling"), ("focus", "neimark_sacker")])
def test_period_doubling_and_neimark_sacker_are_located(twist, kind):
    model = TwistedCycle(twist=twist)
    start = au.shoot_cycle(model, 47.0, np.array([1.02, 0.05, 0.01, 0.01]), 0.98, tol=TOL)
    assert start.status.ok and start.stable
    assert np.sort_complex(start.nontrivial_multipliers) == pytest.approx(np.sort_complex(model.multipliers(47.0)),
                                                                         abs=MU_FD_TOL)
    branch = au.continue_cycles(model, start, ds=0.5, n_points=20, v_min=40.0, v_max=53.0, direction=1, tol=TOL)
    (bif,) = branch.bifurcations
    assert bif.kind == kind and bif.converged and bif.stable_before and not bif.stable_after
    # the transverse growth a = (V - 50) / 10 vanishes at 50 m/s: measured 6e-9 (PD) and 8e-9 (NS) off, what RK4's
    # error in a multiplier (~(omega h)^4 = 1.6e-9) and the differences' (~6e-9 at the NS point) make of a crossing
    # at d|mu|/dV = 0.1 per m/s; the estimated error (the differences' part: 1.7e-9 and 1.3e-7) is below 1e-6
    assert bif.speed == pytest.approx(model.critical_speed, abs=1e-7)
    assert 0.0 < bif.speed_error < 1e-6
    expected = -1.0 if twist == "half" else np.exp(1j * model.nu * model.period_s)
    assert bif.multiplier == pytest.approx(expected, abs=1e-6)


# --------------------------------------------------------------------------- time integration


@pytest.fixture(scope="module")
def outer_cycle() -> au.CycleResult:
    return au.shoot_cycle(MODEL, 49.0, np.array([0.9, 0.0]), 0.5, tol=TOL)


def test_ramp_estimate_approaches_the_fold_as_the_rate_falls(outer_cycle):
    errors = []
    for rate in (0.1, 0.03, 0.01):
        ramp = au.ramp_critical_speed(MODEL, outer_cycle.state, 49.0, rate, 0, 0.5, speed_end=46.0,
                                      sample_dt_s=0.01)
        assert ramp.status.ok, ramp.message
        # the motion lags the branch: hunting dies below the fold
        assert ramp.critical_speed < V_FOLD
        # the estimator: the first extremum below the clearance, after one above it, with none above it again
        k = ramp.index_critical
        assert abs(ramp.extremum_values[k - 1]) >= 0.5 and np.all(np.abs(ramp.extremum_values[k:]) < 0.5)
        assert ramp.critical_speed == pytest.approx(49.0 - rate * ramp.critical_time_s)
        errors.append(V_FOLD - ramp.critical_speed)
    # slow passage through a fold: the lag falls like rate^(2/3) (measured 0.87, 0.42, 0.22 m/s)
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.3
    assert errors[0] / errors[2] == pytest.approx(10.0 ** (2.0 / 3.0), rel=0.3)
    _roundtrip(ramp)
    fast = au.ramp_critical_speed(MODEL, outer_cycle.state, 49.0, 0.3, 0, 0.5, speed_end=46.0, sample_dt_s=0.01)
    assert fast.status is Status.SOLVER_FAILURE and "never fell below" in fast.message and math.isnan(
        fast.critical_speed)


@pytest.mark.parametrize("speed", [47.8, 48.5])
def test_attractor_from_shows_bistability_between_fold_and_hopf(speed):
    inner, outer = MODEL.cycle_radii(speed)
    small = au.attractor_from(MODEL, speed, np.array([0.5 * inner, 0.0]), transient_s=100.0, record_s=5.0,
                              coordinate_index=0)
    assert small.kind == "equilibrium" and small.max_deviation <= au.DEFAULT_EQUILIBRIUM_TOL
    for start in (1.2 * outer, 0.5 * (inner + outer)):
        large = au.attractor_from(MODEL, speed, np.array([start, 0.0]), transient_s=100.0, record_s=5.0,
                                  coordinate_index=0)
        assert large.kind == "periodic" and large.status.ok
        assert large.peak_to_peak == pytest.approx(np.full(2, 2.0 * outer), rel=1e-6)
        assert large.period_s == pytest.approx(PERIOD, rel=1e-6)
        assert np.ptp(large.maxima) <= au.DEFAULT_REPEAT_TOL * large.peak_to_peak[0]
    _roundtrip(large)


def test_attractor_outside_the_bistable_range():
    # above V_H the equilibrium is unstable: a small start hunts; below the fold a large start dies
    up = au.attractor_from(MODEL, 51.0, np.array([0.05, 0.0]), transient_s=60.0, record_s=5.0, coordinate_index=0)
    assert up.kind == "periodic" and up.peak_to_peak[0] == pytest.approx(2.0 * MODEL.cycle_radii(51.0)[0], rel=1e-6)
    down = au.attractor_from(MODEL, 46.0, np.array([1.0, 0.0]), transient_s=100.0, record_s=5.0, coordinate_index=0)
    assert down.kind == "equilibrium"


def test_benettin_exponent_of_the_stable_cycle_and_of_the_equilibrium(outer_cycle):
    cycle = au.largest_lyapunov(MODEL, 49.0, outer_cycle.state, transient_s=0.0, duration_s=200.0, renorm_s=0.5)
    assert cycle.status.ok and cycle.method == "benettin"
    # the direction along the flow neither grows nor decays: 0, approached like O(1) / duration (measured -0.004),
    # against the transverse exponent ln(mu) / T = -1.37 1/s
    transverse = math.log(outer_cycle.nontrivial_multipliers[0].real) / PERIOD
    assert abs(cycle.mle_per_s) < 0.01 * abs(transverse)
    assert cycle.duration_s == pytest.approx(200.0) and cycle.running_per_s.size == 400
    # at the stable focus every separation decays as exp(mu t): mu = -0.2 at 48 m/s
    focus = au.largest_lyapunov(MODEL, 48.0, np.array([0.2, 0.0]), transient_s=200.0, duration_s=50.0, renorm_s=0.5)
    assert focus.mle_per_s == pytest.approx(MODEL.mu(48.0), abs=1e-6)
    _roundtrip(focus)
