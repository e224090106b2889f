"""What one Exudyn step costs beyond its C++ floor in our models: ``python -m benchmarks.exudyn_step_cost``.

The **floor** is the cheapest step Exudyn does for a system of our size: the
same bodies and connectors with the built-in linear contact spring
(``contact_function="linear"``: no user function), no sensors, one long RK44
solve. Our real paths add, one at a time:

1. the symbolic Hertz user function (one long solve);
2. chunking: ``simulate`` ends a solve at every sample time, here every
   :data:`CHUNK_STEPS` steps (the cost per chunk is the difference to one
   long solve of the same steps);
3. copies: ``flow`` integrates ``k`` copies in one system (the central-difference
   monodromy of ``comparison.dynamics.orbits``: ``k = 1 + 2 * 2 n_dof``), per step and
   copy, against the floor of the same ``k`` copies; "dense" is the mass-matrix
   solve these runs had before (Exudyn's dense inverse, O(n^2) per stage).

Sensors cost nothing here: these models have none. Every figure is the best
wall time of ``repeats`` runs in this process, so ours and the floor see the
same machine state; quote ratios, not absolute times. Output is plain text;
nothing is written to disk.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import exudyn as exu
import numpy as np

from mbs_models.exudyn.engine import ExudynModel, build_model
from mbs_models.exudyn.solver import ChunkSolver
from wagon.model import SolverSettings
from wagon.parameters import load_preset
from wagon.units import kmh_to_m_s, m_s_to_kmh

SPEED_M_S = kmh_to_m_s(100.0)

#: Steps between samples in the chunked run: 32 samples per period at 300 km/h (the study's
#: signal sampling at its top speed; T = 0.13 s is 1296 steps of 1e-4 s).
CHUNK_STEPS = 40

#: RK44 steps of ~1e-4 s, the engine's default grid.
MAX_STEP_S = 1.0e-4


def _model(model: str, contact_function: str) -> ExudynModel:
    return build_model(
        load_preset("paper"),
        model,
        contact_function=contact_function,
        solver=SolverSettings(method="rk44", max_step_s=MAX_STEP_S),
    )


def _best_s(run, repeats: int) -> float:
    """Best wall time [s] of ``repeats`` calls of ``run``."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return float(best)


def solve_cost_us(
    model: str, contact_function: str, steps: int, repeats: int, n_copies: int = 1, dense_mass: bool = False
) -> float:
    """Best wall time per RK44 step and copy [us] of one Exudyn solve of ``steps`` steps at 100 km/h.

    All ``n_copies`` copies start at static equilibrium. ``dense_mass`` restores
    the mass-matrix solve used before (dense inverse) instead of the engine's.
    """
    m = _model(model, contact_function)
    y0s = np.repeat(m.static_equilibrium().state()[None, :], n_copies, axis=0)
    grid = m._grid(SPEED_M_S)
    ps = m._system(n_copies, SPEED_M_S, flat_track=False)
    chunk = ChunkSolver(m.solver, grid, mass_inverse_per_body=ps.mass_inverse_per_body)
    if dense_mass:
        chunk.settings.linearSolver.solverType = exu.LinearSolverType.EXUdense
        chunk.settings.timeIntegration.explicit.computeMassMatrixInversePerBody = False

    def run() -> None:
        ps.set_state(y0s)
        ok, message = chunk.run(ps.mbs, 0.0, steps * grid.step_s)
        if not ok:
            raise RuntimeError(message)

    return _best_s(run, repeats) / steps / n_copies * 1e6


def step_cost_us(model: str, contact_function: str, steps: int, repeats: int) -> float:
    """Best wall time per RK44 step [us] of one flow of ``steps`` steps of ~1e-4 s (one copy)."""
    m = _model(model, contact_function)
    y0 = m.static_equilibrium().state()[None, :]
    h = m._grid(SPEED_M_S).step_s

    def run() -> None:
        res = m.flow(y0, 0.0, steps * h, SPEED_M_S)
        if not res.status.ok:
            raise RuntimeError(res.message)

    return _best_s(run, repeats) / steps * 1e6


