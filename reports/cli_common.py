"""Argument groups and input checks shared by every ``wagon-study`` subcommand.

All input is validated here, before any simulation starts; a bad value ends
the program with exit code 2 and one line naming the field (``UsageError``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from typing import Any

from comparison.registry import ENGINE_KINEMATICS, check_engine_options, engine_names
from wagon.model import kmh_to_m_s
from wagon.parameters import ParameterError, WagonParameters, resolve_parameters

#: Speeds the study accepts [km/h]. Above 0 by definition; 500 km/h is beyond
#: any freight wagon and beyond where the irregularity model means anything.
MIN_SPEED_KMH = 0.0
MAX_SPEED_KMH = 500.0

EXIT_USAGE = 2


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
    g.add_argument("--model", default="quarter", help="quarter (6 DOF) or half (10 DOF); default quarter")
    g.add_argument(
        "--engine",
        default="reference",
        help=f"{' or '.join(engines or engine_names())}; default reference",
    )
    kin = ", ".join(f"{e}: {'/'.join(k)}" for e, k in ENGINE_KINEMATICS.items())
    g.add_argument(
        "--kinematics",
        default=None,
        help=f"paper (small-angle, the paper's matrices) or exact (planar rigid-body); supported: {kin}; "
        "default: the engine's first",
    )
    return p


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


def check_speed_kmh(value: Any, field: str = "speed") -> float:
    """A speed in km/h, within (MIN_SPEED_KMH, MAX_SPEED_KMH]; returns m/s."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{field}: expected a speed in km/h, got {value!r}") from None
    if not math.isfinite(v) or v <= MIN_SPEED_KMH or v > MAX_SPEED_KMH:
        raise UsageError(f"{field}: expected a speed in km/h in (0, {MAX_SPEED_KMH:g}], got {value!r}")
    return kmh_to_m_s(v)


def check_positive(value: Any, field: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{field}: expected a positive number ({unit}), got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise UsageError(f"{field}: expected a positive number ({unit}), got {value!r}")
    return v


def check_positive_int(value: Any, field: str) -> int:
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise UsageError(f"{field}: expected a positive integer, got {value!r}") from None
    if v <= 0 or str(value).strip() not in (str(v), f"+{v}"):
        raise UsageError(f"{field}: expected a positive integer, got {value!r}")
    return v


def parse_speed_range(text: str, field: str = "speeds") -> list[float]:
    """``START:STOP:STEP`` in km/h (STOP included when on the grid), or a comma list; returns km/h."""
    text = str(text).strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise UsageError(f"{field}: expected START:STOP:STEP in km/h, got {text!r}")
        start, stop, step = (check_positive(p, field, "km/h") for p in parts)
        if stop < start:
            raise UsageError(f"{field}: expected STOP >= START, got {text!r}")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        speeds = [round(start + i * step, 10) for i in range(n)]
    else:
        speeds = [check_positive(p, field, "km/h") for p in text.split(",") if p.strip()]
        if not speeds:
            raise UsageError(f"{field}: expected at least one speed in km/h, got {text!r}")
    for v in speeds:
        check_speed_kmh(v, field)
    return speeds


def print_json(payload: Any) -> None:
    json.dump(payload, sys.stdout, indent=2, allow_nan=True)
    sys.stdout.write("\n")
