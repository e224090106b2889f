"""Standalone tests of the Exudyn wagon (mbs_models.exudyn): answers known by hand, not from the reference."""

import math

import numpy as np
import pytest

import mbs_models.exudyn
from mbs_models.exudyn.contact import WheelContact, evaluate_symbolic, python_user_function
from wagon.contact import hertz_compression, hertz_force, hertz_stiffness
from wagon.model import SolverSettings, Status
from wagon.parameters import load_preset
from wagon.track import irregularity

PARAMS = load_preset("paper")
SPEED = 100 / 3.6  # m/s, the paper's headline speed
PERIOD = PARAMS.track.irregularity_wavelength_m / SPEED
#: Exudyn's static Newton runs to 1e-12 relative with a residual of ~1e-14 of the weights
#: (mbs_models.exudyn.solver.NEWTON_RELATIVE_TOLERANCE); 1e-10 leaves two orders of margin.
STATIC_RTOL = 1e-10


@pytest.fixture(scope="module")
def quarter():
    return mbs_models.exudyn.build_model(PARAMS, "quarter")


@pytest.fixture(scope="module")
def half():
    return mbs_models.exudyn.build_model(PARAMS, "half")


def test_layout_is_the_design_topology():
    l, L = PARAMS.secondary_lever_arm_m, PARAMS.primary_lever_arm_m
    q = mbs_models.exudyn.build_model(PARAMS, "quarter").layout  # the layout the Exudyn system is built from
    links = {k.name: k for k in q.suspensions}
    assert links["secondary_bogie"].upper.body == "carbody" and links["secondary_bogie"].upper.s_m == -l
    assert links["secondary_ground"].lower.body is None and links["secondary_ground"].upper.s_m == l
    assert [links[f"primary_wheelset{i}"].upper.s_m for i in (1, 2)] == [-L, L]
    h = mbs_models.exudyn.build_model(PARAMS, "half").layout
    assert [b.s_m for b in h.bodies if b.role == "wheelset"] == [-l - L, -l + L, l - L, l + L]
    assert h.wheel_offsets_m == (0.0, 2 * L, 2 * l, 2 * l + 2 * L)


def test_paper_kinematics_is_rejected():
    with pytest.raises(ValueError, match="exact"):
        mbs_models.exudyn.build_model(PARAMS, "quarter", kinematics="paper")
    with pytest.raises(ValueError, match="contact_function"):
        mbs_models.exudyn.build_model(PARAMS, "quarter", contact_function="numba")
    with pytest.raises(ValueError, match="solver.method"):
        mbs_models.exudyn.build_model(PARAMS, "quarter", solver=SolverSettings(method="rk4"))


def test_half_static_equilibrium_by_hand(half):
    """Each stage carries what is above it: car body half-weight per bogie, then per wheel."""
    g = PARAMS.environment.gravity_m_per_s2
    m1, m2, m3 = PARAMS.carbody.mass_kg, PARAMS.bogie.mass_kg, PARAMS.wheelset.mass_kg
    k1, k2 = PARAMS.secondary.stiffness_n_per_m, PARAMS.primary.stiffness_n_per_m
    f_secondary = m1 * g / 2
    f_primary = (f_secondary + m2 * g) / 2
    f_wheel = f_primary + m3 * g
    z_w = hertz_compression(f_wheel, PARAMS.hertz_coefficient)
    z_b = z_w + f_primary / k2
    z_c = z_b + f_secondary / k1
    expected = np.array([z_c, 0.0, z_b, 0.0, z_b, 0.0, z_w, z_w, z_w, z_w])
    eq = half.static_equilibrium()
    np.testing.assert_allclose(eq.q, expected, rtol=STATIC_RTOL, atol=1e-14)
    np.testing.assert_allclose(eq.contact_forces, f_wheel, rtol=STATIC_RTOL)
    assert eq.residual < 1e-12  # Newton to 1e-12 (mbs_models.exudyn.solver)


def test_quarter_static_equilibrium_by_hand_exact_kinematics(quarter):
    """Quarter wagon with exact kinematics, solved by hand.

    Car body pitch balance ``k1 l cos(theta) (2 l sin(theta) + z_b) = 0`` gives
    ``sin(theta) = -z_b / (2 l)``; then the car body bounce balance makes each
    secondary carry ``m1 g / 2`` and the bogie chain is as in the half wagon.
    """
    g = PARAMS.environment.gravity_m_per_s2
    m1, m2, m3 = PARAMS.carbody.mass_kg, PARAMS.bogie.mass_kg, PARAMS.wheelset.mass_kg
    k1, k2 = PARAMS.secondary.stiffness_n_per_m, PARAMS.primary.stiffness_n_per_m
    l = PARAMS.secondary_lever_arm_m
    f_primary = (m1 * g / 2 + m2 * g) / 2
    z_w = hertz_compression(f_primary + m3 * g, PARAMS.hertz_coefficient)
    z_b = z_w + f_primary / k2
    theta = math.asin(-z_b / (2 * l))
    z_c = (m1 * g + k1 * z_b) / (2 * k1)
    eq = quarter.static_equilibrium()
    np.testing.assert_allclose(eq.q, [z_c, theta, z_b, 0.0, z_w, z_w], rtol=STATIC_RTOL, atol=1e-14)


