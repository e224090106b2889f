"""The full 3D wagon on the random track, both engines (issue 11 item 1, docs/model.md §3.3).

The stored profile has a left and a right rail (vertical ± b × cross level, wagon/random_track.py); each wheel of
the full wagon reads its own rail through the one interpolant, ``wagon.track.profile_irregularity``: the
reference compiled (a ``FullSystem`` table row per rail), Exudyn through the pre-step segment variables of the
planar random track. These tests check what each wheel sees, that the engines agree on a 5 s run as closely as
on the planar random track, that RK4 and DOP853 converge to each other at RK4's order, and that on a profile
whose two rails are identical the full wagon is the half wagon with roll exactly 0.

No parameter sets the cross level to zero, so the identical-rails runs put a ``TrackProfile`` with
``left = right = vertical`` under the model: the reference through ``reference_ode.full.system_of`` (what
``ReferenceModel`` builds its system with) and its compiled RK4, Exudyn through ``ExudynModel.track``.
"""

import json

import numpy as np
import pytest

import mbs_models.exudyn
import reference_ode
from comparison.pipeline.registry import build_model
from reference_ode import full, full_kernels, kernels, packing
from reports import cli
from wagon.contact import hertz_compression
from wagon.model import SolverSettings, Status
from wagon.parameters import load_preset
from wagon.random_track import TrackProfile
from wagon.track import RandomTrack
from wagon.units import kmh_to_m_s

#: The full wagon on random track in both engines: minutes of 3D integration.
pytestmark = pytest.mark.integration

SPEED = kmh_to_m_s(100.0)
T_RUN = np.linspace(0.0, 5.0, 1001)


@pytest.fixture(scope="module")
def params():
    return load_preset("paper").replace({"track.kind": "random", "track.spectrum": "fra-5", "track.seed": 3})


@pytest.fixture(scope="module")
def runs(params):
    """5 s at 100 km/h from static equilibrium on each engine (reference/exact: the same RK4 grid as RK44)."""
    out = {}
    for engine in ("reference", "exudyn"):
        model = build_model(engine, params, "full", kinematics="exact")
        traj = model.simulate(model.static_equilibrium().state(), T_RUN, SPEED)
        assert traj.status is Status.SUCCESS, traj.message
        out[engine] = (model, traj)
    return out


def _identical_rails(track: RandomTrack) -> RandomTrack:
    """``track`` with both rails the centre line (cross level zero); its centre line is the original's bit for bit."""
    p = track.profile
    flat_cross = TrackProfile(p.x_m, p.vertical_m, p.vertical_m, p.spectrum, p.seed, p.band_m)
    assert np.array_equal(flat_cross.vertical_m, p.vertical_m)  # (v + v) / 2 == v exactly
    return RandomTrack(flat_cross, track.wheel_offsets_m, track.wheel_rails)


def _eta_seen(model, traj) -> np.ndarray:
    """Each contact's rail height from the motion: ``u_contact - delta``, ``delta`` from the wheel force [m].

    Exact kinematics: the contact point ``(0, y)`` of a wheelset in bounce and roll moves down by
    ``z + y sin(phi)``; the force ``F = c (delta / G)^(3/2)`` (``c`` the contact's hertz_scale) gives ``delta``.
    """
    lay = model.layout
    g = model.params.hertz_coefficient
    out = np.empty_like(traj.contact_forces)
    for i, c in enumerate(lay.contacts):
        z = traj.y[:, lay.dof_index(c.wheelset, "z")]
        phi = traj.y[:, lay.dof_index(c.wheelset, "roll")]
        delta = np.array([hertz_compression(f / c.hertz_scale, g) for f in traj.contact_forces[:, i]])
        out[:, i] = z + c.point.y_m * np.sin(phi) - delta
    return out


def _roll_columns(model) -> list[int]:
    return [i for i, n in enumerate(model.layout.dof_names) if n.endswith("roll")]


def test_the_full_wagons_wheels_run_on_the_left_and_right_rails(runs):
    model, _ = runs["reference"]
    track = model.track
    assert isinstance(track, RandomTrack)
    assert track.wheel_rails == ("left", "right") * 4
    t = np.linspace(4.0, 5.0, 11)
    x = SPEED * t[:, None] - np.asarray(track.wheel_offsets_m)[None, :]
    expected = np.array([[float(track.eta(xi, r)) for xi, r in zip(row, track.wheel_rails, strict=True)] for row in x])
    got = np.array([track.wheel_eta(ti, SPEED) for ti in t])
    np.testing.assert_array_equal(got, expected)
    p = track.profile
    np.testing.assert_array_equal(p.rail_m("left"), p.left_m)
    np.testing.assert_array_equal(p.rail_m("right"), p.right_m)


