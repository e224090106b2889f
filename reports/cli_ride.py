"""``wagon-study ride``: the railway criteria of one run on the preset's track (docs/model.md §3.6).

The wagon starts from static equilibrium on the preset's track (the cosine dip or the random profile every
engine reads, docs/model.md §3.3), runs ``--duration`` seconds at ``--speed``, and the first ``--transient``
seconds are discarded; the rest, sampled at ``--fs`` Hz, is the record the criteria are computed from
(:func:`comparison.dynamics.criteria.record_criteria`: Sperling's ``Wz`` from the Welch PSD of the floor
acceleration, EN 12299's ``6 a_ZP95`` with the Wb filter, wheel unloading, the largest wheel force against
``Q0 + 90 kN`` and the time out of contact). The accelerations are each engine's own
(``Trajectory.accelerations``), not differences of samples.

The output keys are those of ``orbit --json`` (:func:`reports.cli_analyses.criteria_payload`) plus
``comfort_nmv_z`` (per floor point, m/s²), ``record_s``, ``transient_s`` and ``sampling_hz``.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from comparison.dynamics.criteria import (
    EN12299_SETTLE_S,
    EN12299_WINDOW_S,
    WB_MIN_SAMPLING_HZ,
    RideCriteria,
    record_criteria,
)
from comparison.pipeline.registry import build_model
from reports.cli_analyses import criteria_payload
from reports.cli_common import (
    MAX_OUTPUT_ROWS,
    UsageError,
    check_positive,
    check_speed_kmh,
    model_from_args,
    model_parameters_from_args,
    print_json,
    solver_from_args,
    solver_parent,
)
from wagon.model import ComputationError, m_s_to_kmh
from wagon.track import RandomTrack

#: Motion discarded before the record [s] when ``--transient`` is not given: the random profile ramps in over
#: its longest wavelength (120 m by default, 4.3 s at 100 km/h, wagon/random_track.py), so 5 s puts the record
#: on the full profile from 87 km/h up; at lower speeds, or on the lightly damped cosine runs, state a longer one.
DEFAULT_TRANSIENT_S = 5.0

#: Simulated time when ``--duration`` is not given [s]: 55 s of record after the default transient, eleven of
#: EN 12299's 5 s windows after its 5 s filter settling and five of Sperling's 10 s Welch segments.
DEFAULT_DURATION_S = 60.0

#: Shortest record [s]: EN 12299 drops the Wb filter's first seconds and needs one whole window after them.
MIN_RECORD_S = EN12299_SETTLE_S + EN12299_WINDOW_S

#: Longest run [s] (as ``simulate``'s bound, reports.cli_common.MAX_DURATION_S, is for its CSV rows; a ride keeps
#: its samples in memory: 1e4 s at 400 Hz are 4e6 rows of ~30 numbers, 1 GB).
MAX_RIDE_DURATION_S = 1.0e4


def ride_times(duration_s: float, transient_s: float, fs_hz: float) -> np.ndarray:
    """Sample times ``k / fs`` [s] in ``[transient, duration)``: a record of ``(duration - transient) fs`` samples."""
    first = math.ceil(transient_s * fs_hz - 1e-9)
    end = math.floor(duration_s * fs_hz + 1e-9)
    return np.arange(first, end) / fs_hz


def _check_inputs(args: argparse.Namespace) -> tuple[float, float, float, float]:
    """``(speed [m/s], duration [s], transient [s], fs [Hz])`` checked; ``UsageError`` naming the field."""
    speed = check_speed_kmh(args.speed)
    duration = check_positive(args.duration, "duration", "s")
    if duration > MAX_RIDE_DURATION_S:
        raise UsageError(f"duration: expected at most {MAX_RIDE_DURATION_S:g} s, got {args.duration!r}")
    try:
        transient = float(args.transient)
    except (TypeError, ValueError):
        raise UsageError(f"transient: expected a number of seconds >= 0, got {args.transient!r}") from None
    if not (math.isfinite(transient) and transient >= 0.0):
        raise UsageError(f"transient: expected a number of seconds >= 0, got {args.transient!r}")
    fs = check_positive(args.fs, "fs", "Hz")
    if fs < WB_MIN_SAMPLING_HZ:
        raise UsageError(f"fs: the Wb filter needs at least {WB_MIN_SAMPLING_HZ:g} Hz, got {args.fs!r}")
    if duration - transient < MIN_RECORD_S:
        raise UsageError(
            f"duration: expected at least the transient plus {MIN_RECORD_S:g} s of record (EN 12299's filter "
            f"settling and one window), got {duration:g} s with a {transient:g} s transient"
        )
    n_samples = (duration - transient) * fs
    if not n_samples <= MAX_OUTPUT_ROWS:  # before allocating: 1e12 Hz asked for 80 TiB
        raise UsageError(
            f"fs: expected at most {MAX_OUTPUT_ROWS} samples in the record ((duration - transient) x fs), "
            f"got {n_samples:.3g} at {args.fs!r} Hz"
        )
    return speed, duration, transient, fs


def ride_payload(model, speed_m_s: float, criteria: RideCriteria, fs_hz: float) -> dict[str, Any]:
    """The ``ride --json`` document."""
    return {
        "engine": model.engine,
        "model": model.model,
        "kinematics": model.kinematics,
        "track_kind": model.track.kind,
        "speed_kmh": m_s_to_kmh(speed_m_s),
        "status": criteria.status.value,
        **criteria_payload(model.model, criteria),
        "comfort_nmv_z": {p: float(v) for p, v in zip(criteria.floor_points, criteria.comfort_z_m_s2, strict=True)},
        "comfort_units": "m/s^2 (EN 12299 6 a_ZP95, Wb-weighted, 5 s windows)",
        "record_s": float(criteria.record_s),
        "transient_s": float(criteria.transient_s),
        "sampling_hz": float(fs_hz),
    }


def _cmd_ride(args: argparse.Namespace) -> int:
    speed, duration, transient, fs = _check_inputs(args)
    choice = model_from_args(args)
    params = model_parameters_from_args(args, choice.model)
    solver = solver_from_args(args, choice.engine)
    model = build_model(choice.engine, params, choice.model, kinematics=choice.kinematics, solver=solver)
    if isinstance(model.track, RandomTrack) and model.track.reach_m(duration, speed) > model.track.profile.length_m:
        raise UsageError(
            f"duration: the random profile ends at {model.track.profile.length_m:g} m, {duration:g} s at "
            f"{m_s_to_kmh(speed):g} km/h reaches {model.track.reach_m(duration, speed):g} m"
        )
    eq = model.static_equilibrium().checked()
    t_eval = ride_times(duration, transient, fs)
    start = time.perf_counter()
    traj = model.simulate(eq.state(), t_eval, speed)
    wall = time.perf_counter() - start
    if not traj.status.ok:
        reached = traj.t[-1] if traj.t.size else transient
        raise ComputationError(f"{traj.status.value} after {reached:g} s of {duration:g} s: {traj.message}")
    n = model.n_dof
    criteria = record_criteria(
        params, model.kinematics, model.state_names[:n], traj.q, traj.qdot, traj.accelerations, traj.contact_forces,
        eq.contact_forces, fs, transient, readings=model.layout.observables,
    )
    payload = ride_payload(model, speed, criteria, fs)
    if args.json:
        print_json(payload)
        return 0
    print(
        f"ride: {model.engine} {model.model} ({model.kinematics}) on the {model.track.kind} track at "
        f"{payload['speed_kmh']:g} km/h: {payload['record_s']:g} s record after a {transient:g} s transient "
        f"({wall:.1f} s wall)"
    )
    for point in criteria.floor_points:
        print(
            f"  {point:7s} Sperling Wz {payload['sperling_wz'][point]:.3f}   "
            f"EN 12299 comfort {payload['comfort_nmv_z'][point]:.4f} m/s^2"
        )
    for name, unloading, q_max, limit, out in zip(
        payload["contacts"], payload["wheel_unloading"], payload["max_wheel_force_n"], payload["wheel_force_limit_n"],
        payload["fraction_out_of_contact"], strict=True,
    ):
        print(
            f"  {name:16s} dQ/Q0 {unloading:.3f}   max force {q_max / 1e3:.1f} kN (limit {limit / 1e3:.1f} kN)   "
            f"out of contact {out:.3%}"
        )
    return 0


def register(sub: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    """Add ``ride`` to the ``wagon-study`` subcommands (reports.cli)."""
    p = sub.add_parser(
        "ride",
        parents=[*parents, solver_parent()],
        help="railway criteria (Sperling Wz, EN 12299 comfort, wheel unloading) of one run on the preset's track "
        "(cosine or random) after a stated transient",
    )
    p.add_argument("--speed", default="100", help="train speed [km/h] (default 100)")
    p.add_argument("--duration", default=f"{DEFAULT_DURATION_S:g}",
                   help=f"simulated time [s], transient included (default {DEFAULT_DURATION_S:g})")
    p.add_argument("--transient", default=f"{DEFAULT_TRANSIENT_S:g}",
                   help=f"motion discarded before the record [s] (default {DEFAULT_TRANSIENT_S:g})")
    p.add_argument("--fs", default=f"{WB_MIN_SAMPLING_HZ:g}",
                   help=f"record sampling rate [Hz], >= {WB_MIN_SAMPLING_HZ:g} for the Wb filter "
                   f"(default {WB_MIN_SAMPLING_HZ:g})")
    p.add_argument("--json", action="store_true", help="print the criteria as JSON")
    p.set_defaults(func=_cmd_ride)
