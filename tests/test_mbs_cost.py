"""What an Exudyn step costs beyond its floor (issue 13.5): the cheaper paths give the same numbers.

No timing is asserted (the machine is shared); the tests pin the structure that
makes the steps cheaper and that the results are those of the old path.
"""

import exudyn as exu
import numpy as np
import pytest

import mbs_models.exudyn
from benchmarks import exudyn_step_cost as measure
from mbs_models.exudyn.planar import PlanarSystem
from mbs_models.exudyn.solver import ChunkSolver, dynamic_settings
from wagon.model import SolverSettings
from wagon.parameters import load_preset
from wagon.track import forcing_period_s

PARAMS = load_preset("paper")
SPEED = 150 / 3.6  # m/s
PERIOD = forcing_period_s(PARAMS, SPEED)
EXPLICIT = (SolverSettings(method="rk44", max_step_s=1e-4), SolverSettings(method="dopri5", max_step_s=1e-3))


@pytest.mark.parametrize("solver", EXPLICIT, ids=lambda s: s.method)
def test_explicit_mass_solve_is_per_body_and_sparse(solver):
    """The O(n) mass solve: per-body inverses in a sparse matrix (the dense inverse was O(n^2) per stage)."""
    ss = dynamic_settings(solver)
    assert ss.linearSolver.solverType == exu.LinearSolverType.EigenSparse
    assert ss.timeIntegration.explicit.computeMassMatrixInversePerBody


@pytest.mark.parametrize("model", ["quarter", "half"])
@pytest.mark.parametrize("solver", EXPLICIT, ids=lambda s: s.method)
def test_per_body_mass_solve_gives_the_dense_results(model, solver):
    """Several perturbed copies over a quarter period: the engine's mass solve against the dense one.

    Measured bit-identical (every mass matrix is diagonal, both take ``1/m``); 1e-12 relative
    allows for another Exudyn build ordering the products differently.
    """
    m = mbs_models.exudyn.build_model(PARAMS, model, solver=solver)
    rng = np.random.default_rng(13)
    y0s = m.static_equilibrium().state()[None, :] + rng.normal(scale=1e-4, size=(3, 2 * m.n_dof))
    out = []
    for dense in (False, True):
        ps = m._system(3, SPEED, flat_track=False)
        ps.set_state(y0s)
        chunk = ChunkSolver(m.solver, m._grid(SPEED))
        if dense:
            chunk.settings.linearSolver.solverType = exu.LinearSolverType.EXUdense
            chunk.settings.timeIntegration.explicit.computeMassMatrixInversePerBody = False
        ok, message = chunk.run(ps.mbs, 0.0, PERIOD / 4)
        assert ok, message
        out.append(ps.get_state())
    scale = np.max(np.abs(out[1]), axis=0)
    assert np.all(np.abs(out[0] - out[1]) <= 1e-12 * scale)


def test_simulate_reuses_one_solver_and_never_resets_the_state(monkeypatch):
    """Between samples only the solve runs: no new solver object, no state conversion back into Exudyn."""
    made, sets = [], []
    real_solver, real_set = exu.MainSolverExplicit, PlanarSystem.set_state

    def counting_solver():
        made.append(real_solver())
        return made[-1]

    def counting_set(self, ys):
        sets.append(1)
        real_set(self, ys)

    m = mbs_models.exudyn.build_model(PARAMS, "quarter")
    y0 = m.static_equilibrium().state()
    monkeypatch.setattr(exu, "MainSolverExplicit", counting_solver)
    monkeypatch.setattr(PlanarSystem, "set_state", counting_set)
    traj = m.simulate(y0, np.arange(11) * PERIOD / 40, SPEED)
    assert traj.status.ok, traj.message
    # one integrating solver per simulate, not one per chunk, plus the acceleration evaluator (a second solver
    # object that never steps: Trajectory.accelerations, mbs_models/exudyn/engine.py)
    assert len(made) == 2
    assert len(sets) == 1  # y0 only; each chunk's end becomes the next start inside Exudyn


def test_carry_over_is_set_state_of_the_current_state():
    """After a solve, ``carry_over`` returns the current state and makes it the next solve's start."""
    m = mbs_models.exudyn.build_model(PARAMS, "quarter")
    y0 = m.static_equilibrium().state()
    ps = m._system(2, SPEED, flat_track=False)
    ps.set_state(np.vstack([y0, y0 * 1.01]))
    chunk = ChunkSolver(m.solver, m._grid(SPEED))
    assert chunk.run(ps.mbs, 0.0, PERIOD / 8)[0]
    current = ps.get_state()
    np.testing.assert_array_equal(ps.carry_over(), current)
    data = ps.mbs.systemData
    for get in (data.GetODE2Coordinates, data.GetODE2Coordinates_t):
        np.testing.assert_array_equal(
            get(configuration=exu.ConfigurationType.Initial), get(configuration=exu.ConfigurationType.Current)
        )


def test_measure_prints_the_breakdown(capsys):
    """``python -m benchmarks.exudyn_step_cost`` on a few steps: every line of the breakdown, finite costs."""
    b = measure.breakdown("quarter", steps=200, repeats=1)
    assert b.n_copies == 25  # 1 + 2 * 12 states: the central-difference monodromy
    costs = (b.floor_us, b.symbolic_us, b.flow_us, b.chunked_us, b.copies_floor_us, b.copies_us, b.copies_dense_us)
    assert all(np.isfinite(c) and c > 0.0 for c in costs)
    lines = measure.format_breakdown(b)
    assert lines[0].startswith("quarter") and len(lines) == 8
    assert any("per chunk" in line for line in lines)
