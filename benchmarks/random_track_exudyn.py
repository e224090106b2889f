"""How Exudyn reads the random track: three candidates measured on the same run (docs/model.md §3.3's table).

A symbolic user function cannot index a table, so the stored profile reaches Exudyn's Hertz law in one of:

(a) ``harmonic``: the profile as its harmonic sum inside the symbolic function,
    ``eta = ramp(x) sum_k A_k cos(Omega_k x + phi_k)`` (wagon/random_track.py's own harmonics; every term of
    the 10 km profile's band). Exact for the harmonic superposition, not for the stored grid's linear
    interpolant the reference reads, so it differs from the reference by the interpolation error.
(b) ``python``: a Python spring user function calling wagon.track.profile_irregularity (the interpolant).
(c) ``symbolic``: the symbolic law reading three grid segments per wheel from symbolic variables that a
    pre-step user function sets each step (mbs_models.exudyn.contact.ProfileSegments, the engine's choice).

Each runs the quarter wagon (paper, FRA class 5, seed 0) at 100 km/h from static equilibrium with RK44 at
1e-4 s; the wall time per step and the largest ``|q - q_reference| / range(q_reference)`` over the run are
printed, with each time's ratio to (c). (a) costs about a thousand times more per step, so it runs over
``--harmonic-duration`` seconds (default 0.2 s, its cost per step does not depend on the length) and its
agreement is measured over that stretch. No timing is asserted anywhere (machine load varies).

    python -m benchmarks.random_track_exudyn [--duration 20] [--harmonic-duration 0.2]
"""

from __future__ import annotations

import argparse
import contextlib
import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import exudyn as exu
import numpy as np

import mbs_models.exudyn.builder as builder
from comparison.pipeline.registry import build_model
from mbs_models.exudyn.contact import ProfileSegments
from mbs_models.exudyn.engine import build_model as build_exudyn
from wagon.parameters import load_preset
from wagon.random_track import generate_track
from wagon.track import RANDOM_PROFILE_DX_M, RANDOM_PROFILE_LENGTH_M
from wagon.units import kmh_to_m_s

SPEED_M_S = kmh_to_m_s(100.0)


class HarmonicSum(ProfileSegments):
    """Candidate (a) of the random-track study: the profile's harmonic sum inside the symbolic law.

    No variables and no pre-step work, but ~1e4 cosine terms per wheel: measured 1400 times the chosen
    segment variables' cost (benchmarks/random_track_exudyn.py). Kept only for that measurement.
    """

    harmonics: Any = None  # set by :func:`harmonic_candidate` before a system is built
    ramp_m: float = 0.0

    def update(self, t: float) -> None:  # noqa: ARG002 - nothing to set: the sum is a function of t alone
        return None

    def recording_function(self, i: int) -> Callable[..., Any]:
        esym = exu.symbolic
        wheel = self.wheels[i]
        zero = esym.Real(0.0)
        inv_g = 1.0 / wheel.hertz_coefficient
        h = type(self).harmonics
        ramp_m = type(self).ramp_m

        def hertz_spring_force(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):  # noqa: ARG001
            x = esym.max(wheel.speed_m_s * t - wheel.offset_m, zero)
            total = esym.Real(0.0)
            for a, w, p in zip(h.amplitude, h.omega_rad_m, h.phase_rad, strict=True):
                total = total + float(a) * esym.cos(float(w) * x + float(p))
            ramp = esym.IfThenElse(x < ramp_m, 0.5 * (1.0 - esym.cos(math.pi / ramp_m * x)), esym.Real(1.0))
            compression = esym.max(-displacement - ramp * total, zero)
            return -((compression * inv_g) ** 1.5)

        return hertz_spring_force


@contextlib.contextmanager
def harmonic_candidate(params) -> Iterator[int]:
    """Build Exudyn systems with :class:`HarmonicSum` instead of the segments; yields the number of terms."""
    tr = params.track
    band = (tr.band_min_wavelength_m, tr.band_max_wavelength_m)
    generated = generate_track(tr.spectrum, tr.seed, RANDOM_PROFILE_LENGTH_M, RANDOM_PROFILE_DX_M, band)
    HarmonicSum.harmonics = generated.vertical
    HarmonicSum.ramp_m = band[1]
    saved = builder.ProfileSegments
    builder.ProfileSegments = HarmonicSum
    try:
        yield int(generated.vertical.amplitude.size)
    finally:
        builder.ProfileSegments = saved


