"""``wagon-study hunting``: the linear and nonlinear critical speeds of a lateral kind (docs/analyses.md §11).

Prints ``V_L`` (the Hopf point of centred running), its frequency and whether it is subcritical, ``V_NL`` (the
fold of the hunting cycles), and the ramp method's estimate at each deceleration with its error against ``V_NL``;
writes the root locus and the branch of cycles as CSV into ``--out`` (km/h for speeds, mm for displacements, the
command line's units; SI otherwise).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np

from comparison.dynamics.hunting import CriticalSpeeds, HuntingSettings, critical_speeds
from comparison.dynamics.orbits import MONODROMY_METHODS
from comparison.pipeline.registry import build_model
from reports.cli_common import (
    EXIT_FAILURE,
    UsageError,
    check_positive,
    check_positive_int,
    model_from_args,
    model_parent,
    parameters_from_args,
    parse_speed_range,
    print_json,
)
from reports.outputs import add_force_argument, prepare_output_dir
from wagon.files import atomic_open_text, atomic_write_text
from wagon.layout import LATERAL_KINDS, coordinate_of, is_rotation
from wagon.model import kmh_to_m_s, m_s_to_kmh, max_speed_kmh
from wagon.units import MM_PER_M

#: The files ``--out`` receives: the root locus and the branch as CSV, and the whole result as JSON (it rebuilds
#: with :func:`comparison.dynamics.results.result_from_dict`).
ROOT_LOCUS_CSV = "root_locus.csv"
BRANCH_CSV = "branch.csv"
RESULT_JSON = "critical_speeds.json"


def _display(name: str) -> tuple[float, str]:
    """The command line's factor and unit for a state: mm and mrad (and their rates) for the lateral kinds."""
    rotation = is_rotation(coordinate_of(name))
    unit = "mrad" if rotation else "mm"
    return MM_PER_M, unit + ("/s" if name.endswith("_dot") else "")


