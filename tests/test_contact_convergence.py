"""Issue 15: the engines' step placement where the wheel leaves the rail, and the event-located tight reference."""

import numpy as np
import pytest

from comparison.dynamics.orbits import first_periodic_section
from comparison.pipeline.registry import build_model
from comparison.study.contact_convergence import convergence_study
from wagon.model import SolverSettings, kmh_to_m_s
from wagon.parameters import load_preset

CASE = "empty-wagon-large-irregularity"  # the wheels leave the rail at 60 km/h (contact loss ~60 % of the time)


def test_exudyn_off_grid_samples_keep_the_reference_grid():
    """Dense samples T/32 apart are 202.5 steps of 1e-4 s at 60 km/h: Exudyn must stay on the step grid."""
    params, speed = load_preset(CASE), kmh_to_m_s(60.0)
    ref = build_model("reference", params, "quarter", kinematics="exact", solver=SolverSettings(max_step_s=1e-4))
    exu = build_model("exudyn", params, "quarter", kinematics="exact",
                      solver=SolverSettings(method="rk44", max_step_s=1e-4))
    T, n0 = first_periodic_section(ref, speed)
    t_eval = np.linspace(n0 * T, (n0 + 4) * T, 4 * 32 + 1)
    y0 = ref.static_equilibrium().state()
    a, b = exu.simulate(y0, t_eval, speed), ref.simulate(y0, t_eval, speed)
    assert np.max(b.contact_forces) > 0 and np.min(b.contact_forces) == 0.0  # the contact opens
    q_range = np.ptp(b.y[:, :6], axis=0)
    assert np.max(np.abs(a.y[:, :6] - b.y[:, :6]) / q_range) < 1e-10


@pytest.mark.integration
def test_convergence_study_converges_to_the_event_located_reference():
    s = convergence_study(CASE, 60.0, transient_periods=2, n_samples=3, refinements=(1, 2))
    assert s.n_events > 0
    coarse, fine = s.rows
    assert fine.reference_error < coarse.reference_error / 4  # converges (order >= 2 across the kinks)
    assert abs(fine.tested_error - fine.reference_error) <= 1e-9 + 1e-6 * fine.reference_error
    assert coarse.engine_difference < 1e-10 and s.perturbed_difference < 1e-9
