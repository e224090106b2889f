"""The lateral kinds (docs/model.md §7) on MuJoCo (mbs_models/mujoco/lateral.py) against the definitions and the
reference's exact kinematics.

MuJoCo's force laws are its own (docs/model.md §7.3-7.4, not the other engines' code): the creep and flange laws
are checked here against the one definition in ``wagon.creep``, through the saturation switch and the flange's
kink. MuJoCo's RK4 and the reference's share the classical tableau and the grid ``t0 + k h``, so at equal steps
their difference is engine error:

- the vector field is the reference's to round-off (MuJoCo's kinematics, mass matrix and Jacobians against the
  reference's equations);
- the laws are evaluated at every RK stage: one step and 1 s without flange contact agree to round-off;
- MuJoCo has no event location: a step straddling the flange's kink at ``|y| = delta`` differs from the reference's
  (which lands a step on it) by ``O(h^2)`` of the jump; through flange contact MuJoCo and Exudyn, which both step
  across the kink, agree to round-off, and both differ from the reference by that amount;
- the bogie's linear critical speed, and one period of its hunting cycle, are the reference's within the registry's
  tolerances.

Measured values stand beside each bound.
"""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np
import pytest

import reference_ode
from comparison.dynamics import autonomous as au
from comparison.pipeline.registry import engine_spec
from mbs_models.mujoco import MujocoLateralModel, build_model
from mbs_models.mujoco import forces as mjf
from wagon.creep import FULL_SLIDING_BETA, flange_force, wheelset_creep
from wagon.model import ComputationError, SolverSettings, Status
from wagon.parameters import load_preset

TOL = engine_spec("mujoco").tolerances
PRESETS = {"wheelset": "cooperrider-wheelset", "bogie": "cooperrider"}

#: Relative agreement of the vector fields (max-norm over the state's rates): measured 4e-16 at most over the 8
#: states x 2 speeds per kind below (MuJoCo's point positions go through its quaternion and rotation matrix, the
#: reference's through ``cos`` and ``sin``: round-off, not bit for bit); Exudyn's test has the same bound.
VECTOR_FIELD_RTOL = 1.0e-14

#: One RK4 step, and 1 s at 1e-4 s without flange contact, relative to the motion's largest state entry: measured
#: 0 (one step beyond the flange band), 3e-16 (wheelset, 1 s) and 3e-15 (bogie, 1 s).
SAME_STEP_RTOL = 1.0e-13


@pytest.fixture(scope="module", params=tuple(PRESETS))
def kind(request):
    return request.param


@pytest.fixture(scope="module")
def params(kind):
    return load_preset(PRESETS[kind])


@pytest.fixture(scope="module")
def mj(params, kind):
    return build_model(params, kind)


@pytest.fixture(scope="module")
def reference(params, kind):
    return reference_ode.build_model(params, kind, kinematics="exact")


