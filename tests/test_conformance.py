"""One conformance test every registered model passes: the numbered rules of ``wagon.model.Model``.

Runs on every engine in the registry, every model kind it builds, and every kinematics it supports; a model without
wheels (tests/test_toy_kind.py) passes the same rules, its static state unloaded and its motion a free vibration.
"""

import numpy as np
import pytest

from comparison.pipeline.registry import ENGINES, build_model
from wagon.layout import NAMING_PRESETS
from wagon.model import AutonomousModel, LinearModes, Model, SolverSettings, Status, n_wheels, state_names
from wagon.parameters import WagonParameters, load_preset

CASES = [(e, m, k) for e, spec in ENGINES.items() for m in spec.models for k in spec.kinematics]
#: The full wagon's cases (17 DOF; an Exudyn step costs several half wagons') run in the
#: integration tier; the quarter and half cases check every rule in the default run.
TIERED_CASES = [pytest.param(c, marks=pytest.mark.integration) if c[1] == "full" else c for c in CASES]
SPEED = 100 / 3.6  # m/s, the paper's headline speed (below the lateral presets' critical speeds: centred running
# is stable there)


def _params(model: str) -> WagonParameters:
    """The preset a kind is checked with: the paper's wagon, or a lateral kind's own (it needs ``[lateral]``)."""
    return load_preset(NAMING_PRESETS.get(model, "paper"))


def _modes(model: Model) -> LinearModes:
    """A model's linear modes: about static equilibrium, or, for an autonomous one (its linearisation depends on the
    speed), about its steady motion at :data:`SPEED`."""
    return model.linear_modes_at(SPEED) if isinstance(model, AutonomousModel) else model.linear_modes()


def _unforced(model: Model) -> bool:
    """Nothing forces the model from its static state: no wheel on an irregularity (a toy without wheels, or a
    lateral kind on perfect track)."""
    return not model.n_wheels or model.track.period(SPEED) is None


@pytest.fixture(scope="module", params=TIERED_CASES, ids=lambda c: "-".join(c))
def case(request):
    engine, model, kin = request.param
    return build_model(engine, _params(model), model, kinematics=kin)


def test_rule_1_names_and_shapes(case):
    assert isinstance(case, Model)
    assert case.state_names == state_names(case.model)
    assert case.n_dof == len(case.state_names) // 2
    assert case.n_wheels == n_wheels(case.model)


def test_rule_2_static_equilibrium(case):
    eq = case.static_equilibrium()
    # docs/model.md §3.4: residual below 1e-9 of the weights
    assert eq.residual < 1e-9
    assert eq.q.shape == (case.n_dof,) and eq.contact_forces.shape == (case.n_wheels,)
    if case.n_wheels:
        # every wheel loaded (by the weight, or a lateral kind's constant wheel load)
        assert np.all(eq.contact_forces > 0.0)
    if case.layout.weighted:
        assert eq.q[0] > 0.0  # displacements downward (gravity positive down)
    else:
        # no weight (the horizontal plane): the spring-dampers rest unstressed, at the reference
        np.testing.assert_array_equal(eq.q, 0.0)


def test_rule_3_linear_modes_sorted(case):
    modes = _modes(case)
    assert modes.frequencies_hz.shape == (case.n_dof,)
    assert np.all(np.diff(modes.frequencies_hz) >= 0.0)
    # creep damps a lateral kind's modes like 1 / V: some are overdamped (real eigenvalues, zeta = 1) at low speed
    overdamped_allowed = isinstance(case, AutonomousModel)
    assert np.all((modes.damping_ratios > 0.0)
                  & ((modes.damping_ratios <= 1.0) if overdamped_allowed else (modes.damping_ratios < 1.0)))


def test_rule_4_simulate_hits_t_eval_and_is_pure(case):
    y0 = _start(case)
    t_eval = np.array([0.0, 0.0137, 0.1, 0.2503, 0.4])
    a = case.simulate(y0, t_eval, SPEED)
    b = case.simulate(y0, t_eval, SPEED)
    assert a.status is Status.SUCCESS, a.message
    np.testing.assert_array_equal(a.t, t_eval)
    assert a.y.shape == (t_eval.size, 2 * case.n_dof)
    assert a.contact_forces.shape == (t_eval.size, case.n_wheels)
    np.testing.assert_array_equal(a.y, b.y)  # rule 4/8: no hidden state between calls
    np.testing.assert_allclose(a.y[0], y0, rtol=0, atol=1e-14)
    if case.layout.weighted:
        assert np.all(a.contact_forces >= 0.0)  # normal forces (a lateral kind's are creep forces, of either sign)