def chunked_cost_us(model: str, steps: int, repeats: int) -> float:
    """Best wall time per step [us] of ``simulate`` (symbolic) sampling every :data:`CHUNK_STEPS` steps."""
    m = _model(model, "symbolic")
    y0 = m.static_equilibrium().state()
    h = m._grid(SPEED_M_S).step_s
    n_chunks = max(1, steps // CHUNK_STEPS)
    t_eval = np.arange(1, n_chunks + 1) * (CHUNK_STEPS * h)

    def run() -> None:
        res = m.simulate(y0, t_eval, SPEED_M_S)
        if not res.status.ok:
            raise RuntimeError(res.message)

    return _best_s(run, repeats) / (n_chunks * CHUNK_STEPS) * 1e6


def monodromy_copies(model: str) -> int:
    """Copies of one central-difference monodromy flow: the orbit and +- each of the 2 n_dof directions."""
    return 1 + 2 * 2 * _model(model, "linear").n_dof


@dataclass(frozen=True)
class StepBreakdown:
    """Per-step costs of one model [us per step, per copy where copies are named].

    Attributes
    ----------
    floor_us : float
        Built-in linear contact, one copy, one long solve.
    symbolic_us : float
        Symbolic Hertz user function, one copy, one long solve.
    flow_us : float
        The same through ``flow`` (one solve; the system build included, as in ``simulate``).
    chunked_us : float
        ``simulate`` with the symbolic function and a sample every :data:`CHUNK_STEPS` steps.
    n_copies : int
    copies_floor_us, copies_us, copies_dense_us : float
        ``n_copies`` in one solve, per step and copy: linear contact; symbolic; symbolic with the
        dense mass-matrix solve used before.
    """

    model: str
    floor_us: float
    symbolic_us: float
    flow_us: float
    chunked_us: float
    n_copies: int
    copies_floor_us: float
    copies_us: float
    copies_dense_us: float

    @property
    def chunk_overhead_us(self) -> float:
        """Cost of ending one solve at a sample time and starting the next [us per chunk]."""
        return (self.chunked_us - self.flow_us) * CHUNK_STEPS


def breakdown(model: str, steps: int, repeats: int) -> StepBreakdown:
    """Measure :class:`StepBreakdown` for ``model``; the runs with copies take ``steps // 10`` steps."""
    k = monodromy_copies(model)
    copy_steps = max(1, steps // 10)
    return StepBreakdown(
        model=model,
        floor_us=solve_cost_us(model, "linear", steps, repeats),
        symbolic_us=solve_cost_us(model, "symbolic", steps, repeats),
        flow_us=step_cost_us(model, "symbolic", steps, repeats),
        chunked_us=chunked_cost_us(model, steps, repeats),
        n_copies=k,
        copies_floor_us=solve_cost_us(model, "linear", copy_steps, repeats, n_copies=k),
        copies_us=solve_cost_us(model, "symbolic", copy_steps, repeats, n_copies=k),
        copies_dense_us=solve_cost_us(model, "symbolic", copy_steps, repeats, n_copies=k, dense_mass=True),
    )


def format_breakdown(b: StepBreakdown) -> list[str]:
    f = b.floor_us

    def line(label: str, us: float, unit: str = "us/step", floor: float = f) -> str:
        return f"  {label:58s} {us:8.2f} {unit:13s} {us / floor:5.2f}x floor"

    return [
        f"{b.model}: RK44 h <= {MAX_STEP_S:g} s at {m_s_to_kmh(SPEED_M_S):g} km/h",
        line("floor: built-in linear contact, 1 copy, one solve", f),
        line("+ symbolic Hertz user function", b.symbolic_us),
        line(f"+ a sample every {CHUNK_STEPS} steps (simulate)", b.chunked_us)
        + f"   ({b.chunk_overhead_us:.1f} us per chunk)",
        "  + sensors: none in these models",
        line(f"floor, {b.n_copies} copies in one solve", b.copies_floor_us, "us/step/copy"),
        line(f"{b.n_copies} copies, symbolic, dense mass solve (before)", b.copies_dense_us, "us/step/copy",
             b.copies_floor_us),
        line(f"{b.n_copies} copies, symbolic (now)", b.copies_us, "us/step/copy", b.copies_floor_us),
    ]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20_000, help="RK44 steps per timed run (copies: a tenth)")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs; the best counts")
    parser.add_argument("--python", action="store_true", help="also time the Python user function (slow)")
    args = parser.parse_args(argv)
    for model in ("quarter", "half"):
        for text in format_breakdown(breakdown(model, args.steps, args.repeats)):
            print(text, flush=True)
        if args.python:
            us = solve_cost_us(model, "python", max(1, args.steps // 10), args.repeats)
            print(f"  {'(record) Python user function instead of symbolic':58s} {us:8.2f} us/step", flush=True)


if __name__ == "__main__":
    main()