def _random_states(n_dof: int, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """States inside the flange band, beyond it on either side, with saturated creep (as the other engines' tests)."""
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


# -- the laws, against the one definition ----------------------------------------------------------------


def _law(params):
    lat = params.lateral
    return (lat.rolling_radius_m, lat.contact_half_gauge_m, lat.conicity, lat.longitudinal_creep_coefficient_n,
            lat.lateral_creep_coefficient_n, lat.friction_coefficient * lat.wheel_load_n)


def test_creep_law_is_the_definitions_through_the_saturation_switch():
    """Each wheel's ``(F_x, F_y)`` is ``wagon.creep``'s to round-off (measured 4e-16 of the largest) at creepages from
    zero through ``beta = 3`` (full sliding) to beyond it, with and without the longitudinal creepage; across the
    switch the force is continuous (C1: value 1/3 and slope -1/9 of ``u / beta`` on both sides)."""
    law = _law(load_preset("cooperrider"))
    r0, l, conicity, f11, f22, mu_n0 = law
    speed = 30.0
    for beta in (0.0, 1e-9, 0.5, 2.0, 3.0 * (1.0 - 1e-12), 3.0, 3.0 * (1.0 + 1e-12), 7.0):
        psi = beta * mu_n0 / f22  # the lateral creepage alone: |F_lin| = f22 |psi| = beta mu N0
        for y, psi_dot in ((0.0, 0.0), (2e-3, 0.0), (-1e-3, 0.05)):
            for y_dot in (0.0, 0.3):
                got = mjf.creep(y, psi, y_dot, psi_dot, speed, *law)
                expected = wheelset_creep(y, psi, y_dot, psi_dot, speed, *law)[10:14]
                scale = max(np.max(np.abs(expected)), 1.0)
                np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-14 * scale)
    # the switch: continuous value and slope of u(beta)/beta at 3
    eps = 1e-6
    below, at, above = (mjf.saturation(FULL_SLIDING_BETA + d) for d in (-eps, 0.0, eps))
    assert mjf.FULL_SLIDING == FULL_SLIDING_BETA
    assert at == pytest.approx(1.0 / 3.0, rel=1e-15)
    assert (at - below) / eps == pytest.approx(-1.0 / 9.0, rel=1e-5)
    assert (above - at) / eps == pytest.approx(-1.0 / 9.0, rel=1e-5)
    assert mjf.saturation(0.0) == 1.0


def test_flange_law_is_the_definitions_at_the_kink():
    params = load_preset("cooperrider")
    k0, delta = params.lateral.flange_stiffness_n_per_m, params.lateral.flange_clearance_m
    for y in (0.0, delta * (1 - 1e-12), delta, delta * (1 + 1e-12), 2.0 * delta, 0.5 * delta):
        for sign in (1.0, -1.0):
            assert mjf.flange(sign * y, k0, delta) == flange_force(sign * y, k0, delta)[0]
    assert mjf.flange(2.0 * delta, k0, delta) == -k0 * delta


# -- MuJoCo's data and the model's frame -----------------------------------------------------------------


def test_qpos_pointer_is_ambiguous_so_the_pose_comes_from_the_kinematics():
    """Why the creep law reads ``y`` and ``psi`` from ``xipos`` and ``xquat`` (mbs_models/mujoco/forces.py): the word
    ``buffer`` of ``mjData`` holds ``qpos``'s address too, so the pointer cannot be found once; ``qvel``, read for
    the rates, and ``xquat`` are found once (``MJDATA_WORDS``)."""
    m = mujoco.MjModel.from_xml_string(mjf._PROBE_XML)
    d = mujoco.MjData(m)
    words = np.frombuffer(ctypes.string_at(d._address, 8 * (mjf.TIME_WORD + 400)), np.int64)[mjf.TIME_WORD:]
    assert np.count_nonzero(words == d.qpos.ctypes.data) == 2
    assert {"qvel", "xquat"} <= set(mjf.MJDATA_WORDS)


def test_yaw_turns_the_leading_end_left(mj):
    """Every site of the model sits where docs/model.md §7.4 puts a body point ``(e, d)`` of a body at ``(x_c, y,
    psi)``: ``(x_c + e cos psi - d sin psi, y + e sin psi + d cos psi)`` forward and left (MuJoCo's ``x`` is
    rearward); the creep law's ``y`` and ``psi`` read from MuJoCo's kinematics are the state's."""
    m = mj._mj
    d = mujoco.MjData(m)
    rng = np.random.default_rng(7)
    y = rng.normal(size=2 * mj.n_dof) * 0.05
    mj._set_state(d, y, 0.0)
    mujoco.mj_kinematics(m, d)
    for site in range(m.nsite):
        body = int(m.site_bodyid[site])
        e, d_left = -m.site_pos[site][0], m.site_pos[site][1]
        if body == 0:
            expected = (e, d_left)
        else:
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)
            lateral = y[mj.layout.dof_index(name, "y")]
            psi = y[mj.layout.dof_index(name, "yaw")]
            x_c = -mj.layout.body(name).s_m
            expected = (x_c + e * np.cos(psi) - d_left * np.sin(psi), lateral + e * np.sin(psi) + d_left * np.cos(psi))
            assert d.xipos[body][1] == lateral
            assert 2.0 * np.arctan2(-d.xquat[body][3], d.xquat[body][0]) == pytest.approx(psi, rel=4e-16)
        np.testing.assert_allclose((-d.site_xpos[site][0], d.site_xpos[site][1]), expected, rtol=0, atol=1e-15)


