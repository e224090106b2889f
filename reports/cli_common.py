"""Argument groups and input checks shared by every ``wagon-study`` subcommand.

All input is validated here, before any simulation starts; a bad value ends
the program with exit code 2 and one line naming the field (``UsageError``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from typing import Any

import numpy as np

from comparison.pipeline.executor import (
    EXECUTORS,
    Executor,
    check_scheduler_address,
    dask_available,
    default_workers,
    open_executor,
)
from comparison.pipeline.registry import BASELINE_ENGINE, ENGINES, check_engine_options, engine_names, engine_spec
from wagon.model import MAX_SPEED_KMH, MIN_SPEED_KMH, MODEL_KINDS, SolverSettings, dof_names, kmh_to_m_s
from wagon.parameters import ParameterError, WagonParameters, resolve_parameters
from wagon.track import PerfectTrack, checked_track

#: Finest speed difference the outputs tell apart [km/h]: two speeds closer than this would be two rows with
#: one label.
SPEED_RESOLUTION_KMH = 1.0e-6

#: Most speeds one command accepts: 10 000 speeds are a 0.05 km/h grid over the whole (1, 500] km/h
#: range and hours of computing even at the quickest settings; checked before the list is built.
MAX_SPEEDS = 10_000

#: Most rows ``simulate`` writes: 1e7 rows of up to 25 numbers (half model: t, 20 states, 4 forces)
#: are 2 GB in memory (twice that while the CSV is written) and ~5 GB of CSV; use a coarser --dt-out.
MAX_OUTPUT_ROWS = 10_000_000

#: Longest ``simulate`` duration [s]: 1e9 steps of the default 1e-4 s step, ~5 min with the reference
#: engine (280-760 ns per step) and hours with Exudyn; 27.8 h of travel, thousands of forcing periods
#: at every accepted speed.
MAX_DURATION_S = 1.0e5

#: Most of anything counted on the command line (periods, samples, anchors, workers): 1e6 forcing periods are
#: 4.5 days of travel at 100 km/h and hours of computing per speed; a larger count is a typo, not a study.
MAX_COUNT = 1_000_000

EXIT_USAGE = 2
#: A computation that failed (no static equilibrium, a solver failure): one line, no traceback.
EXIT_FAILURE = 1


class UsageError(Exception):
    """Bad command-line input; the message is one line naming the field."""


def preset_parent() -> argparse.ArgumentParser:
    """``--preset`` / ``--params`` / ``--set``: accepted by every subcommand the same way."""
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("parameters")
    g.add_argument(
        "--preset", default=None, help="shipped preset name (default: paper); see `wagon-study params --list`"
    )
    g.add_argument(
        "--params",
        default=None,
        metavar="FILE.toml",
        help="parameter file in the preset schema (may `extends` a preset)",
    )
    g.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one parameter, e.g. --set carbody.mass_kg=1.5e4 (repeatable)",
    )
    return p


def model_parent(engines: tuple[str, ...] | None = None) -> argparse.ArgumentParser:
    """``--model`` / ``--engine`` / ``--kinematics``."""
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("model")
    kinds = " or ".join(f"{m} ({len(dof_names(m))} DOF)" for m in MODEL_KINDS)
    g.add_argument("--model", default=MODEL_KINDS[0], help=f"{kinds}; default {MODEL_KINDS[0]}")
    g.add_argument(
        "--engine",
        default=BASELINE_ENGINE,
        help=f"{' or '.join(engines or engine_names())}; default {BASELINE_ENGINE}",
    )
    kin = ", ".join(f"{e}: {'/'.join(s.kinematics)}" for e, s in ENGINES.items())
    g.add_argument(
        "--kinematics",
        default=None,
        help=f"paper (small-angle, the paper's matrices) or exact (planar rigid-body); supported: {kin}; "
        "default: the engine's first",
    )
    return p


def solver_parent() -> argparse.ArgumentParser:
    """``--integrator`` / ``--max-step`` / ``--rtol`` / ``--atol``: the integrator of a computing command.

    (``--integrator``, not ``--method``: ``lyapunov --method`` already names the Lyapunov method.)
    """
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("integrator")
    methods = "; ".join(f"{e}: {', '.join(s.methods)}" for e, s in ENGINES.items())
    d = SolverSettings()
    g.add_argument("--integrator", default=None, help=f"integrator ({methods}); default: the command's (see its help)")
    g.add_argument("--max-step", default=None, metavar="S",
                   help=f"largest step [s]; fixed-step methods use T / ceil(T / S) (default {d.max_step_s:g})")
    g.add_argument("--rtol", default=None, help=f"relative tolerance of adaptive methods (default {d.rtol:g})")
    g.add_argument("--atol", default=None, help=f"absolute tolerance of adaptive methods (default {d.atol:g})")
    return p


def solver_from_args(
    args: argparse.Namespace, engine: str, default: SolverSettings | None = None
) -> SolverSettings | None:
    """The integrator the options ask for; ``default`` (``None``: the engine's own) when none is given.

    A given option overrides that field of ``default`` (or of the engine's default settings).
    """
    given = {k: getattr(args, k) for k in ("integrator", "max_step", "rtol", "atol") if getattr(args, k) is not None}
    if not given:
        return default
    base = default if default is not None else SolverSettings(method=engine_spec(engine).methods[0])
    method = given.get("integrator", base.method)
    methods = engine_spec(engine).methods
    if method not in methods:
        raise UsageError(f"integrator: engine {engine!r} offers {', '.join(methods)}, got {method!r}")
    return SolverSettings(
        method=method,
        max_step_s=check_positive(given["max_step"], "max-step", "s") if "max_step" in given else base.max_step_s,
        rtol=check_positive(given["rtol"], "rtol", "relative") if "rtol" in given else base.rtol,
        atol=check_positive(given["atol"], "atol", "SI units") if "atol" in given else base.atol,
    )


def check_tangent_solver(engine: str, solver: SolverSettings | None, what: str) -> None:
    """Refuse, for an analysis that uses the exact tangent, an integrator the engine's tangent does not use.

    The reference's tangent-linear flow is integrated by the compiled RK4 on the step grid
    (``EngineSpec.tangent_methods``); shooting with it while the plain flow runs another integrator would
    mix two discretisations in one Newton iteration (their ~1e-9 difference is far above the 1e-10
    Newton tolerance). An engine without an exact tangent uses finite differences with any integrator.
    """
    tangent = engine_spec(engine).tangent_methods
    if tangent and solver is not None and solver.method not in tangent:
        raise UsageError(
            f"integrator: {what} uses the {engine} engine's exact tangent, which integrates with "
            f"{' or '.join(tangent)}; got {solver.method!r}"
        )


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--executor`` and ``--scheduler`` of every command that runs tasks (each has its own ``--workers``)."""
    parser.add_argument(
        "--executor", default="local",
        help="where the tasks run: local (a process pool on this machine, the default) or dask "
        "(dask.distributed; needs the dask extra: pip install -e '.[dask]')",
    )  # fmt: skip
    parser.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT",
        help="with --executor dask: the scheduler of a running cluster (default: a local cluster on 127.0.0.1 "
        "with --workers processes of one thread each). The result store stays on this machine",
    )  # fmt: skip


@dataclass(frozen=True)
class ExecutorChoice:
    """The checked executor options: ``name`` (:data:`comparison.pipeline.executor.EXECUTORS`), workers, scheduler."""

    name: str
    workers: int | None
    scheduler: str | None

    def open(self, n_tasks: int) -> AbstractContextManager[Executor | None]:
        """The executor to pass to ``run_tasks`` for ``n_tasks`` tasks (``None`` for the local pool, which sizes
        itself). A local Dask cluster starts no more workers than there are tasks, as the local pool does."""
        if self.name == "local":
            return nullcontext()
        workers = self.workers
        if self.scheduler is None:
            workers = max(1, min(default_workers() if workers is None else workers, n_tasks))
        return open_executor(self.name, workers=workers, scheduler=self.scheduler)

    @property
    def pool_workers(self) -> int | None:
        """``run_tasks``'s ``workers``: the local pool's size (a Dask cluster brings its own)."""
        return self.workers if self.name == "local" else None


def executor_from_args(args: argparse.Namespace) -> ExecutorChoice:
    """Checked ``--executor`` / ``--scheduler`` / ``--workers``; ``UsageError`` naming the field."""
    if args.executor not in EXECUTORS:
        raise UsageError(f"executor: expected one of {', '.join(EXECUTORS)}, got {args.executor!r}")
    if args.executor == "dask" and not dask_available():
        raise UsageError("executor: dask is not installed (pip install -e '.[dask]'), got 'dask'")
    workers = None if args.workers is None else check_positive_int(args.workers, "workers")
    scheduler = None
    if args.scheduler is not None:
        if args.executor != "dask":
            raise UsageError(f"scheduler: expected only with --executor dask, got {args.scheduler!r}")
        try:
            scheduler = check_scheduler_address(args.scheduler)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        if workers is not None:
            raise UsageError(f"workers: an existing cluster has its own workers; drop --workers, got {args.workers!r}")
    return ExecutorChoice(args.executor, workers, scheduler)


def model_parameters_from_args(args: argparse.Namespace, model_kind: str, periodic: str = "") -> WagonParameters:
    """:func:`parameters_from_args` for a command that builds a ``model_kind`` model.

    ``periodic`` names the periodic analysis the command runs (orbit shooting, Floquet multipliers,
    stroboscopic sampling, ...): a track whose forcing has no period (``track.kind = "random"``) is then bad
    input, refused with one line naming ``track.kind`` before any computation. Every engine runs both kinds
    of track, so a command that only integrates (simulate, ride) passes ``periodic=""``.
    """
    params = parameters_from_args(args)
    check_model_track(params, model_kind, periodic)
    return params


def check_model_track(params: WagonParameters, model_kind: str, periodic: str = "") -> None:
    """``UsageError`` when ``model_kind`` cannot run on the track of ``params`` (:func:`wagon.track.checked_track`),
    or, where ``periodic`` names a periodic analysis, when the track has no period (naming ``track.kind``).

    The track decides (``wagon.track.Track.period``), as the analyses do (``wagon.track.require_period``).
    """
    try:
        track = checked_track(params, model_kind)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if periodic and isinstance(track, PerfectTrack):
        raise UsageError(
            f"model: the {model_kind} model runs on straight, perfect track, which has no forcing period, so "
            f"{periodic} does not apply; its cycles have the period as an unknown (wagon-study hunting, or orbit)"
        )
    if periodic and track.period(1.0) is None:
        raise UsageError(
            f"track.kind: {periodic} needs a periodic forcing and the {track.kind} track has none (simulate and ride "
            f"run on it), got {params.track.kind!r}"
        )


def parameters_from_args(args: argparse.Namespace) -> WagonParameters:
    try:
        return resolve_parameters(args.preset, args.params, tuple(args.overrides))
    except ParameterError as exc:
        raise UsageError(str(exc)) from None


@dataclass(frozen=True)
class ModelChoice:
    engine: str
    model: str
    kinematics: str


def model_from_args(args: argparse.Namespace) -> ModelChoice:
    try:
        kin = check_engine_options(args.engine, args.model, args.kinematics)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return ModelChoice(args.engine, args.model, kin)


def check_speed_kmh(value: Any, field: str = "speed", max_kmh: float = MAX_SPEED_KMH) -> float:
    """A speed in km/h, within [MIN_SPEED_KMH, ``max_kmh``] (a model kind's :func:`wagon.model.max_speed_kmh`);
    returns m/s."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{field}: expected a speed in km/h, got {value!r}") from None
    if not (MIN_SPEED_KMH <= v <= max_kmh):
        raise UsageError(
            f"{field}: expected a speed in km/h in [{MIN_SPEED_KMH:g}, {max_kmh:g}], got {value!r}"
        )
    return kmh_to_m_s(v)


def check_positive(value: Any, field: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{field}: expected a positive number ({unit}), got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise UsageError(f"{field}: expected a positive number ({unit}), got {value!r}")
    return v


def check_positive_int(value: Any, field: str, *, minimum: int = 1, maximum: int | None = None) -> int:
    """An integer in [``minimum``, ``maximum``] (minimum 1: "positive"; 0: "non-negative", e.g. a budget that 0
    switches off); ``maximum`` defaults to :data:`MAX_COUNT`."""
    top = MAX_COUNT if maximum is None else maximum
    kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise UsageError(f"{field}: expected {kind}, got {value!r} (at most {top})") from None
    if not minimum <= v <= top or str(value).strip() not in (str(v), f"+{v}"):
        raise UsageError(f"{field}: expected {kind}, got {value!r} (at most {top})")
    return v


def parse_speed_range(text: str, field: str = "speeds", max_kmh: float = MAX_SPEED_KMH) -> list[float]:
    """``START:STOP:STEP`` in km/h (STOP included when on the grid), or a comma list; returns km/h."""
    text = str(text).strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise UsageError(f"{field}: expected START:STOP:STEP in km/h, got {text!r}")
        start, stop, step = (check_positive(p, field, "km/h") for p in parts)
        if stop < start:
            raise UsageError(f"{field}: expected STOP >= START, got {text!r}")
        n_steps = (stop - start) / step  # inf for a denormal STEP
        if not n_steps + 1.0 <= MAX_SPEEDS:  # before building the list: a tiny STEP would exhaust memory
            raise UsageError(f"{field}: expected at most {MAX_SPEEDS} speeds, got {n_steps + 1.0:.3g} from {text!r}")
        speeds = [round(start + i * step, 10) for i in range(math.floor(n_steps + 1e-9) + 1)]
    else:
        speeds = [check_positive(p, field, "km/h") for p in text.split(",") if p.strip()]
        if not speeds:
            raise UsageError(f"{field}: expected at least one speed in km/h, got {text!r}")
        if len(speeds) > MAX_SPEEDS:
            raise UsageError(f"{field}: expected at most {MAX_SPEEDS} speeds, got {len(speeds)}")
    for v in speeds:
        check_speed_kmh(v, field, max_kmh)
    repeated = sorted(v for v, count in Counter(speeds).items() if count > 1)
    if repeated:
        # each would be computed twice and every CSV row written twice
        raise UsageError(f"{field}: expected distinct speeds, got {', '.join(f'{v:g}' for v in repeated)} repeated")
    ordered = sorted(speeds)
    for a, b in zip(ordered, ordered[1:], strict=False):
        if b - a < SPEED_RESOLUTION_KMH:
            # two rows the outputs would label alike: the same speed to whoever reads them
            raise UsageError(f"{field}: expected speeds at least {SPEED_RESOLUTION_KMH:g} km/h apart (the outputs' "
                             f"resolution), got {a!r} and {b!r}")
    return speeds


def output_times(duration_value: Any, dt_out_value: Any) -> np.ndarray:
    """Sample times ``0, dt, 2 dt, ... <= duration`` [s] of ``simulate`` from the ``--duration`` and ``--dt-out`` text.

    Refuses (``UsageError``) a duration above :data:`MAX_DURATION_S`, an
    interval above the duration, and more than :data:`MAX_OUTPUT_ROWS`
    samples, before any array is allocated.
    """
    duration = check_positive(duration_value, "duration", "s")
    if duration > MAX_DURATION_S:
        raise UsageError(f"duration: expected at most {MAX_DURATION_S:g} s, got {duration_value!r}")
    dt_out = check_positive(dt_out_value, "dt-out", "s")
    if dt_out > duration:
        raise UsageError(f"dt-out: expected at most the duration ({duration:g} s), got {dt_out_value!r}")
    n_intervals = duration / dt_out  # inf for a denormal interval
    if not n_intervals + 1.0 <= MAX_OUTPUT_ROWS:
        raise UsageError(
            f"dt-out: expected at most {MAX_OUTPUT_ROWS} output rows (duration / dt-out + 1), "
            f"got {n_intervals + 1.0:.3g}: use a longer interval"
        )
    return np.arange(math.floor(n_intervals + 1e-9) + 1) * dt_out


def print_json(payload: Any) -> None:
    json.dump(payload, sys.stdout, indent=2, allow_nan=True)
    sys.stdout.write("\n")
