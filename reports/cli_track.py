"""``wagon-study track``: write the track profile of a parameter set as CSV (docs/model.md §3.3).

The file has the columns ``x_m, left_m, right_m`` (SI, positive downward, flat before ``x = 0``): for
``[track] kind = "random"`` the sampled profile of wagon/random_track.py (spectrum, band and seed from the
parameters), for ``kind = "cosine"`` the cosine irregularity of wagon/track.py on both rails. The quarter
and half models see the centre line, ``(left + right)/2``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from reports.cli_common import MAX_OUTPUT_ROWS, UsageError, check_positive, parameters_from_args, preset_parent
from reports.outputs import output_file
from wagon.layout import layout
from wagon.parameters import WagonParameters
from wagon.random_track import generate_profile, write_profile_csv, write_rails_csv
from wagon.track import RANDOM_PROFILE_DX_M, RANDOM_PROFILE_LENGTH_M, wagon_track
from wagon.units import MM_PER_M

#: The defaults are the stored profile the engines read (wagon.track): 10 km (6 min of travel at 100 km/h), every
#: 0.25 m (a quarter of the default band's shortest wavelength, 1 m).
DEFAULT_LENGTH_M = RANDOM_PROFILE_LENGTH_M
DEFAULT_DX_M = RANDOM_PROFILE_DX_M


def _cosine_rails(params: WagonParameters, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The left and right cosine rails at ``x_m`` [m]: the rails the engines read (wagon.track.wagon_track under
    the full wagon's contacts, which read each rail; a planar model reads their centre line)."""
    track = wagon_track(params, layout(params, "full"))
    return track.eta(x_m, "left"), track.eta(x_m, "right")


def _cmd_track(args: argparse.Namespace) -> int:
    params = parameters_from_args(args)
    length = check_positive(args.length, "length", "m")
    dx = check_positive(args.dx, "dx", "m")
    n_points = length / dx + 1.0  # inf for a denormal step
    if not n_points <= MAX_OUTPUT_ROWS:
        raise UsageError(
            f"length, dx: expected at most {MAX_OUTPUT_ROWS} points (length / dx + 1), got {n_points:.3g} "
            f"(length {length:g} m, dx {dx:g} m)"
        )
    out = output_file(args.out)
    track = params.track
    if track.kind == "random":
        band = (track.band_min_wavelength_m, track.band_max_wavelength_m)
        try:
            profile = generate_profile(track.spectrum, track.seed, length, dx, band)
        except ValueError as exc:  # dx or length against the band: input, named by the message
            raise UsageError(str(exc)) from None
        write_profile_csv(profile, out)
        rms_mm = MM_PER_M * float(np.sqrt(np.mean(profile.vertical_m[profile.x_m >= band[1]] ** 2)))
        print(
            f"random track {track.spectrum}, seed {track.seed}, wavelengths {band[0]:g}-{band[1]:g} m: "
            f"{profile.x_m.size} points every {dx:g} m to {profile.length_m:g} m, "
            f"vertical rms {rms_mm:.3f} mm after the {band[1]:g} m ramp-in -> {out}"
        )
        return 0
    x = np.arange(math.ceil(length / dx - 1e-9) + 1) * dx
    left, right = _cosine_rails(params, x)
    write_rails_csv(out, x, left, right)
    print(
        f"cosine track, depth {track.irregularity_depth_m * MM_PER_M:g} mm, "
        f"wavelength {track.irregularity_wavelength_m:g} m: {x.size} points every {dx:g} m to {x[-1]:g} m -> {out}"
    )
    return 0


def register(subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    """Add ``track`` to the ``wagon-study`` parser (parameters only: no model or engine is built)."""
    p = subparsers.add_parser(
        "track",
        parents=[preset_parent()],
        help="write the preset's track profile as CSV (x_m, left_m, right_m; SI, positive down): the random "
        "profile every engine will read ([track] kind = \"random\"), or the cosine irregularity",
    )
    p.add_argument("--length", default=str(DEFAULT_LENGTH_M), metavar="M",
                   help=f"profile length [m] (default {DEFAULT_LENGTH_M:g}; rounded up to a whole step)")
    p.add_argument("--dx", default=str(DEFAULT_DX_M), metavar="M",
                   help=f"grid step [m] (default {DEFAULT_DX_M:g}; below half the band's shortest wavelength)")
    p.add_argument("--out", default="wagon-track.csv", metavar="FILE.csv",
                   help="CSV file to write (default wagon-track.csv)")
    p.set_defaults(func=_cmd_track)