def test_linearisation_matches_hand_tangents(quarter):
    """Exudyn's M, K, D about equilibrium against the exact-kinematics tangents.

    Pitch: ``K = sum k s^2 cos^2(theta) - F s sin(theta)``, and both secondaries
    carry ``m1 g / 2`` so the second term cancels; ``D = sum c s^2 cos^2(theta)``.
    Wheelset: ``k2 + dF/d delta``.
    """
    M, K, D = quarter.linear_matrices()
    eq = quarter.static_equilibrium()
    l = PARAMS.secondary_lever_arm_m
    k1, c1, k2 = (
        PARAMS.secondary.stiffness_n_per_m,
        PARAMS.secondary.damping_n_s_per_m,
        PARAMS.primary.stiffness_n_per_m,
    )
    cos2 = math.cos(eq.q[1]) ** 2
    masses = [
        PARAMS.carbody.mass_kg,
        PARAMS.carbody.pitch_inertia_kg_m2,
        PARAMS.bogie.mass_kg,
        PARAMS.bogie.pitch_inertia_kg_m2,
        PARAMS.wheelset.mass_kg,
        PARAMS.wheelset.mass_kg,
    ]
    np.testing.assert_allclose(M, np.diag(masses), rtol=1e-14, atol=1e-9)  # mass matrix is exact
    # 1e-9: Exudyn's analytic Cartesian-spring Jacobian, round-off only
    np.testing.assert_allclose(K[1, 1], 2 * k1 * l**2 * cos2, rtol=1e-9)
    np.testing.assert_allclose(D[1, 1], 2 * c1 * l**2 * cos2, rtol=1e-9)
    k_hertz = hertz_stiffness(eq.q[4], PARAMS.hertz_coefficient)
    # 1e-7: forward-difference Jacobian of the user function (error h / 4 delta = 2.5e-8, mbs_models.exudyn.solver)
    np.testing.assert_allclose(K[4, 4], k2 + k_hertz, rtol=1e-7)
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-7 * np.abs(K).max())  # conservative springs


def _sample_points():
    """Times before/after entry and compressions in and out of contact (wheel 2 of the quarter)."""
    offset = 2 * PARAMS.primary_lever_arm_m
    times = np.array([0.0, 0.5 * offset / SPEED, offset / SPEED, 0.07, 0.13, 0.2, 0.31, 1.7])
    displacements = np.array([-3e-3, -1.2e-2, -7.3e-4, -2e-4, 0.0, 1e-4])  # Exudyn u (up positive) [m]
    return offset, times, displacements


def test_symbolic_python_and_wagon_contact_agree():
    offset, times, displacements = _sample_points()
    wheel = WheelContact(
        offset,
        SPEED,
        PARAMS.track.irregularity_depth_m,
        PARAMS.track.irregularity_wavelength_m,
        PARAMS.hertz_coefficient,
    )
    sym = evaluate_symbolic(wheel, times, displacements)
    py = python_user_function(wheel)
    n_contact = n_free = 0
    for i, t in enumerate(times):
        for j, u in enumerate(displacements):
            eta = irregularity(
                t, SPEED, offset, PARAMS.track.irregularity_depth_m, PARAMS.track.irregularity_wavelength_m
            )
            expected = -hertz_force(-u - eta, PARAMS.hertz_coefficient)
            n_contact += expected < 0.0
            n_free += expected == 0.0
            assert py(None, t, 0, u, 0.0, 0.0, 0.0, 0.0) == expected  # the same code path
            # 1e-12: the symbolic tree evaluates the same formula in another operation order;
            # abs 1e-6 N only matters for the exact zeros out of contact
            assert sym[i, j] == pytest.approx(expected, rel=1e-12, abs=1e-6)
    assert n_contact > 10 and n_free > 5  # both branches of the law are exercised


def test_symbolic_and_python_simulations_agree():
    sym = mbs_models.exudyn.build_model(PARAMS, "quarter", contact_function="symbolic")
    py = mbs_models.exudyn.build_model(PARAMS, "quarter", contact_function="python")
    y0 = sym.static_equilibrium().state()
    t = np.linspace(0.0, 0.3, 7)
    a = sym.simulate(y0, t, SPEED)
    b = py.simulate(y0, t, SPEED)
    assert a.status.ok and b.status.ok
    # same integrator and steps; forces agree to ~1e-15 relative per evaluation
    np.testing.assert_allclose(a.y, b.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=1e-10)