def test_rule_4_flat_track_keeps_static_state(case):
    flat = build_model(
        case.engine,
        _params(case.model).replace({"track.irregularity_depth_m": 0.0}),
        case.model,
        kinematics=case.kinematics,
    )
    y0 = flat.static_equilibrium().state()
    traj = flat.simulate(y0, np.array([0.0, 0.5]), SPEED)
    # static residual 1e-9 of the weights over 0.5 s gives drifts far below 1 nm
    np.testing.assert_allclose(traj.y[-1], y0, rtol=0, atol=1e-9)


def test_rule_5_failure_is_a_status(case):
    y0 = case.static_equilibrium().state()
    y0[0] = np.nan
    traj = case.simulate(y0, np.array([0.0, 0.1]), SPEED)
    assert traj.status is Status.BLOWUP
    res = case.flow(y0[None, :], 0.0, 0.1, SPEED)
    assert res.status is Status.BLOWUP


def test_rule_6_flow_rows_are_independent_and_match_simulate(case):
    y0 = case.static_equilibrium().state()
    y1 = y0.copy()
    y1[case.n_dof] += 1e-3  # a car-body velocity kick
    T = 10.8 / SPEED
    both = case.flow(np.vstack([y0, y1]), 0.0, T, SPEED)
    one = case.flow(y1[None, :], 0.0, T, SPEED)
    assert both.status is Status.SUCCESS
    np.testing.assert_array_equal(both.y[1], one.y[0])
    sim = case.simulate(y0, np.array([0.0, T]), SPEED)
    # flow and simulate use the same steps; identical up to rounding of the step sequence
    np.testing.assert_allclose(both.y[0], sim.y[-1], rtol=0, atol=1e-12 * (1 + np.abs(sim.y[-1])).max())


def test_rule_7_invalid_speed_raises_before_integrating(case):
    y0 = case.static_equilibrium().state()
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="speed"):
            case.simulate(y0, np.array([0.0, 0.1]), bad)


def test_rule_6_invalid_flow_inputs_raise_by_name(case):
    """Every engine's ``flow`` refuses a wrong row shape, a non-finite start time and a negative or non-finite
    duration before integrating, naming the input (one check, ``wagon.model.flow_inputs``)."""
    y0 = case.static_equilibrium().state()
    for rows, t0, duration, field in ((y0[None, :-1], 0.0, 0.1, "y0s"), (np.zeros((1, 2, 3)), 0.0, 0.1, "y0s"),
                                      (np.zeros((0, y0.size)), 0.0, 0.1, "y0s"),
                                      (y0[None, :], np.nan, 0.1, "t0"), (y0[None, :], np.inf, 0.1, "t0"),
                                      (y0[None, :], 0.0, -0.1, "duration"), (y0[None, :], 0.0, np.nan, "duration")):
        with pytest.raises(ValueError, match=f"^{field}: expected"):
            case.flow(rows, t0, duration, SPEED)


#: Sample spacing of the acceleration checks [s], and the integrator step they run with: 1e-5 s puts the
#: integration error of the sampled velocities (RK4 at h w = 0.2 on the 325 Hz wheelset modes would leave
#: 1e-4 of the range in their central difference, measured) far below the difference's own O(dt^2) error.
ACCEL_DT_S = 1.0e-4
ACCEL_MAX_STEP_S = 1.0e-5


def _fine(case) -> Model:
    """``case`` with its engine's default integrator at :data:`ACCEL_MAX_STEP_S`."""
    method = ENGINES[case.engine].methods[0]
    return build_model(case.engine, _params(case.model), case.model, kinematics=case.kinematics,
                       solver=SolverSettings(method=method, max_step_s=ACCEL_MAX_STEP_S))


def _accel_window(model) -> np.ndarray:
    """201 samples ``ACCEL_DT_S`` apart, once every wheel is on the irregularity (the forcing is smooth); from 0.05 s
    on a track that does not force."""
    on = model.track.periodic_from_s(SPEED)
    return (0.0 if on is None else on) + 0.05 + ACCEL_DT_S * np.arange(201)


