"""Railway criteria of a motion: Sperling's Wz, the EN 12299 comfort component, wheel unloading.

Pure functions of arrays, SI units in and out (m/s², N, Hz, s); the only unit
change is inside Sperling's formula, which wants accelerations in cm/s².
Specification: docs/model.md §3.6.

* **Sperling's ride index** (vertical) ``Wz = (2 ∫ B²(f) G_a(f) df)^0.15`` over
  0.5-30 Hz, ``G_a`` the one-sided PSD of the vertical floor acceleration in
  (cm/s²)²/Hz: from a record (:func:`sperling_wz`, Welch PSD) or from the
  harmonics of a periodic motion (:func:`sperling_wz_harmonics`, no window, no
  transient).
* **EN 12299 vertical comfort component** ``6 a_ZP95`` (:func:`en12299_comfort_z`):
  ``a`` the rms of the Wb-weighted acceleration (ISO 8041-1 Wb) over
  consecutive 5 s windows, ``a_ZP95`` their 95th percentile.
* **Wheel unloading** per wheel (:func:`wheel_unloading`): ``ΔQ/Q0``, the
  largest wheel force against ``90 kN + Q0``, the fraction of time out of
  contact.
* **Floor points** of the car body's centre line (:func:`floor_points`,
  :func:`floor_displacement`, :func:`floor_acceleration`): ``front`` at
  ``s = -l`` (above bogie1, the quarter model's bogie), ``centre`` at 0,
  ``rear`` at ``+l``, with ``l`` the secondary lever arm of the parameters.

Nothing here reads a model or a trajectory object: the ``orbit`` and ``ride``
runners (:mod:`comparison.pipeline.runners`) and ``wagon-study ride`` apply the
criteria to an engine's run; ``orbit --json`` and the report show them.
"""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass

import numpy as np
import scipy.signal

from comparison.dynamics.results import AnalysisResult
from wagon.layout import Observables
from wagon.model import Kinematics, Status
from wagon.parameters import WagonParameters

# -- Sperling ----------------------------------------------------------------------------------------

#: Sperling's formula takes accelerations in cm/s².
CM_PER_M = 100.0

#: Band of the Sperling integral [Hz] (docs/model.md §3.6).
SPERLING_BAND_HZ = (0.5, 30.0)

#: Exponent of the mean square in ``Wz = (2 ∫ B² G_a df)^0.15`` (docs/model.md §3.6; 0.15 = 0.3 / 2, so a single
#: harmonic of peak ``a`` gives ``(a B)^0.3``, Sperling's original single-frequency form).
SPERLING_EXPONENT = 0.15

#: Constants of Sperling's vertical frequency weighting
#: ``B(f) = 0.588 √[(1.911 f² + (0.25 f²)²) / ((1 - 0.277 f²)² + (1.563 f - 0.0368 f³)²)]``, f in Hz, as given in
#: docs/model.md §3.6 (the rational form of Sperling & Betzhold's weighting found in the railway literature, e.g. Garg &
#: Dukkipati, Dynamics of Railway Vehicle Systems, 1984).
SPERLING_B_GAIN = 0.588
SPERLING_B_NUM_F2 = 1.911
SPERLING_B_NUM_F4 = 0.25
SPERLING_B_DEN_F2 = 0.277
SPERLING_B_DEN_F1 = 1.563
SPERLING_B_DEN_F3 = 0.0368

#: Welch segment for the record path [s]: a 0.1 Hz bin, five bins across the lower band edge. Hann window,
#: 50 % overlap, one-sided density (scipy.signal.welch's defaults for the window and overlap).
SPERLING_WELCH_SEGMENT_S = 10.0

#: Relative error of the record path's Wz on a pure sinusoid (0.6-25 Hz, 120 s record, 10 s segments): the
#: variation of B² across the Hann main lobe and the lobe's leakage past the band edge; measured < 0.05 %.
SPERLING_WELCH_TOLERANCE = 1.0e-3


def sperling_weighting(f_hz: np.ndarray | float) -> np.ndarray:
    """Sperling's vertical weighting ``B(f)`` [-] (docs/model.md §3.6).

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz], >= 0.

    Returns
    -------
    ndarray
        ``B(f)``, same shape as ``f_hz``.
    """
    f = np.asarray(f_hz, dtype=float)
    num = SPERLING_B_NUM_F2 * f**2 + (SPERLING_B_NUM_F4 * f**2) ** 2
    den = (1.0 - SPERLING_B_DEN_F2 * f**2) ** 2 + (SPERLING_B_DEN_F1 * f - SPERLING_B_DEN_F3 * f**3) ** 2
    return SPERLING_B_GAIN * np.sqrt(num / den)


