"""RK4 order, modes, Jacobian, tangent-linear flow, blow-up, and the Model protocol."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from reference_ode import build_model
from wagon.contact import hertz_stiffness
from wagon.model import Model, SolverSettings, Status, TangentModel, kmh_to_m_s
from wagon.parameters import load_preset
from wagon.track import forcing_period_s

SPEED = kmh_to_m_s(100.0)


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper")


def test_protocols(paper):
    m = build_model(paper)
    assert isinstance(m, Model) and isinstance(m, TangentModel)
    assert m.engine == "reference" and m.kinematics == "paper" and m.solver == SolverSettings()
    assert m.state_names[:2] == ("carbody_z", "carbody_pitch") and len(m.state_names) == 12
    assert (m.n_dof, m.n_wheels) == (6, 2)
    y0 = m.static_equilibrium().state()
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="speed"):
            m.simulate(y0, np.array([0.1]), bad)
        with pytest.raises(ValueError, match="speed"):
            m.flow(y0[None], 0.0, 0.1, bad)


def test_rk4_order_four_against_dop853(paper):
    """Contact closed, before wheel 2 reaches the irregularity: a smooth problem, so order 4."""
    horizon = 0.9 * 2 * paper.primary_lever_arm_m / SPEED  # wheel 2 enters at 2L/V
    ref_model = build_model(paper, solver=SolverSettings(method="dop853", rtol=1e-13, atol=1e-15))
    y0 = ref_model.static_equilibrium().state()
    y0[8] += 0.05  # a bogie velocity kick [m/s] so the stiff modes are excited too
    t = np.array([horizon])
    ref = ref_model.simulate(y0, t, SPEED).y[-1]
    hs, errs = [], []
    for max_step in (2e-4, 1e-4, 5e-5):
        m = build_model(paper, solver=SolverSettings(max_step_s=max_step))
        hs.append(m.step_size(SPEED))
        errs.append(np.max(np.abs(m.simulate(y0, t, SPEED).y[-1] - ref)))
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # classical RK4 is 4th order; 0.3 allows the pre-asymptotic part of the stiff wheel mode (h w <= 0.4)
    assert abs(order - 4.0) < 0.3, (order, errs)
    # the reference error (rtol 1e-13) is far below the smallest RK4 error fitted
    assert errs[-1] > 1e3 * 1e-13 * np.max(np.abs(ref))


def test_default_step_matches_dop853(paper):
    """Default RK4 (max_step 1e-4 s) vs DOP853 over two periods including both wheels' entry."""
    period = forcing_period_s(paper, SPEED)
    t = np.linspace(0.0, 2 * period, 41)
    rk = build_model(paper)
    ref = build_model(paper, solver=SolverSettings(method="dop853", rtol=1e-12, atol=1e-14))
    y0 = rk.static_equilibrium().state()
    a, b = rk.simulate(y0, t, SPEED), ref.simulate(y0, t, SPEED)
    assert a.status.ok and b.status.ok
    np.testing.assert_array_equal(a.t, t)
    q_range = np.max(np.ptp(b.q, axis=0))
    # measured by benchmarks.reference_convergence: 1.4e-8 of the displacement range; 1e-7 leaves margin
    assert np.max(np.abs(a.q - b.q)) < 1e-7 * q_range
    np.testing.assert_allclose(a.contact_forces, b.contact_forces, rtol=1e-6)


def test_modes_against_quadratic_eigenproblem(paper):
    """Eigenvalues of the first-order matrix vs the companion pencil built from M, C, K + Hertz stiffness."""
    for model in ("quarter", "half"):
        m = build_model(paper, model)
        modes = m.linear_modes()
        mats = m.matrices
        se = m.static_equilibrium()
        k_hertz = [hertz_stiffness(d, paper.hertz_coefficient) for d in se.q[list(m.topology.wheel_dofs)]]
        K = mats.K + mats.H @ np.diag(k_hertz) @ mats.H.T
        n = m.n_dof
        # mass-normalised coordinates x = M^(1/2) q make the pencil well scaled (masses span 1e3..1e8)
        s = 1.0 / np.sqrt(np.diag(mats.M))
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-(s[:, None] * K * s), -(s[:, None] * mats.C * s)]])
        lam = scipy.linalg.eig(A, np.eye(2 * n), right=False)
        lam = lam[lam.imag > 0]  # all modes are underdamped here
        lam = lam[np.argsort(np.abs(lam))]
        # two dense eigen-solves of differently built forms of the same problem:
        # measured agreement 1.3e-10 on the car-body pitch (the unscaled M, C, K pencil
        # only reaches 4e-7; np.linalg's balanced solver 1e-13), 1e-8 allowed
        np.testing.assert_allclose(modes.eigenvalues, lam, rtol=1e-8)
        assert np.all(np.diff(modes.frequencies_hz) >= 0.0)
        # the mode shapes solve (lambda^2 M + lambda C + K) phi = 0
        for j in range(n):
            lj, phi = modes.eigenvalues[j], modes.shapes[:, j]
            resid = (lj**2 * mats.M + lj * mats.C + K) @ phi
            scale = np.abs(lj) ** 2 * np.max(np.diag(mats.M)) + np.max(np.abs(K))
            assert np.max(np.abs(resid)) < 1e-9 * scale


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
@pytest.mark.parametrize("model", ["quarter", "half"])
def test_jacobian_against_central_differences(paper, model, kinematics):
    m = build_model(paper, model, kinematics=kinematics)
    rng = np.random.default_rng(1)
    y = m.static_equilibrium().state()
    y[m.n_dof :] = rng.normal(scale=0.05, size=m.n_dof)  # velocities [m/s, rad/s]
    y[1] += 0.02  # a larger pitch so sin/cos terms matter
    t = 0.25 * forcing_period_s(paper, SPEED) + 0.3  # every wheel on the irregularity
    J = m.jacobian(t, y, SPEED)
    fd = np.empty_like(J)
    for j in range(y.size):
        eps = 1e-7 * max(1.0, abs(y[j]))
        e = np.zeros_like(y)
        e[j] = eps
        fd[:, j] = (m.rhs(t, y + e, SPEED) - m.rhs(t, y - e, SPEED)) / (2 * eps)
    # central differences: O(eps^2) truncation, O(1e-16 |f| / eps) rounding -> 1e-6 of each row's scale
    scale = np.max(np.abs(J), axis=1, keepdims=True)
    assert np.max(np.abs(J - fd) / scale) < 1e-6


