"""The linear response to random track from a wagon's layout: a cross-check of both engines (docs/analyses.md §10).

Neither engine is used. The wagon's physical description (:mod:`wagon.layout`) is linearised about the
static equilibrium of flat track, small-angle, the Hertz contacts replaced by their tangent stiffness at
the static wheel loads:

* a body point ``(s, y)`` moves down by ``w . q`` with ``w`` = 1 on the body's ``z``, ``s`` on its pitch and
  ``y`` on its roll (docs/model.md §2);
* a suspension adds ``k (w_u - w_l)(w_u - w_l)^T`` to ``K`` and the same with ``c`` to ``C``;
* a contact of Hertz factor ``h`` at static load ``Q0`` has ``k_H = dF/d delta = 1.5 h^(2/3) Q0^(1/3) / G``
  (``F = h (delta / G)^(3/2)``); it adds ``k_H w_c w_c^T`` to ``K`` and forces the wheelset by ``k_H w_c eta_c``.

Wheel ``c`` sees the profile ``eta`` a distance ``s_c`` behind the leading wheel, ``eta_c(t) = eta(V t - s_c)``,
so in the frequency domain its input is ``eta e^{-i omega s_c / V}``: the receptance of the floor point's
acceleration to the profile is

    A(omega) = -omega^2 f^T (K - omega^2 M + i omega C)^{-1} sum_c k_H,c w_c e^{-i omega s_c / V},

``f`` the floor point's direction, and the one-sided PSD of its acceleration is ``|A|^2 S_t(f)``, with the
temporal PSD of the profile ``S_t(f) = S(Omega) 2 pi / V`` at ``Omega = 2 pi f / V`` (``S(Omega)``
[m^2/(rad/m)] the spectrum of wagon.random_track, zero outside its wavelength band).

The engines' Welch PSDs of the same quantity are compared with it band by band (:func:`band_comparison`). The
band power of a record of length ``T`` is, to the window's small loss, the time average of the squared
band-limited signal, whose variance for a Gaussian process is (Bendat & Piersol, *Random Data*, 4th ed. 2010,
§8.2; the time average of ``x^2`` with autocorrelation ``R_x(tau)^2`` for ``x^2``'s covariance)

    var = (4 / T) int_0^T (1 - tau / T) R_b(tau)^2 d tau,   R_b(tau) = int_band S(f) cos(2 pi f tau) df,

so its relative standard error ``sqrt(var) / R_b(0)`` follows from the predicted spectrum's *shape*: ``1 /
sqrt(B T)`` for a flat band of width ``B``, far larger where the power sits in narrow peaks (the car body's
modes, ``zeta f`` ~ 0.003 Hz) or between the wheelbase filter's notches. A count of Welch bins and segments,
which assumes a flat band, understates it there (measured: 0.17 against 0.73 in 0.5-1 Hz, 0.032 against 0.11
in 16-30 Hz for the paper wagon at 70 km/h, 60 s record). ``tests/test_linear_response.py`` checks the formula
against Monte Carlo Welch estimates of a white and a lightly damped resonant process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.signal

from comparison.dynamics.criteria import SPERLING_BAND_HZ, SPERLING_EXPONENT, floor_acceleration, sperling_weighting
from comparison.dynamics.results import AnalysisResult
from wagon.layout import Layout, Point
from wagon.model import Status, Trajectory, WagonModel
from wagon.parameters import WagonParameters
from wagon.random_track import vertical_psd
from wagon.track import RANDOM_PROFILE_DX_M

#: Agreement asked of an engine's band power with the linear prediction, in combined standard errors.
BAND_SIGMAS = 3.0

#: Frequency bands of the cross-check [Hz]: car-body bounce and pitch (~1-2 Hz), the gap above, and the
#: bogie/wheelset range up to Sperling's band edge.
CROSS_CHECK_BANDS_HZ = ((0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (4.0, 8.0), (8.0, 16.0), (16.0, 30.0))


def point_direction(layout: Layout, point: Point) -> np.ndarray:
    """``w`` with ``w . q`` the small-angle downward displacement of ``point``, shape (n_dof,)."""
    w = np.zeros(layout.n_dof)
    if point.is_ground:
        return w
    for coordinate, lever in (("z", 1.0), ("pitch", point.s_m), ("roll", point.y_m)):
        i = layout.dof_index(point.body, coordinate)
        if i >= 0:
            w[i] = lever
    return w


@dataclass(frozen=True)
class LinearSystem:
    """``M q'' + C q' + K q = sum_c b_c eta_c(t)`` about static equilibrium (small angle), shapes (n, n)/(c, n)."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    inputs: np.ndarray
    offsets_m: np.ndarray


