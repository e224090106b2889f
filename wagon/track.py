"""The forcing as an object: the track under a model and each wheel's input (docs/model.md §3.3).

A :class:`Track` answers what an analysis needs to know about the forcing, so that no analysis reads
wagon parameters: the forcing period at a speed (``None`` when the forcing has none), the time after
which the forcing is periodic, the rail profiles ``eta(x)`` (left, right and the centre line
``"vertical"`` the planar models see), and each wheel's input ``eta_i(t) = eta_rail(V t - s_i)`` at its
own position along the track (flat before ``x = 0``). Every model has one (``model.track``); a wagon's
comes from :func:`wagon_track`, built from its parameters and its layout's contacts.

The cosine irregularity (the one formula):

    eta(x) = a/2 * (1 - cos(2 pi (x - x_r) / d))   for x >= x_r,  else 0,

positive downward (a dip in the rail), with depth ``a``, wavelength ``d`` and the rail's start ``x_r``
(0 for the left rail; a right rail may start elsewhere, or be flat). Wheel ``i``, a distance ``s_i``
behind the leading wheelset, is at ``x = V t - s_i``. The scalar functions :func:`irregularity` and
:func:`irregularity_rate` use only ``math`` so that engines may compile them
(e.g. ``numba.njit(irregularity)``) without a second copy of the formula; everything else here calls them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from wagon.layout import Layout, layout
from wagon.parameters import WagonParameters
from wagon.random_track import RAILS, Rail, TrackProfile, generate_profile

#: Length [m] and grid step [m] of the random profile a model's track samples: 10 km is 6 min of travel at
#: 100 km/h; 0.25 m is a quarter of the default band's shortest wavelength (1 m).
RANDOM_PROFILE_LENGTH_M = 10_000.0
RANDOM_PROFILE_DX_M = 0.25


def irregularity(t: float, speed_m_s: float, offset_m: float, depth_m: float, wavelength_m: float) -> float:
    """``eta_i(t)`` [m] for one wheel at ``x = V t - offset`` (flat track before the wheel reaches the section)."""
    x = speed_m_s * t - offset_m
    if x < 0.0:
        return 0.0
    return 0.5 * depth_m * (1.0 - math.cos(2.0 * math.pi * x / wavelength_m))


def irregularity_rate(t: float, speed_m_s: float, offset_m: float, depth_m: float, wavelength_m: float) -> float:
    """``d eta_i / dt`` [m/s] for one wheel."""
    x = speed_m_s * t - offset_m
    if x < 0.0:
        return 0.0
    return 0.5 * depth_m * math.sin(2.0 * math.pi * x / wavelength_m) * 2.0 * math.pi * speed_m_s / wavelength_m


def profile_irregularity(t: float, speed_m_s: float, offset_m: float, dx_m: float, values_m: np.ndarray) -> float:
    """``eta_i(t)`` [m] on a sampled profile, for one wheel at ``x = V t - offset``: linear interpolation.

    ``values_m[j]`` is the profile at ``x_j = j dx`` (wagon/random_track.py): with ``u = x / dx``,
    ``j = min(floor(u), n - 2)``, ``eta = values[j] + (u - j) (values[j + 1] - values[j])``; 0 before ``x = 0``
    (flat track) and NaN beyond the last point (the engines check the run's reach first, so NaN is only a
    safety net that their blow-up checks catch). The one definition of the interpolant: the reference
    compiles it, Exudyn calls it, and :meth:`wagon.random_track.TrackProfile.eta` is its vectorised form.
    Uses only ``math`` and indexing, so ``numba.njit`` compiles it.
    """
    x = speed_m_s * t - offset_m
    if x < 0.0:
        return 0.0
    u = x / dx_m
    last = values_m.shape[0] - 1
    if u > last:
        return math.nan
    j = min(int(math.floor(u)), last - 1)
    return values_m[j] + (u - j) * (values_m[j + 1] - values_m[j])


def profile_irregularity_rate(
    t: float, speed_m_s: float, offset_m: float, dx_m: float, values_m: np.ndarray
) -> float:
    """``d eta_i / dt`` [m/s] of :func:`profile_irregularity`: ``V`` times the slope of the segment holding ``x``.

    The interpolant is piecewise linear, so its rate is piecewise constant (the segment to the right of a
    grid point at the point itself); 0 before ``x = 0``, NaN beyond the last point.
    """
    x = speed_m_s * t - offset_m
    if x < 0.0:
        return 0.0
    u = x / dx_m
    last = values_m.shape[0] - 1
    if u > last:
        return math.nan
    j = min(int(math.floor(u)), last - 1)
    return speed_m_s * (values_m[j + 1] - values_m[j]) / dx_m


class AperiodicForcingError(ValueError):
    """A periodic analysis (shooting, Floquet, stroboscopic sampling) was asked of a forcing with no period."""


def _check_speed(speed_m_s: float) -> float:
    speed = float(speed_m_s)
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed: expected a positive finite speed, got {speed_m_s!r} m/s")
    return speed


@runtime_checkable
class Track(Protocol):
    """The forcing of a model (module docstring); every ``Model`` has one as ``model.track``.

    ``kind`` names it in messages (``"cosine"``, ``"random"``, a toy's own name).
    """

    kind: str

    def period(self, speed_m_s: float) -> float | None:
        """Forcing period [s] at ``speed_m_s``, or ``None`` when the forcing is not periodic."""
        ...

    def periodic_from_s(self, speed_m_s: float) -> float | None:
        """Time [s] from which the forcing is periodic (every wheel on the irregularity), ``None`` if never."""
        ...

    def wheel_eta(self, t_s: float, speed_m_s: float) -> np.ndarray:
        """Each wheel's rail input ``eta_i(t)`` [m], shape (n_wheels,), leading wheel first."""
        ...


def require_period(track: Track, speed_m_s: float) -> float:
    """``track.period(speed_m_s)``, or :class:`AperiodicForcingError` naming the track when it has none."""
    period = track.period(speed_m_s)
    if period is None:
        raise AperiodicForcingError(
            f"track.kind: the {track.kind} track's forcing has no period, so periodic analyses (shooting, Floquet "
            "multipliers, stroboscopic sampling) do not apply"
        )
    return period


@dataclass(frozen=True)
class PerfectTrack:
    """Straight track without irregularity: no forcing (the lateral kinds, docs/model.md §7), so no period either.

    A forced analysis refuses it by name (:func:`require_period`); the autonomous ones of docs/analyses.md §11 are
    the ones that apply.
    """

    n_wheels: int
    kind: str = "perfect"

    def period(self, speed_m_s: float) -> float | None:
        _check_speed(speed_m_s)
        return None

    def periodic_from_s(self, speed_m_s: float) -> float | None:
        _check_speed(speed_m_s)
        return None

    def wheel_eta(self, t_s: float, speed_m_s: float) -> np.ndarray:
        return np.zeros(self.n_wheels)


@dataclass(frozen=True)
class CosineRail:
    """One rail with the cosine dip (module docstring): depth ``a`` >= 0, wavelength ``d`` > 0, start >= 0 [m]."""

    depth_m: float
    wavelength_m: float
    start_m: float = 0.0

    def __post_init__(self) -> None:
        for name, low_ok in (("depth_m", True), ("wavelength_m", False), ("start_m", True)):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and (value >= 0.0 if low_ok else value > 0.0)):
                bound = ">= 0" if low_ok else "> 0"
                raise ValueError(f"rail {name}: expected a finite number {bound} [m], got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)

    def eta(self, x_m: np.ndarray | float) -> np.ndarray:
        """``eta(x)`` [m] at positions ``x_m`` along the track (any shape)."""
        x = np.asarray(x_m, dtype=float)
        flat = [irregularity(float(v), 1.0, self.start_m, self.depth_m, self.wavelength_m) for v in x.reshape(-1)]
        return np.array(flat).reshape(x.shape)


def _rails_for(contacts_rails: tuple[Rail, ...]) -> set[str]:
    """The physical rails ``contacts_rails`` read (the centre line reads both)."""
    out: set[str] = set()
    for rail in contacts_rails:
        out |= {"left", "right"} if rail == "vertical" else {rail}
    return out


@dataclass(frozen=True)
class CosineTrack:
    """The cosine irregularity on a left and a right rail, seen by wheels at ``wheel_offsets_m``.

    Attributes
    ----------
    left, right : CosineRail
    wheel_offsets_m : tuple of float
        ``s_i`` as the forcing sees them [m], leading wheel first (all 0 without wheelset delay).
    wheel_rails : tuple of {"vertical", "left", "right"}
        The rail each wheel runs on (``"vertical"``: the centre line, ``(left + right) / 2``).
    """

    left: CosineRail
    right: CosineRail
    wheel_offsets_m: tuple[float, ...]
    wheel_rails: tuple[Rail, ...]
    kind: str = "cosine"

    def __post_init__(self) -> None:
        offsets = tuple(float(s) for s in self.wheel_offsets_m)
        rails = tuple(self.wheel_rails)
        if len(offsets) != len(rails):
            raise ValueError("wheel_offsets_m, wheel_rails: expected one entry per wheel each")
        if any(not (math.isfinite(s) and s >= 0.0) for s in offsets):
            raise ValueError(f"wheel_offsets_m: expected finite offsets >= 0 [m], got {offsets!r}")
        if any(r not in RAILS for r in rails):
            raise ValueError(f"wheel_rails: expected rails of {RAILS}, got {rails!r}")
        object.__setattr__(self, "wheel_offsets_m", offsets)
        object.__setattr__(self, "wheel_rails", rails)

    @property
    def rails_identical(self) -> bool:
        return self.left == self.right

    def _rails_read(self) -> tuple[CosineRail, ...]:
        named = {"left": self.left, "right": self.right}
        return tuple(named[r] for r in sorted(_rails_for(self.wheel_rails)))

    def period(self, speed_m_s: float) -> float | None:
        """``T = d / V`` [s] when every rail the wheels read has the same wavelength ``d``, else ``None``.

        Rails of different wavelengths give a quasi-periodic forcing (no common period in general).
        A model without wheels is forced by the left rail's wavelength.
        """
        speed = _check_speed(speed_m_s)
        rails = self._rails_read() or (self.left,)
        wavelengths = {r.wavelength_m for r in rails}
        if len(wavelengths) != 1:
            return None
        return rails[0].wavelength_m / speed

    def _entries_m(self) -> list[float]:
        """Where each wheel's forcing becomes periodic: its offset plus the start of the rails it reads [m]."""
        named = {"left": self.left, "right": self.right}
        out = []
        for s, rail in zip(self.wheel_offsets_m, self.wheel_rails, strict=True):
            # s + 0.0 == s exactly: a track starting at x = 0 gives max(s_i) / V as docs/model.md §3.3 states
            out.append(s + max(named[r].start_m for r in _rails_for((rail,))))
        return out

    def periodic_from_s(self, speed_m_s: float) -> float | None:
        """``t_on = max_i(s_i + x_r) / V`` [s]: every wheel on the irregular section (docs/model.md §3.3)."""
        speed = _check_speed(speed_m_s)
        if self.period(speed) is None:
            return None
        entries = self._entries_m()
        return float(np.max(entries)) / speed if entries else 0.0

    def eta(self, x_m: np.ndarray | float, rail: Rail = "vertical") -> np.ndarray:
        """Rail profile at ``x_m`` [m]; ``"vertical"`` is the centre line ``(left + right) / 2``."""
        if rail not in RAILS:
            raise ValueError(f"rail: expected one of {', '.join(RAILS)}, got {rail!r}")
        if rail == "left" or (rail == "vertical" and self.rails_identical):
            return self.left.eta(x_m)
        if rail == "right":
            return self.right.eta(x_m)
        return 0.5 * (self.left.eta(x_m) + self.right.eta(x_m))

    def centre_line(self) -> CosineRail:
        """The one cosine rail the planar models see; ``ValueError`` when the rails differ (their mean is no cosine)."""
        if not self.rails_identical:
            raise ValueError(
                "track: the left and right rails differ, so the centre line is not one cosine; the planar models "
                "see one rail (a model with left and right contacts is needed)"
            )
        return self.left

    def wheel_eta(self, t_s: float, speed_m_s: float) -> np.ndarray:
        """``eta_i(t) = eta_rail_i(V t - s_i)`` [m], shape (n_wheels,)."""
        speed = _check_speed(speed_m_s)
        x = speed * float(t_s) - np.asarray(self.wheel_offsets_m, dtype=float)
        return np.array([float(self.eta(xi, r)) for xi, r in zip(x, self.wheel_rails, strict=True)])


@dataclass(frozen=True, eq=False)
class RandomTrack:
    """A sampled random profile (wagon/random_track.py) seen by wheels at ``wheel_offsets_m``: no period.

    Each wheel reads the rail ``wheel_rails`` names: the full model's wheels the profile's ``"left"`` and
    ``"right"`` rails, the planar models' the centre line ``"vertical"`` (their mean), docs/model.md §3.3.
    """

    profile: TrackProfile
    wheel_offsets_m: tuple[float, ...]
    wheel_rails: tuple[Rail, ...]
    kind: str = "random"

    def period(self, speed_m_s: float) -> float | None:
        _check_speed(speed_m_s)
        return None

    def periodic_from_s(self, speed_m_s: float) -> float | None:
        _check_speed(speed_m_s)
        return None

    def eta(self, x_m: np.ndarray | float, rail: Rail = "vertical") -> np.ndarray:
        return self.profile.eta(x_m, rail)

    def wheel_eta(self, t_s: float, speed_m_s: float) -> np.ndarray:
        """``eta_i(t)`` [m], shape (n_wheels,): :func:`profile_irregularity` on each wheel's rail, as the engines."""
        speed = _check_speed(speed_m_s)
        dx = self.profile.dx_m
        return np.array([
            profile_irregularity(float(t_s), speed, s, dx, self.profile.rail_m(r))
            for s, r in zip(self.wheel_offsets_m, self.wheel_rails, strict=True)
        ])

    def reach_m(self, t_end_s: float, speed_m_s: float) -> float:
        """Farthest position [m] a wheel reaches by ``t_end_s``: the leading wheel's ``V t_end - min(s_i)``."""
        offsets = self.wheel_offsets_m or (0.0,)
        return _check_speed(speed_m_s) * float(t_end_s) - min(offsets)

    def check_reach(self, t_end_s: float, speed_m_s: float) -> None:
        """``ValueError`` naming ``t_eval`` when a run to ``t_end_s`` would pass the end of the sampled profile."""
        reach = self.reach_m(t_end_s, speed_m_s)
        if reach > self.profile.length_m:
            raise ValueError(
                f"t_eval: the random profile ends at {self.profile.length_m:g} m, but the leading wheel reaches "
                f"{reach:g} m by t = {float(t_end_s):g} s at {float(speed_m_s):g} m/s (a shorter run or a lower speed)"
            )


def forcing_offsets_m(params: WagonParameters, model_layout: Layout) -> tuple[float, ...]:
    """Each contact's ``s_i`` as the forcing sees it: the layout's offsets, or all 0 with ``wheelset_delay = false``."""
    offsets = model_layout.wheel_offsets_m
    return offsets if params.track.wheelset_delay else tuple(0.0 for _ in offsets)


def wagon_track(params: WagonParameters, model_layout: Layout) -> CosineTrack | RandomTrack | PerfectTrack:
    """The track of a wagon: ``[track]`` of ``params`` under the contacts of ``model_layout``.

    A layout whose contacts follow no rail profile (every normal law ``constant-load``, the lateral kinds'
    knife-edge rails, docs/model.md §7.2) runs on :class:`PerfectTrack`: straight, no irregularity, no forcing.

    ``kind = "cosine"``: the cosine dip on the left rail, and on the right rail the same dip shifted
    along the track by ``track.right_rail_shift_m`` (its start ``x_r``) with depth
    ``params.right_rail_depth_m`` (docs/model.md §2.5); the defaults give identical rails.
    ``kind = "random"``: the profile of wagon/random_track.py over :data:`RANDOM_PROFILE_LENGTH_M` every
    :data:`RANDOM_PROFILE_DX_M` (sampled on construction; its left and right rails come from its cross level).
    """
    if model_layout.contacts and all(c.normal_law == "constant-load" for c in model_layout.contacts):
        return PerfectTrack(model_layout.n_wheels)
    tr = params.track
    offsets = forcing_offsets_m(params, model_layout)
    rails = tuple(c.rail for c in model_layout.contacts)
    if tr.kind == "random":
        band = (tr.band_min_wavelength_m, tr.band_max_wavelength_m)
        profile = generate_profile(tr.spectrum, tr.seed, RANDOM_PROFILE_LENGTH_M, RANDOM_PROFILE_DX_M, band)
        return RandomTrack(profile, offsets, rails)
    left = CosineRail(tr.irregularity_depth_m, tr.irregularity_wavelength_m)
    right = CosineRail(params.right_rail_depth_m, tr.irregularity_wavelength_m, start_m=tr.right_rail_shift_m)
    return CosineTrack(left, right, offsets, rails)


def checked_track(params: WagonParameters, model_kind: str) -> CosineTrack | RandomTrack | PerfectTrack:
    """The track :func:`wagon_track` gives ``model_kind``'s wheels, checked before any computation.

    The one compatibility check of a wagon, its model kind and its track (the command line and any
    caller that builds tasks ask it first): a planar model reads one rail, the centre line, so unequal
    rails need a model with left and right contacts; a random band must fit the engines' stored
    profile (its length and step). ``ValueError`` names the fields and what is expected.
    """
    model_layout = layout(params, model_kind)
    tr = params.track
    try:
        track = wagon_track(params, model_layout)
    except ValueError as exc:
        if tr.kind != "random":
            raise
        raise ValueError(
            f"track.band_min_wavelength_m, track.band_max_wavelength_m: the band [{tr.band_min_wavelength_m:g}, "
            f"{tr.band_max_wavelength_m:g}] m does not fit the profile every engine reads "
            f"({RANDOM_PROFILE_LENGTH_M:g} m every {RANDOM_PROFILE_DX_M:g} m: wavelengths from "
            f"{2 * RANDOM_PROFILE_DX_M:g} m up to the length): {exc}"
        ) from None
    if isinstance(track, CosineTrack) and "vertical" in track.wheel_rails and not track.rails_identical:
        raise ValueError(
            f"model: the {model_kind} model reads one rail (the centre line) and this track's rails differ "
            f"(track.right_rail_shift_m = {tr.right_rail_shift_m:g}, right rail depth "
            f"{params.right_rail_depth_m:g} m against {tr.irregularity_depth_m:g} m); use a model with left and "
            "right contacts (full)"
        )
    return track


# -- the scalar facts of the wagon's cosine track (for callers holding parameters, not a model) -----------


def wheel_offsets_m(params: WagonParameters, model: str) -> np.ndarray:
    """Distance of each wheel behind the leading wheelset as the forcing sees it [m], leading first.

    Quarter: ``(0, 2L)``; half: ``(0, 2L, 2l, 2l + 2L)`` (docs/model.md §2.4, from :mod:`wagon.layout`).
    With ``track.wheelset_delay = false`` all offsets are zero (wheels in phase).

    Returns
    -------
    ndarray, shape (n_wheels,)
    """
    return np.array(forcing_offsets_m(params, layout(params, model)), dtype=float)


def forcing_period_s(params: WagonParameters, speed_m_s: float) -> float:
    """``T = d / V`` [s], the period of the cosine irregularity (a model's own: ``model.track.period``)."""
    return params.track.irregularity_wavelength_m / speed_m_s


def all_on_irregularity_time_s(params: WagonParameters, model: str, speed_m_s: float) -> float:
    """Time after which every wheel is on the irregular section, so the forcing is T-periodic [s]."""
    return float(np.max(wheel_offsets_m(params, model))) / speed_m_s


__all__ = [
    "AperiodicForcingError",
    "CosineRail",
    "CosineTrack",
    "RandomTrack",
    "Track",
    "all_on_irregularity_time_s",
    "forcing_offsets_m",
    "forcing_period_s",
    "irregularity",
    "irregularity_rate",
    "profile_irregularity",
    "profile_irregularity_rate",
    "require_period",
    "wagon_track",
    "wheel_offsets_m",
]
