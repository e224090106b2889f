"""The lateral kinds (docs/model.md §7) on Exudyn against the reference's exact kinematics.

Both engines build the same layout and apply the one contact law (``wagon.creep``); Exudyn's RK44 and the
reference's RK4 share the classical tableau and the grid ``t0 + k h``, so at equal steps their difference is
pure engine error:

- the vector field is the reference's (Exudyn's bodies, markers and Cartesian spring-dampers give exact kinematics
  by construction);
- the contact law is evaluated at every RK stage from the stage state: one step, and 1 s without flange contact,
  agree with the reference to round-off;
- through flange contact Exudyn cannot locate the kink at ``|y| = delta`` (the reference lands a step on it): the
  difference is ``O(h^2)``, and Exudyn alone converges with order 2 there (the reference with 4);
- flows of perturbed copies are independent rows equal to ``simulate``; the ramp at zero deceleration is the
  constant-speed run; bad input is refused by name.

Measured values are stated beside each bound (``mbs_models.exudyn.lateral`` module docstring for the cost per step).
"""

from __future__ import annotations

import numpy as np
import pytest

import mbs_models.exudyn
import reference_ode
from mbs_models.exudyn.lateral import ExudynLateralModel, LateralSystem, ODE2Evaluator
from wagon.model import ComputationError, SolverSettings, Status
from wagon.parameters import load_preset

pytestmark = pytest.mark.integration

PRESETS = {"wheelset": "cooperrider-wheelset", "bogie": "cooperrider"}
KINDS = tuple(PRESETS)

#: Relative agreement of the vector fields (max-norm over the state's rates): both evaluate the same operations
#: on the same numbers, measured bit for bit (0) on every state below; 1e-14 leaves room for another order of
#: summation in a later Exudyn.
VECTOR_FIELD_RTOL = 1.0e-14

#: One RK step and 1 s at 1e-4 s without flange contact, relative to the motion's largest state entry: measured
#: 2e-16 (one step), 1e-15 (wheelset, 1 s) and 1.6e-14 (bogie, 1 s); the stages are the reference's.
SAME_STEP_RTOL = 1.0e-13

#: Engine difference through flange contact over 1 s at 70 m/s from y1 = 5 mm [m, rad, m/s, rad/s per s^2]:
#: ``max |Exudyn - reference| <= C h^2``. A step straddling a kink integrates a kinked right-hand side, a
#: quadrature error ``~ jump * h^2`` that depends on where in the step the kink falls (erratic in ``h``);
#: measured ``diff / h^2`` = 18, 52, 21, 34 at h = 2e-4, 1e-4, 5e-5, 2.5e-5 s (largest state 0.215 rad/s).
FLANGE_H2_COEFFICIENT = 100.0


@pytest.fixture(scope="module", params=KINDS)
def kind(request):
    return request.param


@pytest.fixture(scope="module")
def params(kind):
    return load_preset(PRESETS[kind])


@pytest.fixture(scope="module")
def exudyn(params, kind):
    return mbs_models.exudyn.build_model(params, kind)


@pytest.fixture(scope="module")
def reference(params, kind):
    return reference_ode.build_model(params, kind, kinematics="exact")