def linear_system(layout: Layout, params: WagonParameters, static_loads_n: np.ndarray) -> LinearSystem:
    """The linearised wagon of ``layout`` (module docstring), Hertz tangents at ``static_loads_n`` [N] per contact.

    The small-angle vertical kinematics of :func:`point_direction`: bodies in bounce, pitch and roll, vertical
    spring-dampers and Hertz contacts; any other layout is refused by name (it would be linearised wrong).
    """
    layout.check_supported("the linear prediction", coordinates=("z", "pitch", "roll"))
    n = layout.n_dof
    M = np.zeros((n, n))
    for body in layout.bodies:
        for coordinate, inertia in (("z", body.mass_kg), ("pitch", body.pitch_inertia_kg_m2),
                                    ("roll", body.roll_inertia_kg_m2)):
            i = layout.dof_index(body.name, coordinate)
            if i >= 0:
                M[i, i] = inertia
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for s in layout.suspensions:
        d = point_direction(layout, s.upper) - point_direction(layout, s.lower)
        K += s.stiffness_n_per_m * np.outer(d, d)
        C += s.damping_n_s_per_m * np.outer(d, d)
    loads = np.asarray(static_loads_n, dtype=float)
    if loads.shape != (layout.n_wheels,):
        raise ValueError(f"static_loads_n: expected one load per contact ({layout.n_wheels}), got {loads.shape}")
    g = params.hertz_coefficient
    inputs = np.zeros((layout.n_wheels, n))
    for i, (contact, q0) in enumerate(zip(layout.contacts, loads, strict=True)):
        k_h = 1.5 * contact.hertz_scale ** (2.0 / 3.0) * q0 ** (1.0 / 3.0) / g
        w = point_direction(layout, contact.point)
        K += k_h * np.outer(w, w)
        inputs[i] = k_h * w
    return LinearSystem(M, C, K, inputs, np.array(layout.wheel_offsets_m, dtype=float))


def floor_receptance(system: LinearSystem, floor: np.ndarray, f_hz: np.ndarray, speed_m_s: float) -> np.ndarray:
    """``A(f)``: floor-point acceleration per unit profile amplitude, all wheels delayed, shape (k,) complex."""
    out = np.empty(np.size(f_hz), dtype=complex)
    for j, f in enumerate(np.atleast_1d(f_hz)):
        w = 2.0 * math.pi * f
        z = system.K - w**2 * system.M + 1j * w * system.C
        force = (system.inputs * np.exp(-1j * w * system.offsets_m / speed_m_s)[:, None]).sum(axis=0)
        out[j] = -(w**2) * (floor @ np.linalg.solve(z, force))
    return out


def profile_temporal_psd(params: WagonParameters, f_hz: np.ndarray, speed_m_s: float) -> np.ndarray:
    """One-sided temporal PSD of the profile the engines read at speed ``V`` [m^2/Hz].

    ``S(2 pi f / V) 2 pi / V`` inside the spectrum's wavelength band, times the power transfer of the
    engines' linear interpolation between the stored samples ``dx`` apart (wagon.track.RANDOM_PROFILE_DX_M):
    ``sinc^4(pi dx / lambda)`` (a linear interpolant is the samples convolved with a triangle; 0.62 at
    lambda = 1 m and dx = 0.25 m).
    """
    t = params.track
    omega = 2.0 * math.pi * np.asarray(f_hz, dtype=float) / speed_m_s
    inside = (omega >= 2.0 * math.pi / t.band_max_wavelength_m) & (omega <= 2.0 * math.pi / t.band_min_wavelength_m)
    psd = np.zeros_like(omega)
    interpolation = np.sinc(omega[inside] * RANDOM_PROFILE_DX_M / (2.0 * math.pi)) ** 4
    psd[inside] = vertical_psd(t.spectrum, omega[inside]) * 2.0 * math.pi / speed_m_s * interpolation
    return psd