# -- against the reference with exact kinematics -----------------------------------------------------------


def test_vector_field_is_the_reference_exact_kinematics(mj, reference):
    rng = np.random.default_rng(3)
    assert isinstance(mj, MujocoLateralModel)
    for y in _random_states(mj.n_dof, rng, 8):
        for speed in (20.0, 90.0):
            got, expected = mj.vector_field(y, speed), reference.vector_field(y, speed)
            assert np.max(np.abs(got - expected)) <= VECTOR_FIELD_RTOL * np.max(np.abs(expected)), (y, speed)
    ys = np.array(_random_states(mj.n_dof, rng, 4))
    np.testing.assert_array_equal(mj.vector_fields(ys, 50.0), np.array([mj.vector_field(y, 50.0) for y in ys]))
    # the creep record, each wheel's (F_x, F_y) and the flange force: the reference's to round-off (measured 0
    # wheelset, 9e-17 bogie)
    y = _random_states(mj.n_dof, rng, 3)[2]  # wheelset1 at +12 mm
    wheels, flanges = mj.creep_forces(y, 30.0)
    ref_wheels, ref_flanges = reference.creep_forces(y, 30.0)
    np.testing.assert_allclose(wheels, ref_wheels, rtol=0, atol=1e-14 * np.max(np.abs(ref_wheels)))
    np.testing.assert_allclose(flanges, ref_flanges, rtol=1e-14)
    assert flanges[0] != 0.0  # beyond the band: the flange is struck


def test_one_step_in_flange_contact_is_the_references(mj, reference, params):
    """A step from a state pressed on the flange, beyond the band at both ends (no kink inside it), is the
    reference's RK4 step (measured 0: bit for bit)."""
    speed = 40.0
    h = mj.step_s
    y0 = _random_states(mj.n_dof, np.random.default_rng(11), 3)[2]  # wheelset1 at -12 mm: flange struck
    got = mj.flow(y0[None, :], 0.0, h, speed).y[0]
    expected = reference.flow(y0[None, :], 0.0, h, speed).y[0]
    assert abs(got[0]) > params.lateral.flange_clearance_m
    assert np.max(np.abs(got - expected)) <= SAME_STEP_RTOL * np.max(np.abs(expected))


def test_a_step_across_the_flange_kink_differs_by_order_h_squared(mj, reference, params):
    """A step from just beyond the clearance, moving into the band at 0.1 m/s, straddles the kink: the reference
    splits it there, MuJoCo integrates the kinked right-hand side. Measured: 1.7e-7, 5.9e-7, 1.7e-7 (of a 0.1 m/s
    state) with the kink at 0.1, 0.5, 0.9 of the step, below the bound ``jump |y_dot| h^2 / 8`` (1.8e-6; the jump
    ``k0 / m_w`` of the Jacobian, docs/model.md §7.3)."""
    lat = params.lateral
    h = mj.step_s
    y_dot = -0.1
    bound = lat.flange_stiffness_n_per_m / lat.wheelset_mass_kg * abs(y_dot) * h**2 / 8.0
    for fraction in (0.1, 0.5, 0.9):
        y0 = _start(mj.n_dof, lat.flange_clearance_m + fraction * h * abs(y_dot))
        y0[mj.n_dof] = y_dot
        got = mj.flow(y0[None, :], 0.0, h, 40.0).y[0]
        expected = reference.flow(y0[None, :], 0.0, h, 40.0).y[0]
        assert got[0] < lat.flange_clearance_m  # the step ends inside the band
        assert 1e-8 < np.max(np.abs(got - expected)) <= bound, fraction