def _random_states(n_dof: int, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """States inside the flange band, beyond it on either side, with saturated creep (as the reference's test)."""
    states = []
    for k in range(count):
        y = rng.normal(size=2 * n_dof) * np.r_[np.full(n_dof, 4e-3), np.full(n_dof, 0.1)]
        y[0] = (-1.0) ** k * (0.004 + 0.004 * k)  # wheelset1 from inside the band to 7 mm beyond it
        states.append(y)
    return states


def _start(n_dof: int, y1: float) -> np.ndarray:
    y0 = np.zeros(2 * n_dof)
    y0[0] = y1
    return y0


def test_vector_field_is_the_reference_exact_kinematics(exudyn, reference):
    """Measured: bit for bit (relative 0) at 8 states x 2 speeds per kind, inside and beyond the flange band."""
    rng = np.random.default_rng(3)
    assert isinstance(exudyn, ExudynLateralModel)
    for y in _random_states(exudyn.n_dof, rng, 8):
        for speed in (20.0, 90.0):
            got, expected = exudyn.vector_field(y, speed), reference.vector_field(y, speed)
            assert np.max(np.abs(got - expected)) <= VECTOR_FIELD_RTOL * np.max(np.abs(expected)), (y, speed)
    # the creep record, each wheel's (F_x, F_y) and the flange force, is the reference's
    y = _random_states(exudyn.n_dof, rng, 3)[2]  # wheelset1 at +12 mm
    wheels, flanges = exudyn.creep_forces(y, 30.0)
    ref_wheels, ref_flanges = reference.creep_forces(y, 30.0)
    np.testing.assert_array_equal(wheels, ref_wheels)
    np.testing.assert_array_equal(flanges, ref_flanges)
    assert flanges[0] != 0.0  # beyond the band: the flange is struck


def test_longitudinal_coordinate_is_held_exactly(exudyn, reference, params):
    """Exudyn's mass matrix is diagonal (each body's ``diag(m, m, I)``, the held inertia on ``x``), so the held
    ``x`` does not couple into ``y`` and yaw; the explicit solver zeroes ``x`` only at each step's end, and inside
    a step exact kinematics push along ``x``: without the held inertia that drift shows over 1 s of the bogie
    (measured 7e-13, 7e-11 of the motion), with it the run is the reference's to round-off (measured 8e-17, 8e-15
    of the motion). The wheelset's axlebox loads cancel exactly (no frame to yaw): there the two agree."""
    ps = LateralSystem(exudyn.layout, params, n_copies=1, speed_m_s=40.0)
    y = _random_states(exudyn.n_dof, np.random.default_rng(5), 3)[2]
    ps.set_state(y[None, :])
    mass = ODE2Evaluator(ps.mbs).mass
    np.testing.assert_array_equal(mass, np.diag(np.diag(mass)))
    y0 = _start(exudyn.n_dof, 5e-3)
    expected = reference.flow(y0[None, :], 0.0, 1.0, 40.0).y[0]
    scale = np.max(np.abs(expected))
    ends = {}
    for inertia in (0.0, None):
        options = {} if inertia is None else {"longitudinal_inertia_kg": inertia}
        ps = LateralSystem(exudyn.layout, params, n_copies=1, speed_m_s=40.0, **options)
        ps.set_state(y0[None, :])
        assert ps.advance(0.0, 1.0, 1e-4) == (True, "")
        ends[inertia] = ps.get_state()[0]
        held = np.setdiff1d(np.arange(ps.n_ode2), ps.dof_index.ravel())
        assert np.all(np.asarray(ps.mbs.systemData.GetODE2Coordinates())[held] == 0.0)  # x is 0 at step ends
    assert np.max(np.abs(ends[None] - expected)) <= SAME_STEP_RTOL * scale
    if exudyn.model == "bogie":
        # the wheelsets' axleboxes are loaded longitudinally by the frame's yaw (k_px a psi_b^2): measured 7e-13
        assert np.max(np.abs(ends[0.0] - expected)) > SAME_STEP_RTOL * scale


def _contact_forces(reference, y: np.ndarray, speed: float) -> np.ndarray:
    """The reference's contact law as generalized forces on the coordinates (n_dof,): ``Y + F_fl`` on each
    wheelset's ``y``, ``M = l (F_x,R - F_x,L)`` on its yaw."""
    wheels, flanges = reference.creep_forces(y, speed)
    lay = reference.layout
    out = np.zeros(reference.n_dof)
    half_gauge = reference.params.lateral.contact_half_gauge_m
    for w, flange in enumerate(lay.flanges):
        left, right = wheels[2 * w], wheels[2 * w + 1]
        out[lay.dof_index(flange.wheelset, "y")] = left[1] + right[1] + flanges[w]
        out[lay.dof_index(flange.wheelset, "yaw")] = half_gauge * (right[0] - left[0])
    return out


def test_contact_law_is_evaluated_at_every_stage(exudyn, reference):
    """One RK44 step from a state beyond the flange band (no kink inside the step) is the reference's RK4 step to
    round-off (measured 3e-17 wheelset, 3e-18 bogie, of a 0.15 and 0.08 state), while a law held at the step's start
    over the step (an RK4 whose contact forces are frozen at ``y0``) differs by 1e-5 (the creep forces follow the
    stage velocities, ``f22 / V`` = 1.6e5 N s/m): the creep and flange forces follow the stages."""
    speed = 40.0
    h = exudyn.step_s
    y0 = _random_states(exudyn.n_dof, np.random.default_rng(11), 3)[2]  # wheelset1 at -12 mm: flange struck
    masses = np.array([inertia for b in reference.layout.bodies for inertia in (b.mass_kg, b.yaw_inertia_kg_m2)])
    frozen_force = _contact_forces(reference, y0, speed)

    def frozen(y):
        rate = reference.vector_field(y, speed)
        rate[exudyn.n_dof:] += (frozen_force - _contact_forces(reference, y, speed)) / masses
        return rate

    k1 = frozen(y0)
    k2 = frozen(y0 + 0.5 * h * k1)
    k3 = frozen(y0 + 0.5 * h * k2)
    k4 = frozen(y0 + h * k3)
    held = y0 + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    expected = reference.flow(y0[None, :], 0.0, h, speed).y[0]
    got = exudyn.flow(y0[None, :], 0.0, h, speed).y[0]
    engine = np.max(np.abs(got - expected))
    frozen_gap = np.max(np.abs(held - expected))
    assert frozen_gap > 1e-6
    assert engine <= 1e-10 * frozen_gap
    assert engine <= SAME_STEP_RTOL * np.max(np.abs(expected))


def test_simulate_without_flange_contact_is_the_reference_rk4(exudyn, reference, params):
    """y1(0) = 1 mm at 40 m/s for 1 s at h = 1e-4 s, samples on and off the grid: the same RK4 stages, so the
    trajectories agree to round-off (measured 1e-17 wheelset, 2e-16 bogie, of a 1e-2 motion), and so do the
    sampled creep forces ``F_y`` (measured 7e-12 N of 740 N) and Exudyn's accelerations (1e-13 relative)."""
    y0 = _start(exudyn.n_dof, 1e-3)
    t_eval = np.sort(np.r_[np.linspace(0.0, 1.0, 101), 0.01237, 0.50005])
    got = exudyn.simulate(y0, t_eval, 40.0)
    expected = reference.simulate(y0, t_eval, 40.0)
    assert got.status is Status.SUCCESS, got.message
    np.testing.assert_array_equal(got.t, t_eval)
    assert got.state_names == expected.state_names
    assert np.max(np.abs(expected.y[:, 0])) < params.lateral.flange_clearance_m  # no flange contact
    scale = np.max(np.abs(expected.y))
    assert np.max(np.abs(got.y - expected.y)) <= SAME_STEP_RTOL * scale
    assert got.contact_forces.shape == (t_eval.size, exudyn.n_wheels)
    # forces of ~1e3 N from states equal to round-off: measured 3e-12 N (wheelset), 7e-12 N (bogie)
    force_scale = np.max(np.abs(expected.contact_forces))
    assert np.max(np.abs(got.contact_forces - expected.contact_forces)) <= 1e-12 * force_scale
    acc_scale = np.max(np.abs(expected.accelerations))
    assert np.max(np.abs(got.accelerations - expected.accelerations)) <= 1e-12 * acc_scale


#: The flange-striking runs, per kind: ``(speed [m/s], y1(0) [m], duration [s])``. The bogie hunts at 70 m/s and
#: strikes both flanges; the cooperrider wheelset, held this stiffly, is stable there, so it starts pressed on its
#: flange (12 mm against the 9.1 mm clearance) and leaves it through the kink after 12 ms.
FLANGE_RUNS = {"bogie": (70.0, 5e-3, 1.0), "wheelset": (70.0, 12e-3, 0.1)}


def test_flange_contact_costs_order_two_at_the_kinks(params, kind):
    """Exudyn and the reference agree to round-off until the first crossing of the kink (measured 2e-15 of a 0.35
    motion) and then differ by ``C h^2``, C erratic in ``h`` (:data:`FLANGE_H2_COEFFICIENT`). Measured at 1e-4 s:
    bogie 5.2e-7 of a largest end-state entry 0.215 rad/s over 1 s (2.4e-6 relative; the displacements 5e-9 m of
    18 mm); wheelset 1.2e-7 of 0.015 over 0.1 s (displacements 1.4e-9 m of 12 mm; diff / h^2 = 8, 12, 9, 36 at
    h = 2e-4 .. 2.5e-5 s)."""
    speed, y1, duration = FLANGE_RUNS[kind]
    n_dof = 2 if kind == "wheelset" else 6
    y0 = _start(n_dof, y1)
    delta = params.lateral.flange_clearance_m
    diffs = []
    for h in (2e-4, 1e-4, 5e-5, 2.5e-5):
        exudyn = mbs_models.exudyn.build_model(params, kind, solver=SolverSettings(method="rk44", max_step_s=h))
        reference = reference_ode.build_model(params, kind, kinematics="exact", solver=SolverSettings(max_step_s=h))
        diff = np.max(np.abs(exudyn.flow(y0[None], 0.0, duration, speed).y[0]
                             - reference.flow(y0[None], 0.0, duration, speed).y[0]))
        assert 1e-10 < diff <= FLANGE_H2_COEFFICIENT * h**2, (h, diff)
        diffs.append(diff)
    # an eighth of the step: faster than h (8), as h^2 (64) on average; measured 34 (bogie), 13 (wheelset)
    assert diffs[-1] < diffs[0] / 8.0
    # before the first crossing of |y| = delta the two runs are the same stages; after it they are not
    exudyn = mbs_models.exudyn.build_model(params, kind)
    reference = reference_ode.build_model(params, kind, kinematics="exact")
    t_eval = np.linspace(0.0, duration, 1001)
    got, expected = exudyn.simulate(y0, t_eval, speed), reference.simulate(y0, t_eval, speed)
    flanged = [reference.layout.dof_index(f.wheelset, "y") for f in reference.layout.flanges]
    contact = np.abs(expected.y[:, flanged]).max(axis=1) > delta
    first = int(np.argmax(contact != contact[0]))
    assert first > 0
    difference = np.max(np.abs(got.y - expected.y), axis=1)
    assert np.max(difference[:first]) <= SAME_STEP_RTOL * np.max(np.abs(expected.y))
    assert np.max(difference[first:]) > 1e-9


def test_exudyn_alone_converges_with_order_two_through_flange_contact(params, kind):
    """The reference's convergence test on Exudyn: the end-state error over 0.4 s at halved steps against the
    reference (kinks located) at a quarter of the finest step. The steps straddling the kinks make the fitted
    order 2, where the reference keeps 4 (tests/test_lateral_reference.py). The error of one crossing is ``C h^2``
    with C changing sign with where the kink falls in the step (a single crossing's fit ranges 1.1 to 3.1), so the
    order is fitted on many crossings: the bogie's hunting strikes both flanges (measured 2.15, errors 8.5e-6 ..
    1.4e-7); the wheelset leaves its flange from 8 starts, 10 to 17 mm, averaged (measured 2.34)."""
    speed = 70.0
    if kind == "bogie":
        base = reference_ode.build_model(params, kind, kinematics="exact")
        starts = base.simulate(_start(6, 5e-3), np.array([0.0, 3.0]), speed).y[-1:]
    else:
        starts = np.zeros((8, 4))
        starts[:, 0] = np.linspace(10e-3, 17e-3, 8)
    truth = reference_ode.build_model(params, kind, kinematics="exact", solver=SolverSettings(max_step_s=2.5e-5)) \
        .flow(starts, 0.0, 0.4, speed).y
    steps = np.array([8e-4, 4e-4, 2e-4, 1e-4])
    errors = np.array([
        np.mean(np.max(np.abs(mbs_models.exudyn.build_model(params, kind,
                                                            solver=SolverSettings(method="rk44", max_step_s=h))
                              .flow(starts, 0.0, 0.4, speed).y - truth), axis=1))
        for h in steps])
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 1.6 <= order <= 2.8, (errors, order)


def test_flow_rows_are_independent_and_equal_simulate(exudyn, kind):
    speed = 70.0 if kind == "bogie" else 40.0
    y0 = _start(exudyn.n_dof, 5e-3)
    rows = np.vstack([y0, y0 + 1e-6, -y0])
    duration = 0.3 + 0.37e-4  # a partial last step
    both = exudyn.flow(rows, 0.0, duration, speed)
    assert both.status is Status.SUCCESS, both.message
    for r in range(rows.shape[0]):
        one = exudyn.flow(rows[r][None], 0.0, duration, speed)
        np.testing.assert_array_equal(both.y[r], one.y[0])
    # simulate solves chunk by chunk, Exudyn's step in each (t_b - t_a) / n: h to round-off (measured 2e-15 of
    # the state after 0.3 s), as in the vertical kinds' conformance test
    sim = exudyn.simulate(rows[1], np.array([0.0, 0.1, duration]), speed)
    np.testing.assert_allclose(sim.y[-1], both.y[1], rtol=0, atol=1e-13 * np.max(np.abs(both.y[1])))
    # autonomy (rule A3): the same states from another time origin
    later = exudyn.flow(rows, 2.5, duration, speed)
    np.testing.assert_allclose(later.y, both.y, rtol=0, atol=1e-13 * np.max(np.abs(both.y)))
    # a failure is a status (rule 5)
    bad = rows.copy()
    bad[1, 0] = np.nan
    assert exudyn.flow(bad, 0.0, 0.01, speed).status is Status.BLOWUP
    assert exudyn.simulate(bad[1], np.array([0.0, 0.01]), speed).status is Status.BLOWUP


def test_compiled_and_python_contact_functions_agree(params, kind):
    """The compiled law is :mod:`wagon.creep` as it stands: the uncompiled fallback gives the same run bit for bit
    (0.3 s at 70 m/s from 5 mm, through flange contact for the bogie)."""
    y0 = _start(len(mbs_models.exudyn.build_model(params, kind).state_names) // 2, 5e-3)
    runs = [mbs_models.exudyn.build_model(params, kind, contact_function=cf)
            .simulate(y0, np.linspace(0.0, 0.3, 4), 70.0)
            for cf in ("compiled", "python")]
    np.testing.assert_array_equal(runs[0].y, runs[1].y)
    np.testing.assert_array_equal(runs[0].contact_forces, runs[1].contact_forces)


def test_ramp(exudyn, reference):
    """At zero deceleration the ramp is the constant-speed run bit for bit; with one, ``V(t)`` is read at each
    stage's time as the reference reads it (measured 1e-15 wheelset, 8e-15 bogie, of the motion over 0.5 s without
    flange contact)."""
    y0 = _start(exudyn.n_dof, 1e-3)
    t = np.linspace(0.2, 0.7, 51)
    steady = exudyn.simulate(y0, t, 60.0, t0=0.2)
    ramp = exudyn.simulate_ramp(y0, t, 60.0, 0.0)
    np.testing.assert_array_equal(ramp.y, steady.y)
    slowing = exudyn.simulate_ramp(y0, t, 60.0, 20.0)
    expected = reference.simulate_ramp(y0, t, 60.0, 20.0)
    assert not np.array_equal(slowing.y[-1], steady.y[-1])
    assert np.max(np.abs(slowing.y - expected.y)) <= SAME_STEP_RTOL * np.max(np.abs(expected.y))
    with pytest.raises(ValueError, match="^speed: "):
        exudyn.simulate_ramp(y0, np.linspace(0.0, 10.0, 3), 60.0, 10.0)  # would reach -40 m/s
    with pytest.raises(ValueError, match="^deceleration: "):
        exudyn.simulate_ramp(y0, t, 60.0, np.nan)


def test_statics_and_linear_modes(exudyn, reference, params):
    """The centred state with each wheel's load ``N0`` and a zero residual; no modes without a speed; at a speed,
    the finite-difference Jacobian (``wagon.model.LATERAL_JACOBIAN_STEP``) is the reference's exact one to 1e-8
    (measured 4e-10 wheelset, 3e-9 bogie, at the equilibrium and at a generic state) and so are the eigenvalues
    (3e-10, 4e-9)."""
    eq = exudyn.static_equilibrium()
    assert eq.status is Status.SUCCESS and eq.residual == 0.0
    np.testing.assert_array_equal(eq.q, 0.0)
    np.testing.assert_array_equal(eq.contact_forces, params.lateral.wheel_load_n)
    np.testing.assert_array_equal(exudyn.equilibrium(55.0), 0.0)
    np.testing.assert_array_equal(exudyn.vector_field(exudyn.equilibrium(55.0), 55.0), 0.0)
    with pytest.raises(ComputationError, match="^modes: "):
        exudyn.linear_modes()
    y_generic = _random_states(exudyn.n_dof, np.random.default_rng(2), 1)[0]
    for y in (exudyn.equilibrium(55.0), y_generic):
        jac = exudyn.vector_field_jacobian_fd(y, 55.0)
        exact = reference.vector_field_jacobian(y, 55.0)
        assert np.max(np.abs(jac - exact)) <= 1e-8 * np.max(np.abs(exact))
    got, expected = exudyn.linear_modes_at(55.0), reference.linear_modes_at(55.0)
    np.testing.assert_allclose(got.eigenvalues, expected.eigenvalues, rtol=1e-7)
    assert np.all(np.diff(got.frequencies_hz) >= 0.0)


def test_bad_input_is_refused_by_name(exudyn, params, kind):
    y0 = np.zeros(2 * exudyn.n_dof)
    with pytest.raises(ValueError, match="^speed: "):
        exudyn.simulate(y0, np.array([0.0, 1.0]), 250.0)
    with pytest.raises(ValueError, match="^speed: "):
        exudyn.flow(y0[None], 0.0, 1.0, 200.1)
    with pytest.raises(ValueError, match="^speed: "):
        exudyn.vector_field(y0, np.nan)
    assert exudyn.vector_field(y0, 199.0).shape == y0.shape  # lateral kinds run to 200 m/s
    for method in ("rk4", "dopri5", "genalpha"):
        with pytest.raises(ValueError, match="^solver.method: ") as info:
            mbs_models.exudyn.build_model(params, kind, solver=SolverSettings(method=method))
        assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="^contact_function: "):
        mbs_models.exudyn.build_model(params, kind, contact_function="symbolic")
    with pytest.raises(ValueError, match="^kinematics: "):
        mbs_models.exudyn.build_model(params, kind, kinematics="paper")
    with pytest.raises(ValueError, match=r"^lateral: the \w+ model needs a \[lateral\] section"):
        mbs_models.exudyn.build_model(load_preset("paper"), kind)
    with pytest.raises(ValueError, match="^y0: "):
        exudyn.simulate(np.zeros(3), np.array([0.0, 1.0]), 40.0)
    with pytest.raises(ValueError, match="^t_eval: "):
        exudyn.simulate(y0, np.array([1.0, 0.5]), 40.0)