#: Frequency step of the fine grid the prediction is evaluated on [Hz]: the car body's lightly damped modes
#: (decay times of minutes, docs/analyses.md) are far narrower than a Welch bin, so the prediction is not
#: sampled at the bins but smeared by the window's spectral kernel as Welch's estimate is.
PREDICTION_DF_HZ = 1.0e-3

#: Half-width of the window kernel kept in the convolution [Hz]: the Hann kernel's sidelobes fall 18 dB per
#: octave, so beyond 5 Hz they are ~1e-9 of the main lobe.
KERNEL_HALF_WIDTH_HZ = 5.0


@dataclass(frozen=True)
class ExpectedPsd:
    """The linear prediction of a floor point's acceleration PSD, on a Welch estimate's bins and on the fine grid.

    Attributes
    ----------
    f_hz : ndarray, shape (k,)
        Welch bins ``j fs / nperseg`` [Hz].
    welch : ndarray, shape (k,)
        The expectation of the Welch estimate there (the prediction smeared by the window) [(m/s^2)^2/Hz].
    fine_df_hz : float
        Step of the fine grid ``f_i = i df``, i = 1, 2, ... [Hz] (:data:`PREDICTION_DF_HZ`).
    fine : ndarray, shape (m,)
        The unsmeared prediction on the fine grid [(m/s^2)^2/Hz]: the spectrum's shape, which sets the standard
        error of a band power (module docstring).
    """

    f_hz: np.ndarray
    welch: np.ndarray
    fine_df_hz: float
    fine: np.ndarray