def test_simulate_without_flange_contact_is_the_reference_rk4(mj, reference, params):
    """y1(0) = 1 mm at 40 m/s for 1 s, samples on and off the grid: the same RK4 stages, so the trajectories
    agree to round-off (measured 3e-16 wheelset, 3e-15 bogie, of a 1e-2 motion), and so do the sampled creep forces
    ``F_y`` (8e-16, 4e-15 relative) and MuJoCo's own accelerations (6e-16, 1e-13 relative)."""
    y0 = _start(mj.n_dof, 1e-3)
    t_eval = np.sort(np.r_[np.linspace(0.0, 1.0, 101), 0.01237, 0.50005])
    got = mj.simulate(y0, t_eval, 40.0)
    expected = reference.simulate(y0, t_eval, 40.0)
    assert got.status is Status.SUCCESS, got.message
    np.testing.assert_array_equal(got.t, t_eval)
    assert got.state_names == expected.state_names
    assert np.max(np.abs(expected.y[:, 0])) < params.lateral.flange_clearance_m  # no flange contact
    assert np.max(np.abs(got.y - expected.y)) <= SAME_STEP_RTOL * np.max(np.abs(expected.y))
    assert got.contact_forces.shape == (t_eval.size, mj.n_wheels)
    force_scale = np.max(np.abs(expected.contact_forces))
    assert np.max(np.abs(got.contact_forces - expected.contact_forces)) <= 1e-12 * force_scale
    acc_scale = np.max(np.abs(expected.accelerations))
    assert np.max(np.abs(got.accelerations - expected.accelerations)) <= 1e-12 * acc_scale


def test_ramp(mj, reference):
    """At zero deceleration the ramp is the constant-speed run bit for bit; with one, ``V(t)`` is read at each
    stage's time as the reference reads it (measured 3e-15 wheelset, 9e-15 bogie, of the motion over 0.5 s)."""
    y0 = _start(mj.n_dof, 1e-3)
    t = np.linspace(0.2, 0.7, 51)
    steady = mj.simulate(y0, t, 60.0, t0=0.2)
    ramp = mj.simulate_ramp(y0, t, 60.0, 0.0)
    np.testing.assert_array_equal(ramp.y, steady.y)
    slowing = mj.simulate_ramp(y0, t, 60.0, 20.0)
    expected = reference.simulate_ramp(y0, t, 60.0, 20.0)
    assert not np.array_equal(slowing.y[-1], steady.y[-1])
    assert np.max(np.abs(slowing.y - expected.y)) <= SAME_STEP_RTOL * np.max(np.abs(expected.y))
    # the sampled forces at the sample's own speed
    force_scale = np.max(np.abs(expected.contact_forces))
    assert np.max(np.abs(slowing.contact_forces - expected.contact_forces)) <= 1e-12 * force_scale


def test_flow_rows_are_independent_and_equal_simulate(mj, kind):
    speed = 70.0 if kind == "bogie" else 40.0
    y0 = _start(mj.n_dof, 5e-3)
    rows = np.vstack([y0, y0 + 1e-6, -y0])
    duration = 0.1 + 0.37e-4  # a partial last step
    both = mj.flow(rows, 0.0, duration, speed)
    assert both.status is Status.SUCCESS, both.message
    for r in range(rows.shape[0]):
        np.testing.assert_array_equal(both.y[r], mj.flow(rows[r][None], 0.0, duration, speed).y[0])
    # simulate's samples on and off the grid do not move the grid: its end is the flow's
    sim = mj.simulate(rows[1], np.array([0.0, 0.05, 0.05003, duration]), speed)
    np.testing.assert_array_equal(sim.y[-1], both.y[1])
    # autonomy (rule A3): the same states from another time origin (the grid's time only differs by round-off)
    later = mj.flow(rows, 2.5, duration, speed)
    np.testing.assert_allclose(later.y, both.y, rtol=0, atol=1e-13 * np.max(np.abs(both.y)))
    # the flow is smooth in its duration: a partial step, not a rounded one
    assert not np.array_equal(mj.flow(rows[:1], 0.0, 0.1, speed).y, both.y[:1])
    # a failure is a status (rule 5); a row that blows up is NaN, the others are kept
    bad = rows.copy()
    bad[1, 0] = np.nan
    assert mj.flow(bad, 0.0, 0.01, speed).status is Status.BLOWUP
    assert mj.simulate(bad[1], np.array([0.0, 0.01]), speed).status is Status.BLOWUP
    wild = rows.copy()
    wild[2, 0] = 99.0  # inside the blow-up bound; the flange's 1.5e8 N then drives y_dot beyond it in one step
    res = mj.flow(wild, 0.0, 0.01, speed)
    assert res.status is Status.BLOWUP and np.all(np.isnan(res.y[2])) and np.all(np.isfinite(res.y[:2]))