#: Velocity given to every coordinate of a model the track does not force (no wheel) [m/s, rad/s], so it moves.
FREE_VIBRATION_KICK = 1.0e-2


def _start(model) -> np.ndarray:
    """Static equilibrium; a model that nothing forces (:func:`_unforced`) starts from it with every velocity kicked."""
    y0 = model.static_equilibrium().state()
    if _unforced(model):
        y0[model.n_dof:] += FREE_VIBRATION_KICK
    return y0


def test_accelerations_are_the_derivative_of_the_sampled_velocities(case):
    model = _fine(case)
    t = _accel_window(model)
    traj = model.simulate(_start(model), t, SPEED)
    assert traj.status is Status.SUCCESS, traj.message
    n = model.n_dof
    assert traj.accelerations.shape == (t.size, n)
    a, v = traj.accelerations, traj.qdot
    scale = np.ptp(a, axis=0)
    # a coordinate the forcing does not excite (the full wagon's roll on identical rails) stays still exactly
    still = scale == 0.0
    assert not np.all(still) and np.all(a[:, still] == 0.0) and np.all(v[:, still] == 0.0)
    a, v, scale = a[:, ~still], v[:, ~still], scale[~still]

    def central_error(k: int) -> np.ndarray:
        """max_t |(v(t + k dt) - v(t - k dt)) / (2 k dt) - a(t)| / range(a), per coordinate."""
        fd = (v[2 * k :] - v[: -2 * k]) / (2 * k * ACCEL_DT_S)
        return np.max(np.abs(fd - a[k:-k]), axis=0) / scale

    fine, coarse = central_error(1), central_error(2)
    # second order: halving the spacing divides the error by 4 in every coordinate ...
    assert np.all((coarse / fine > 3.0) & (coarse / fine < 5.0)), (coarse, fine)
    # ... and it is the difference's own: dt^2 / 6 |a''| <= (w dt)^2 / 6 of the range for motion at the
    # highest natural frequency w (the wheelsets', 2 pi 325 Hz: 7e-3; measured up to 3e-3 in this transient)
    w_max = 2.0 * np.pi * float(np.max(_modes(model).frequencies_hz))
    assert np.all(fine < (w_max * ACCEL_DT_S) ** 2 / 6.0), (fine, w_max)


def test_accelerations_of_a_failed_run_match_its_samples(case):
    y0 = case.static_equilibrium().state()
    y0[0] = np.nan
    traj = case.simulate(y0, np.array([0.0, 0.1]), SPEED)
    assert traj.status is Status.BLOWUP
    assert traj.accelerations.shape == (traj.t.size, case.n_dof)


#: (model, kinematics) pairs that more than one engine runs: their accelerations on the same run must agree.
SHARED = sorted({(m, k) for _, m, k in CASES if sum((m, k) == (mm, kk) for _, mm, kk in CASES) > 1})


@pytest.mark.parametrize(("model", "kinematics"),
                         [pytest.param(*c, marks=pytest.mark.integration) if c[0] == "full" else c for c in SHARED],
                         ids=lambda x: str(x))
def test_engines_agree_on_the_accelerations_of_the_same_run(model, kinematics):
    engines = [e for e, m, k in CASES if (m, k) == (model, kinematics)]
    runs = {}
    for e in engines:
        m = build_model(e, _params(model), model, kinematics=kinematics)
        t = _accel_window(m)
        runs[e] = m.simulate(_start(m), t, SPEED)
        assert runs[e].status is Status.SUCCESS, runs[e].message
    base, *others = engines
    # a coordinate that stays exactly still (the full model's roll on identical rails) has no range: its
    # accelerations are compared absolutely (both engines give exactly 0 there)
    ptp = np.ptp(runs[base].accelerations, axis=0)
    scale = np.where(ptp > 0.0, ptp, 1.0)
    for e in others:
        # the states agree to ~1e-13 m (the engines' cross-validation); the stiff wheelset modes amplify
        # that in the accelerations to ~1e-9 of their range (measured, quarter and half, 100 km/h)
        diff = np.max(np.abs(runs[e].accelerations - runs[base].accelerations), axis=0) / scale
        assert np.all(diff < 1.0e-7), (e, base, diff)