def _in_band(f_hz: np.ndarray, band_hz: tuple[float, float]) -> np.ndarray:
    return (f_hz >= band_hz[0]) & (f_hz <= band_hz[1])


def _finite_1d(values: np.ndarray | list[float], field: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{field}: expected a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{field}: expected finite values, got a non-finite one")
    return arr


def _positive(value: float, field: str, unit: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{field}: expected a positive number ({unit}), got {value!r}")
    return v


def sperling_wz(
    accel_m_s2: np.ndarray,
    fs_hz: float,
    *,
    segment_s: float = SPERLING_WELCH_SEGMENT_S,
    band_hz: tuple[float, float] = SPERLING_BAND_HZ,
) -> float:
    """Sperling's ``Wz`` of a vertical acceleration record [-].

    ``Wz = (2 ∫ B²(f) G_a(f) df)^0.15`` with ``G_a`` the one-sided PSD of the
    acceleration in cm/s² (Welch: Hann window of ``segment_s``, 50 % overlap,
    mean removed per segment), the integral a sum over the Welch bins inside
    ``band_hz``.

    Accuracy: on a pure sinusoid the Hann main lobe spreads the mean square
    over 4 bins of ``1/segment_s`` Hz, across which ``B²`` varies; with the
    default 10 s segment and a 120 s record the result is within
    :data:`SPERLING_WELCH_TOLERANCE` of ``(a B(f))^0.3`` for 0.6-25 Hz, on a
    bin or between bins (tests/test_criteria.py).
    A record shorter than ``segment_s`` is one segment of its own length.

    Parameters
    ----------
    accel_m_s2 : ndarray, shape (n,)
        Vertical acceleration [m/s²], uniformly sampled, after any transient.
    fs_hz : float
        Sampling rate [Hz]; above twice the band's upper edge.
    segment_s : float
        Welch segment length [s].
    band_hz : (float, float)
        Integration band [Hz].
    """
    a = _finite_1d(accel_m_s2, "accel_m_s2") * CM_PER_M
    fs = _positive(fs_hz, "fs_hz", "Hz")
    if fs <= 2.0 * band_hz[1]:
        raise ValueError(
            f"fs_hz: expected a sampling rate above {2.0 * band_hz[1]:g} Hz (twice the band), got {fs_hz!r}"
        )
    nperseg = min(a.size, max(2, round(_positive(segment_s, "segment_s", "s") * fs)))
    f, g = scipy.signal.welch(a, fs=fs, window="hann", nperseg=nperseg, scaling="density", detrend="constant")
    df = f[1] - f[0]
    inside = _in_band(f, band_hz)
    weighted_mean_square = float(np.sum(sperling_weighting(f[inside]) ** 2 * g[inside]) * df)
    return (2.0 * weighted_mean_square) ** SPERLING_EXPONENT


def sperling_wz_harmonics(
    freqs_hz: np.ndarray, peak_amplitudes_m_s2: np.ndarray, *, band_hz: tuple[float, float] = SPERLING_BAND_HZ
) -> float:
    """Sperling's ``Wz`` of a periodic motion from its harmonics [-]: no window, no transient.

    Derivation: a harmonic of peak ``a_k`` (cm/s²) at ``f_k`` is a line in the
    one-sided PSD holding its mean square, ``∫ G_a df = a_k²/2``. So
    ``2 ∫ B² G_a df = Σ_k 2 B(f_k)² a_k²/2 = Σ_k (B(f_k) a_k)²`` and
    ``Wz = (Σ_k (B(f_k) a_k)²)^0.15``; a single harmonic gives ``(a B(f))^0.3``.
    Harmonics outside ``band_hz`` are left out, as the record path leaves them out.

    Parameters
    ----------
    freqs_hz : ndarray, shape (n,)
        Harmonic frequencies [Hz], distinct (a repeated frequency would add mean squares of what are
        really one line's parts).
    peak_amplitudes_m_s2 : ndarray, shape (n,)
        Peak amplitude of each harmonic [m/s²] (``|c_k|`` of ``a(t) = Σ |c_k| cos(2π f_k t + φ_k)``).
    band_hz : (float, float)
        Band [Hz].
    """
    f = _finite_1d(freqs_hz, "freqs_hz")
    a = _finite_1d(peak_amplitudes_m_s2, "peak_amplitudes_m_s2") * CM_PER_M
    if f.shape != a.shape:
        raise ValueError(f"peak_amplitudes_m_s2: expected the shape of freqs_hz {f.shape}, got {a.shape}")
    if np.unique(f).size != f.size:
        raise ValueError("freqs_hz: expected distinct frequencies, got a repeated one")
    inside = _in_band(f, band_hz)
    return float(np.sum((sperling_weighting(f[inside]) * a[inside]) ** 2)) ** SPERLING_EXPONENT


# -- EN 12299 / ISO 8041-1 Wb -----------------------------------------------------------------------

#: ISO 8041-1 weighting Wb (EN 12299's vertical weighting), parameters of ISO 8041-1 Table (as reproduced in the
#: Larson Davis HVM200 manual, Table 3.1 "source: ISO 8041"; docs/model.md §3.6): band limiting f1, f2 with Q1 = Q2 =
#: 1/√2, a-v transition f3 = f4, Q4, upward step f5, Q5, f6, Q6, gain K.
WB_F1_HZ = 0.4
WB_F2_HZ = 100.0
WB_Q1 = 1.0 / math.sqrt(2.0)
WB_Q2 = 1.0 / math.sqrt(2.0)
WB_F3_HZ = 16.0
WB_F4_HZ = 16.0
WB_Q4 = 0.55
WB_F5_HZ = 2.5
WB_Q5 = 0.90
WB_F6_HZ = 4.0
WB_Q6 = 0.95
WB_K = 1.024

#: Lowest sampling rate of the digital Wb filter [Hz]: the prewarped bilinear transform needs every corner
#: frequency below Nyquist, and the 100 Hz band limit (f2) sets it; from 400 Hz on, the digital magnitude is within
#: :data:`WB_DIGITAL_TOLERANCE` of |Wb| below min(fs/10, WB_DIGITAL_MAX_HZ). Engine outputs are sampled at
#: 1000 Hz (``simulate --dt-out 0.001``).
WB_MIN_SAMPLING_HZ = 400.0

#: Upper end of the frequencies where the digital Wb is held to its tolerance [Hz]: the top of Wb's nominal
#: range 0.5-80 Hz (ISO 8041-1; above it |Wb| < 0.09 and falling as f^-3).
WB_DIGITAL_MAX_HZ = 80.0

#: Largest relative error of the digital Wb magnitude against the analog one below min(fs/10, 80 Hz), for
#: fs >= WB_MIN_SAMPLING_HZ. It is the bilinear transform's frequency warping between the prewarped corners,
#: (fs/π) tan(π f/fs) against f, times the local slope of |Wb|; measured (tests/test_criteria.py): 1.9 % at
#: 400 Hz, 2.1 % at 800 Hz, 1.3 % at 1000 Hz, 0.3 % at 2000 Hz; below 30 Hz 0.9 % at 400 Hz, 0.14 % at 1000 Hz.
WB_DIGITAL_TOLERANCE = 0.025

#: EN 12299 simplified method: rms over consecutive 5 s windows, then their 95th percentile, times 6.
EN12299_WINDOW_S = 5.0
EN12299_PERCENTILE = 95.0
EN12299_FACTOR = 6.0

#: Start of the Wb-filtered record dropped before windowing [s]: the filter starts at rest, and its slowest pole
#: (the 0.4 Hz band-limit high-pass, decay rate 2π·0.4/(2 Q1) = 1.78 1/s) leaves 1.4e-4 of its start-up after 5 s.
EN12299_SETTLE_S = 5.0


def _second_order(omega: float, q: float) -> np.ndarray:
    """Coefficients of ``s² + (ω/Q) s + ω²``, highest power first."""
    return np.array([1.0, omega / q, omega**2])


def _wb_sections(warp: typing.Callable[[float], float]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The four analog sections of Wb as (numerator, denominator) in s, corner frequencies passed through ``warp``.

    High-pass ``s²/(s² + ω1 s/Q1 + ω1²)``; low-pass ``ω2²/(s² + ω2 s/Q2 + ω2²)``; a-v transition
    ``(1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²)``; upward step ``(ω5/ω6)² (1 + s/(Q5 ω5) + s²/ω5²)/(1 + s/(Q6 ω6) +
    s²/ω6²) = (s² + ω5 s/Q5 + ω5²)/(s² + ω6 s/Q6 + ω6²)`` (ISO 8041-1's forms; the step's gain is (f5/f6)² at low
    frequency, 1 at high frequency).
    """
    w1, w2, w3, w4, w5, w6 = (
        warp(2.0 * math.pi * f) for f in (WB_F1_HZ, WB_F2_HZ, WB_F3_HZ, WB_F4_HZ, WB_F5_HZ, WB_F6_HZ)
    )
    return [
        (np.array([1.0, 0.0, 0.0]), _second_order(w1, WB_Q1)),
        (np.array([w2**2]), _second_order(w2, WB_Q2)),
        (np.array([w4**2 / w3, w4**2]), _second_order(w4, WB_Q4)),
        (_second_order(w5, WB_Q5), _second_order(w6, WB_Q6)),
    ]


def wb_analog_ba() -> tuple[np.ndarray, np.ndarray]:
    """Analog transfer function ``K H_h H_l H_t H_s`` of ISO 8041-1 Wb as polynomials in s (highest power first).

    Returns
    -------
    b, a : ndarray
        Numerator and denominator; ``|Wb(f)| = |b(j2πf) / a(j2πf)|`` [-] (acceleration in, weighted acceleration out).
    """
    b, a = np.array([WB_K]), np.array([1.0])
    for num, den in _wb_sections(lambda w: w):
        b, a = np.polymul(b, num), np.polymul(a, den)
    return b, a


def wb_magnitude(f_hz: np.ndarray | float) -> np.ndarray:
    """``|Wb(f)|`` [-], the ISO 8041-1 Wb weighting factor, from :func:`wb_analog_ba`.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    """
    b, a = wb_analog_ba()
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    return np.abs(np.polyval(b, s) / np.polyval(a, s))


def wb_digital_sos(fs_hz: float) -> np.ndarray:
    """Digital Wb filter for records sampled at ``fs_hz``, as second-order sections (scipy.signal.sosfilt).

    Each section's corner frequencies are prewarped, ``ω' = 2 fs tan(ω / (2 fs))``, and the product mapped by
    the bilinear transform (scipy.signal.bilinear_zpk), so that every corner lands where the analog one is;
    between corners the bilinear warping leaves the magnitude within :data:`WB_DIGITAL_TOLERANCE` of
    :func:`wb_magnitude` below min(fs/10, :data:`WB_DIGITAL_MAX_HZ`).

    Parameters
    ----------
    fs_hz : float
        Sampling rate [Hz], >= :data:`WB_MIN_SAMPLING_HZ`.

    Returns
    -------
    ndarray, shape (n_sections, 6)
    """
    fs = _positive(fs_hz, "fs_hz", "Hz")
    if fs < WB_MIN_SAMPLING_HZ:
        raise ValueError(
            f"fs_hz: expected a sampling rate >= {WB_MIN_SAMPLING_HZ:g} Hz for the Wb filter, got {fs_hz!r}"
        )
    b, a = np.array([WB_K]), np.array([1.0])
    for num, den in _wb_sections(lambda w: 2.0 * fs * math.tan(w / (2.0 * fs))):
        b, a = np.polymul(b, num), np.polymul(a, den)
    z, p, k = scipy.signal.tf2zpk(b, a)
    zd, pd, kd = scipy.signal.bilinear_zpk(z, p, k, fs)
    return scipy.signal.zpk2sos(zd, pd, kd)


def wb_filter(accel_m_s2: np.ndarray, fs_hz: float) -> np.ndarray:
    """The Wb-weighted acceleration [m/s²] of a record, filter starting at rest (:func:`wb_digital_sos`)."""
    a = _finite_1d(accel_m_s2, "accel_m_s2")
    return scipy.signal.sosfilt(wb_digital_sos(fs_hz), a)


def en12299_comfort_z(accel_m_s2: np.ndarray, fs_hz: float, *, settle_s: float = EN12299_SETTLE_S) -> float:
    """EN 12299 vertical comfort component ``6 a_ZP95`` [m/s²] of a vertical floor acceleration record.

    The record is Wb-weighted (:func:`wb_filter`), its first ``settle_s`` dropped (the filter's start-up), then
    cut into consecutive :data:`EN12299_WINDOW_S` windows (an incomplete last one dropped); ``a_ZP95`` is the
    95th percentile of the windows' rms (numpy.percentile, linear interpolation).

    Parameters
    ----------
    accel_m_s2 : ndarray, shape (n,)
        Vertical acceleration [m/s²], uniformly sampled, after any transient of the motion.
    fs_hz : float
        Sampling rate [Hz], >= :data:`WB_MIN_SAMPLING_HZ`.
    settle_s : float
        Filtered record dropped at the start [s], >= 0.
    """
    weighted = wb_filter(accel_m_s2, fs_hz)
    settle = float(settle_s)
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle_s: expected a number >= 0 (s), got {settle_s!r}")
    weighted = weighted[round(settle * fs_hz):]
    per_window = round(EN12299_WINDOW_S * fs_hz)
    n_windows = weighted.size // per_window
    if n_windows == 0:
        raise ValueError(
            f"accel_m_s2: expected a record longer than {settle + EN12299_WINDOW_S:g} s "
            f"({settle:g} s settling + one {EN12299_WINDOW_S:g} s window), got {len(accel_m_s2) / fs_hz:g} s"
        )
    windows = weighted[: n_windows * per_window].reshape(n_windows, per_window)
    rms = np.sqrt(np.mean(windows**2, axis=1))
    return EN12299_FACTOR * float(np.percentile(rms, EN12299_PERCENTILE))


# -- wheel unloading ---------------------------------------------------------------------------------

#: Limit of the wheel unloading ``ΔQ/Q0`` [-] (EN 14363, as stated in docs/model.md §3.6).
WHEEL_UNLOADING_LIMIT = 0.6

#: The largest wheel force is judged against ``Q0 + WHEEL_FORCE_MARGIN_N`` [N] (EN 14363's 90 kN + Q0,
#: docs/model.md §3.6).
WHEEL_FORCE_MARGIN_N = 90.0e3


@dataclass(frozen=True)
class WheelUnloading:
    """Vertical running-safety criteria of one wheel over a record (docs/model.md §3.6).

    Attributes
    ----------
    q0_n : float
        Static wheel load ``Q0`` [N].
    q_min_n, q_max_n : float
        Smallest and largest wheel force [N] (``q_min_n = 0`` when the contact opens).
    unloading : float
        ``ΔQ/Q0 = (Q0 - Q_min)/Q0`` [-]; 1.0 when the contact opens.
    fraction_out_of_contact : float
        Fraction of the samples with no contact force (force <= 0) [-].
    """

    q0_n: float
    q_min_n: float
    q_max_n: float
    unloading: float
    fraction_out_of_contact: float

    @property
    def max_force_limit_n(self) -> float:
        """``Q0 + 90 kN`` [N], the limit of the largest wheel force."""
        return self.q0_n + WHEEL_FORCE_MARGIN_N

    @property
    def unloading_exceeds_limit(self) -> bool:
        """``ΔQ/Q0 > 0.6`` (:data:`WHEEL_UNLOADING_LIMIT`)."""
        return self.unloading > WHEEL_UNLOADING_LIMIT

    @property
    def max_force_exceeds_limit(self) -> bool:
        """``Q_max > Q0 + 90 kN``."""
        return self.q_max_n > self.max_force_limit_n


def wheel_unloading(forces_n: np.ndarray, q0_n: float) -> WheelUnloading:
    """Wheel unloading, largest force and time out of contact of one wheel.

    Parameters
    ----------
    forces_n : ndarray, shape (n,)
        Wheel-rail contact force of one wheel [N], compression positive, uniformly sampled after any transient
        (a Hertz contact carries no tension: a force <= 0 is an open contact).
    q0_n : float
        Static wheel load [N] (e.g. ``wagon.model.static_wheel_load_n``), > 0.
    """
    q = _finite_1d(forces_n, "forces_n")
    q0 = _positive(q0_n, "q0_n", "N")
    q_min = max(float(np.min(q)), 0.0)
    return WheelUnloading(
        q0_n=q0,
        q_min_n=q_min,
        q_max_n=float(np.max(q)),
        unloading=(q0 - q_min) / q0,
        fraction_out_of_contact=float(np.count_nonzero(q <= 0.0)) / q.size,
    )


def wheels_unloading(forces_n: np.ndarray, q0_n: float) -> tuple[WheelUnloading, ...]:
    """:func:`wheel_unloading` of every wheel: ``forces_n`` of shape (n, n_wheels), as in a Trajectory."""
    forces = np.asarray(forces_n, dtype=float)
    if forces.ndim != 2:
        raise ValueError(f"forces_n: expected shape (n, n_wheels), got {forces.shape}")
    return tuple(wheel_unloading(forces[:, i], q0_n) for i in range(forces.shape[1]))


# -- floor points ------------------------------------------------------------------------------------

FLOOR_POINT_NAMES = ("front", "centre", "rear")


@dataclass(frozen=True)
class FloorPoint:
    """A point of the car body's centre line: ``name`` and lever arm ``s_m`` [m] from its centre, rearward positive."""

    name: str
    s_m: float


def floor_points(params: WagonParameters) -> tuple[FloorPoint, ...]:
    """``front`` (s = -l, above bogie1 / the quarter model's bogie), ``centre`` (0), ``rear`` (+l).

    ``l`` is ``params.secondary_lever_arm_m``, the lever arm the models put the secondaries at
    (reference_ode/matrices.py, wagon/track.py).
    """
    l = params.secondary_lever_arm_m
    return (FloorPoint("front", -l), FloorPoint("centre", 0.0), FloorPoint("rear", l))


def _check_kinematics(kinematics: str) -> None:
    allowed = typing.get_args(Kinematics)
    if kinematics not in allowed:
        raise ValueError(f"kinematics: expected one of {', '.join(allowed)}, got {kinematics!r}")


def floor_displacement(
    q_carbody_z: np.ndarray, q_carbody_pitch: np.ndarray, s_m: float, kinematics: Kinematics
) -> np.ndarray:
    """Vertical displacement of the floor point at lever arm ``s_m`` [m], positive down (docs/model.md §1).

    ``z + s θ`` (paper kinematics) or ``z + s sin θ`` (exact), as the models move a body point.

    Parameters
    ----------
    q_carbody_z : ndarray
        Car-body bounce [m].
    q_carbody_pitch : ndarray
        Car-body pitch [rad] (positive lowers the rear).
    s_m : float
        Lever arm [m] (:func:`floor_points`).
    kinematics : {"paper", "exact"}
    """
    _check_kinematics(kinematics)
    z = np.asarray(q_carbody_z, dtype=float)
    theta = np.asarray(q_carbody_pitch, dtype=float)
    return z + s_m * (theta if kinematics == "paper" else np.sin(theta))


def floor_acceleration(
    z_dd: np.ndarray,
    theta: np.ndarray,
    theta_d: np.ndarray,
    theta_dd: np.ndarray,
    s_m: float,
    kinematics: Kinematics,
) -> np.ndarray:
    """Vertical acceleration of the floor point at ``s_m`` [m/s²], the second time derivative of
    :func:`floor_displacement`: ``z'' + s θ''`` (paper) or ``z'' + s (cos θ θ'' - sin θ θ'²)`` (exact).

    Parameters
    ----------
    z_dd : ndarray
        Car-body bounce acceleration [m/s²].
    theta, theta_d, theta_dd : ndarray
        Car-body pitch [rad], its rate [rad/s] and acceleration [rad/s²].
    s_m : float
        Lever arm [m].
    kinematics : {"paper", "exact"}
    """
    _check_kinematics(kinematics)
    z_dd = np.asarray(z_dd, dtype=float)
    th, th_d, th_dd = (np.asarray(v, dtype=float) for v in (theta, theta_d, theta_dd))
    if kinematics == "paper":
        return z_dd + s_m * th_dd
    return z_dd + s_m * (np.cos(th) * th_dd - np.sin(th) * th_d**2)


# -- the criteria of one motion ------------------------------------------------------------------------

#: Where a :class:`RideCriteria` comes from.
FROM_ORBIT = "orbit harmonics"
FROM_RECORD = "record"


@dataclass(frozen=True, eq=False)
class RideCriteria(AnalysisResult):
    """Ride comfort at the floor points and vertical running safety per wheel of one motion (docs/model.md §3.6).

    Attributes
    ----------
    source : str
        :data:`FROM_ORBIT` (a periodic orbit's own harmonics: no window, no transient) or :data:`FROM_RECORD`
        (a record after ``transient_s``).
    floor_points : tuple of str
        :data:`FLOOR_POINT_NAMES`.
    sperling_wz : ndarray, shape (n_points,)
        Sperling's vertical ride index at each floor point [-].
    comfort_z_m_s2 : ndarray, shape (n_points,)
        EN 12299 vertical component ``6 a_ZP95`` [m/s²]. On an orbit every 5 s window of the stationary
        periodic motion has the same rms up to a part of one period, so ``a_ZP95`` is the rms of the
        Wb-weighted acceleration, from the harmonics: ``sqrt(Σ (|Wb(f_k)| a_k)² / 2)``.
    q0_n : ndarray, shape (n_wheels,)
        Static wheel loads ``Q0`` [N] (the model's static equilibrium).
    unloading : ndarray, shape (n_wheels,)
        ``ΔQ/Q0`` per wheel [-] (1 when the contact opens).
    q_max_n : ndarray, shape (n_wheels,)
        Largest wheel force [N], to be judged against ``Q0 + 90 kN``.
    fraction_out_of_contact : ndarray, shape (n_wheels,)
        Fraction of the samples without contact [-].
    record_s : float
        Length of the motion the criteria come from [s] (one orbit period times its period number).
    transient_s : float
        Motion discarded before it [s] (0 for an orbit).
    status : Status
    message : str
    """

    result_type: typing.ClassVar[str] = "ride_criteria"

    source: str
    floor_points: tuple[str, ...]
    sperling_wz: np.ndarray
    comfort_z_m_s2: np.ndarray
    q0_n: np.ndarray
    unloading: np.ndarray
    q_max_n: np.ndarray
    fraction_out_of_contact: np.ndarray
    record_s: float
    transient_s: float
    status: Status
    message: str = ""

    @property
    def max_unloading(self) -> float:
        """The largest ``ΔQ/Q0`` over the wheels [-]."""
        return float(np.max(self.unloading)) if self.unloading.size else math.nan

    def sperling(self) -> dict[str, float]:
        return {name: float(w) for name, w in zip(self.floor_points, self.sperling_wz, strict=True)}


def periodic_harmonics(x: np.ndarray, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies [Hz] and peak amplitudes of the harmonics of one period of a periodic signal.

    ``x`` holds ``n`` uniform samples of ``[t0, t0 + duration)`` (the end point, which repeats the start,
    left out). With ``X = rfft(x)`` the harmonic ``k`` (1 <= k < n/2) has frequency ``k / duration`` and peak
    amplitude ``2 |X_k| / n``; the mean (k = 0) and the Nyquist line are left out.
    """
    x = _finite_1d(x, "x")
    duration = _positive(duration_s, "duration_s", "s")
    n = x.size
    k = np.arange(1, (n + 1) // 2)
    spectrum = np.fft.rfft(x)
    return k / duration, 2.0 * np.abs(spectrum[k]) / n


def _wheel_rows(forces_n: np.ndarray, q0_n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    forces = np.asarray(forces_n, dtype=float)
    q0 = np.asarray(q0_n, dtype=float)
    if forces.ndim != 2 or forces.shape[1] != q0.size:
        raise ValueError(f"forces_n: expected shape (n, {q0.size}) for {q0.size} static loads, got {forces.shape}")
    rows = [wheel_unloading(forces[:, i], q0[i]) for i in range(q0.size)]
    return (np.array([r.unloading for r in rows]), np.array([r.q_max_n for r in rows]),
            np.array([r.fraction_out_of_contact for r in rows]))


def _carbody(q: np.ndarray, names: tuple[str, ...], readings: Observables) -> tuple[np.ndarray, np.ndarray]:
    """The floor's bounce and pitch columns of ``q`` (the layout's :class:`wagon.layout.Observables`)."""
    try:
        return q[:, names.index(readings.floor_bounce)], q[:, names.index(readings.floor_pitch)]
    except ValueError:
        raise ValueError(f"state names: expected {readings.floor_bounce} and {readings.floor_pitch} among "
                         f"{names}") from None


def orbit_criteria(
    params: WagonParameters, kinematics: Kinematics, dof_names: tuple[str, ...], q: np.ndarray,
    forces_n: np.ndarray, q0_n: np.ndarray, duration_s: float, *, readings: Observables,
) -> RideCriteria:
    """The criteria of a periodic orbit from its own harmonics (no window, no transient).

    The floor displacement (:func:`floor_displacement`, exact or small-angle as the model moves the car
    body) over one period is expanded in harmonics (:func:`periodic_harmonics`); the acceleration of
    harmonic ``k`` has peak ``(2π f_k)² c_k``. Sperling from :func:`sperling_wz_harmonics`, the comfort
    component as :class:`RideCriteria` states, the wheel criteria from the period's force samples.

    Parameters
    ----------
    q : ndarray, shape (n, n_dof)
        Displacements at ``n`` uniform samples of one period ``[t0, t0 + duration)`` [m, rad].
    forces_n : ndarray, shape (n, n_wheels)
        Wheel forces at the same samples [N].
    q0_n : ndarray, shape (n_wheels,)
        Static wheel loads [N].
    duration_s : float
        The period (times the orbit's period number) [s].
    """
    z, theta = _carbody(np.asarray(q, dtype=float), dof_names, readings)
    wz, comfort = [], []
    for point in floor_points(params):
        f, c = periodic_harmonics(floor_displacement(z, theta, point.s_m, kinematics), duration_s)
        a = (2.0 * math.pi * f) ** 2 * c
        wz.append(sperling_wz_harmonics(f, a))
        comfort.append(EN12299_FACTOR * math.sqrt(float(np.sum((wb_magnitude(f) * a) ** 2)) / 2.0))
    unloading, q_max, out = _wheel_rows(forces_n, q0_n)
    return RideCriteria(
        source=FROM_ORBIT, floor_points=FLOOR_POINT_NAMES, sperling_wz=np.array(wz), comfort_z_m_s2=np.array(comfort),
        q0_n=np.asarray(q0_n, dtype=float), unloading=unloading, q_max_n=q_max, fraction_out_of_contact=out,
        record_s=float(duration_s), transient_s=0.0, status=Status.SUCCESS,
    )


def record_criteria(
    params: WagonParameters, kinematics: Kinematics, dof_names: tuple[str, ...], q: np.ndarray, qdot: np.ndarray,
    qddot: np.ndarray, forces_n: np.ndarray, q0_n: np.ndarray, fs_hz: float, transient_s: float, *,
    readings: Observables,
) -> RideCriteria:
    """The criteria of a record sampled at ``fs_hz``, already cut after a transient of ``transient_s``.

    The floor acceleration is :func:`floor_acceleration` of the record's car-body accelerations (each
    engine's own equations of motion, ``Trajectory.accelerations``); Sperling from its Welch PSD
    (:func:`sperling_wz`), the comfort component by :func:`en12299_comfort_z`, the wheel criteria from the
    force samples.

    Parameters
    ----------
    q, qdot, qddot : ndarray, shape (n, n_dof)
        Displacements, velocities and accelerations [m, rad, /s, /s²].
    forces_n : ndarray, shape (n, n_wheels)
    q0_n : ndarray, shape (n_wheels,)
    fs_hz : float
        Sampling rate [Hz].
    transient_s : float
        The motion discarded before the record [s] (stated in the result).
    """
    z_dd, th_dd = _carbody(np.asarray(qddot, dtype=float), dof_names, readings)
    _, th = _carbody(np.asarray(q, dtype=float), dof_names, readings)
    _, th_d = _carbody(np.asarray(qdot, dtype=float), dof_names, readings)
    wz, comfort = [], []
    for point in floor_points(params):
        a = floor_acceleration(z_dd, th, th_d, th_dd, point.s_m, kinematics)
        wz.append(sperling_wz(a, fs_hz))
        comfort.append(en12299_comfort_z(a, fs_hz))
    unloading, q_max, out = _wheel_rows(forces_n, q0_n)
    return RideCriteria(
        source=FROM_RECORD, floor_points=FLOOR_POINT_NAMES, sperling_wz=np.array(wz), comfort_z_m_s2=np.array(comfort),
        q0_n=np.asarray(q0_n, dtype=float), unloading=unloading, q_max_n=q_max, fraction_out_of_contact=out,
        record_s=float(np.asarray(q).shape[0] / fs_hz), transient_s=float(transient_s), status=Status.SUCCESS,
    )