def test_compiled_and_python_callbacks_agree(params, kind):
    """The compiled callback and the same law called back into Python give the same run bit for bit (0.05 s at
    70 m/s from 12 mm, on the flange)."""
    y0 = _start(2 if kind == "wheelset" else 6, 12e-3)
    runs = [build_model(params, kind, callback=cb).simulate(y0, np.linspace(0.0, 0.05, 3), 70.0)
            for cb in ("compiled", "python")]
    np.testing.assert_array_equal(runs[0].y, runs[1].y)
    np.testing.assert_array_equal(runs[0].contact_forces, runs[1].contact_forces)


def test_statics_and_linear_modes(mj, reference, params):
    """The centred state with each wheel's load ``N0`` and a zero residual; no modes without a speed; at a speed,
    the finite-difference Jacobian is the reference's exact one to 1e-8 (measured 2e-10 wheelset, 2e-9 bogie) and
    so are the eigenvalues."""
    eq = mj.static_equilibrium()
    assert eq.status is Status.SUCCESS and eq.residual == 0.0
    np.testing.assert_array_equal(eq.q, 0.0)
    np.testing.assert_array_equal(eq.contact_forces, params.lateral.wheel_load_n)
    np.testing.assert_array_equal(mj.equilibrium(55.0), 0.0)
    np.testing.assert_array_equal(mj.vector_field(mj.equilibrium(55.0), 55.0), 0.0)
    with pytest.raises(ComputationError, match="^modes: "):
        mj.linear_modes()
    y_generic = _random_states(mj.n_dof, np.random.default_rng(2), 1)[0]
    for y in (mj.equilibrium(55.0), y_generic):
        jac = mj.vector_field_jacobian_fd(y, 55.0)
        exact = reference.vector_field_jacobian(y, 55.0)
        assert np.max(np.abs(jac - exact)) <= 1e-8 * np.max(np.abs(exact))
    got, expected = mj.linear_modes_at(55.0), reference.linear_modes_at(55.0)
    np.testing.assert_allclose(got.eigenvalues, expected.eigenvalues, rtol=1e-7)
    assert np.all(np.diff(got.frequencies_hz) >= 0.0)


def test_linear_critical_speed_of_the_bogie_is_the_references():
    """The Hopf point ``V_L`` (docs/analyses.md §11.1) from central differences of MuJoCo's vector field against
    the reference's exact Jacobian: measured 45.5583791 m/s both, relative 1.4e-9, within the registry's
    ``critical_speed`` tolerance."""
    params = load_preset("cooperrider")
    got = au.hopf_point(build_model(params, "bogie"), 40.0, 50.0)
    expected = au.hopf_point(reference_ode.build_model(params, "bogie", kinematics="exact"), 40.0, 50.0)
    assert got.status.ok and expected.status.ok
    assert got.jacobian_method == "fd-central"
    assert abs(got.speed - expected.speed) <= TOL.critical_speed * expected.speed
    assert got.frequency_hz == pytest.approx(expected.frequency_hz, rel=TOL.critical_speed)