@pytest.mark.parametrize("engine", ["reference", "exudyn"])
def test_every_wheel_sees_its_own_rail_of_the_stored_profile(engine, runs):
    """The rail height under each wheel, recovered from its force, is the stored profile's on that wheel's rail."""
    model, traj = runs[engine]
    assert np.all(traj.contact_forces > 0.0)  # FRA 5 at 100 km/h: in contact throughout, so delta is defined
    seen = _eta_seen(model, traj)
    expected = np.array([model.track.wheel_eta(ti, SPEED) for ti in traj.t])
    # round-off of delta = G (F/c)^(2/3) on a ~0.5 mm compression and of z + y sin(phi) (measured < 1e-18 m)
    np.testing.assert_allclose(seen, expected, rtol=0.0, atol=1e-15)
    # left and right differ by the cross level: the wheels of a pair see different heights
    assert np.max(np.abs(expected[:, 0::2] - expected[:, 1::2])) > 1e-4


def test_engines_agree_on_a_five_second_full_random_track_run(runs):
    """Pure engine error: the same RK4 grid h = max_step_s and the same interpolant in both engines."""
    (ref_model, ref), (_, exu) = runs["reference"], runs["exudyn"]
    n = ref_model.n_dof
    error = np.max(np.abs(exu.y - ref.y), axis=0) / np.ptp(ref.y, axis=0)
    print(f"full, random track, 5 s: max |dq|/range {error[:n].max():.3g}, |dv|/range {error[n:].max():.3g}")
    # the planar random-track bound (tests/test_random_engines.py: 1e-6 of the range); measured 1.9e-13 (q) and
    # 2.1e-12 (v) over 10 s
    assert np.all(error < 1e-6), error
    forces = np.max(np.abs(exu.contact_forces - ref.contact_forces)) / np.max(ref.contact_forces)
    assert forces < 1e-6, forces
    roll = _roll_columns(ref_model)
    assert np.min(np.ptp(ref.y[:, roll], axis=0)) > 1e-4  # the cross level rolls every body [rad]


def test_reference_rk4_converges_to_dop853_on_the_full_random_track(params):
    """The interpolant's kinks keep RK4 at order 4 on the full wagon as on the half (docs/model.md §3.3)."""
    t = np.linspace(0.0, 5.0, 501)
    dop = build_model("reference", params, "full", kinematics="exact",
                      solver=SolverSettings(method="dop853-numba", rtol=1e-12, atol=1e-14))
    truth = dop.simulate(dop.static_equilibrium().state(), t, SPEED)
    assert truth.status.ok, truth.message
    n = dop.n_dof
    errors = []
    for h in (1e-4, 5e-5):
        rk4 = build_model("reference", params, "full", kinematics="exact", solver=SolverSettings(max_step_s=h))
        run = rk4.simulate(rk4.static_equilibrium().state(), t, SPEED)
        assert run.status.ok, run.message
        errors.append(np.max(np.max(np.abs(run.y[:, :n] - truth.y[:, :n]), axis=0) / np.ptp(truth.y[:, :n], axis=0)))
    # coordinates: measured 2.5e-6 and 1.6e-7 of the range (the half: 1.5e-6 and 9.8e-8); the wheelsets'
    # velocities, which the kinks kick, 3.4e-4 at 1e-4 s, as on the half
    assert errors[0] < 1e-5, errors
    assert errors[0] / errors[1] > 10.0, errors  # order 4: 16 for a halved step


