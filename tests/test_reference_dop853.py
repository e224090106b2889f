"""The compiled DOP853 (``reference_ode.dop853``, ``SolverSettings(method="dop853-numba")``).

Coefficients against the order conditions and scipy's table, a damped linear
oscillator against its analytic solution (both kinematics' loops), agreement
with scipy's DOP853 at the same tolerance, tolerance proportionality against
a tight run, outputs at exactly the requested times, and failures as a Status.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference_ode import build_model, dop853, kernels
from wagon.model import SolverSettings, Status, kmh_to_m_s
from wagon.parameters import load_preset
from wagon.track import forcing_period_s

SPEED = kmh_to_m_s(300.0)
#: Damped oscillator: 2 Hz, 5 % damping (10 periods: about 3 e-folds of decay).
OMEGA = 2.0 * math.pi * 2.0
ZETA = 0.05


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper")


def oscillator(kinematics: int) -> kernels.System:
    """``x'' + 2 zeta omega x' + omega^2 x = 0`` as a one-coordinate System without contacts.

    Paper kinematics carries it in ``lin_*``; exact kinematics as one
    spring-damper from coordinate 0 to ground (no pitch: ``s sin theta`` unused).
    """
    k, c = OMEGA**2, 2.0 * ZETA * OMEGA
    no_int = np.zeros(0, dtype=np.int64)
    return kernels.System(
        kinematics=kinematics,
        minv=np.ones(1),
        gacc=np.zeros(1),
        mc=np.array([[c]]),
        mk=np.array([[k]]),
        wheel_dof=no_int,
        offsets=np.zeros(0),
        hertz_g=1.0,
        depth=0.0,
        wavelength=1.0,
        track_kind=kernels.COSINE,
        table_dx=1.0,
        table=np.zeros((1, 2)),
        wheel_rail=no_int,
        el_dof=np.array([[0, -1, -1, -1]], dtype=np.int64),
        el_par=np.array([[0.0, 0.0, k, c]]),
        lin_row=np.zeros(1, dtype=np.int64),
        lin_col=np.zeros(1, dtype=np.int64),
        lin_k=np.array([k]),
        lin_c=np.array([c]),
    )


def _run(sy: kernels.System, y0: np.ndarray, t0: float, t_eval: np.ndarray, speed: float, rtol: float,
         atol: float) -> dop853.Dop853Run:
    """The compiled DOP853 on ``sy``'s field of its kinematics, packed as the reference model packs it."""
    field = kernels.field_paper_afn if sy.kinematics == kernels.PAPER else kernels.field_exact_afn
    return dop853.run(field, kernels.pack(sy), sy.offsets, y0, t0, t_eval, speed, rtol, atol)


def oscillator_exact(t: np.ndarray) -> np.ndarray:
    """Analytic ``[x, x']`` from ``x(0) = 1, x'(0) = 0``, shape (len(t), 2)."""
    wd = OMEGA * math.sqrt(1.0 - ZETA**2)
    sigma = ZETA * OMEGA
    e = np.exp(-sigma * t)
    x = e * (np.cos(wd * t) + sigma / wd * np.sin(wd * t))
    v = -e * (OMEGA**2 / wd) * np.sin(wd * t)
    return np.stack([x, v], axis=1)


def test_coefficients_order_conditions_and_scipy_table():
    # Quadrature order conditions sum b_i c_i^(k-1) = 1/k, k = 1..8 (Hairer et al. II.2, the
    # bushy-tree conditions an 8th-order method must meet); 1e-14: rounding of 30-digit
    # coefficients with terms up to ~40 in magnitude.
    for k in range(1, 9):
        assert abs(np.sum(dop853.B * dop853.C ** (k - 1)) - 1.0 / k) < 1e-14
    # consistency of each stage (row sums = c) and of both error estimates (weights sum to 0)
    np.testing.assert_allclose(dop853.A.sum(axis=1), dop853.C, rtol=0, atol=1e-14)
    assert abs(np.sum(dop853.E5)) < 1e-14 and abs(np.sum(dop853.E3)) < 1e-14
    # the 3rd-order weights integrate t^0..t^2 exactly (order 3)
    for k in range(1, 4):
        assert abs(np.sum(dop853.BHH * dop853.C ** (k - 1)) - 1.0 / k) < 1e-14
    # independent transcription: scipy's table of the same published coefficients (exact equality)
    from scipy.integrate._ivp import dop853_coefficients as ref

    np.testing.assert_array_equal(dop853.A, ref.A[:12, :12])
    np.testing.assert_array_equal(dop853.C, ref.C[:12])
    np.testing.assert_array_equal(dop853.B, ref.B)
    np.testing.assert_array_equal(dop853.E5, ref.E5[:12])
    np.testing.assert_array_equal(dop853.E3, ref.E3[:12])


