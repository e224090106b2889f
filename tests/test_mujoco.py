"""The MuJoCo wagon (mbs_models/mujoco/) against the definitions and the reference/exact wagon.

Its force laws are its own (docs/model.md, not the other engines' code): they are checked here against the one
definition in ``wagon.contact`` and ``wagon.track``. Its static state, modes and motion are checked against the
reference with exact kinematics within the registry's engine tolerances: what is left is engine error (MuJoCo's RK4
and the reference's RK4 have the same tableau on the same grid, so it is round-off).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import reference_ode
from comparison.pipeline.registry import engine_spec
from mbs_models.mujoco import MujocoModel, build_model
from mbs_models.mujoco import forces as mjf
from mbs_models.mujoco.engine import DEFAULT_SOLVER
from wagon.contact import hertz_force
from wagon.model import SolverSettings
from wagon.parameters import load_preset
from wagon.track import irregularity, profile_irregularity

TOL = engine_spec("mujoco").tolerances
SPEED = 100 / 3.6


def _range_error(a: np.ndarray, b: np.ndarray, n: int) -> float:
    """Largest coordinate difference of two runs relative to the reference's range of motion."""
    return float(np.max(np.abs(a[:, :n] - b[:, :n])) / np.max(np.ptp(b[:, :n], axis=0)))


# -- the force laws, against the one definition --------------------------------------------------------


def test_hertz_law_is_the_definitions():
    g = load_preset("paper").hertz_coefficient
    for delta in (-1e-5, 0.0, 1e-7, 3.3e-5, 9.2e-5, 4e-4):
        for scale in (1.0, 0.5):
            assert mjf.hertz(delta, scale, g) == pytest.approx(scale * hertz_force(delta, g), rel=1e-15, abs=0.0)


def _one_contact(row: mjf.ContactRow, dx: float = 1.0) -> np.ndarray:
    return mjf.pack(2, 1, 4.2e-8, dx, (), (row,))


def test_cosine_rail_is_the_definitions():
    depth, wavelength, offset = 0.01, 9.6, 1.8
    ud = _one_contact(mjf.ContactRow(0, 1, 1.0, offset, 0.0, depth, wavelength))
    row = int(ud[mjf.H_CONTACTS])
    for t in (0.0, 0.05, 0.0648, 0.1, 0.37, 2.0):
        x = SPEED * t - offset
        assert mjf.rail_dip(ud, row, x) == pytest.approx(irregularity(t, SPEED, offset, depth, wavelength),
                                                         rel=1e-14, abs=1e-18)


def test_profile_rail_is_the_definitions_interpolant():
    rng = np.random.default_rng(3)
    values, dx = rng.normal(0.0, 2e-3, 200), 0.25
    ud = _one_contact(mjf.ContactRow(0, 1, 1.0, 0.0, profile_m=values), dx)
    row = int(ud[mjf.H_CONTACTS])
    for t in (0.0, 0.0031, 0.5, 1.7, 1.78):
        x = SPEED * t
        assert mjf.rail_dip(ud, row, x) == pytest.approx(profile_irregularity(t, SPEED, 0.0, dx, values), rel=1e-14,
                                                         abs=1e-18)
    assert np.isnan(mjf.rail_dip(ud, row, 10.0 * values.size * dx))


# -- the compiled callback and MuJoCo's data -----------------------------------------------------------


def test_mjdata_layout_is_the_pinned_ones():
    assert mjf.mjdata_word_offsets() == mjf.MJDATA_WORDS


def test_a_changed_mjdata_layout_is_refused_naming_the_version(monkeypatch):
    monkeypatch.setitem(mjf.MJDATA_WORDS, "cvel", mjf.MJDATA_WORDS["cvel"] + 1)
    mjf.check_mjdata_layout.cache_clear()
    try:
        with pytest.raises(RuntimeError, match=rf"mujoco {mujoco.__version__}: its mjData layout"):
            mjf.check_mjdata_layout()
    finally:
        monkeypatch.undo()
        mjf.check_mjdata_layout.cache_clear()
        mjf.check_mjdata_layout()


def test_the_callback_leaves_another_mujoco_model_alone():
    """The passive callback is a global of the library: a model without the wagon's userdata falls freely."""
    build_model(load_preset("paper"), "quarter")  # installs the wagon's callback
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><option integrator="RK4" timestep="0.001"/><worldbody><body><joint type="slide" axis="0 0 1"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>')
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=100)
    assert d.qpos[0] == pytest.approx(-0.5 * 9.81 * 0.1**2, rel=1e-12)


def test_python_and_compiled_callbacks_agree():
    p = load_preset("paper")
    compiled, python = build_model(p, "quarter"), build_model(p, "quarter", callback="python")
    y0 = compiled.static_equilibrium().state()
    t = np.linspace(0.0, 0.05, 6)
    a, b = compiled.simulate(y0, t, SPEED), python.simulate(y0, t, SPEED)
    assert a.status.ok and b.status.ok
    np.testing.assert_allclose(a.y, b.y, rtol=0.0, atol=1e-15)
    np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=1e-14)


# -- against the reference with exact kinematics --------------------------------------------------------


