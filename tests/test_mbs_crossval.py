"""Cross-validation: the Exudyn wagon against the reference ODE (issue 3).

Engine error = Exudyn vs the exact-kinematics reference (should be round-off:
both run classical RK4 on the same grid h = T/N). Modelling difference =
exact vs the paper's small-angle kinematics, measured through the references.
"""

import math

import numpy as np
import pytest

import mbs_models.exudyn
import reference_ode
from wagon.parameters import load_preset
from wagon.track import forcing_period_s

PARAMS = load_preset("paper")
SPEED = 100 / 3.6  # m/s, the paper's headline speed (issue 3)
MODELS = ("quarter", "half")


@pytest.fixture(scope="module", params=MODELS)
def engines(request):
    model = request.param
    return (
        mbs_models.exudyn.build_model(PARAMS, model),
        reference_ode.build_model(PARAMS, model, kinematics="exact"),
        reference_ode.build_model(PARAMS, model, kinematics="paper"),
    )


def test_static_equilibrium_matches_exact_reference(engines):
    exu, ref_exact, _ = engines
    # 1e-9 relative (issue 3); both Newton solutions have residuals ~1e-14 of the weights
    np.testing.assert_allclose(exu.static_equilibrium().q, ref_exact.static_equilibrium().q, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(
        exu.static_equilibrium().contact_forces, ref_exact.static_equilibrium().contact_forces, rtol=1e-9
    )


def test_static_pitch_differs_from_paper_kinematics_by_third_order(engines):
    """Only the car body pitch of the quarter wagon differs, and by exactly ``asin``.

    Pitch balance: exact ``sin(theta) = -z_b / 2l``, paper ``theta = -z_b / 2l``;
    the vertical balances are the same in both, so ``z_b`` is too. Hence
    ``theta_exact = asin(theta_paper)``: an absolute difference of order
    ``theta^3 / 6`` (2.2e-7 rad at theta = -0.011), relative ``theta^2 / 6`` (2e-5).
    In the half wagon the pitch is zero by symmetry and nothing differs.
    """
    exu, _, ref_paper = engines
    q_exu = exu.static_equilibrium().q
    q_paper = ref_paper.static_equilibrium().q
    others = np.arange(q_exu.size) != 1
    np.testing.assert_allclose(q_exu[others], q_paper[others], rtol=1e-9, atol=1e-15)  # 1e-9: as above
    theta_p = q_paper[1]
    # 1e-9 relative: Newton's accuracy; the difference itself is 2e-5 relative, 4 orders larger
    assert q_exu[1] == pytest.approx(math.asin(theta_p), rel=1e-9, abs=1e-15)
    if exu.model == "quarter":
        assert abs(q_exu[1] - theta_p) == pytest.approx(abs(theta_p) ** 3 / 6, rel=1e-3)  # next term 3/40 theta^5


def test_modes_match_exact_reference(engines):
    exu, ref_exact, _ = engines
    a, b = exu.linear_modes(), ref_exact.linear_modes()
    # 1e-6 relative (issue 3); measured 1.2e-8 (Exudyn's forward-difference contact stiffness)
    np.testing.assert_allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-6)
    np.testing.assert_allclose(a.damping_ratios, b.damping_ratios, rtol=1e-6)


def _runs(engines, duration_s):
    """States of the three engines from their own static equilibria, 8 samples per period (on the grid)."""
    period = forcing_period_s(PARAMS, SPEED)
    t = np.arange(int(duration_s / period * 8) + 1) * period / 8
    out = []
    for m in engines:
        traj = m.simulate(m.static_equilibrium().state(), t, SPEED)
        assert traj.status.ok, traj.message
        out.append(traj)
    return out


def _relative_to_range(a, b, n):
    """Max |a - b| of each coordinate divided by that coordinate's range in ``b``, shape (n,)."""
    return np.max(np.abs(a.y[:, :n] - b.y[:, :n]), axis=0) / np.ptp(b.y[:, :n], axis=0)


def _check_runs(engines, duration_s):
    exu, ref_exact, ref_paper = _runs(engines, duration_s)
    n = engines[0].n_dof
    engine_error = _relative_to_range(exu, ref_exact, n)
    # 1e-6 of the range (issue 3); measured < 6e-12 over 20 s (same RK4 on the same grid)
    assert np.all(engine_error < 1e-6), engine_error
    forces = np.max(np.abs(exu.contact_forces - ref_exact.contact_forces)) / np.ptp(ref_exact.contact_forces)
    assert forces < 1e-6, forces  # same bound for the contact forces; measured < 6e-11
    modelling = _relative_to_range(exu, ref_paper, n)
    # 1e-3 of the range (issue 3); measured 9.5e-4 (quarter car body pitch, 20 s), 7.8e-7 (half)
    assert np.all(modelling < 1e-3), modelling
    # the difference to the paper is kinematics, not engine: the two references differ by the same
    # amount to within the engine error
    kinematics = _relative_to_range(ref_exact, ref_paper, n)
    np.testing.assert_allclose(modelling, kinematics, rtol=0, atol=1e-6)
    return engine_error, modelling


def test_short_run_matches_reference(engines):
    """2 s at 100 km/h: the default-suite variant of the 20 s runs."""
    _check_runs(engines, 2.0)


@pytest.mark.slow
def test_twenty_second_run_matches_reference(engines):
    """20 s at 100 km/h from static equilibrium (issue 3); about 1-2 s per model on Exudyn."""
    engine_error, modelling = _check_runs(engines, 20.0)
    # over 20 s the kinematic difference of the quarter wagon grows far above the engine error
    if engines[0].model == "quarter":
        assert modelling.max() > 1e4 * engine_error.max()