@pytest.mark.parametrize("kinematics", [kernels.PAPER, kernels.EXACT])
@pytest.mark.parametrize("rtol", [1e-8, 1e-11])
def test_linear_oscillator_analytic(kinematics, rtol):
    sy = oscillator(kinematics)
    # irregular output times (not multiples of anything) over 10 periods
    t_eval = np.sort(np.random.default_rng(1).uniform(0.0, 5.0, 37))
    res = _run(sy, np.array([1.0, 0.0]), 0.0, t_eval, 1.0, rtol, rtol * 1e-2)
    assert res.code == kernels.OK and res.y.shape == (37, 2)
    err = np.abs(res.y - oscillator_exact(t_eval))
    # Displacement scale 1, velocity scale omega. The global error of a tolerance-controlled
    # method is a modest multiple of rtol over a few periods (Hairer et al. II.4, "tolerance
    # proportionality"); measured 0.42-0.51 rtol here, 5 rtol leaves margin and still fails for
    # an output shifted by 1e-8 s (error ~omega * 1e-8 ~ 1e-7).
    assert np.max(err[:, 0]) < 5.0 * rtol
    assert np.max(err[:, 1]) < 5.0 * rtol * OMEGA


def test_outputs_at_exact_times_and_edge_cases():
    sy = oscillator(kernels.PAPER)
    y0 = np.array([1.0, 0.0])
    # t0 itself, a duplicate, and a time 1e-13 s after another (within rounding: no sliver step)
    t_eval = np.array([0.0, 0.3, 0.3, 0.3 + 1e-13, 1.7])
    res = _run(sy, y0, 0.0, t_eval, 1.0, 1e-10, 1e-12)
    assert res.code == kernels.OK
    np.testing.assert_array_equal(res.y[0], y0)
    np.testing.assert_array_equal(res.y[1], res.y[2])
    # 5e-10: the 5 rtol bound of the analytic test at rtol 1e-10
    np.testing.assert_allclose(res.y, oscillator_exact(t_eval), rtol=0, atol=5e-10 * OMEGA)
    # a step that stops on an output starts the next from its own unshortened proposal:
    # dense outputs cost at most one extra step each
    sparse = _run(sy, y0, 0.0, np.array([5.0]), 1.0, 1e-10, 1e-12)
    dense = _run(sy, y0, 0.0, np.linspace(0.01, 5.0, 50), 1.0, 1e-10, 1e-12)
    assert dense.n_accepted <= sparse.n_accepted + 50


def test_model_samples_at_periods_match_scipy_same_rtol(paper):
    rtol, atol = 1e-8, 1e-10
    ours = build_model(paper, solver=SolverSettings(method="dop853-numba", rtol=rtol, atol=atol))
    scipy_ = build_model(paper, solver=SolverSettings(method="dop853", rtol=rtol, atol=atol))
    y0 = ours.static_equilibrium().state()
    T = forcing_period_s(paper, SPEED)
    t = T * np.arange(0, 6)
    a = ours.simulate(y0, t, SPEED)
    b = scipy_.simulate(y0, t, SPEED)
    assert a.status.ok and b.status.ok
    np.testing.assert_array_equal(a.t, t)
    motion = np.max(np.abs(b.q - y0[:6]))
    # Both solve to rtol: each is ~0.12 rtol of the motion from a rtol 1e-12 run here (measured,
    # benchmarks workload 1 gives the same at 10 periods), so they differ by far less than
    # 3 rtol (the sum of two tolerance-level errors with margin).
    assert np.max(np.abs(a.q - b.q)) / motion < 3.0 * rtol
    # contact forces come from the same states: relative to the wheel load, same bound
    load = np.max(b.contact_forces)
    assert np.max(np.abs(a.contact_forces - b.contact_forces)) / load < 3.0 * rtol * 1e2
    # flow is the same integration without intermediate stops: same map to the tolerance
    f = ours.flow(np.stack([y0, y0]), 0.0, 5 * T, SPEED)
    assert f.status.ok
    np.testing.assert_array_equal(f.y[0], f.y[1])
    assert np.max(np.abs(f.y[0, :6] - a.y[-1, :6])) / motion < 3.0 * rtol