@pytest.mark.parametrize("kind", ["quarter", "half", "full"])
def test_static_state_and_modes_agree_with_the_reference(kind):
    p = load_preset("paper")
    mj, ref = build_model(p, kind), reference_ode.build_model(p, kind, kinematics="exact")
    a, b = mj.static_equilibrium().checked(), ref.static_equilibrium().checked()
    assert np.max(np.abs(a.q - b.q)) / np.max(np.abs(b.q)) <= TOL.static
    assert np.max(np.abs(a.contact_forces - b.contact_forces)) / np.max(b.contact_forces) <= TOL.static
    ma, mb = mj.linear_modes(), ref.linear_modes()
    assert np.max(np.abs(ma.frequencies_hz - mb.frequencies_hz) / mb.frequencies_hz) <= TOL.modes_frequency
    assert np.max(np.abs(ma.damping_ratios - mb.damping_ratios)) <= TOL.modes_damping


@pytest.mark.parametrize(("preset", "kind"), [
    ("paper", "quarter"), ("paper", "half"),
    # the contacts open on the large dip: the non-smooth Hertz law on the same grid
    ("empty-wagon-large-irregularity", "quarter"),
    # rails out of phase: roll, and the exact kinematics' roll-pitch coupling
    ("paper-antiphase-rails", "full"),
    ("paper-fra-5", "half"),
])
def test_a_run_agrees_with_the_reference(preset, kind):
    p = load_preset(preset)
    mj, ref = build_model(p, kind), reference_ode.build_model(p, kind, kinematics="exact")
    y0 = ref.static_equilibrium().state()
    t = np.linspace(0.0, 2.0, 401)
    a, b = mj.simulate(y0, t, SPEED), ref.simulate(y0, t, SPEED)
    assert a.status.ok and b.status.ok
    n = mj.n_dof
    assert _range_error(a.y, b.y, n) <= TOL.time_history
    assert np.max(np.abs(a.contact_forces - b.contact_forces)) / np.max(b.contact_forces) <= TOL.time_history
    # MuJoCo's own accelerations at each sample (its mass matrix and bias forces), not a difference quotient
    assert np.max(np.abs(a.accelerations - b.accelerations)) / np.max(np.abs(b.accelerations)) <= 1e-6


def test_off_grid_samples_keep_the_grid():
    """A sample between grid points is a partial step; the next sample is as if it had not been taken."""
    p = load_preset("empty-wagon-large-irregularity")
    mj = build_model(p, "quarter")
    y0 = mj.static_equilibrium().state()
    period = mj.track.period(SPEED)
    on = mj.simulate(y0, np.array([period, 2 * period]), SPEED)
    both = mj.simulate(y0, np.array([period, 1.37 * period, 2 * period]), SPEED)
    np.testing.assert_array_equal(on.y[-1], both.y[-1])


def test_flow_is_the_simulation_and_rows_do_not_interact():
    p = load_preset("paper")
    mj = build_model(p, "half")
    y0 = mj.static_equilibrium().state()
    period = mj.track.period(SPEED)
    rows = np.stack([y0, y0 + 1e-4, y0 - 2e-4])
    together = mj.flow(rows, 0.0, period, SPEED)
    alone = mj.flow(rows[1:2], 0.0, period, SPEED)
    run = mj.simulate(rows[0], np.array([period]), SPEED)
    np.testing.assert_array_equal(together.y[1], alone.y[0])
    np.testing.assert_array_equal(together.y[0], run.y[-1])


def test_rk4_converges_at_order_four():
    """MuJoCo's RK4 against the reference's DOP853 at rtol 1e-12 over one forcing period: error ∝ h^4."""
    p = load_preset("paper")
    ref = reference_ode.build_model(p, "quarter", kinematics="exact",
                                    solver=SolverSettings(method="dop853", rtol=1e-12, atol=1e-14))
    y0 = ref.static_equilibrium().state()
    period = ref.track.period(SPEED)
    exact = ref.flow(y0[None, :], 0.0, period, SPEED).y[0]
    steps = np.array([4e-4, 2e-4, 1e-4])
    errors = []
    for h in steps:
        mj = build_model(p, "quarter", solver=SolverSettings(method="rk4", max_step_s=float(h)))
        errors.append(np.max(np.abs(mj.flow(y0[None, :], 0.0, period, SPEED).y[0] - exact)))
    used = np.array([period / np.ceil(period / h - 1e-9) for h in steps])
    order = np.polyfit(np.log(used), np.log(errors), 1)[0]
    assert 3.7 < order < 4.3, (order, errors)


# -- refusals -------------------------------------------------------------------------------------------


def test_refusals_name_the_field():
    p = load_preset("paper")
    with pytest.raises(ValueError, match="kinematics: the MuJoCo engine has exact"):
        build_model(p, "quarter", kinematics="paper")
    with pytest.raises(ValueError, match="solver.method: the MuJoCo engine supports rk4"):
        build_model(p, "quarter", solver=SolverSettings(method="rk44"))
    with pytest.raises(ValueError, match="callback: expected one of compiled, python"):
        build_model(p, "quarter", callback="c")
    # the vertical kinds' class refuses a lateral layout by name (build_model gives those to MujocoLateralModel)
    with pytest.raises(ValueError, match="model: mujoco supports bodies in"):
        MujocoModel(load_preset("cooperrider"), "bogie", DEFAULT_SOLVER)