def expected_welch_psd(
    layout: Layout, params: WagonParameters, static_loads_n: np.ndarray, floor_s_m: float, speed_m_s: float,
    fs_hz: float, nperseg: int,
) -> ExpectedPsd:
    """The expectation of a Welch PSD (Hann window of ``nperseg`` samples at ``fs_hz``) of the floor point's
    acceleration on the stationary random track: the predicted PSD convolved with the window's normalised
    spectral kernel ``|W(f)|^2 / (fs sum w^2)`` (so a strong, narrow mode leaks into neighbouring bins exactly as
    in the engines' estimates), at the Welch bins ``k fs / nperseg`` [Hz], [(m/s^2)^2/Hz]; and the unsmeared
    prediction on the fine grid.
    """
    n_fft = int(round(fs_hz / PREDICTION_DF_HZ))
    df = fs_hz / n_fft
    window = np.hanning(nperseg + 1)[:-1]  # periodic Hann, scipy.signal.welch's "hann"
    spectrum = np.abs(np.fft.fft(window, n_fft)) ** 2 / (fs_hz * np.sum(window**2))
    half = int(KERNEL_HALF_WIDTH_HZ / df)
    kernel = np.concatenate([spectrum[-half:], spectrum[: half + 1]])  # offsets -half .. +half
    f_bins = np.arange(nperseg // 2 + 1) * fs_hz / nperseg
    fine = np.arange(1, int((f_bins[-1] + KERNEL_HALF_WIDTH_HZ) / df) + 1) * df
    psd_fine = predicted_floor_psd(layout, params, static_loads_n, floor_s_m, fine, speed_m_s)
    # the one-sided density's negative-frequency image is left out: the profile has no power below its longest
    # wavelength's frequency, far more than a kernel width above 0 Hz at every speed of the study
    smeared = scipy.signal.fftconvolve(psd_fine, kernel, mode="same") * df
    index = np.clip(np.rint(f_bins / df).astype(int) - 1, 0, fine.size - 1)
    expected = smeared[index]
    expected[0] = 0.0
    return ExpectedPsd(f_bins, expected, df, psd_fine)


def predicted_floor_psd(
    layout: Layout, params: WagonParameters, static_loads_n: np.ndarray, floor_s_m: float, f_hz: np.ndarray,
    speed_m_s: float,
) -> np.ndarray:
    """One-sided PSD of the vertical acceleration of the car-body floor point at ``floor_s_m`` [(m/s^2)^2/Hz]."""
    system = linear_system(layout, params, static_loads_n)
    floor = point_direction(layout, Point("carbody", floor_s_m))
    return np.abs(floor_receptance(system, floor, f_hz, speed_m_s)) ** 2 * profile_temporal_psd(params, f_hz,
                                                                                                 speed_m_s)


@dataclass(frozen=True, eq=False)
class BandComparison(AnalysisResult):
    """An engine's Welch PSD against the linear prediction, band by band.

    Attributes
    ----------
    bands_hz : ndarray, shape (b, 2)
    measured, predicted : ndarray, shape (b,)
        Band power (integral of the PSD over the band) [(m/s^2)^2].
    relative_se : ndarray, shape (b,)
        Relative standard error of the measured band power (Welch, module docstring) [-].
    z : ndarray, shape (b,)
        ``(measured - predicted) / (relative_se predicted)`` [-].
    agree : bool
        ``|z| <= BAND_SIGMAS`` in every band with predicted power.
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "psd_band_comparison"

    bands_hz: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    relative_se: np.ndarray
    z: np.ndarray
    agree: bool
    status: Status
    message: str = ""

    @property
    def worst_z(self) -> float:
        finite = self.z[np.isfinite(self.z)]
        return float(np.max(np.abs(finite))) if finite.size else math.nan


def band_relative_se(fine_df_hz: float, fine_psd: np.ndarray, band_hz: tuple[float, float], record_s: float) -> float:
    """Relative standard error of a band power estimated from a record of ``record_s`` seconds of a Gaussian
    process with the one-sided PSD ``fine_psd`` on ``f_i = i fine_df_hz`` (module docstring's formula) [-].

    ``R_b`` comes from one inverse real FFT of the band-limited PSD; its period ``1 / fine_df_hz`` must exceed
    twice the record so that the lags up to ``T`` do not wrap.
    """
    if not record_s > 0.0:
        raise ValueError(f"record_s: expected a positive record length [s], got {record_s!r}")
    if 2.0 * record_s >= 1.0 / fine_df_hz:
        raise ValueError(f"record_s: the fine grid's step {fine_df_hz:g} Hz resolves lags up to "
                         f"{0.5 / fine_df_hz:g} s, shorter than the record {record_s:g} s")
    f = np.arange(1, fine_psd.size + 1) * fine_df_hz
    band = np.where((f >= band_hz[0]) & (f < band_hz[1]), fine_psd, 0.0)
    if not np.any(band > 0.0):
        return math.nan
    n = 2 * (band.size + 1)
    autocorrelation = np.fft.irfft(np.concatenate([[0.0], band]), n)  # R_b(j / (n df)), up to a constant factor
    dtau = 1.0 / (n * fine_df_hz)
    lags = np.arange(int(record_s / dtau) + 1) * dtau
    r = autocorrelation[: lags.size]
    variance = 4.0 / record_s * np.trapezoid((1.0 - lags / record_s) * r**2, lags)
    return float(math.sqrt(variance) / r[0])


def band_comparison(
    f_hz: np.ndarray, measured_psd: np.ndarray, expected: ExpectedPsd, record_s: float,
    bands_hz: tuple[tuple[float, float], ...] = CROSS_CHECK_BANDS_HZ,
) -> BandComparison:
    """Compare a Welch PSD of a ``record_s`` second record with its expectation (:func:`expected_welch_psd`) on the
    same bins, band by band: ``z`` in the standard errors :func:`band_relative_se` gives for the predicted shape."""
    f = np.asarray(f_hz, dtype=float)
    if f.shape != expected.f_hz[: f.size].shape or not np.allclose(f, expected.f_hz[: f.size]):
        raise ValueError("f_hz: expected the bins of the expected PSD (the same fs and nperseg)")
    df = f[1] - f[0]
    welch = expected.welch[: f.size]
    rows = []
    for lo, hi in bands_hz:
        inside = (f >= lo) & (f < hi)
        m = float(np.sum(measured_psd[inside]) * df)
        p = float(np.sum(welch[inside]) * df)
        se = band_relative_se(expected.fine_df_hz, expected.fine, (lo, hi), record_s)
        z = (m - p) / (se * p) if p > 0.0 and math.isfinite(se) else math.nan
        rows.append((lo, hi, m, p, se, z))
    a = np.array(rows)
    z = a[:, 5]
    agree = bool(np.all(np.abs(z[np.isfinite(z)]) <= BAND_SIGMAS))
    return BandComparison(bands_hz=a[:, :2], measured=a[:, 2], predicted=a[:, 3], relative_se=a[:, 4], z=z,
                          agree=agree, status=Status.SUCCESS)


def startup_deficit(decay_rate_per_s: float, transient_s: float, record_s: float) -> float:
    """Relative power a lightly damped mode lacks, averaged over a record, when the motion starts from rest [-].

    Driven by a broadband input from ``t = 0``, a mode of amplitude decay rate ``sigma = zeta omega`` has the
    mean square ``P (1 - e^{-2 sigma t})``; over a record from ``transient_s`` to ``transient_s + record_s`` it
    lacks ``e^{-2 sigma T0} (1 - e^{-2 sigma R}) / (2 sigma R)`` of ``P``.
    """
    if decay_rate_per_s <= 0.0:
        return 1.0
    two_s = 2.0 * decay_rate_per_s
    return float(math.exp(-two_s * transient_s) * -math.expm1(-two_s * record_s) / (two_s * record_s))


@dataclass(frozen=True)
class FloorSpectrum:
    """A ride record's centre floor acceleration spectrum and, on random track, its linear prediction.

    Attributes
    ----------
    f_hz : ndarray, shape (k,)
        Welch bins up to the highest frequency asked for [Hz].
    psd : ndarray, shape (k,)
        One-sided PSD of the centre floor point's acceleration [(m/s^2)^2/Hz] (Hann, 50 % overlap).
    n_segments : int
        Welch segments averaged.
    expected : ndarray, shape (k,) or (0,)
        The prediction's expected Welch PSD at the same bins (random track; empty otherwise).
    check : BandComparison or None
        Band powers against the prediction (random track).
    sperling_relative_se : float
        Standard error of Sperling's index from the record's length, relative [-] (NaN without a prediction).
    """

    f_hz: np.ndarray
    psd: np.ndarray
    n_segments: int
    expected: np.ndarray
    check: BandComparison | None
    sperling_relative_se: float


def floor_spectrum(model: WagonModel, traj: Trajectory, static_loads_n: np.ndarray, speed_m_s: float, fs_hz: float,
                   segment_s: float, max_hz: float) -> FloorSpectrum:
    """The centre floor point's acceleration of a ride record (``traj`` sampled at ``fs_hz``), its Welch PSD over
    ``segment_s`` segments up to ``max_hz``, and on random track the linear prediction it is compared with
    (:func:`expected_welch_psd`, :func:`band_comparison`; docs/analyses.md §10)."""
    names = model.state_names[: model.n_dof]
    seen = model.layout.observables
    iz, ip = names.index(seen.floor_bounce), names.index(seen.floor_pitch)
    a = floor_acceleration(traj.accelerations[:, iz], traj.q[:, ip], traj.qdot[:, ip], traj.accelerations[:, ip],
                           0.0, model.kinematics)
    nper = int(round(segment_s * fs_hz))
    f, pxx = scipy.signal.welch(a, fs=fs_hz, window="hann", nperseg=nper, noverlap=nper // 2, detrend="constant")
    n_seg = 1 + (a.size - nper) // (nper // 2)
    keep = f <= max_hz
    expected, check, wz_se = np.zeros(0), None, math.nan
    if model.track.kind == "random":
        prediction = expected_welch_psd(model.layout, model.params, static_loads_n, 0.0, speed_m_s, fs_hz, nper)
        expected = prediction.welch[keep]
        check = band_comparison(f[keep], pxx[keep], prediction, a.size / fs_hz)
        fine_f = np.arange(1, prediction.fine.size + 1) * prediction.fine_df_hz
        weighted = sperling_weighting(fine_f) ** 2 * prediction.fine
        wz_se = SPERLING_EXPONENT * band_relative_se(prediction.fine_df_hz, weighted, SPERLING_BAND_HZ, a.size / fs_hz)
    return FloorSpectrum(f[keep], pxx[keep], int(n_seg), expected, check, float(wz_se))
