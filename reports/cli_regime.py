"""``wagon-study regime-map``: regime and largest Lyapunov exponent over speed x one parameter (docs/analyses.md §9).

The grid, its tasks and the classification are :mod:`comparison.study.regime_map`;
the tasks run on the chosen executor (:mod:`comparison.pipeline.executor`) into a
resumable store in ``--out``, and the map is written there as
``regime_map.csv`` and ``regime_map.png``. Every input is checked before any
computation (exit 2, one line naming the field). The executor arguments
(:func:`reports.cli_common.add_executor_arguments`, :func:`reports.cli_common.executor_from_args`)
are those of every command that runs tasks.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import warnings

import numpy as np

from comparison.pipeline.registry import trajectory_solver
from comparison.pipeline.store import RESULTS_DIR, CorruptEntryWarning
from comparison.pipeline.sweep import run_tasks
from comparison.study.regime_map import (
    DEFAULT_BIFURCATION,
    DEFAULT_LYAPUNOV,
    MISSING,
    RegimeMapSettings,
    VaryAxis,
    collect_regime_map,
    plan_regime_map,
    write_regime_map_csv,
)
from reports.cli_common import (
    MAX_SPEEDS,
    UsageError,
    add_executor_arguments,
    check_positive_int,
    executor_from_args,
    model_from_args,
    model_parameters_from_args,
    parse_speed_range,
    solver_from_args,
    solver_parent,
)
from reports.html_regime import regime_map_png
from reports.outputs import add_force_argument, prepare_output_dir
from wagon.files import atomic_write_bytes
from wagon.model import kmh_to_m_s
from wagon.parameters import ParameterError, WagonParameters

#: Most values of ``--vary``; the cells (speeds x values) are capped at MAX_SPEEDS as one sweep's speeds are.
MAX_VARY_VALUES = 1000

CSV_NAME = "regime_map.csv"
PNG_NAME = "regime_map.png"

#: Exit code of an interrupted run (128 + SIGINT), as ``sweep``.
EXIT_INTERRUPTED = 130


# -- --vary ------------------------------------------------------------------------------------------------


def parse_vary(text: str, params: WagonParameters) -> VaryAxis:
    """``SECTION.KEY=START:STOP:N`` (SI, as ``--set``) into an axis; every value checked on ``params``."""
    key, sep, grid = str(text).partition("=")
    parts = grid.split(":")
    if not sep or not key.strip() or len(parts) != 3:
        raise UsageError(f"vary: expected SECTION.KEY=START:STOP:N, got {text!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise UsageError(f"vary: expected numbers START and STOP in SECTION.KEY=START:STOP:N, got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise UsageError(f"vary: expected finite START and STOP, got {text!r}")
    n = check_positive_int(parts[2], "vary")
    if n > MAX_VARY_VALUES:
        raise UsageError(f"vary: expected N at most {MAX_VARY_VALUES}, got {parts[2]!r}")
    if n > 1 and start == stop:
        raise UsageError(f"vary: expected START != STOP for N > 1 (the values would repeat), got {text!r}")
    axis = VaryAxis.linspace(key.strip(), start, stop, n)
    for value in axis.values:
        try:
            params.replace({axis.key: value})
        except ParameterError as exc:
            raise UsageError(f"vary: {exc}") from None
    return axis


# -- the command -------------------------------------------------------------------------------------------


def _cmd_regime_map(args: argparse.Namespace) -> int:
    speeds_kmh = parse_speed_range(args.speeds)
    choice = model_from_args(args)
    params = model_parameters_from_args(args, choice.model, periodic="regime-map (stroboscopic sampling)")
    axis = parse_vary(args.vary, params)
    if len(speeds_kmh) * len(axis.values) > MAX_SPEEDS:
        raise UsageError(
            f"vary: expected at most {MAX_SPEEDS} cells (speeds x values), got {len(speeds_kmh) * len(axis.values)}"
        )
    executor_choice = executor_from_args(args)
    bifurcation = dataclasses.replace(
        DEFAULT_BIFURCATION,
        max_transient_periods=check_positive_int(args.max_transient_periods, "max-transient-periods"),
        n_samples=check_positive_int(args.samples, "samples"),
    )
    if bifurcation.max_transient_periods < bifurcation.transient_periods:
        raise UsageError(
            f"max-transient-periods: expected at least the minimum transient ({bifurcation.transient_periods}), "
            f"got {args.max_transient_periods!r}"
        )
    lyapunov = dataclasses.replace(
        DEFAULT_LYAPUNOV, n_periods=check_positive_int(args.lyapunov_periods, "lyapunov-periods")
    )
    # as sweep: the given integrator for every task, else the trajectory default for the brute force
    solver = solver_from_args(args, choice.engine)
    bifurcation_solver = solver or trajectory_solver(choice.engine)
    plan = plan_regime_map(
        [kmh_to_m_s(v) for v in speeds_kmh], axis, engine=choice.engine, model=choice.model,
        kinematics=choice.kinematics, params=params, settings=RegimeMapSettings(bifurcation, lyapunov),
        solver=solver, bifurcation_solver=bifurcation_solver,
    )  # fmt: skip
    out_dir = prepare_output_dir(args.out, "regime-map", force=args.force)  # checked, locked, marked
    store = out_dir.open_store()
    # every cell starts from static equilibrium: a wagon without one fails once, with one line
    for cell in plan.cells[:: len(plan.speeds_m_s)]:
        cell.bifurcation.build_model().static_equilibrium().checked()
    out = out_dir.path
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CorruptEntryWarning)
        with executor_choice.open(len(plan.tasks())) as ex:
            report = run_tasks(plan.tasks(), store, workers=executor_choice.pool_workers, executor=ex,
                               progress=not args.no_progress, desc="regime map")  # fmt: skip
        rmap = collect_regime_map(store, plan)
        write_regime_map_csv(out / CSV_NAME, rmap)
        atomic_write_bytes(out / PNG_NAME, regime_map_png(rmap))
    n_missing = rmap.counts().get(MISSING, 0)  # cells whose entries vanished from the store during the run
    out_dir.finish([out / CSV_NAME, out / PNG_NAME, out / RESULTS_DIR],
                   complete=not report.interrupted and not n_missing)
    for w in caught:
        if issubclass(w.category, CorruptEntryWarning):
            print(f"warning: {w.message}", file=sys.stderr)
    counts = ", ".join(f"{n} {label}" for label, n in rmap.counts().items())
    counts += " (concluded by " + ", ".join(f"{route}: {n}" for route, n in rmap.route_counts().items()) + ")"
    n_unsettled = int(np.sum(~rmap.grid("settled").astype(bool)))
    print(
        f"regime map {choice.engine}/{choice.model}/{choice.kinematics} {speeds_kmh[0]:g}..{speeds_kmh[-1]:g} km/h "
        f"({len(speeds_kmh)} speeds) x {axis.key} {axis.values[0]:g}..{axis.values[-1]:g} ({len(axis.values)} values) "
        f"on {executor_choice.name}: {report.one_line()}; {counts}; {n_unsettled} cells not settled within "
        f"{bifurcation.max_transient_periods} periods -> {out / CSV_NAME}, {out / PNG_NAME}"
    )
    if report.interrupted:
        print("interrupted: every finished cell is stored; rerun the same command to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    if n_missing:
        print(f"incomplete: {n_missing} cells have no valid stored result (the store lost them during the run); "
              "rerun the same command to compute them", file=sys.stderr)
        return 1
    return 1 if report.has_failures else 0


def register(subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    """Add ``regime-map`` to the ``wagon-study`` parser."""
    p = subparsers.add_parser(
        "regime-map",
        parents=[*parents, solver_parent()],
        help="regime (period-n, quasi-periodic, chaotic, unresolved) and largest Lyapunov exponent over speed x "
        "one parameter, by settled brute force with the exponent's sign; a resumable store in --out, with "
        f"{CSV_NAME} and {PNG_NAME}",
    )
    p.add_argument(
        "--speeds", required=True,
        help="START:STOP:STEP in km/h (STOP included when on the grid) or a comma list of distinct speeds",
    )  # fmt: skip
    p.add_argument(
        "--vary", required=True, metavar="SECTION.KEY=START:STOP:N",
        help="the second axis: N values of one parameter from START to STOP, SI as in --set, e.g. "
        "carbody.mass_kg=1.5e4:9.03e4:4 or track.irregularity_depth_m=0.005:0.04:4",
    )  # fmt: skip
    p.add_argument(
        "--max-transient-periods", default=str(DEFAULT_BIFURCATION.max_transient_periods),
        help="cap of each settled transient in forcing periods; a cell not settled by then is classified as it is "
        f"(default {DEFAULT_BIFURCATION.max_transient_periods}; the paper preset can need ~30000)",
    )  # fmt: skip
    p.add_argument(
        "--samples", default=str(DEFAULT_BIFURCATION.n_samples),
        help=f"Poincare samples per cell (default {DEFAULT_BIFURCATION.n_samples})",
    )  # fmt: skip
    p.add_argument(
        "--lyapunov-periods", default=str(DEFAULT_LYAPUNOV.n_periods),
        help=f"forcing periods the exponent is averaged over (default {DEFAULT_LYAPUNOV.n_periods})",
    )  # fmt: skip
    add_executor_arguments(p)
    p.add_argument("--workers", default=None, help="worker processes (default: the number of CPUs)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the result store, the CSV and the PNG")
    add_force_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_regime_map)