def _run(model, t_eval: np.ndarray) -> tuple[np.ndarray, float]:
    y0 = model.static_equilibrium().state()
    start = time.perf_counter()
    traj = model.simulate(y0, t_eval, SPEED_M_S)
    wall = time.perf_counter() - start
    if not traj.status.ok:
        raise RuntimeError(f"{model!r}: {traj.status.value} {traj.message}")
    return traj.y[:, : model.n_dof], wall


def _agreement(q: np.ndarray, q_ref: np.ndarray) -> float:
    return float(np.max(np.max(np.abs(q - q_ref), axis=0) / np.ptp(q_ref, axis=0)))


def harmonic_eta_mismatch(params, length_m: float) -> float:
    """``max |eta_harmonic - eta_stored| / range(eta_stored)`` over ``[0, length_m]`` every 1 cm: what (a) changes.

    The harmonic sum is the profile before sampling; the stored grid's linear interpolant differs from it by the
    interpolation error, which the engines would then not share.
    """
    tr = params.track
    band = (tr.band_min_wavelength_m, tr.band_max_wavelength_m)
    generated = generate_track(tr.spectrum, tr.seed, RANDOM_PROFILE_LENGTH_M, RANDOM_PROFILE_DX_M, band)
    h = generated.vertical
    x = np.arange(0.0, length_m, 0.01)
    total = np.zeros_like(x)
    for start in range(0, h.amplitude.size, 500):  # chunks of 500 terms: (n_x, 500) stays small
        sl = slice(start, start + 500)
        total += np.cos(np.outer(x, h.omega_rad_m[sl]) + h.phase_rad[sl]) @ h.amplitude[sl]
    ramp_m = band[1]
    harmonic = np.where(x < ramp_m, 0.5 * (1.0 - np.cos(math.pi * x / ramp_m)), 1.0) * total
    stored = generated.profile.eta(x)
    return float(np.max(np.abs(harmonic - stored)) / np.ptp(stored))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.random_track_exudyn", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--duration", type=float, default=20.0, help="run length of (b), (c) [s] (default 20)")
    parser.add_argument("--harmonic-duration", type=float, default=0.05, help="run length of (a) [s] (default 0.05)")
    args = parser.parse_args(argv)
    params = load_preset("paper").replace({"track.kind": "random", "track.spectrum": "fra-5", "track.seed": 0})
    reference = build_model("reference", params, "quarter", kinematics="exact")
    h = float(reference.solver.max_step_s)
    rows = []
    # the cosine track's symbolic law on the same run: what reading the random profile adds to a step
    cosine = load_preset("paper")
    t_cos = np.linspace(0.0, args.duration, max(2, round(args.duration * 10)) + 1)
    q_cos, wall_cos = _run(build_exudyn(cosine, "quarter", contact_function="symbolic"), t_cos)
    q_cos_ref, _ = _run(build_model("reference", cosine, "quarter", kinematics="exact"), t_cos)
    cosine_row = ("cosine", args.duration, wall_cos / (args.duration / h), _agreement(q_cos, q_cos_ref),
                  "the cosine track's symbolic law, for comparison")
    candidates = (("symbolic", args.duration), ("python", args.duration), ("harmonic", args.harmonic_duration))
    for name, duration in candidates:
        t_eval = np.linspace(0.0, duration, max(2, round(duration * 10)) + 1)  # every 0.1 s: few chunks
        q_ref, _ = _run(reference, t_eval)
        terms = ""
        if name == "harmonic":
            with harmonic_candidate(params) as n_terms:
                q, wall = _run(build_exudyn(params, "quarter", contact_function="symbolic"), t_eval)
            mismatch = harmonic_eta_mismatch(params, SPEED_M_S * args.duration)
            terms = f"{n_terms} cosine terms per wheel; its eta vs the stored interpolant: {mismatch:.1e} of the range"
        else:
            q, wall = _run(build_exudyn(params, "quarter", contact_function=name), t_eval)
        rows.append((name, duration, wall / (duration / h), _agreement(q, q_ref), terms))
    base = rows[0][2]
    print(f"Exudyn on the random track (paper, fra-5, seed 0), quarter wagon, {SPEED_M_S * 3.6:g} km/h, "
          f"RK44 h = {h:g} s; max|dq|/range against the reference (exact kinematics) on the same run")
    print(f"{'candidate':10s} {'run [s]':>8s} {'us/step':>9s} {'x (c)':>7s} {'max|dq|/range':>14s}")
    for name, duration, per_step, agreement, terms in [*rows, cosine_row]:
        print(f"{name:10s} {duration:8g} {per_step * 1e6:9.1f} {per_step / base:7.1f} {agreement:14.2e}  {terms}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