def _write_locus(result: CriticalSpeeds, path: Path) -> None:
    locus = result.root_locus
    eig = np.asarray(locus.eigenvalues)
    header = ["speed_kmh", "max_real_per_s", "frequency_hz"]
    header += [f"{part}{k + 1}" for k in range(eig.shape[1]) for part in ("re", "im")]
    with atomic_open_text(path, newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for v, top, f, row in zip(locus.speeds, locus.max_real, locus.frequency_hz, eig, strict=True):
            writer.writerow([repr(m_s_to_kmh(float(v))), repr(float(top)), repr(float(f))]
                            + [repr(float(x)) for z in row for x in (z.real, z.imag)])


def _write_branch(result: CriticalSpeeds, state_names: tuple[str, ...], n_dof: int, flanges: list[tuple[int, float]],
                  path: Path) -> None:
    names = state_names[:n_dof]
    header = ["speed_kmh", "period_s", "stable", "n_unstable", "max_multiplier_modulus", "trivial_multiplier_error"]
    header += [f"{n}_peak_to_peak_{_display(n)[1]}" for n in names]
    header += [f"flange{j + 1}_penetration_mm" for j in range(len(flanges))]
    with atomic_open_text(path, newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for cycle in (result.branch.cycles if result.branch is not None else ()):
            nontrivial = np.abs(np.asarray(cycle.nontrivial_multipliers))
            ptp = np.asarray(cycle.peak_to_peak)
            # the hunting cycle is symmetric under y -> -y (the model is), so its largest |y| is half its range
            penetration = [MM_PER_M * (0.5 * float(ptp[i]) - clearance) for i, clearance in flanges]
            writer.writerow([repr(m_s_to_kmh(float(cycle.speed))), repr(float(cycle.period_s)), int(cycle.stable),
                             int(cycle.n_unstable), repr(float(nontrivial.max()) if nontrivial.size else math.nan),
                             repr(float(cycle.trivial_error))]
                            + [repr(_display(n)[0] * float(ptp[i])) for i, n in enumerate(names)]
                            + [repr(p) for p in penetration])


def _payload(result: CriticalSpeeds, model, files: tuple[Path, Path, Path]) -> dict:
    def kmh(v: float) -> float | None:
        return m_s_to_kmh(v) if math.isfinite(v) else None

    hopf = result.hopf
    return {
        "engine": model.engine, "model": model.model, "kinematics": model.kinematics,
        "status": result.status.value, "message": result.message,
        "linear_critical_speed_kmh": kmh(result.linear_critical_speed),
        "hopf_frequency_hz": float(hopf.frequency_hz) if hopf is not None and hopf.status.ok else None,
        "subcritical": bool(result.subcritical),
        "nonlinear_critical_speed_kmh": kmh(result.nonlinear_critical_speed),
        "fold_speed_error_kmh": kmh(result.fold_speed_error),
        "branch_points": len(result.branch.cycles) if result.branch is not None else 0,
        "branch_stop": result.branch.stop_reason if result.branch is not None else "",
        "ramps": [{"deceleration_m_s2": r.deceleration, "critical_speed_kmh": kmh(r.critical_speed),
                   "error_kmh": kmh(r.critical_speed - result.nonlinear_critical_speed), "status": r.status.value,
                   "message": r.message} for r in result.ramps],
        "root_locus_csv": str(files[0]), "branch_csv": str(files[1]), "result_json": str(files[2]),
    }


def _print(payload: dict) -> None:
    def speed(value: float | None) -> str:
        return "-" if value is None else f"{value:.3f} km/h ({kmh_to_m_s(value):.4f} m/s)"

    print(f"hunting ({payload['engine']}, {payload['model']}, {payload['kinematics']} kinematics)")
    kind = "subcritical" if payload["subcritical"] else "supercritical"
    freq = "" if payload["hopf_frequency_hz"] is None else f", {payload['hopf_frequency_hz']:.4f} Hz, {kind}"
    print(f"  linear critical speed V_L     {speed(payload['linear_critical_speed_kmh'])}{freq}")
    error = payload["fold_speed_error_kmh"]
    located = "" if error is None else f" (fold located to {error:.1e} km/h)" if error else " (= V_L: no fold below it)"
    print(f"  nonlinear critical speed V_NL {speed(payload['nonlinear_critical_speed_kmh'])}{located}")
    for ramp in payload["ramps"]:
        err = "" if ramp["error_kmh"] is None else f", {ramp['error_kmh']:+.3f} km/h from V_NL"
        print(f"  ramp at {ramp['deceleration_m_s2']:g} m/s^2        {speed(ramp['critical_speed_kmh'])}{err}")
    print(f"  branch: {payload['branch_points']} cycles ({payload['branch_stop']}) -> {payload['branch_csv']}; "
          f"root locus -> {payload['root_locus_csv']}")
    if payload["status"] != "success":
        print(f"  {payload['status']}: {payload['message']}")


def _cmd_hunting(args: argparse.Namespace) -> int:
    choice = model_from_args(args)
    if choice.model not in LATERAL_KINDS:
        raise UsageError(f"model: hunting is an analysis of the lateral kinds ({' or '.join(LATERAL_KINDS)}), got "
                         f"{choice.model!r}")
    speeds_kmh = parse_speed_range(args.speeds, max_kmh=max_speed_kmh(choice.model))
    if len(speeds_kmh) < 2:
        raise UsageError(f"speeds: expected at least two speeds to bracket the critical speed, got {args.speeds!r}")
    rates = tuple(check_positive(r, "ramp", "m/s^2") for r in str(args.ramp).split(",") if r.strip())
    if args.monodromy not in MONODROMY_METHODS:
        raise UsageError(f"monodromy: expected one of {', '.join(MONODROMY_METHODS)}, got {args.monodromy!r}")
    settings = HuntingSettings(n_points=check_positive_int(args.points, "points", minimum=2),
                               ds=check_positive(args.ds, "ds", "scaled arclength"), ramp_decelerations=rates,
                               monodromy=args.monodromy)
    params = parameters_from_args(args)
    try:
        model = build_model(choice.engine, params, choice.model, kinematics=choice.kinematics)
    except ValueError as exc:  # a parameter set this kind cannot build (no [lateral] section): input
        raise UsageError(str(exc)) from None
    out_dir = prepare_output_dir(args.out, "hunting", force=args.force)  # checked, locked, marked
    files = (out_dir.path / ROOT_LOCUS_CSV, out_dir.path / BRANCH_CSV, out_dir.path / RESULT_JSON)
    with out_dir:
        result = critical_speeds(model, np.array([kmh_to_m_s(v) for v in sorted(speeds_kmh)]), model.layout,
                                 settings)
        _write_locus(result, files[0])
        flanges = [(model.layout.dof_index(f.wheelset, "y"), f.clearance_m) for f in model.layout.flanges]
        _write_branch(result, model.state_names, model.n_dof, flanges, files[1])
        atomic_write_text(files[2], json.dumps(result.to_dict(), allow_nan=False) + "\n")
        out_dir.finish(files)
    payload = _payload(result, model, files)
    if args.json:
        print_json(payload)
    else:
        _print(payload)
    return 0 if result.status.ok else EXIT_FAILURE


def register(sub: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    # its own model options, defaulting to the bogie: the other commands' parent is shared, and set_defaults on a
    # subparser would change the default of the shared action for every command
    model_options = model_parent()
    model_options.set_defaults(model="bogie")
    p = sub.add_parser(
        "hunting",
        parents=[parents[0], model_options],
        help="linear and nonlinear critical speeds of a lateral kind (wheelset, bogie): root locus, Hopf point, "
             "branch of hunting cycles through its fold, ramp method",
    )
    p.add_argument("--speeds", default="72:360:1",
                   help="speeds of the root locus [km/h], START:STOP:STEP or a list; the branch stays inside them "
                        "(default 72:360:1)")
    p.add_argument("--points", default="100", help="most cycles of the branch (default 100)")
    p.add_argument("--ramp", default="0.5,0.1", help="decelerations of the ramp method [m/s^2] (default 0.5,0.1)")
    p.add_argument("--ds", default=str(HuntingSettings().ds),
                   help=f"first arclength step of the branch, in mm and m/s (default {HuntingSettings().ds:g}; it "
                        "adapts from 1e-4 to 10 times this)")
    p.add_argument("--monodromy", default="auto",
                   help="monodromy of the branch's cycles: auto (the exact tangent where the engine has one, else "
                        "central differences), tangent, fd-central or fd-forward (half the copies: Exudyn's 40-point "
                        "bogie branch with --ds 1 took 223 s against 9.5 min for 100 central-difference points)")
    p.add_argument("--json", action="store_true", help="print the critical speeds as JSON")
    p.add_argument("--out", default="hunting-out", metavar="DIR",
                   help=f"folder for {ROOT_LOCUS_CSV}, {BRANCH_CSV} and {RESULT_JSON} (default hunting-out)")
    add_force_argument(p)
    p.set_defaults(func=_cmd_hunting)