def test_linear_contact_is_the_tangent_spring(quarter):
    lin = mbs_models.exudyn.build_model(PARAMS, "quarter", contact_function="linear")
    y0 = quarter.static_equilibrium().state()
    traj = lin.simulate(y0, np.array([0.0, 0.5]), SPEED)
    # the linear spring carries the static force at the static state: the wagon stays at rest
    # (residual 1e-14 of the weights; 1e-10 m is far above the drift it can cause)
    np.testing.assert_allclose(traj.y[-1], y0, rtol=0, atol=1e-10)
    np.testing.assert_allclose(traj.contact_forces[-1], quarter.static_equilibrium().contact_forces, rtol=1e-9)
    # same tangent, so the same modes (1e-7: the Hertz modes' numerical differentiation)
    np.testing.assert_allclose(lin.linear_modes().frequencies_hz, quarter.linear_modes().frequencies_hz, rtol=1e-7)


def test_blowup_is_a_status_not_an_exception():
    # RK44 is stable for omega h < 2.8; the 326 Hz wheelset modes at h = 5 ms give omega h = 10
    unstable = mbs_models.exudyn.build_model(PARAMS, "quarter", solver=SolverSettings(method="rk44", max_step_s=5e-3))
    y0 = unstable.static_equilibrium().state()
    t = np.linspace(0.0, 20.0, 41)
    traj = unstable.simulate(y0, t, SPEED)
    assert traj.status is Status.BLOWUP
    assert 0 < traj.t.size < t.size and np.all(np.isfinite(traj.y))
    res = unstable.flow(y0[None, :], 0.0, 20.0, SPEED)
    assert res.status is Status.BLOWUP


def test_nothing_printed_and_nothing_written(capfd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for contact in ("symbolic", "python", "linear"):
        for method in ("rk44", "dopri5", "genalpha"):
            m = mbs_models.exudyn.build_model(
                PARAMS, "quarter", contact_function=contact, solver=SolverSettings(method=method, max_step_s=1e-3)
            )
            y0 = m.static_equilibrium().state()
            m.linear_modes()
            m.simulate(y0, np.array([0.0, 0.01, 0.02]), SPEED)
            m.flow(np.vstack([y0, y0]), 0.0, 0.02, SPEED)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert list(tmp_path.iterdir()) == []


def test_stroboscopic_samples_are_whole_periods(quarter):
    """Samples at n T equal a flow of whole periods (the Poincare map), step for step."""
    y0 = quarter.static_equilibrium().state()
    traj = quarter.simulate(y0, PERIOD * np.arange(4), SPEED)
    y = y0[None, :]
    for n in range(1, 4):
        y = quarter.flow(y, (n - 1) * PERIOD, PERIOD, SPEED).y
        # same steps, same order of operations: equal to round-off of t = t0 + i h
        np.testing.assert_allclose(y[0], traj.y[n], rtol=0, atol=1e-13)


def _one_period(method, max_step_s, **tol):
    m = mbs_models.exudyn.build_model(PARAMS, "quarter",
                                      solver=SolverSettings(method=method, max_step_s=max_step_s, **tol))
    y0 = m.static_equilibrium().state()
    return m.flow(y0[None, :], 0.0, PERIOD, SPEED).y[0]


@pytest.fixture(scope="module")
def fine_period():
    """One period by RK44 at T/25600 (error ~5e-12 by the fourth-order fit below)."""
    return _one_period("rk44", PERIOD / 25600)


def test_rk44_is_fourth_order(fine_period):
    """Max state error after one period at N = 1600, 3200, 6400 steps falls by 2^4 per halving.

    (N below ~300 is unstable for the 326 Hz wheelset modes; at N = 800 the
    error is not yet asymptotic.)
    """
    errors = np.array([np.max(np.abs(_one_period("rk44", PERIOD / n) - fine_period)) for n in (1600, 3200, 6400)])
    orders = np.log2(errors[:-1] / errors[1:])
    # measured 3.93 and 4.07; 0.3 allows for the reference's own error and pre-asymptotic terms
    assert np.all(np.abs(orders - 4.0) < 0.3), orders


def test_accuracy_of_each_method(fine_period):
    """Each Exudyn integrator over one period at 100 km/h, against the fine RK44 solution.

    Measured (max over the state, m and m/s): RK44 at h <= 1e-4 s: 1.1e-8;
    DOPRI5 at rtol 1e-10: 3e-12; generalized-alpha (spectral radius 0.99) at
    1e-4 s: 1.0e-6 and at 1e-5 s: 1.9e-8, an observed order of 1.73 (nominally
    second order; not yet asymptotic, or the 0.99 damping). Bounds are 3x the measured values.
    """
    err = {
        "rk44": np.max(np.abs(_one_period("rk44", 1e-4) - fine_period)),
        "dopri5": np.max(np.abs(_one_period("dopri5", 1e-3, rtol=1e-10, atol=1e-12) - fine_period)),
        "genalpha": np.max(np.abs(_one_period("genalpha", 1e-4) - fine_period)),
        "genalpha_fine": np.max(np.abs(_one_period("genalpha", 1e-5) - fine_period)),
    }
    assert err["rk44"] < 3.3e-8, err
    assert err["dopri5"] < 1e-11, err
    assert err["genalpha"] < 3e-6, err
    # observed order 1.73 (measured): clearly above first order, at most second
    assert 1.5 < np.log10(err["genalpha"] / err["genalpha_fine"]) < 2.2, err