@pytest.mark.parametrize("kin", ["paper", "exact"])
def test_reference_full_on_identical_rails_is_the_half_model_with_roll_zero(kin, params):
    half = reference_ode.build_model(params, "half", kinematics=kin)
    model = reference_ode.build_model(params, "full", kinematics=kin)
    track = _identical_rails(model.track)
    system = full.system_of(model.topology, track, params, kin)
    y0 = model.static_equilibrium().state()
    out_y = np.empty((T_RUN.size, y0.size))
    out_f = np.empty((T_RUN.size, model.layout.n_wheels))
    p = packing.with_speed(full_kernels.pack(system), SPEED)
    n_ok, code = kernels.simulate(full_kernels.field, p, y0, 0.0, model.step_size(SPEED), T_RUN, out_y)
    assert (n_ok, code) == (T_RUN.size, full_kernels.OK)
    full_kernels.contact_forces_at(system, T_RUN, out_y, SPEED, out_f)
    th = half.simulate(half.static_equilibrium().state(), T_RUN, SPEED)
    assert th.status.ok, th.message
    names = model.state_names
    part = out_y[:, [names.index(n) for n in half.state_names]]
    err = np.max(np.abs(part - th.y), axis=0) / np.ptp(th.y, axis=0)
    assert np.max(err) < 1e-9, np.max(err)  # the cosine reduction's bound (tests/test_full_reference.py)
    roll = [i for i, n in enumerate(names) if "roll" in n]
    assert np.all(out_y[:, roll] == 0.0)
    np.testing.assert_array_equal(out_f[:, 0::2], out_f[:, 1::2])  # left = right, bit for bit
    np.testing.assert_allclose(out_f[:, 0::2] + out_f[:, 1::2], th.contact_forces, rtol=1e-9)


def test_exudyn_full_on_identical_rails_is_the_half_model_with_roll_zero(params):
    t = np.linspace(0.0, 2.0, 201)
    half = mbs_models.exudyn.build_model(params, "half")
    model = mbs_models.exudyn.build_model(params, "full")
    model.track = _identical_rails(model.track)
    tf = model.simulate(model.static_equilibrium().state(), t, SPEED)
    th = half.simulate(half.static_equilibrium().state(), t, SPEED)
    assert tf.status.ok and th.status.ok, (tf.message, th.message)
    names = model.state_names
    part = tf.y[:, [names.index(n) for n in half.state_names]]
    scale = np.abs(th.y).max(axis=0)
    err = np.abs(part - th.y).max(axis=0) / np.maximum(scale, 1e-300)
    assert err.max() <= 1e-10, err.max()  # round-off, as on identical cosine rails (tests/test_full_exudyn.py)
    assert np.all(tf.y[:, [i for i, n in enumerate(names) if "roll" in n]] == 0.0)
    pairs = tf.contact_forces[:, 0::2] + tf.contact_forces[:, 1::2]
    assert np.abs(pairs - th.contact_forces).max() <= 1e-10 * np.abs(th.contact_forces).max()


def test_exudyn_python_and_symbolic_profile_laws_agree_on_the_full_wagon(params):
    """The checked fallback (a Python callback calling the one interpolant) against the segment variables."""
    t = np.linspace(0.0, 1.0, 101)
    runs = []
    for cf in ("symbolic", "python"):
        m = mbs_models.exudyn.build_model(params, "full", contact_function=cf)
        runs.append(m.simulate(m.static_equilibrium().state(), t, SPEED))
        assert runs[-1].status.ok, runs[-1].message
    n = runs[0].y.shape[1] // 2
    error = np.max(np.abs(runs[0].y[:, :n] - runs[1].y[:, :n]), axis=0) / np.ptp(runs[1].y[:, :n], axis=0)
    assert np.all(error < 1e-9), error  # the same interpolant twice (the planar test's bound)
    np.testing.assert_allclose(runs[0].contact_forces, runs[1].contact_forces, rtol=1e-9)


def test_ride_runs_the_full_model_on_the_random_preset(capsys):
    """``wagon-study ride --model full --preset paper-fra-5``: the record's criteria for all eight wheels.

    The floor points lie on the car body's centre line, which roll does not move; the cross level reaches it
    only through the Hertz law's curvature (two wheels at different compressions), so the full model's Sperling
    index is the half model's to second order (measured 5e-8 relative at 100 km/h).
    """
    out = {}
    for model in ("full", "half"):
        code = cli.main(["ride", "--json", "--engine", "reference", "--model", model, "--preset", "paper-fra-5",
                         "--duration", "15", "--transient", "5"])
        captured = capsys.readouterr()
        assert code == 0, captured.err
        out[model] = json.loads(captured.out)
    d = out["full"]
    assert d["model"] == "full" and d["track_kind"] == "random" and d["status"] == "success"
    assert d["criteria_source"] == "record" and d["record_s"] == 10.0
    assert d["contacts"] == [f"contact{i}_{side}" for i in range(1, 5) for side in ("left", "right")]
    assert len(d["wheel_unloading"]) == 8 and d["max_wheel_unloading"] == max(d["wheel_unloading"])
    for point, wz in d["sperling_wz"].items():
        assert wz == pytest.approx(out["half"]["sperling_wz"][point], rel=1e-4)
