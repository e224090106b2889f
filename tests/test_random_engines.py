"""The random track in both engines (issue 11 item 1, docs/model.md §3.3): one stored profile, one interpolant.

Both engines read the profile of ``wagon.random_track`` through ``wagon.track.profile_irregularity`` (linear
interpolation on the stored grid): the reference compiled, Exudyn through symbolic variables a pre-step
function sets (or a Python callback). These tests check what each wheel sees, that the engines agree on a
10 s run as closely as on the cosine track, that the track is flat before x = 0, that runs past the profile's
end are refused, and that the cosine path still evaluates the one cosine formula.
"""

import math

import numpy as np
import pytest

from comparison.pipeline.registry import build_model
from mbs_models.exudyn.engine import build_model as build_exudyn
from wagon.contact import hertz_compression, hertz_force
from wagon.model import Status
from wagon.parameters import load_preset
from wagon.track import RandomTrack, irregularity, profile_irregularity, profile_irregularity_rate

SPEED = 100.0 / 3.6


@pytest.fixture(scope="module")
def random_params():
    return load_preset("paper").replace({"track.kind": "random", "track.spectrum": "fra-5", "track.seed": 3})


def _wheel_z(model, y: np.ndarray) -> np.ndarray:
    """Each contact's wheelset coordinate, shape (k, n_wheels) [m]."""
    idx = [model.layout.dof_index(c.wheelset, "z") for c in model.layout.contacts]
    return np.atleast_2d(y)[:, idx]


def test_profile_interpolant_is_the_profiles_eta_bit_for_bit(random_params):
    model = build_model("reference", random_params, "quarter")
    profile = model.track.profile
    x = np.concatenate([[-3.0, 0.0], np.linspace(0.0, 400.0, 4001) + 0.013, [profile.length_m]])
    scalar = np.array([profile_irregularity(xi, 1.0, 0.0, profile.dx_m, profile.vertical_m) for xi in x])
    assert np.array_equal(scalar, profile.eta(x))
    # the rate is the slope of the same interpolant inside each segment
    t = np.array([3.01, 5.52, 7.77])
    h = 1e-6
    fd = [(profile_irregularity(ti + h, SPEED, 1.8, profile.dx_m, profile.vertical_m)
           - profile_irregularity(ti - h, SPEED, 1.8, profile.dx_m, profile.vertical_m)) / (2 * h) for ti in t]
    rate = [profile_irregularity_rate(ti, SPEED, 1.8, profile.dx_m, profile.vertical_m) for ti in t]
    np.testing.assert_allclose(rate, fd, rtol=1e-6)
    assert math.isnan(profile_irregularity(1.0, 1.0, -profile.length_m, profile.dx_m, profile.vertical_m))


@pytest.mark.parametrize("engine", ["reference", "exudyn"])
def test_every_wheel_sees_the_stored_profile_at_the_contact(engine, random_params):
    """The wheel force of each sample is Hertz of ``z_w - eta_i(t)`` with eta from the one stored profile."""
    model = build_model(engine, random_params, "half")
    again = build_model(engine, random_params, "half")
    assert isinstance(model.track, RandomTrack)
    assert np.array_equal(model.track.profile.vertical_m, again.track.profile.vertical_m)  # the seed, bit for bit
    t = np.linspace(1.0, 1.5, 51)
    traj = model.simulate(model.static_equilibrium().state(), t, SPEED)
    assert traj.status is Status.SUCCESS, traj.message
    g = random_params.hertz_coefficient
    eta_seen = _wheel_z(model, traj.y) - np.vectorize(hertz_compression)(traj.contact_forces, g)
    eta_track = np.array([model.track.wheel_eta(ti, SPEED) for ti in t])
    assert np.ptp(eta_track) > 1e-4  # the wheels are on the irregularity, and they see different parts of it
    # round-off of delta = G F^(2/3) on a ~0.7 mm compression (measured < 3e-19 m)
    np.testing.assert_allclose(eta_seen, eta_track, rtol=0, atol=1e-16)


