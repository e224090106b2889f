"""Random track irregularity: PSD spectra and one sampled profile that every engine reads (docs/model.md §3.3).

Spectra (one-sided, in the spatial angular frequency Ω [rad/m]; S in m²/(rad/m)):

* FRA classes 1-6: ``S(Ω) = k A_v Ω_c² / (Ω² (Ω² + Ω_c²))``, ``k = 0.25``, ``Ω_c = 0.8245 rad/m``,
  ``A_v`` in cm²·rad/m (converted to m² here).
* German low / high interference: ``S(Ω) = A_v Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²))``, ``Ω_c = 0.8246``,
  ``Ω_r = 0.0206 rad/m``, ``A_v`` in m·rad.
* Cross level (angle, rad²/(rad/m)), the German form for every spectrum:
  ``S_c(Ω) = (A_v/b²) Ω_c² Ω² / ((Ω² + Ω_r²)(Ω² + Ω_c²)(Ω² + Ω_s²))``, ``Ω_s = 0.4380 rad/m``, ``b = 0.75 m``.

Generation (random-phase harmonic superposition): on a grid ``x_j = j dx``, ``j = 0..n`` with
``n = ceil(L / dx)``, the frequencies ``Ω_k = k dΩ``, ``dΩ = 2π / (n dx)``, that lie in the band
``[2π/λ_max, 2π/λ_min]`` get amplitudes ``A_k = sqrt(2 S(Ω_k) dΩ)`` and phases ``φ_k`` uniform in
``[0, 2π)`` from ``numpy.random.default_rng(seed)``, and

    η(x) = Σ_k A_k cos(Ω_k x + φ_k).

Since the Ω_k are multiples of 2π/(n dx), the sum on the grid is evaluated exactly by one inverse FFT (the same
harmonic sum, not a different method). Over one whole period ``n dx`` its sample variance is exactly
``Σ_k A_k²/2 = Σ_k S(Ω_k) dΩ``, the rectangle rule of ``∫ S dΩ`` over the band (tests/test_random_track.py).

The cross level has no seed of its own: its phases are the next ``K`` draws of the same generator, after the
``K`` vertical ones (the same frequencies ``Ω_k``). The vertical phases are therefore the first draws of
``default_rng(seed)`` whether or not a model reads the cross level, and one ``seed`` fixes both rails.

The track is flat (0) before ``x = 0`` and ramps in: the sum is multiplied by ``(1 - cos(π x / λ_max))/2`` over
the first ``λ_max`` metres, so that no wheel meets a step at ``x = 0`` (a step of several mm would be a Hertz
impact no real track has; a ride record discards that stretch as transient). Left and right rails are the
vertical profile ± ``b`` times the cross-level angle (both ramped in alike). The stored profile is the two rails
(:class:`TrackProfile`, the CSV's ``left_m, right_m``): the full model's left and right wheels read them, the
quarter and half models their mean, the centre line ``(left + right)/2`` (docs/model.md §3.3). Displacements
are positive downward, as the cosine irregularity of :mod:`wagon.track`.

This module imports numpy only, so every engine can use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from wagon.files import atomic_open_text

# -- spectra: the constants of the FRA and German PSD forms of the module docstring -------------------

#: FRA spectra: ``k`` [-] and the cut-off ``Ω_c`` [rad/m], in the metric form the vehicle-track literature uses
#: (US Federal Railroad Administration track classes).
FRA_K = 0.25
FRA_OMEGA_C_RAD_M = 0.8245

#: FRA roughness coefficient ``A_v`` [cm²·rad/m] per track class 1 (worst) ... 6 (best).
FRA_AV_CM2_RAD_M = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}

#: cm² -> m².
M2_PER_CM2 = 1.0e-4

#: German spectra: cut-off frequencies [rad/m].
GERMAN_OMEGA_C_RAD_M = 0.8246
GERMAN_OMEGA_R_RAD_M = 0.0206
GERMAN_OMEGA_S_RAD_M = 0.4380

#: German roughness coefficient ``A_v`` [m·rad] for low and high track interference.
GERMAN_AV_M_RAD = {"low": 4.032e-7, "high": 1.080e-6}

#: Half the distance between the rails' contact points, ``b`` [m], the cross level's lever.
CROSS_LEVEL_HALF_GAUGE_M = 0.75

#: ``A_v`` of the cross-level spectrum per vertical spectrum [m·rad]. This module has the cross level in
#: the German form only: the German spectra use their own A_v; the FRA classes use the German high-interference
#: A_v (the rougher of the two, a stated choice until FRA cross-level constants are specified).
_FRA_CROSS_LEVEL_AV_M_RAD = GERMAN_AV_M_RAD["high"]

#: Spectrum names, as ``[track] spectrum`` takes them.
SPECTRUM_NAMES = tuple(f"fra-{c}" for c in FRA_AV_CM2_RAD_M) + tuple(f"german-{lvl}" for lvl in GERMAN_AV_M_RAD)

#: Default band in wavelength [m].
DEFAULT_BAND_M = (1.0, 120.0)

Rail = Literal["vertical", "left", "right"]
RAILS = ("vertical", "left", "right")


def check_spectrum(name: str) -> str:
    """``name`` if it is one of :data:`SPECTRUM_NAMES`; ``ValueError`` otherwise."""
    if name not in SPECTRUM_NAMES:
        raise ValueError(f"spectrum: expected one of {', '.join(SPECTRUM_NAMES)}, got {name!r}")
    return name


def vertical_psd(spectrum: str, omega_rad_m: np.ndarray | float) -> np.ndarray:
    """One-sided vertical-profile PSD ``S(Ω)`` [m²/(rad/m)] of ``spectrum`` at ``Ω`` [rad/m] (> 0)."""
    check_spectrum(spectrum)
    w2 = np.asarray(omega_rad_m, dtype=float) ** 2
    family, level = spectrum.split("-")
    if family == "fra":
        a_v = FRA_AV_CM2_RAD_M[int(level)] * M2_PER_CM2
        wc2 = FRA_OMEGA_C_RAD_M**2
        return FRA_K * a_v * wc2 / (w2 * (w2 + wc2))
    a_v = GERMAN_AV_M_RAD[level]
    wc2 = GERMAN_OMEGA_C_RAD_M**2
    return a_v * wc2 / ((w2 + GERMAN_OMEGA_R_RAD_M**2) * (w2 + wc2))


def cross_level_psd(spectrum: str, omega_rad_m: np.ndarray | float) -> np.ndarray:
    """One-sided PSD of the cross-level angle ``S_c(Ω)`` [rad²/(rad/m)] that goes with ``spectrum``."""
    check_spectrum(spectrum)
    family, level = spectrum.split("-")
    a_v = _FRA_CROSS_LEVEL_AV_M_RAD if family == "fra" else GERMAN_AV_M_RAD[level]
    w2 = np.asarray(omega_rad_m, dtype=float) ** 2
    wc2 = GERMAN_OMEGA_C_RAD_M**2
    return (
        (a_v / CROSS_LEVEL_HALF_GAUGE_M**2)
        * wc2
        * w2
        / ((w2 + GERMAN_OMEGA_R_RAD_M**2) * (w2 + wc2) * (w2 + GERMAN_OMEGA_S_RAD_M**2))
    )


# -- generation ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Harmonics:
    """The harmonics of one random profile: ``η(x) = Σ amplitude_k cos(omega_k x + phase_k)``.

    Attributes
    ----------
    omega_rad_m : ndarray
        ``Ω_k = k dΩ`` [rad/m], inside the band.
    amplitude : ndarray
        ``sqrt(2 S(Ω_k) dΩ)`` [m for the vertical profile, rad for the cross level].
    phase_rad : ndarray
        ``φ_k`` [rad].
    d_omega_rad_m : float
        ``dΩ`` [rad/m].
    """

    omega_rad_m: np.ndarray
    amplitude: np.ndarray
    phase_rad: np.ndarray
    d_omega_rad_m: float

    @property
    def variance(self) -> float:
        """``Σ A_k²/2``: the variance over one period [m² or rad²]."""
        return float(np.sum(self.amplitude**2) / 2.0)


def _check_grid(length_m: float, dx_m: float, band_m: tuple[float, float]) -> tuple[int, float, float]:
    """(n, λ_min, λ_max) of a valid grid and band; ValueError naming the field."""
    lam_min, lam_max = (float(v) for v in band_m)
    if not (math.isfinite(lam_min) and math.isfinite(lam_max) and 0.0 < lam_min < lam_max):
        raise ValueError(f"band: expected wavelengths 0 < min < max [m], got {band_m!r}")
    dx = float(dx_m)
    if not (math.isfinite(dx) and 0.0 < dx < lam_min / 2.0):
        raise ValueError(
            f"dx: expected a positive step below half the shortest wavelength ({lam_min / 2:g} m), got {dx_m!r}"
        )
    length = float(length_m)
    if not (math.isfinite(length) and length >= lam_max):
        raise ValueError(
            f"length: expected at least the longest wavelength of the band ({lam_max:g} m), got {length_m!r}"
        )
    return math.ceil(length / dx - 1e-9), lam_min, lam_max


def _harmonics(psd: np.ndarray, omega_grid: np.ndarray, d_omega: float, rng: np.random.Generator) -> Harmonics:
    """Amplitudes ``sqrt(2 S dΩ)`` and phases from ``rng`` for the PSD values ``psd`` at ``omega_grid``."""
    phases = rng.uniform(0.0, 2.0 * math.pi, size=omega_grid.size)
    return Harmonics(omega_grid, np.sqrt(2.0 * psd * d_omega), phases, d_omega)


def _band_omegas(n: int, dx: float, lam_min: float, lam_max: float) -> tuple[np.ndarray, np.ndarray, float]:
    d_omega = 2.0 * math.pi / (n * dx)
    k_lo = math.ceil(2.0 * math.pi / lam_max / d_omega - 1e-9)
    k_hi = math.floor(2.0 * math.pi / lam_min / d_omega + 1e-9)
    k = np.arange(k_lo, k_hi + 1)
    return k, k * d_omega, d_omega


def _superpose_on_grid(h: Harmonics, k: np.ndarray, n: int) -> np.ndarray:
    """``Σ A_k cos(Ω_k x_j + φ_k)`` at ``x_j = j dx``, ``j = 0..n-1``, with ``Ω_k = k 2π/(n dx)``: one inverse FFT."""
    coefficients = np.zeros(n, dtype=complex)
    coefficients[k] = h.amplitude * np.exp(1j * h.phase_rad)
    return n * np.fft.ifft(coefficients).real


@dataclass(frozen=True, eq=False)
class TrackProfile:
    """One sampled random track, the profile every engine reads (module docstring).

    Attributes
    ----------
    x_m : ndarray, shape (n + 1,)
        Grid ``0, dx, ..., n dx`` [m].
    left_m, right_m : ndarray, shape (n + 1,)
        Left and right rail irregularity [m], positive downward.
    spectrum : str
        One of :data:`SPECTRUM_NAMES`.
    seed : int
        Seed of ``numpy.random.default_rng``.
    band_m : (float, float)
        Wavelength band (min, max) [m].
    """

    x_m: np.ndarray
    left_m: np.ndarray
    right_m: np.ndarray
    spectrum: str
    seed: int
    band_m: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("x_m", "left_m", "right_m"):
            arr = np.array(getattr(self, name), dtype=float)  # a private copy, read-only: the profile is fixed
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not (self.x_m.ndim == 1 and self.x_m.shape == self.left_m.shape == self.right_m.shape):
            raise ValueError("x_m, left_m, right_m: expected three 1-D arrays of one length")
        if self.x_m.size < 2 or not np.array_equal(self.x_m, np.arange(self.x_m.size) * self.x_m[1]):
            raise ValueError("x_m: expected the uniform grid 0, dx, 2 dx, ... (at least two points)")
        vertical = 0.5 * (self.left_m + self.right_m)
        vertical.setflags(write=False)
        object.__setattr__(self, "_vertical_m", vertical)  # computed once: every wheel of a planar model reads it

    @property
    def vertical_m(self) -> np.ndarray:
        """Centre-line profile ``(left + right)/2`` [m]: what the quarter and half models see."""
        return self._vertical_m

    @property
    def dx_m(self) -> float:
        """Grid step [m] (``x_j = j dx``)."""
        return float(self.x_m[1])

    def rail_m(self, rail: Rail) -> np.ndarray:
        """The grid values of ``rail`` [m], shape (n + 1,): what the engines interpolate."""
        if rail not in RAILS:
            raise ValueError(f"rail: expected one of {', '.join(RAILS)}, got {rail!r}")
        return {"vertical": self.vertical_m, "left": self.left_m, "right": self.right_m}[rail]

    @property
    def cross_level_rad(self) -> np.ndarray:
        """Cross-level angle ``(left - right)/(2 b)`` [rad]."""
        return (self.left_m - self.right_m) / (2.0 * CROSS_LEVEL_HALF_GAUGE_M)

    @property
    def length_m(self) -> float:
        """Last grid point [m]: the profile is defined on ``x <= length_m``."""
        return float(self.x_m[-1])

    def eta(self, x_m: np.ndarray | float, rail: Rail = "vertical") -> np.ndarray:
        """Irregularity at ``x_m`` [m] by linear interpolation; 0 for ``x < 0`` (flat before the section).

        The vectorised form of :func:`wagon.track.profile_irregularity`, the interpolant both engines
        evaluate (same operations in the same order, so the same numbers bit for bit).

        Raises
        ------
        ValueError
            A position beyond :attr:`length_m` (generate a longer profile), or an unknown ``rail``.
        """
        values = self.rail_m(rail)
        x = np.asarray(x_m, dtype=float)
        if np.any(x > self.length_m):
            raise ValueError(f"x: the profile ends at {self.length_m:g} m, got {float(np.max(x)):g} m")
        last = values.size - 1
        u = np.maximum(x, 0.0) / self.dx_m
        j = np.minimum(np.floor(u), last - 1).astype(np.int64)
        inside = values[j] + (u - j) * (values[j + 1] - values[j])
        return np.where(x < 0.0, 0.0, inside)


def ramp_in(x_m: np.ndarray, ramp_length_m: float) -> np.ndarray:
    """``(1 - cos(π x / ramp))/2`` for ``0 <= x < ramp``, 1 beyond [-]: the start of the random section."""
    x = np.asarray(x_m, dtype=float)
    return np.where(x < ramp_length_m, 0.5 * (1.0 - np.cos(math.pi * np.clip(x, 0.0, None) / ramp_length_m)), 1.0)


@dataclass(frozen=True, eq=False)
class GeneratedTrack:
    """A profile and the harmonics it was built from (for tests and spectra checks).

    ``untapered_vertical_m`` [m] and ``untapered_cross_level_rad`` [rad], shape (n,): the two harmonic sums at
    ``x_j = j dx`` over one whole period, before the ramp-in.
    """

    profile: TrackProfile
    vertical: Harmonics
    cross_level: Harmonics
    untapered_vertical_m: np.ndarray
    untapered_cross_level_rad: np.ndarray


def generate_track(
    spectrum: str,
    seed: int,
    length_m: float,
    dx_m: float,
    band_m: tuple[float, float] = DEFAULT_BAND_M,
) -> GeneratedTrack:
    """Sample a random track (module docstring): the one generator; :func:`generate_profile` returns its profile.

    Parameters
    ----------
    spectrum : str
        One of :data:`SPECTRUM_NAMES`.
    seed : int
        ``numpy.random.default_rng(seed)``, >= 0; the same seed gives the same profile bit for bit.
    length_m : float
        Profile length [m] (rounded up to a whole number of steps), >= the band's longest wavelength.
    dx_m : float
        Grid step [m], below half the band's shortest wavelength.
    band_m : (float, float)
        Wavelength band (min, max) [m].
    """
    check_spectrum(spectrum)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
    n, lam_min, lam_max = _check_grid(length_m, dx_m, band_m)
    dx = float(dx_m)
    k, omega, d_omega = _band_omegas(n, dx, lam_min, lam_max)
    rng = np.random.default_rng(int(seed))
    # vertical phases first, then the cross level's from the same stream (module docstring)
    vertical = _harmonics(vertical_psd(spectrum, omega), omega, d_omega, rng)
    cross = _harmonics(cross_level_psd(spectrum, omega), omega, d_omega, rng)
    eta_v = _superpose_on_grid(vertical, k, n)
    eta_c = _superpose_on_grid(cross, k, n)
    x = np.arange(n + 1) * dx
    # the sum is periodic with period n dx: the last grid point repeats the first
    ramp = ramp_in(x, lam_max)
    v_full = np.append(eta_v, eta_v[0]) * ramp
    c_full = np.append(eta_c, eta_c[0]) * ramp
    b = CROSS_LEVEL_HALF_GAUGE_M
    profile = TrackProfile(
        x_m=x,
        left_m=v_full + b * c_full,
        right_m=v_full - b * c_full,
        spectrum=spectrum,
        seed=int(seed),
        band_m=(lam_min, lam_max),
    )
    return GeneratedTrack(profile, vertical, cross, eta_v, eta_c)


def generate_profile(
    spectrum: str, seed: int, length_m: float, dx_m: float, band_m: tuple[float, float] = DEFAULT_BAND_M
) -> TrackProfile:
    """The :class:`TrackProfile` of :func:`generate_track`."""
    return generate_track(spectrum, seed, length_m, dx_m, band_m).profile


#: Columns of a profile CSV file.
CSV_COLUMNS = ("x_m", "left_m", "right_m")


def write_rails_csv(path: str | Path, x_m: np.ndarray, left_m: np.ndarray, right_m: np.ndarray) -> Path:
    """Write the columns :data:`CSV_COLUMNS` (SI, full precision) atomically (wagon/files.py); returns the path."""
    path = Path(path)
    with atomic_open_text(path, newline="") as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        for row in zip(x_m, left_m, right_m, strict=True):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


def write_profile_csv(profile: TrackProfile, path: str | Path) -> Path:
    """Write a profile's ``x_m, left_m, right_m`` (:func:`write_rails_csv`); returns the path."""
    return write_rails_csv(path, profile.x_m, profile.left_m, profile.right_m)
