"""``wagon-study orbit | lyapunov | sweep``: the analysis subcommands.

Every input is checked (through :mod:`reports.cli_common`) before any
computation; a bad value exits with code 2 and one line naming the field.
Displacements are printed in mm and pitch angles in mrad, relative to static
equilibrium unless a field says otherwise; exponents in 1/s.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from comparison.dynamics.criteria import WHEEL_FORCE_MARGIN_N, RideCriteria
from comparison.dynamics.results import BifurcationPoint
from comparison.pipeline.executor import default_workers
from comparison.pipeline.registry import BASELINE_ENGINE, build_model, engine_spec, trajectory_solver
from comparison.pipeline.runners import (
    LYAPUNOV_METHODS,
    PROFILE_SAMPLES_PER_PERIOD,
    BifurcationSettings,
    LyapunovSettings,
    OrbitPoint,
    OrbitSettings,
    run_lyapunov,
    run_orbit,
)
from comparison.pipeline.store import RESULTS_DIR, CorruptEntryWarning, ResultStore
from comparison.pipeline.sweep import CONTINUATIONS, LocatePlan, plan_locate_tasks, plan_speed_sweep, run_tasks
from comparison.pipeline.tasks import Task
from comparison.study.export import write_poincare_csv, write_summary_csv
from reports.cli_common import (
    MAX_SPEED_KMH,
    MAX_SPEEDS,
    MIN_SPEED_KMH,
    UsageError,
    add_executor_arguments,
    check_positive_int,
    check_speed_kmh,
    check_tangent_solver,
    executor_from_args,
    model_from_args,
    model_parameters_from_args,
    parameters_from_args,
    parse_speed_range,
    print_json,
    solver_from_args,
    solver_parent,
)
from reports.outputs import add_force_argument, prepare_output_dir
from wagon.files import atomic_open_text
from wagon.layout import LATERAL_KINDS
from wagon.model import (
    ComputationError,
    contact_names,
    dof_names,
    kmh_to_m_s,
    m_s_to_kmh,
    max_speed_kmh,
    state_names,
)
from wagon.units import MM_PER_M, display_scale


def _finite(x: float) -> float | None:
    """A JSON-safe number: non-finite values become null (strict JSON has no NaN)."""
    x = float(x)
    return x if math.isfinite(x) else None


def to_report_units(name: str, value_si: float) -> float:
    """mm for a displacement, mrad for an angle (:func:`wagon.units.display_scale`)."""
    return float(value_si) * display_scale(name)[0]


def _per_dof_mm(model_kind: str, values_si: np.ndarray) -> dict[str, float | None]:
    return {n: _finite(to_report_units(n, v)) for n, v in zip(dof_names(model_kind), values_si, strict=True)}


def _task_from_args(args: argparse.Namespace, analysis: str, settings: Any, *, tangent: str = "",
                    flow_workers: int = 1) -> Task:
    """Resolve the shared arguments into a task; every check happens here, before any computation.

    ``tangent`` names the analysis when it uses the exact tangent (the integrator must then be RK4);
    ``flow_workers`` is :attr:`comparison.pipeline.tasks.Task.flow_workers`.
    """
    speed = check_speed_kmh(args.speed)
    choice = model_from_args(args)
    params = model_parameters_from_args(args, choice.model, periodic=f"the {analysis} analysis")
    solver = solver_from_args(args, choice.engine)
    if tangent:
        check_tangent_solver(choice.engine, solver, tangent)
    return Task(
        engine=choice.engine,
        model=choice.model,
        kinematics=choice.kinematics,
        params=params,
        speed_m_s=speed,
        analysis=analysis,
        settings=settings,
        solver=solver,
        flow_workers=flow_workers,
    )


# -- orbit -------------------------------------------------------------------------------------------


def orbit_payload(task: Task, point: OrbitPoint) -> dict[str, Any]:
    """The ``orbit --json`` document of one orbit task."""
    orbit, profile = point.orbit, point.profile
    n_dof = len(dof_names(task.model))
    nan_dof = np.full(n_dof, np.nan)
    return {
        "engine": task.engine,
        "model": task.model,
        "kinematics": task.kinematics,
        "speed_kmh": task.speed_kmh,
        "status": point.status.value,
        "message": point.message,
        "route": point.route,
        "routes_tried": list(point.routes_tried),
        "converged": bool(orbit.converged),
        "residual": _finite(orbit.residual),
        "iterations": int(orbit.iterations),
        "period_n": int(orbit.period_n),
        "period_s": float(orbit.period_s),
        "poincare_time_s": float(orbit.t0_s),
        "state_names": list(state_names(task.model)),
        "poincare_state_units": "SI (m, rad, m/s, rad/s), absolute from the unloaded reference, positive down",
        "poincare_state": [_finite(v) for v in orbit.poincare_state],
        "floquet_multipliers_abs": [_finite(v) for v in np.abs(orbit.multipliers)],
        "stable": bool(orbit.stable),
        "monodromy_method": orbit.monodromy_method,
        "mle_per_s": _finite(orbit.mle_per_s),
        "mle_method": "floquet: ln|mu_max| / (n T)",
        "amplitude_units": "mm for displacements, mrad for pitch",
        "peak_to_peak_mm": _per_dof_mm(task.model, profile.peak_to_peak if profile else nan_dof),
        "max_rel_static_mm": _per_dof_mm(task.model, profile.max_rel_static if profile else nan_dof),
        "min_contact_force_n": _finite(profile.min_contact_force_n) if profile else None,
        "max_contact_force_n": _finite(profile.max_contact_force_n) if profile else None,
        "contact_loss_fraction": [_finite(v) for v in profile.contact_loss_fraction] if profile else None,
        **criteria_payload(task.model, profile.criteria if profile else None),
    }


def criteria_payload(model_kind: str, criteria: RideCriteria | None) -> dict[str, Any]:
    """The railway criteria keys of ``orbit --json`` and ``ride --json`` (``None`` values when absent).

    ``sperling_wz``: Sperling's ride index per floor point; ``wheel_unloading``: ΔQ/Q0 per contact (in the
    order of ``contacts``); ``max_wheel_unloading`` their largest; ``max_wheel_force_n`` and
    ``wheel_force_limit_n`` (Q0 + 90 kN) per contact; ``fraction_out_of_contact`` per contact.
    """
    if criteria is None:
        return {"criteria_source": None, "sperling_wz": None, "wheel_unloading": None, "max_wheel_unloading": None,
                "max_wheel_force_n": None, "wheel_force_limit_n": None, "fraction_out_of_contact": None}
    return {
        "criteria_source": criteria.source,
        "sperling_wz": {k: _finite(v) for k, v in criteria.sperling().items()},
        "contacts": list(contact_names(model_kind)),
        "wheel_unloading": [_finite(v) for v in criteria.unloading],
        "max_wheel_unloading": _finite(criteria.max_unloading),
        "max_wheel_force_n": [_finite(v) for v in criteria.q_max_n],
        "wheel_force_limit_n": [_finite(v + WHEEL_FORCE_MARGIN_N) for v in criteria.q0_n],
        "fraction_out_of_contact": [_finite(v) for v in criteria.fraction_out_of_contact],
    }


def _orbit_settings(args: argparse.Namespace) -> OrbitSettings:
    return OrbitSettings(
        period_n=check_positive_int(args.period_n, "period-n"),
        seed_transient_periods=check_positive_int(args.transient_periods, "transient-periods"),
        long_transient_periods=check_positive_int(args.long_transient_periods, "long-transient-periods", minimum=0),
        max_anchors=check_positive_int(args.max_anchors, "max-anchors", minimum=0),
        profile_samples_per_period=check_positive_int(args.samples_per_period, "samples-per-period"),
    )


#: How ``orbit`` finds a lateral kind's cycle (docs/analyses.md §11.2): from the leading wheelset displaced by
#: 5 mm (DESIGN's disturbed start) simulated this long [s], the period read off its maxima, then shot.
AUTONOMOUS_START_M = 5.0e-3
AUTONOMOUS_TRANSIENT_S = 20.0


def _cmd_orbit_autonomous(args: argparse.Namespace, choice) -> int:
    """``orbit`` for a lateral kind: the cycle a disturbed start settles on, shot with the period as an unknown."""
    from comparison.dynamics.autonomous import cycle_from_simulation
    from comparison.dynamics.hunting import flange_watch

    speed = check_speed_kmh(args.speed, max_kmh=max_speed_kmh(choice.model))
    params = parameters_from_args(args)
    try:
        model = build_model(choice.engine, params, choice.model, kinematics=choice.kinematics,
                            solver=solver_from_args(args, choice.engine))
    except ValueError as exc:  # a parameter set this kind cannot build (no [lateral] section): input
        raise UsageError(str(exc)) from None
    watch, clearance = flange_watch(model.layout)
    y0 = model.equilibrium(speed)
    y0[watch] += AUTONOMOUS_START_M
    cycle = cycle_from_simulation(model, speed, y0, AUTONOMOUS_TRANSIENT_S, coordinate_index=watch)
    names = model.state_names[: model.n_dof]
    payload = {
        "engine": model.engine, "model": model.model, "kinematics": model.kinematics, "speed_kmh": m_s_to_kmh(speed),
        "status": cycle.status.value, "message": cycle.message, "converged": bool(cycle.converged),
        "period_s": float(cycle.period_s), "residual": float(cycle.residual), "stable": bool(cycle.stable),
        "floquet_multipliers_abs": [float(abs(m)) for m in cycle.nontrivial_multipliers],
        "trivial_multiplier_error": float(cycle.trivial_error), "monodromy_method": cycle.monodromy_method,
        "peak_to_peak_mm": {n: float(MM_PER_M * cycle.peak_to_peak[i]) for i, n in enumerate(names)},
        "flange_clearance_mm": MM_PER_M * clearance,
        "start": f"{names[watch]} + {MM_PER_M * AUTONOMOUS_START_M:g} mm, {AUTONOMOUS_TRANSIENT_S:g} s simulated",
    }
    if args.json:
        print_json(payload)
    else:
        state = "converged" if cycle.converged else "NOT converged"
        print(f"cycle ({model.engine}, {model.model}, {model.kinematics}) at {payload['speed_kmh']:g} km/h, period "
              f"{_fmt(cycle.period_s)} s (an unknown): {state}, residual {_fmt(cycle.residual)}, "
              f"{'stable' if cycle.stable else 'unstable'}")
        print("  |mu| (nontrivial) = " + ", ".join(_fmt(v) for v in payload["floquet_multipliers_abs"]))
        print(f"  trivial multiplier off 1 by {_fmt(cycle.trivial_error)} ({cycle.monodromy_method})")
        print("  peak-to-peak (mm, yaw mrad):")
        for name, value in payload["peak_to_peak_mm"].items():
            print(f"    {name:<16s} {_fmt(value)}")
        print(f"  start: {payload['start']}; flange clearance {_fmt(payload['flange_clearance_mm'])} mm")
    if not (cycle.converged and cycle.status.ok):
        print(f"wagon-study orbit: error: no cycle at {payload['speed_kmh']:g} km/h from the disturbed start: "
              f"{cycle.message or cycle.status.value}", file=sys.stderr)
        return 1
    return 0


def _cmd_orbit(args: argparse.Namespace) -> int:
    workers = default_workers() if args.workers is None else check_positive_int(args.workers, "workers")
    choice = model_from_args(args)
    if choice.model in LATERAL_KINDS:
        return _cmd_orbit_autonomous(args, choice)  # a cycle's flows stay in one process
    settings = _orbit_settings(args)
    task = _task_from_args(args, "orbit", settings, tangent="orbit shooting", flow_workers=workers)
    point: OrbitPoint = run_orbit(task, None).result
    payload = orbit_payload(task, point)
    if args.json:
        print_json(payload)
    else:
        state = "converged" if payload["converged"] else "NOT converged"
        print(
            f"period-{settings.period_n} orbit ({task.engine}, {task.model}, {task.kinematics}) "
            f"at {task.speed_kmh:g} km/h: "
            f"{state}, residual {orbit_residual(payload)}, {'stable' if payload['stable'] else 'unstable'}"
        )
        print("  |mu| = " + ", ".join(_fmt(v) for v in payload["floquet_multipliers_abs"]))
        print(f"  MLE (Floquet) = {_fmt(payload['mle_per_s'])} 1/s")
        print("  peak-to-peak / max |x - x_static|  (mm, pitch mrad):")
        for name in payload["peak_to_peak_mm"]:
            print(
                f"    {name:<16s} {_fmt(payload['peak_to_peak_mm'][name])}  {_fmt(payload['max_rel_static_mm'][name])}"
            )
        if payload["contact_loss_fraction"] is not None:
            print(
                f"  contact force {_fmt(payload['min_contact_force_n'])} .. {_fmt(payload['max_contact_force_n'])} N, "
                f"loss fraction per wheel {', '.join(_fmt(v) for v in payload['contact_loss_fraction'])}"
            )
        if payload["sperling_wz"] is not None:
            print("  Sperling Wz " + ", ".join(f"{k} {_fmt(v)}" for k, v in payload["sperling_wz"].items())
                  + f"; max dQ/Q0 {_fmt(payload['max_wheel_unloading'])} ({payload['criteria_source']})")
        if payload["route"]:
            print(f"  found by: {payload['route']}")
        if payload["message"]:
            print(f"  note: {payload['message']}")
    if not (payload["converged"] and point.status.ok):
        print(f"wagon-study orbit: error: no period-{settings.period_n} orbit at {task.speed_kmh:g} km/h: "
              f"{point.message or point.status.value}", file=sys.stderr)
        return 1
    return 0


def orbit_residual(payload: dict[str, Any]) -> str:
    return _fmt(payload["residual"])


def _fmt(v: float | None) -> str:
    return "nan" if v is None else f"{v:.6g}"


# -- lyapunov ----------------------------------------------------------------------------------------


def _cmd_lyapunov(args: argparse.Namespace) -> int:
    if args.method not in LYAPUNOV_METHODS:
        raise UsageError(f"method: expected one of {', '.join(LYAPUNOV_METHODS)}, got {args.method!r}")
    n_periods = check_positive_int(args.periods, "periods")
    renorm_periods = check_positive_int(args.renorm_periods, "renorm-periods")
    if renorm_periods > n_periods:
        # the average runs over whole renormalisation intervals, at least one: it would silently
        # run renorm-periods periods instead of the periods asked for
        raise UsageError(f"renorm-periods: expected at most --periods ({n_periods}), got {args.renorm_periods!r}")
    settings = LyapunovSettings(
        method=args.method,
        transient_periods=check_positive_int(args.transient_periods, "transient-periods"),
        n_periods=n_periods,
        renorm_periods=renorm_periods,
        orbit=OrbitSettings(seed_transient_periods=check_positive_int(args.transient_periods, "transient-periods")),
    )
    task = _task_from_args(args, "lyapunov", settings,
                           tangent="" if settings.method == "benettin" else f"the {settings.method} exponent")
    if settings.method == "tangent" and not engine_spec(task.engine).has_exact_tangent:
        raise UsageError(
            f"method: engine {task.engine!r} has no exact tangent-linear flow; use --method benettin or floquet"
        )
    result = run_lyapunov(task, None).result
    payload = {
        "engine": task.engine,
        "model": task.model,
        "kinematics": task.kinematics,
        "speed_kmh": task.speed_kmh,
        "method": result.method,
        "mle_per_s": _finite(result.mle_per_s),
        "uncertainty_per_s": _finite(result.uncertainty_per_s),
        "spectrum_per_s": [_finite(v) for v in result.spectrum_per_s],
        "transient_periods": int(result.transient_periods),
        "n_periods": int(result.n_periods),
        "renorm_periods": int(result.renorm_periods),
        "period_s": float(result.period_s),
        "status": result.status.value,
        "message": result.message,
    }
    if args.json:
        print_json(payload)
    else:
        print(
            f"MLE ({payload['method']}, {task.engine}, {task.model}, {task.kinematics}) at {task.speed_kmh:g} km/h: "
            f"{_fmt(payload['mle_per_s'])} +- {_fmt(payload['uncertainty_per_s'])} 1/s "
            f"over {payload['n_periods']} periods after {payload['transient_periods']}"
        )
        if payload["spectrum_per_s"]:
            print("  spectrum [1/s]: " + ", ".join(_fmt(v) for v in payload["spectrum_per_s"]))
        if payload["message"]:
            print(f"  note: {payload['message']}")
    return 0 if result.status.ok else 1


# -- registration ------------------------------------------------------------------------------------


def register(subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    """Add ``orbit``, ``lyapunov`` and ``sweep`` to the ``wagon-study`` parser."""
    p = subparsers.add_parser(
        "orbit",
        parents=[*parents, solver_parent()],
        help="periodic orbit at one speed by shooting (Newton on the period map), with Floquet multipliers, "
        "amplitudes (mm, pitch mrad) and contact forces over the orbit",
    )
    p.add_argument("--speed", required=True, help=f"train speed [km/h], in [{MIN_SPEED_KMH:g}, {MAX_SPEED_KMH:g}]")
    p.add_argument("--period-n", default="1", help="forcing periods of the orbit sought (default 1)")
    p.add_argument(
        "--transient-periods",
        default="20",
        help="forcing periods simulated from static equilibrium to make the first guess (default 20)",
    )
    odef = OrbitSettings()
    p.add_argument(
        "--long-transient-periods",
        default=str(odef.long_transient_periods),
        help="when Newton from the first guess fails: forcing periods of a longer seeding run to shoot from "
        f"(default {odef.long_transient_periods}; 0 skips this route)",
    )
    p.add_argument(
        "--max-anchors",
        default=str(odef.max_anchors),
        help="when that fails too: continue the orbit from up to this many anchor speeds on each side, "
        f"{m_s_to_kmh(odef.anchor_step_m_s):g} km/h apart (default {odef.max_anchors}; 0 skips this route); "
        "the JSON's route says which route found the orbit",
    )
    p.add_argument(
        "--samples-per-period",
        default=str(PROFILE_SAMPLES_PER_PERIOD),
        help=f"samples per forcing period of the orbit's profile (default {PROFILE_SAMPLES_PER_PERIOD})",
    )
    p.add_argument(
        "--workers",
        default=None,
        help="processes that share each finite-difference monodromy's perturbed copies (Exudyn, MuJoCo: the same "
        "result on any number; default: the number of CPUs)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_orbit)

    defaults = LyapunovSettings()
    p = subparsers.add_parser(
        "lyapunov",
        parents=[*parents, solver_parent()],
        help="maximum Lyapunov exponent of the whole system at one speed [1/s]",
    )
    p.add_argument("--speed", required=True, help=f"train speed [km/h], in [{MIN_SPEED_KMH:g}, {MAX_SPEED_KMH:g}]")
    p.add_argument(
        "--method",
        default="benettin",
        help="benettin (two trajectories, any engine), tangent (tangent-linear QR with the full spectrum; "
        "engines with an exact tangent only) or floquet (ln|mu_max|/T of the orbit found by shooting); "
        "default benettin",
    )
    p.add_argument(
        "--transient-periods",
        default=str(defaults.transient_periods),
        help=f"forcing periods discarded before averaging (default {defaults.transient_periods})",
    )
    p.add_argument(
        "--periods",
        default=str(defaults.n_periods),
        help=f"forcing periods averaged over (default {defaults.n_periods})",
    )
    p.add_argument(
        "--renorm-periods",
        default=str(defaults.renorm_periods),
        help=f"renormalisation interval in forcing periods (default {defaults.renorm_periods})",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_lyapunov)

    bdef = BifurcationSettings()
    p = subparsers.add_parser(
        "sweep",
        parents=[*parents, solver_parent()],
        help="brute-force bifurcation sweep over speed (optionally with Lyapunov exponents and periodic orbits); "
        "results go to a resumable store in --out, with poincare.csv and summary.csv. Integrator: --integrator "
        "for every task; by default the reference's brute-force columns use "
        f"{trajectory_solver(BASELINE_ENGINE).method} at rtol {trajectory_solver(BASELINE_ENGINE).rtol:g} (cheaper and "
        "more accurate than RK4 there) and its orbits and tangent exponents the engine default, RK4",
    )
    p.add_argument(
        "--speeds",
        required=True,
        help=f"START:STOP:STEP in km/h (STOP included when on the grid) or a comma list of distinct speeds, "
        f"in [{MIN_SPEED_KMH:g}, {MAX_SPEED_KMH:g}], at most {MAX_SPEEDS}",
    )
    tr = p.add_mutually_exclusive_group()
    tr.add_argument(
        "--transient-periods",
        default=None,
        help=f"forcing periods discarded before sampling (default {bdef.transient_periods}); "
        "with --settled: the minimum",
    )
    tr.add_argument(
        "--settled",
        action="store_true",
        help="extend each transient until the Poincare points repeat to the settling tolerance "
        f"({bdef.settle_tol:g} of each coordinate's own range), at most {bdef.max_transient_periods} periods",
    )
    p.add_argument(
        "--samples", default=str(bdef.n_samples), help=f"Poincare samples per speed (default {bdef.n_samples})"
    )
    p.add_argument(
        "--lyapunov",
        default=None,
        metavar="METHOD",
        help="also compute the largest Lyapunov exponent at each speed: benettin, tangent or floquet",
    )
    p.add_argument(
        "--lyapunov-periods",
        default=str(LyapunovSettings().n_periods),
        help=f"forcing periods averaged by --lyapunov (default {LyapunovSettings().n_periods})",
    )
    p.add_argument(
        "--orbits", action="store_true", help="also shoot the period-1 orbit at each speed (Floquet multipliers)"
    )
    p.add_argument(
        "--criteria", action="store_true",
        help="add the railway criteria of each speed's period-1 orbit to summary.csv (Sperling Wz and EN 12299 "
        "comfort at the floor points, wheel unloading dQ/Q0, largest wheel force); implies --orbits",
    )
    p.add_argument(
        "--continuation",
        default="off",
        help="seed each speed with the previous speed's stored end state: off (every speed from static "
        "equilibrium, the default), forward, backward or both (two chains side by side)",
    )
    p.add_argument("--workers", default=None, help="worker processes (default: the number of CPUs)")
    add_executor_arguments(p)
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the result store and the CSV files")
    add_force_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


# -- sweep -------------------------------------------------------------------------------------------


def _cmd_sweep(args: argparse.Namespace) -> int:
    speeds_kmh = parse_speed_range(args.speeds)
    choice = model_from_args(args)
    params = model_parameters_from_args(args, choice.model, periodic="sweep (stroboscopic sampling, orbits)")
    bdef = BifurcationSettings()
    transient = bdef.transient_periods
    if args.transient_periods is not None:
        transient = check_positive_int(args.transient_periods, "transient-periods")
    bif = BifurcationSettings(
        mode="settled" if args.settled else "fixed",
        transient_periods=transient,
        n_samples=check_positive_int(args.samples, "samples"),
    )
    lyap = None
    if args.lyapunov is not None:
        if args.lyapunov not in LYAPUNOV_METHODS:
            raise UsageError(f"lyapunov: expected one of {', '.join(LYAPUNOV_METHODS)}, got {args.lyapunov!r}")
        lyap = LyapunovSettings(
            method=args.lyapunov,
            transient_periods=transient,
            n_periods=check_positive_int(args.lyapunov_periods, "lyapunov-periods"),
        )
    orbit = OrbitSettings() if args.orbits or args.criteria else None
    if args.continuation not in CONTINUATIONS:
        raise UsageError(f"continuation: expected one of {', '.join(CONTINUATIONS)}, got {args.continuation!r}")
    executor_choice = executor_from_args(args)
    # the integrator: as asked for every task, or by default the engine's trajectory integrator for the
    # brute-force columns (comparison.pipeline.registry.trajectory_solver) and the engine default for the rest
    solver = solver_from_args(args, choice.engine)
    if orbit is not None:
        check_tangent_solver(choice.engine, solver, "--orbits (shooting)")
    if lyap is not None and lyap.method != "benettin":
        check_tangent_solver(choice.engine, solver, f"--lyapunov {lyap.method}")
    bifurcation_solver = solver or trajectory_solver(choice.engine)
    points, tasks = plan_speed_sweep(
        [kmh_to_m_s(v) for v in speeds_kmh],
        engine=choice.engine,
        model=choice.model,
        kinematics=choice.kinematics,
        params=params,
        bifurcation=bif,
        lyapunov=lyap,
        orbit=orbit,
        continuation=args.continuation,
        solver=solver,
        bifurcation_solver=bifurcation_solver,
    )
    if lyap is not None and lyap.method == "tangent" and not engine_spec(choice.engine).has_exact_tangent:
        raise UsageError(
            f"lyapunov: engine {choice.engine!r} has no exact tangent-linear flow; use benettin or floquet"
        )
    out_dir = prepare_output_dir(args.out, "sweep", force=args.force)  # checked, locked, marked as a sweep's
    out = out_dir.path
    store = out_dir.open_store()
    try:
        # every speed (every chain's first at least) starts from static equilibrium: fail once, with one
        # line, rather than store the same failure at every speed
        tasks[0].build_model().static_equilibrium().checked()
    except ComputationError:
        out_dir.release()
        raise
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CorruptEntryWarning)
        with executor_choice.open(len(tasks)) as ex:
            report = run_tasks(tasks, store, workers=executor_choice.pool_workers, executor=ex,
                               progress=not args.no_progress)
            n_rows = write_poincare_csv(out / "poincare.csv", points, store)
            write_summary_csv(out / "summary.csv", points, store, criteria=args.criteria)
            located: list[LocatePlan] = []
            locate_report = None
            if orbit is not None and not report.interrupted:
                # second phase: bracket bifurcations along the stored orbit chains, then bisect each bracket
                located = plan_locate_tasks(points, store)
                if located:
                    locate_report = run_tasks([p.task for p in located], store, workers=executor_choice.pool_workers,
                                              executor=ex, progress=not args.no_progress)
                write_bifurcations_csv(out / "bifurcations.csv", located, store)
    written = ["poincare.csv", "summary.csv", RESULTS_DIR]
    written += ["bifurcations.csv"] if orbit is not None and not report.interrupted else []
    out_dir.finish([out / name for name in written], complete=not report.interrupted)
    for w in caught:
        if issubclass(w.category, CorruptEntryWarning):
            print(f"warning: {w.message}", file=sys.stderr)
    print(
        f"sweep {choice.engine}/{choice.model}/{choice.kinematics} {speeds_kmh[0]:g}..{speeds_kmh[-1]:g} km/h "
        f"(brute force: {bifurcation_solver.method if bifurcation_solver else 'engine default integrator'}) "
        f"({len(speeds_kmh)} speeds): {report.one_line()}; {n_rows} Poincare rows -> {out / 'poincare.csv'}, "
        f"{out / 'summary.csv'}"
    )
    if orbit is not None and not report.interrupted:
        rows = bifurcation_rows(located, store)
        print(f"bifurcations along the orbit chains: {len(rows)} -> {out / 'bifurcations.csv'}")
        for row in rows:
            print("  " + bifurcation_line(row))
    interrupted = report.interrupted or (locate_report is not None and locate_report.interrupted)
    if interrupted:
        print("interrupted: every finished point is stored; rerun the same command to resume", file=sys.stderr)
        return 130
    # a failure reused from the store is still a failed point of this sweep (summary.csv shows it)
    failures = report.has_failures or (locate_report is not None and locate_report.has_failures)
    return 0 if not failures else 1


#: Columns of ``bifurcations.csv`` (speeds in km/h).
BIFURCATION_COLUMNS = (
    "direction",
    "kind",
    "crossing",
    "bracket_low_kmh",
    "bracket_high_kmh",
    "speed_kmh",
    "located_low_kmh",
    "located_high_kmh",
    "multiplier_re",
    "multiplier_im",
    "n_outside_low",
    "n_outside_high",
    "located",
    "status",
    "message",
)


def bifurcation_rows(plans: list[LocatePlan], store: ResultStore) -> list[dict[str, Any]]:
    """One row per bracketed bifurcation: the grid bracket and, when located, the bisected speed (km/h)."""
    from comparison.dynamics.orbits import CROSSING_LABELS

    rows = []
    for plan in plans:
        b = plan.bracket
        entry = store.get(plan.task.key)
        point = BifurcationPoint.from_dict(entry.result) if entry is not None and entry.result is not None else None
        ok = point is not None and entry.ok and point.converged
        kind = point.kind if ok else b.kind
        rows.append(
            {
                "direction": plan.direction,
                "kind": kind,
                "crossing": CROSSING_LABELS.get(kind, kind),
                "bracket_low_kmh": m_s_to_kmh(b.speed_low),
                "bracket_high_kmh": m_s_to_kmh(b.speed_high),
                "speed_kmh": m_s_to_kmh(point.speed) if ok else math.nan,
                "located_low_kmh": m_s_to_kmh(point.speed_low) if ok else math.nan,
                "located_high_kmh": m_s_to_kmh(point.speed_high) if ok else math.nan,
                "multiplier_re": point.multiplier_re if ok else b.multiplier_re,
                "multiplier_im": point.multiplier_im if ok else b.multiplier_im,
                "n_outside_low": b.n_outside_low,
                "n_outside_high": b.n_outside_high,
                "located": bool(ok),
                "status": entry.status if entry is not None else "missing",
                "message": (entry.message if entry is not None else "locate task not stored"),
            }
        )
    return rows


def bifurcation_line(row: dict[str, Any]) -> str:
    where = f"at {row['speed_kmh']:.4f} km/h" if row["located"] else "not located"
    return (
        f"{row['direction']}: {row['kind']} (multiplier {row['crossing']}) in "
        f"[{row['bracket_low_kmh']:g}, {row['bracket_high_kmh']:g}] km/h, {where}"
        + (f" ({row['message']})" if row["message"] else "")
    )


def write_bifurcations_csv(path: Path, plans: list[LocatePlan], store: ResultStore) -> int:
    """Write :data:`BIFURCATION_COLUMNS` for every bracket (header only when there is none); returns the rows."""
    rows = bifurcation_rows(plans, store)
    with atomic_open_text(path, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=BIFURCATION_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()})
    return len(rows)
