"""``wagon-study compare`` and ``wagon-study report``: the comparison study and its HTML report.

Both run a :class:`comparison.study.config.StudyConfig` through the result store in
``--out`` (a rerun reuses every stored result), then read the store alone to
write their outputs. Every input is checked before any computation, the
output folder included: it is claimed with :func:`reports.outputs.prepare_output_dir`
(locked for the run, marked as this command's, a foreign non-empty folder
refused without ``--force``), and every file in it is written atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings

from comparison.pipeline.store import CorruptEntryWarning, ResultStore
from comparison.pipeline.sweep import default_workers
from comparison.study.config import (
    CONFIGS,
    DEFAULT_SIZING,
    QUICK_SIZING,
    Case,
    StudyConfig,
    build_config,
    comparison_kind,
)
from comparison.study.metrics import NOT_APPLICABLE, PASS, compute_metrics, verdict_matrix
from comparison.study.plan import plan_study, run_study
from reports.cli_common import (
    ExecutorChoice,
    UsageError,
    add_executor_arguments,
    check_model_track,
    executor_from_args,
    parameters_from_args,
    parse_speed_range,
)
from reports.outputs import add_force_argument, prepare_output_dir

DEFAULT_REPORT_DIR = "wagon-report"
#: The result store's folder inside ``--out``.
STORE_DIR = "store"


def _run(config: StudyConfig, store: ResultStore, executor: ExecutorChoice, progress: bool):
    plan = plan_study(config)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CorruptEntryWarning)
        with executor.open(len(plan.tasks())) as ex:
            report = run_study(plan, store, workers=executor.pool_workers, executor=ex, progress=progress)
    for w in caught:
        if issubclass(w.category, CorruptEntryWarning):
            print(f"warning: {w.message}", file=sys.stderr)
    return plan, store, report


def _cmd_report(args: argparse.Namespace) -> int:
    executor = executor_from_args(args)
    config = CONFIGS[args.config]() if args.config else (CONFIGS["quick"]() if args.quick else CONFIGS["default"]())
    with prepare_output_dir(args.out, "report", force=args.force) as out_dir:
        out = out_dir.path
        start = time.perf_counter()
        plan, store, report = _run(config, out_dir.open_store(STORE_DIR), executor, not args.no_progress)
        from reports.html import render_report  # local: matplotlib only when rendering

        # the figures are drawn on this machine, by as many processes as the local pool would have
        written = render_report(plan, store, out, study_wall_s=report.wall_s,
                                workers=executor.workers or default_workers())
        out_dir.finish([out / STORE_DIR, *(out / f for f in written.files)], complete=not report.interrupted)
    path = written.index
    size = path.stat().st_size
    print(f"study ({config.name}): {report.one_line()}")
    print(f"report: {path.resolve()} ({size / 1e6:.2f} MB, {time.perf_counter() - start:.1f} s wall)")
    if report.interrupted:
        print("interrupted: every finished task is stored; rerun the same command to resume", file=sys.stderr)
        return 130
    return 0


def compare_config(args: argparse.Namespace) -> StudyConfig:
    """The ``compare`` study: the given preset, models and speeds on every variant (no figures' extras)."""
    models = tuple(m.strip() for m in args.models.split(",") if m.strip())
    for m in models:
        if m not in ("quarter", "half"):
            raise UsageError(f"models: expected quarter and/or half, got {m!r}")
    if not models:
        raise UsageError("models: expected at least one of quarter, half")
    params = parameters_from_args(args)
    for m in models:  # every model, before any task: a track one of them cannot run on is bad input
        check_model_track(params, m, periodic="the study (orbits, Floquet multipliers)")
    speeds = tuple(float(v) for v in parse_speed_range(args.speeds))
    if len(set(speeds)) != len(speeds):
        raise UsageError(f"speeds: expected distinct speeds, got {args.speeds!r}")
    # the base study's sizing on these speeds; its per-case scopes name its own cases (paper, empty-wagon, ...),
    # which this one-case study lacks: every engine runs the one case, and it is not a nonlinear case
    size = dataclasses.replace(
        QUICK_SIZING if args.quick else DEFAULT_SIZING, grid_kmh=speeds, tested_grid_kmh=speeds,
        lyapunov_grid_kmh=speeds, figure_speeds_kmh=speeds, tested_figure_speeds_kmh=None, settled_speeds_kmh=(),
        tested_settled_speeds_kmh=(), settling_speeds_kmh=(), tested_cases=None, nonlinear_grid_kmh=(),
        nonlinear_settled_speeds_kmh=(), nonlinear_tested_speeds_kmh=(), nonlinear_lyapunov_speeds_kmh=(),
        nonlinear_tested_models=None,
    )
    return build_config("compare", (Case(params.name, params),), models, size)


def _cmd_compare(args: argparse.Namespace) -> int:
    config = compare_config(args)
    executor = executor_from_args(args)
    with prepare_output_dir(args.out, "compare", force=args.force) as out_dir:
        out = out_dir.path
        plan, store, report = _run(config, out_dir.open_store(STORE_DIR), executor, not args.no_progress)
        from reports.html import METRICS_CSV, write_metrics_csv

        metrics = compute_metrics(plan, store)
        write_metrics_csv(out / METRICS_CSV, metrics)
        out_dir.finish([out / STORE_DIR, out / METRICS_CSV], complete=not report.interrupted)
    print(f"study (compare): {report.one_line()}")
    for c in verdict_matrix(metrics):
        print(f"  {c.case:<12s} {c.model:<8s} {c.comparison:<14s} {c.analysis:<19s} {c.verdict.upper():<8s} "
              f"{c.n_pass}/{c.n_total}")
    print(f"metrics: {(out / METRICS_CSV).resolve()} ({len(metrics)} rows)")
    # an information-only metric (a chaotic motion's trajectory distance) neither passes nor fails
    return 0 if all(m.verdict in (PASS, NOT_APPLICABLE) for m in metrics
                    if comparison_kind(m.comparison) == "engine") else 1


def register(subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    """Add ``compare`` and ``report`` to the ``wagon-study`` parser."""
    preset = parents[0]
    p = subparsers.add_parser(
        "compare", parents=[preset],
        help="run both engines over a speed range (through the result store) and write engine-vs-reference "
        "and modelling metrics with tolerances and verdicts to DIR/metrics.csv",
    )
    p.add_argument("--models", default="quarter,half", help="comma list of quarter, half (default both)")
    p.add_argument("--speeds", default="60:120:10", help="START:STOP:STEP or comma list in km/h (default 60:120:10)")
    p.add_argument("--quick", action="store_true", help="shorter runs (the report's --quick settings)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the result store and metrics.csv")
    add_force_argument(p)
    p.add_argument("--workers", default=None, help="worker processes (default: the number of CPUs)")
    add_executor_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_compare)

    p = subparsers.add_parser(
        "report",
        help="the main job: run the study (preset paper and empty-wagon, both models, both engines) and write "
        "one self-contained index.html with the CSV data behind every figure",
    )
    p.add_argument(
        "--out", default=DEFAULT_REPORT_DIR, metavar="DIR", help=f"output folder (default {DEFAULT_REPORT_DIR})"
    )
    add_force_argument(p)
    p.add_argument("--quick", action="store_true", help="coarser speed grid and shorter runs (about a minute)")
    p.add_argument("--config", default=None, choices=sorted(CONFIGS), help=argparse.SUPPRESS)
    p.add_argument("--workers", default=None, help="worker processes (default: the number of CPUs)")
    add_executor_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_report)