# -- through flange contact (integration tier) -------------------------------------------------------------

#: The flange-striking runs, per kind: ``(speed [m/s], y1(0) [m], duration [s])``, as Exudyn's test: the bogie
#: hunts at 70 m/s and strikes both flanges; the stiffly held wheelset starts on its flange and leaves it.
FLANGE_RUNS = {"bogie": (70.0, 5e-3, 1.0), "wheelset": (70.0, 12e-3, 0.1)}

#: ``max |MuJoCo - reference| <= C h^2`` through flange contact: the steps straddling a kink (erratic in ``h``,
#: with where the kink falls in the step). Measured ``diff / h^2``: the same as Exudyn's (MuJoCo and Exudyn agree
#: to round-off there, below), 18-52 (bogie), 8-36 (wheelset).
FLANGE_H2_COEFFICIENT = 100.0


@pytest.mark.integration
def test_flange_contact_costs_order_two_at_the_kinks(params, kind):
    """Until the first crossing of the kink MuJoCo is the reference to round-off; after it they differ by ``C h^2``
    (measured at 1e-4 s: bogie 5.2e-7 of a largest end-state entry 0.215 over 1 s, wheelset 1.2e-7 of 0.015)."""
    speed, y1, duration = FLANGE_RUNS[kind]
    n_dof = 2 if kind == "wheelset" else 6
    y0 = _start(n_dof, y1)
    delta = params.lateral.flange_clearance_m
    diffs = []
    for h in (2e-4, 1e-4, 5e-5, 2.5e-5):
        mj = build_model(params, kind, solver=SolverSettings(method="rk4", max_step_s=h))
        reference = reference_ode.build_model(params, kind, kinematics="exact", solver=SolverSettings(max_step_s=h))
        diff = np.max(np.abs(mj.flow(y0[None], 0.0, duration, speed).y[0]
                             - reference.flow(y0[None], 0.0, duration, speed).y[0]))
        assert 1e-10 < diff <= FLANGE_H2_COEFFICIENT * h**2, (h, diff)
        diffs.append(diff)
    assert diffs[-1] < diffs[0] / 8.0  # faster than h over an eighth of the step
    mj = build_model(params, kind)
    reference = reference_ode.build_model(params, kind, kinematics="exact")
    t_eval = np.linspace(0.0, duration, 1001)
    got, expected = mj.simulate(y0, t_eval, speed), reference.simulate(y0, t_eval, speed)
    flanged = [reference.layout.dof_index(f.wheelset, "y") for f in reference.layout.flanges]
    contact = np.abs(expected.y[:, flanged]).max(axis=1) > delta
    first = int(np.argmax(contact != contact[0]))
    assert first > 0
    difference = np.max(np.abs(got.y - expected.y), axis=1)
    assert np.max(difference[:first]) <= SAME_STEP_RTOL * np.max(np.abs(expected.y))
    assert np.max(difference[first:]) > 1e-9


@pytest.mark.integration
def test_mujoco_and_exudyn_step_across_the_kinks_alike(params, kind):
    """The two multibody engines, neither locating the kink, integrate the same kinked right-hand side with the same
    tableau: through flange contact they agree to round-off (measured 6e-16 bogie, 4e-16 wheelset, of a 0.215 and
    0.015 end state), while each differs from the reference by the event location's 5.2e-7 and 1.2e-7. A vote
    between them separates the kink treatment from engine error."""
    import mbs_models.exudyn

    speed, y1, duration = FLANGE_RUNS[kind]
    n_dof = 2 if kind == "wheelset" else 6
    y0 = _start(n_dof, y1)[None]
    mj = build_model(params, kind).flow(y0, 0.0, duration, speed).y[0]
    exudyn = mbs_models.exudyn.build_model(params, kind).flow(y0, 0.0, duration, speed).y[0]
    reference = reference_ode.build_model(params, kind, kinematics="exact").flow(y0, 0.0, duration, speed).y[0]
    scale = np.max(np.abs(reference))
    assert np.max(np.abs(mj - exudyn)) <= SAME_STEP_RTOL * scale
    assert np.max(np.abs(mj - reference)) > 1e3 * SAME_STEP_RTOL * scale