def test_error_proportional_to_tolerance(paper):
    truth_model = build_model(paper, solver=SolverSettings(method="dop853", rtol=1e-12, atol=1e-14))
    y0 = truth_model.static_equilibrium().state()
    T = forcing_period_s(paper, SPEED)
    t = T * np.arange(1, 4)
    truth = truth_model.simulate(y0, t, SPEED)
    motion = np.max(np.abs(truth.q - y0[:6]))
    rtols = np.array([1e-6, 1e-7, 1e-8, 1e-9, 1e-10])
    errs = []
    for rtol in rtols:
        m = build_model(paper, solver=SolverSettings(method="dop853-numba", rtol=rtol, atol=rtol * 1e-2))
        errs.append(np.max(np.abs(m.simulate(y0, t, SPEED).q - truth.q)) / motion)
    slope = np.polyfit(np.log10(rtols), np.log10(errs), 1)[0]
    # Tolerance proportionality (Hairer et al. II.4): error ~ C tol^alpha with alpha ~ 1 for
    # DOP853's controller (measured here: 0.87, errors 6.6e-8 .. 2.5e-11 of the motion);
    # 0.75..1.25 admits the scatter of 5 points and fails for an error not controlled by
    # rtol (slope ~0) or one that falls faster than the tolerance.
    assert 0.75 < slope < 1.25, (slope, errs)
    # the truth's own error (~1e-12 relative) is far below the smallest error fitted
    assert min(errs) > 1e-11


def test_blowup_and_failure_are_statuses(paper):
    # x'' = +omega^2 x from (1, 0): x = cosh(omega t), x' = omega sinh(omega t); the velocity
    # passes BLOWUP_BOUND = 100 first, at t = asinh(100 / omega) / omega = 0.2205 s.
    # The samples before it are returned, none after.
    sy = oscillator(kernels.PAPER)._replace(lin_k=np.array([-(OMEGA**2)]), lin_c=np.zeros(1))
    t_eval = np.linspace(0.0, 0.3, 31)
    res = _run(sy, np.array([1.0, 0.0]), 0.0, t_eval, 1.0, 1e-10, 1e-12)
    assert res.code == kernels.BLOWUP
    t_cross = math.asinh(100.0 / OMEGA) / OMEGA
    assert res.y.shape[0] == np.count_nonzero(t_eval < t_cross)
    np.testing.assert_allclose(res.y[:, 0], np.cosh(OMEGA * t_eval[: res.y.shape[0]]), rtol=1e-8)

    m = build_model(paper, solver=SolverSettings(method="dop853-numba"))
    y0 = m.static_equilibrium().state()
    start = y0.copy()
    start[0] = 150.0  # beyond BLOWUP_BOUND from the start
    traj = m.simulate(start, np.array([0.0, 0.01]), SPEED)
    assert traj.status is Status.BLOWUP and traj.t.size == 0 and traj.message
    res = m.flow(np.stack([start, y0]), 0.0, 0.01, SPEED)
    assert res.status is Status.BLOWUP and np.all(np.isnan(res.y[0])) and np.all(np.isfinite(res.y[1]))
    # an unreachable tolerance: the step shrinks until it underflows -> SOLVER_FAILURE, no raise
    tiny = build_model(paper, solver=SolverSettings(method="dop853-numba", rtol=1e-300, atol=1e-300))
    traj = tiny.simulate(y0, np.array([0.0, 0.01]), SPEED)
    assert traj.status is Status.SOLVER_FAILURE and traj.t.size == 1 and traj.message
    assert tiny.flow(y0[None], 0.0, 0.01, SPEED).status is Status.SOLVER_FAILURE


def test_method_is_validated(paper):
    with pytest.raises(ValueError, match="solver.method"):
        build_model(paper, solver=SolverSettings(method="dop853_numba"))