@pytest.mark.integration
@pytest.mark.parametrize("model_kind", ["quarter", "half"])
def test_engines_agree_on_a_ten_second_random_track_run(model_kind, random_params):
    t = np.linspace(0.0, 10.0, 2001)
    runs = {}
    for engine in ("reference", "exudyn"):
        m = build_model(engine, random_params, model_kind, kinematics="exact")
        runs[engine] = m.simulate(m.static_equilibrium().state(), t, SPEED)
        assert runs[engine].status is Status.SUCCESS, runs[engine].message
    ref, exu = runs["reference"], runs["exudyn"]
    n = ref.y.shape[1] // 2
    error = np.max(np.abs(exu.y[:, :n] - ref.y[:, :n]), axis=0) / np.ptp(ref.y[:, :n], axis=0)
    # the bound of the planar cosine runs (tests/test_mbs_crossval.py: 1e-6 of the range); the same RK4 on the
    # same grid h = max_step_s, the same interpolant: measured 5e-13 (quarter) and 3e-13 (half)
    assert np.all(error < 1e-6), error
    forces = np.max(np.abs(exu.contact_forces - ref.contact_forces)) / np.max(ref.contact_forces)
    assert forces < 1e-6, forces


def test_exudyn_python_and_symbolic_profile_functions_agree(random_params):
    t = np.linspace(0.0, 1.0, 201)
    runs = []
    for cf in ("symbolic", "python"):
        m = build_exudyn(random_params, "quarter", contact_function=cf)
        runs.append(m.simulate(m.static_equilibrium().state(), t, SPEED))
    n = runs[0].y.shape[1] // 2
    error = np.max(np.abs(runs[0].y[:, :n] - runs[1].y[:, :n]), axis=0) / np.ptp(runs[1].y[:, :n], axis=0)
    assert np.all(error < 1e-9), error  # the same interpolant twice; measured ~1e-12


@pytest.mark.parametrize("engine", ["reference", "exudyn"])
def test_flat_before_the_section(engine, random_params):
    """Before a wheel reaches x = 0 its rail is flat: at t = 0 every wheel carries its static load exactly."""
    model = build_model(engine, random_params, "half")
    eq = model.static_equilibrium()
    traj = model.simulate(eq.state(), np.array([0.0]), SPEED)
    assert np.array_equal(traj.contact_forces[0], eq.contact_forces)
    assert np.all(model.track.wheel_eta(-1.0, SPEED) == 0.0)
    # the rear wheels (s_i > 0) still on flat track at t > 0
    t = 0.5 * model.track.wheel_offsets_m[1] / SPEED
    assert model.track.wheel_eta(t, SPEED)[1] == 0.0


@pytest.mark.parametrize("engine", ["reference", "exudyn"])
def test_a_run_past_the_profiles_end_is_refused_before_integrating(engine, random_params):
    model = build_model(engine, random_params, "quarter")
    y0 = model.static_equilibrium().state()
    end = model.track.profile.length_m / SPEED
    with pytest.raises(ValueError, match="t_eval: the random profile ends"):
        model.simulate(y0, np.array([0.0, end + 1.0]), SPEED)
    with pytest.raises(ValueError, match="t_eval: the random profile ends"):
        model.flow(y0[None, :], end - 0.5, 1.0, SPEED)


def test_exudyn_refuses_a_step_that_passes_a_grid_step(random_params):
    from wagon.model import SolverSettings

    model = build_exudyn(random_params, "quarter", solver=SolverSettings(method="rk44", max_step_s=0.02))
    with pytest.raises(ValueError, match="solver.max_step_s"):
        model.simulate(model.static_equilibrium().state(), np.array([0.0, 0.1]), SPEED)


def test_the_cosine_path_evaluates_the_one_cosine_formula():
    """The reference's cosine kernels still call wagon.track.irregularity: the forces are that formula's, bit for
    bit."""
    params = load_preset("paper")
    model = build_model("reference", params, "half")
    y = model.static_equilibrium().state()
    tr = params.track
    for t in (0.0, 0.3, 1.7):
        expected = [
            hertz_force(y[d] - irregularity(t, SPEED, s, tr.irregularity_depth_m, tr.irregularity_wavelength_m),
                        params.hertz_coefficient)
            for d, s in zip(model.topology.wheel_dofs, model.track.wheel_offsets_m, strict=True)
        ]
        assert model.contact_forces(t, y, SPEED).tolist() == expected