@pytest.mark.integration
def test_one_period_of_the_bogies_hunting_cycle():
    """The reference's stable hunting cycle at 170 km/h (the study's check speed), through flange contact: MuJoCo's
    flow over one period from its section state differs from the reference's by 1.5e-8 (5e-8 of the smallest
    coordinate's range), and MuJoCo's own cycle (shot with central-difference monodromies) has the period to
    1.3e-8, both within the registry's orbit tolerance."""
    params = load_preset("cooperrider")
    speed = 170.0 / 3.6
    mj = build_model(params, "bogie")
    reference = reference_ode.build_model(params, "bogie", kinematics="exact")
    cycle = au.cycle_from_simulation(reference, speed, _start(6, 5e-3), 10.0)
    assert cycle.status.ok, cycle.message
    x0, period = cycle.state, cycle.period_s
    assert np.max(np.abs(x0[:6:2])) > params.lateral.flange_clearance_m  # it strikes the flange
    motion = reference.simulate(x0, np.linspace(0.0, period, 400), speed).y
    got = mj.flow(x0[None], 0.0, period, speed).y[0]
    assert np.max(np.abs(got - motion[-1]) / np.ptp(motion, axis=0)) <= TOL.orbit
    own = au.shoot_cycle(mj, speed, x0, period, monodromy="fd-central")
    assert own.status.ok, own.message
    assert abs(own.period_s - period) <= TOL.orbit * period


# -- refusals --------------------------------------------------------------------------------------------------


def test_bad_input_is_refused_by_name(mj, params, kind):
    y0 = np.zeros(2 * mj.n_dof)
    with pytest.raises(ValueError, match="^speed: "):
        mj.simulate(y0, np.array([0.0, 1.0]), 250.0)
    with pytest.raises(ValueError, match="^speed: "):
        mj.flow(y0[None], 0.0, 1.0, 200.1)
    with pytest.raises(ValueError, match="^speed: "):
        mj.vector_field(y0, np.nan)
    assert mj.vector_field(y0, 199.0).shape == y0.shape  # lateral kinds run to 200 m/s (720 km/h)
    for method in ("rk44", "dopri5", "dop853"):
        with pytest.raises(ValueError, match="^solver.method: the MuJoCo engine supports rk4"):
            build_model(params, kind, solver=SolverSettings(method=method))
    with pytest.raises(ValueError, match="^callback: "):
        build_model(params, kind, callback="symbolic")
    with pytest.raises(ValueError, match="^kinematics: "):
        build_model(params, kind, kinematics="paper")
    with pytest.raises(ValueError, match=r"^lateral: the \w+ model needs a \[lateral\] section"):
        build_model(load_preset("paper"), kind)
    with pytest.raises(ValueError, match="^model: the MuJoCo lateral model builds wheelset and bogie"):
        MujocoLateralModel(load_preset("paper"), "quarter")
    with pytest.raises(ValueError, match="^y0: "):
        mj.simulate(np.zeros(3), np.array([0.0, 1.0]), 40.0)
    with pytest.raises(ValueError, match="^ys: "):
        mj.vector_fields(np.zeros((2, 3)), 40.0)
    with pytest.raises(ValueError, match="^t_eval: "):
        mj.simulate(y0, np.array([1.0, 0.5]), 40.0)
    with pytest.raises(ValueError, match="^speed: "):
        mj.simulate_ramp(y0, np.linspace(0.0, 10.0, 3), 60.0, 10.0)  # would reach -40 m/s
    with pytest.raises(ValueError, match="^deceleration: "):
        mj.simulate_ramp(y0, np.linspace(0.0, 1.0, 3), 60.0, np.nan)
    with pytest.raises(ValueError, match="^duration: "):
        mj.flow(y0[None], 0.0, -1.0, 40.0)
