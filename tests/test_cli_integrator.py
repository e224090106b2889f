"""The integrator on every computing command (issue 13.4): --integrator, --max-step, --rtol, --atol."""

from __future__ import annotations

import dataclasses

import pytest

from comparison.pipeline.registry import ENGINES, trajectory_solver
from comparison.pipeline.store import ResultStore
from reports.cli import main
from wagon.model import SolverSettings


def test_registry_lists_the_integrators_each_engine_accepts():
    from mbs_models.exudyn.solver import METHODS as EXUDYN_METHODS
    from reference_ode.model import _METHODS as REFERENCE_METHODS

    assert set(ENGINES["reference"].methods) == set(REFERENCE_METHODS)
    assert set(ENGINES["exudyn"].methods) == set(EXUDYN_METHODS)
    # the first is each engine's own default
    from mbs_models.exudyn.solver import DEFAULT_SOLVER

    assert ENGINES["exudyn"].methods[0] == DEFAULT_SOLVER.method
    assert ENGINES["reference"].methods[0] == SolverSettings().method


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["simulate", "--integrator", "euler"], "integrator"),
        (["simulate", "--engine", "exudyn", "--integrator", "rk4"], "integrator"),
        (["simulate", "--max-step", "0"], "max-step"),
        (["simulate", "--rtol=-1e-9"], "rtol"),
        # the reference's exact tangent integrates with RK4: shooting with another flow would mix schemes
        (["orbit", "--speed", "100", "--integrator", "dop853-numba"], "integrator"),
        (["lyapunov", "--speed", "100", "--method", "tangent", "--integrator", "dop853-numba"], "integrator"),
        (["sweep", "--speeds", "100", "--orbits", "--integrator", "dop853-numba", "--out", "unused"], "integrator"),
    ],
)
def test_bad_integrator_input_exits_2_naming_the_field(argv, field, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"error: {field}:" in err[0]
    assert not (tmp_path / "unused").exists()  # refused before anything was created


def test_simulate_uses_the_integrator_asked_for(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", "--duration", "0.5", "--integrator", "dop853-numba", "--rtol", "1e-9",
                 "--out", str(out)]) == 0
    assert "dop853-numba" in capsys.readouterr().out


def test_sweep_default_integrates_brute_force_with_the_trajectory_solver(tmp_path):
    out = tmp_path / "sw"
    assert main(["sweep", "--speeds", "200,250", "--transient-periods", "5", "--samples", "3",
                 "--workers", "1", "--no-progress", "--out", str(out)]) == 0
    store = ResultStore(out)
    solvers = [store.get(k).identity["solver"] for k in store.keys()]
    expected = dataclasses.asdict(trajectory_solver("reference"))
    assert solvers and all(s["fields"] == expected for s in solvers), solvers


def test_sweep_integrator_option_applies_to_every_task(tmp_path):
    out = tmp_path / "sw"
    assert main(["sweep", "--speeds", "200", "--transient-periods", "5", "--samples", "3", "--workers", "1",
                 "--lyapunov", "benettin", "--lyapunov-periods", "5", "--integrator", "rk4", "--max-step", "2e-4",
                 "--no-progress", "--out", str(out)]) == 0
    store = ResultStore(out)
    solvers = [store.get(k).identity["solver"] for k in store.keys()]
    assert len(solvers) == 2
    assert all(s["fields"]["method"] == "rk4" and s["fields"]["max_step_s"] == 2e-4 for s in solvers)