@pytest.mark.parametrize("kinematics", ["paper", "exact"])
def test_tangent_flow_against_finite_difference_flow(paper, kinematics):
    m = build_model(paper, "quarter", kinematics=kinematics)
    y0 = m.static_equilibrium().state()
    y0[7] += 0.01
    # 200 steps: long enough to couple every body; short enough that the Hertz
    # nonlinearity leaves the central difference accurate (its error grows with duration)
    duration = 0.02
    t0 = 0.3
    Q0 = np.eye(12)[:, [0, 1, 4, 7, 10]]
    flow = m.flow_tangent(y0, t0, duration, SPEED, Q0)
    y1, Q1 = flow.y, flow.Q
    assert flow.status is Status.SUCCESS and flow.message == ""
    np.testing.assert_array_equal(y1, m.flow(y0[None], t0, duration, SPEED).y[0])
    eps = 1e-7
    plus = m.flow(y0[None] + eps * Q0.T, t0, duration, SPEED).y
    minus = m.flow(y0[None] - eps * Q0.T, t0, duration, SPEED).y
    fd = ((plus - minus) / (2 * eps)).T
    # RK4 on the variational equations is the exact derivative of the RK4 map: only the
    # central-difference error (eps^2 and rounding/eps) remains, 1e-6 of each column's scale
    scale = np.max(np.abs(Q1), axis=0)
    assert np.max(np.abs(Q1 - fd) / scale) < 1e-6


def test_off_grid_outputs_do_not_disturb_the_grid(paper):
    m = build_model(paper)
    y0 = m.static_equilibrium().state()
    h = m.step_size(SPEED)
    t_end = 100 * h
    alone = m.simulate(y0, np.array([t_end]), SPEED).y[-1]
    mixed = m.simulate(y0, np.array([0.3 * h, 17.5 * h, t_end]), SPEED)
    np.testing.assert_array_equal(mixed.y[-1], alone)
    # a partial step equals the flow over the same duration (same arithmetic)
    np.testing.assert_array_equal(mixed.y[1], m.flow(y0[None], 0.0, 17.5 * h, SPEED).y[0])
    # on-grid stroboscopic samples: n T lands on the grid exactly
    period = forcing_period_s(paper, SPEED)
    np.testing.assert_array_equal(
        m.simulate(y0, np.array([period, 2 * period]), SPEED).y[1],
        m.flow(m.flow(y0[None], 0.0, period, SPEED).y, period, period, SPEED).y[0],
    )


def test_flow_rows_independent(paper):
    m = build_model(paper)
    y0 = m.static_equilibrium().state()
    rows = np.stack([y0, y0 + 1e-3, y0 - 1e-3])
    together = m.flow(rows, 0.0, 0.1, SPEED)
    for r in range(3):
        np.testing.assert_array_equal(together.y[r], m.flow(rows[r : r + 1], 0.0, 0.1, SPEED).y[0])


def test_blowup_is_a_status(paper):
    # h w ~ 10 for the 325 Hz wheelset mode: far past RK4's stability limit (2.8), so it diverges
    m = build_model(paper, solver=SolverSettings(max_step_s=5e-3))
    y0 = m.static_equilibrium().state()
    t = np.linspace(0.0, 5.0, 101)
    traj = m.simulate(y0, t, SPEED)
    assert traj.status is Status.BLOWUP and traj.message
    assert 0 < traj.t.size < t.size
    np.testing.assert_array_equal(traj.t, t[: traj.t.size])
    assert np.all(np.isfinite(traj.y)) and traj.contact_forces.shape == (traj.t.size, 2)
    good = build_model(paper).static_equilibrium().state()
    res = m.flow(np.stack([y0, good]), 0.0, 5.0, SPEED)
    assert res.status is Status.BLOWUP and np.all(np.isnan(res.y))
    flow = m.flow_tangent(y0, 0.0, 5.0, SPEED, np.eye(12))
    assert flow.status is Status.BLOWUP and "non-finite" in flow.message
    # DOP853 reports it too (terminal event at the bound), without raising
    big = build_model(paper, solver=SolverSettings(method="dop853"))
    start = y0.copy()
    start[0] = 150.0  # beyond BLOWUP_BOUND from the start
    assert big.simulate(start, t[:3], SPEED).status is not Status.SUCCESS
