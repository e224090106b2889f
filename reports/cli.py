"""``wagon-study``: the command line, the top of the stack.

Subcommands here: ``params``, ``static``, ``modes``, ``simulate``. The
analysis subcommands (orbit, lyapunov, sweep, ...) register themselves from
``reports.cli_analyses``; the report from ``reports.cli_report``.

Every input is checked before any computation; a bad value exits with code 2
and one line naming the field.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import math
import os
import sys
import time

import numpy as np

from comparison.pipeline.registry import build_model
from comparison.pipeline.sweep import interrupt_on_sigterm
from reports.cli_common import (
    EXIT_FAILURE,
    EXIT_USAGE,
    UsageError,
    check_speed_kmh,
    model_from_args,
    model_parameters_from_args,
    model_parent,
    output_times,
    parameters_from_args,
    preset_parent,
    print_json,
    solver_from_args,
    solver_parent,
)
from reports.outputs import output_file, tool_version
from wagon.files import OutputPathError, atomic_open_text
from wagon.layout import LATERAL_KINDS, coordinate_of, is_rotation
from wagon.model import ComputationError, contact_names, m_s_to_kmh, max_speed_kmh, state_names
from wagon.parameters import preset_names

#: Modules that add subcommands with ``register(subparsers, parents)``; absent ones are skipped.
SUBCOMMAND_MODULES = ("reports.cli_analyses", "reports.cli_report", "reports.cli_regime", "reports.cli_track",
                      "reports.cli_hunting",
                      "reports.cli_ride", "benchmarks.cli")


def _cmd_params(args: argparse.Namespace) -> int:
    if args.list:
        for name in preset_names():
            print(name)
        return 0
    params = parameters_from_args(args)
    if args.json:
        print_json(params.to_dict())
    else:
        sys.stdout.write(params.to_toml())
    return 0


def _build(args: argparse.Namespace, *, with_solver: bool = False):
    choice = model_from_args(args)
    params = model_parameters_from_args(args, choice.model)
    solver = solver_from_args(args, choice.engine) if with_solver else None
    return build_model(choice.engine, params, choice.model, kinematics=choice.kinematics, solver=solver)


def _identity(model) -> dict[str, str]:
    """Which engine, model and kinematics produced a payload (every JSON output says so)."""
    return {"engine": model.engine, "model": model.model, "kinematics": model.kinematics}


def _cmd_static(args: argparse.Namespace) -> int:
    model = _build(args)
    eq = model.static_equilibrium().checked()
    payload = {
        "state_names": list(model.state_names[: model.n_dof]),
        "x": [float(v) for v in eq.q],
        "contact_forces_n": [float(v) for v in eq.contact_forces],
        "residual": float(eq.residual),
        **_identity(model),
    }
    if args.json:
        print_json(payload)
    else:
        signs = "positive down" if model.layout.weighted else "y positive left, yaw positive turning left"
        print(f"static equilibrium ({model.engine}, {model.model}, {model.kinematics} kinematics; SI, {signs})")
        for name, value in zip(payload["state_names"], payload["x"], strict=True):
            unit = "rad" if is_rotation(coordinate_of(name)) else "m"
            print(f"  {name:<16s} {value: .9e} {unit}")
        for name, f in zip(contact_names(model.model), payload["contact_forces_n"], strict=True):
            print(f"  {name:<16s} {f: .9e} N")
        print(f"  relative residual {payload['residual']:.2e}")
    return 0


def _cmd_modes(args: argparse.Namespace) -> int:
    choice = model_from_args(args)
    autonomous = choice.model in LATERAL_KINDS
    if autonomous and args.speed is None:
        raise UsageError(f"speed: the {choice.model} model's modes depend on the speed (creep damping ~ 1/V); give "
                         "--speed in km/h")
    if not autonomous and args.speed is not None:
        raise UsageError(f"speed: the {choice.model} model's modes are about static equilibrium and take no speed, "
                         f"got {args.speed!r}")
    speed = check_speed_kmh(args.speed, max_kmh=max_speed_kmh(choice.model)) if autonomous else None
    model = _build(args)
    modes = model.linear_modes_at(speed) if autonomous else model.linear_modes()
    payload = {
        "frequencies_hz": [float(v) for v in modes.frequencies_hz],
        "damping_ratios": [float(v) for v in modes.damping_ratios],
        **_identity(model),
    }
    if speed is not None:
        payload["speed_kmh"] = m_s_to_kmh(speed)
    if args.json:
        print_json(payload)
    else:
        about = f"centred running at {m_s_to_kmh(speed):g} km/h" if speed is not None else "static equilibrium"
        print(f"linear modes about {about} ({model.engine}, {model.model}, {model.kinematics})")
        print("  f = |lambda|/2pi [Hz]   zeta = -Re(lambda)/|lambda|")
        for f, z in zip(payload["frequencies_hz"], payload["damping_ratios"], strict=True):
            print(f"  {f:12.6f}   {z:.6f}")
    return 0


def _initial_offsets(texts: list[str], model_kind: str) -> dict[int, float]:
    """``--initial NAME=VALUE`` (SI) as state indices and offsets from static equilibrium; ``UsageError`` naming
    ``initial`` for an unknown state name or a value that is not a finite number."""
    names = state_names(model_kind)
    offsets: dict[int, float] = {}
    for text in texts:
        name, sep, value = (part.strip() for part in text.partition("="))
        if not sep or name not in names:
            raise UsageError(f"initial: expected NAME=VALUE with NAME one of the {model_kind} model's states "
                             f"({', '.join(names)}), got {text!r}")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not math.isfinite(number):
            raise UsageError(f"initial: expected a finite number (SI) for {name}, got {value!r}")
        offsets[names.index(name)] = number
    return offsets


def _cmd_simulate(args: argparse.Namespace) -> int:
    choice = model_from_args(args)
    speed = check_speed_kmh(args.speed, max_kmh=max_speed_kmh(choice.model))
    t_eval = output_times(args.duration, args.dt_out)
    offsets = _initial_offsets(args.initial, choice.model)
    out = output_file(args.out)
    model = _build(args, with_solver=True)
    y0 = model.static_equilibrium().state()
    for index, offset in offsets.items():
        y0[index] += offset
    start = time.perf_counter()
    traj = model.simulate(y0, t_eval, speed)
    wall = time.perf_counter() - start
    header = ["t", *state_names(model.model), *contact_names(model.model)]
    # atomic: an interrupted write leaves the previous file, never a shorter valid-looking one
    with atomic_open_text(out, newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in np.column_stack([traj.t, traj.y, traj.contact_forces]):
            writer.writerow([repr(float(v)) for v in row])
    print(
        f"{traj.status.value}: {model.engine} {model.model} ({model.kinematics}, {model.solver.method}) at "
        f"{m_s_to_kmh(speed):g} km/h, "
        f"{traj.t[-1] if traj.t.size else 0.0:g} s simulated in {wall:.2f} s wall, {traj.t.size} rows -> {out}"
        + (f" ({traj.message})" if traj.message else "")
    )
    return 0 if traj.status.ok else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wagon-study",
        description="Exudyn vs reference-ODE validation study of a freight wagon's nonlinear vertical vibration "
        "(Yang, Wang & Zhao, ERA 30(12), 2022). SI units inside; km/h and mm at the edges.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {tool_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    params_p = preset_parent()
    both = [params_p, model_parent()]

    p = sub.add_parser("params", parents=[params_p], help="print the resolved parameters")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print as JSON")
    fmt.add_argument("--toml", action="store_true", help="print as TOML (default)")
    p.add_argument("--list", action="store_true", help="list the shipped presets and exit")
    p.set_defaults(func=_cmd_params)

    p = sub.add_parser("static", parents=both, help="static equilibrium on flat track (SI, positive down)")
    p.add_argument("--json", action="store_true", help="print {state_names, x, contact_forces_n} as JSON")
    p.set_defaults(func=_cmd_static)

    p = sub.add_parser(
        "modes",
        parents=both,
        help="linear modes about static equilibrium: undamped natural frequency |lambda|/2pi and "
        "damping ratio zeta = -Re(lambda)/|lambda| of the damped eigenvalues, sorted by frequency",
    )
    p.add_argument("--json", action="store_true", help="print {frequencies_hz, damping_ratios} as JSON")
    p.add_argument("--speed", default=None,
                   help="speed [km/h] of the centred running the lateral kinds' modes are about (required by them, "
                        "refused by the others)")
    p.set_defaults(func=_cmd_modes)

    p = sub.add_parser(
        "simulate",
        parents=[*both, solver_parent()],
        help="time history from static equilibrium; CSV of t, states, velocities, contact forces (SI)",
    )
    p.add_argument("--speed", default="100", help="train speed [km/h] (default 100)")
    p.add_argument("--initial", action="append", default=[], metavar="STATE=VALUE",
                   help="offset of one state from static equilibrium at t = 0 (SI), e.g. wheelset1_y=0.005: a lateral "
                        "kind on perfect track needs a disturbance to move (repeatable)")
    p.add_argument("--duration", default="60", help="simulated time [s] (default 60)")
    p.add_argument("--dt-out", default="0.001", help="output interval [s] (default 0.001)")
    p.add_argument(
        "--out", default="wagon-simulate.csv", metavar="FILE.csv", help="CSV file to write (default wagon-simulate.csv)"
    )
    p.set_defaults(func=_cmd_simulate)

    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is None or not (name == exc.name or name.startswith(exc.name + ".")):
                raise
            continue
        module.register(sub, both)
    return parser


#: Exit status when stdout's reader closed the pipe: 128 + SIGPIPE, what the shell reports for a process
#: that SIGPIPE ended (``yes | head`` gives it too).
EXIT_BROKEN_PIPE = 141


def main(argv: list[str] | None = None) -> int:
    interrupt_on_sigterm()  # SIGTERM stops a run as Ctrl-C does: workers stopped, finished results kept
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # here, not at exit: a closed pipe is then caught below
        return code
    except UsageError as exc:
        print(f"wagon-study {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ComputationError as exc:
        print(f"wagon-study {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OutputPathError as exc:
        # an output replaced by a link or a device while the command ran (checked before it, refused at the write)
        print(f"wagon-study {args.command}: error: out: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # the reader of stdout went away (``| head``): stop quietly, as a process killed by SIGPIPE does;
        # stdout goes to the null device so the interpreter's final flush cannot raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
