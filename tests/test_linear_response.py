"""The random-track cross-check without either engine (comparison/dynamics/linear_response.py, issue 11 item 4)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from comparison.dynamics.linear_response import (
    BAND_SIGMAS,
    PREDICTION_DF_HZ,
    ExpectedPsd,
    band_comparison,
    band_relative_se,
    expected_welch_psd,
    linear_system,
    profile_temporal_psd,
    startup_deficit,
)
from comparison.pipeline.registry import build_model
from comparison.pipeline.runners import RideSettings, run_ride
from comparison.pipeline.tasks import Task
from wagon.parameters import load_preset
from wagon.random_track import vertical_psd
from wagon.units import kmh_to_m_s


@pytest.mark.parametrize("kind", ["quarter", "half"])
def test_the_layouts_linearisation_has_the_reference_engines_modes(kind):
    params = load_preset("paper")
    model = build_model("reference", params, kind, kinematics="paper")
    eq = model.static_equilibrium()
    sys_ = linear_system(model.layout, params, eq.contact_forces)
    n = model.n_dof
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(sys_.M, sys_.K), -np.linalg.solve(sys_.M, sys_.C)]])
    lam = np.linalg.eigvals(a)
    ours = np.sort(np.abs(lam[lam.imag > 0]))
    theirs = np.sort(np.abs(model.linear_modes().eigenvalues))
    assert ours == pytest.approx(theirs, rel=1e-9)


def test_profile_psd_is_the_spectrum_in_the_band_and_zero_outside():
    params = load_preset("paper-fra-5")
    v = kmh_to_m_s(100.0)
    f = np.array([0.1, 1.0, 40.0])  # 278 m (outside), 27.8 m (inside), 0.69 m (outside) wavelengths
    psd = profile_temporal_psd(params, f, v)
    omega = 2 * np.pi * f[1] / v
    interpolation = np.sinc(omega * 0.25 / (2 * np.pi)) ** 4
    assert psd[0] == 0.0 and psd[2] == 0.0
    assert psd[1] == pytest.approx(vertical_psd("fra-5", omega) * 2 * np.pi / v * interpolation, rel=1e-12)


def _flat_expectation(f: np.ndarray, level: float, fs: float) -> ExpectedPsd:
    fine = np.full(int(fs / 2 / PREDICTION_DF_HZ), level)
    return ExpectedPsd(f, np.full(f.size, level), PREDICTION_DF_HZ, fine)


def test_band_comparison_of_white_noise_with_its_flat_expectation():
    rng = np.random.default_rng(11)
    fs, sigma, nper = 200.0, 0.3, 2000
    x = sigma * rng.standard_normal(80_000)
    f, pxx = scipy.signal.welch(x, fs=fs, window="hann", nperseg=nper, noverlap=nper // 2)
    good = band_comparison(f, pxx, _flat_expectation(f, 2 * sigma**2 / fs, fs), x.size / fs)
    assert good.agree and good.worst_z <= BAND_SIGMAS
    assert good.relative_se[1] == pytest.approx(1.0 / np.sqrt(1.0 * x.size / fs), rel=0.02)  # 1/sqrt(B T), 1-2 Hz
    bad = band_comparison(f, pxx, _flat_expectation(f, 1.2 * 2 * sigma**2 / fs, fs), x.size / fs)
    assert not bad.agree  # a 20 % error is many standard errors here


def _ar2(f0_hz: float, zeta: float, fs: float) -> tuple[list[float], list[float]]:
    r = np.exp(-zeta * 2 * np.pi * f0_hz / fs)
    theta = 2 * np.pi * f0_hz / fs * np.sqrt(1 - zeta**2)
    return [1.0], [1.0, -2 * r * np.cos(theta), r * r]


@pytest.mark.parametrize(("f0", "zeta", "band"), [(None, None, (2.0, 4.0)), (3.0, 0.05, (2.0, 4.0)),
                                                  (0.55, 0.006, (0.5, 1.0))])
def test_band_standard_error_is_the_monte_carlo_spread_of_welch_band_powers(f0, zeta, band):
    """White noise, a damped resonance and one as narrow as the car body's (zeta f = 0.003 Hz, its correlation
    time about the record): the formula's error against the spread of 300 Welch estimates of 60 s records.
    A count of bins and segments gives 0.17 for the last, which has 0.70."""
    fs, record, nper = 100.0, 60.0, 1000
    b, a = ([1.0], [1.0]) if f0 is None else _ar2(f0, zeta, fs)
    fine_f = np.arange(1, int(fs / 2 / PREDICTION_DF_HZ)) * PREDICTION_DF_HZ
    psd = np.abs(scipy.signal.freqz(b, a, worN=fine_f, fs=fs)[1]) ** 2 * 2 / fs
    rng = np.random.default_rng(5)
    n, settle = int(record * fs), 20_000
    powers = []
    for _ in range(300):
        x = scipy.signal.lfilter(b, a, rng.standard_normal(n + settle))[settle:]
        f, pxx = scipy.signal.welch(x, fs=fs, window="hann", nperseg=nper, noverlap=nper // 2)
        inside = (f >= band[0]) & (f < band[1])
        powers.append(np.sum(pxx[inside]) * (f[1] - f[0]))
    spread = np.std(powers) / np.mean(powers)
    assert band_relative_se(PREDICTION_DF_HZ, psd, band, record) == pytest.approx(spread, rel=0.12)


def test_startup_deficit_is_the_missing_power_of_a_resonance_started_from_rest():
    fs, f0, zeta, transient, record = 50.0, 0.55, 0.01, 5.0, 60.0
    b, a = _ar2(f0, zeta, fs)
    rng = np.random.default_rng(9)
    n0, n1 = int(transient * fs), int((transient + record) * fs)
    started = [np.mean(scipy.signal.lfilter(b, a, rng.standard_normal(n1))[n0:] ** 2) for _ in range(400)]
    h = scipy.signal.lfilter(b, a, np.r_[1.0, np.zeros(200_000)])
    deficit = 1.0 - np.mean(started) / np.sum(h**2)  # the stationary variance of unit white noise filtered
    expected = startup_deficit(zeta * 2 * np.pi * f0, transient, record)
    assert deficit == pytest.approx(expected, abs=0.03), deficit
    assert startup_deficit(zeta * 2 * np.pi * f0, 10 * transient * 100, record) < 1e-12


@pytest.mark.integration
def test_expected_welch_psd_is_on_the_welch_bins_and_positive_in_the_band():
    params = load_preset("paper-fra-5")
    model = build_model("reference", params, "quarter", kinematics="paper")
    e = expected_welch_psd(model.layout, params, model.static_equilibrium().contact_forces, 0.0,
                           kmh_to_m_s(100.0), 400.0, 4000)
    assert np.allclose(np.diff(e.f_hz), 0.1) and e.f_hz[0] == 0.0
    assert np.all(e.welch[(e.f_hz > 0.5) & (e.f_hz < 25.0)] > 0.0)
    # the smeared and the fine prediction hold the same power (the window's kernel integrates to one)
    fine_f = np.arange(1, e.fine.size + 1) * e.fine_df_hz
    assert np.sum(e.welch[1:]) * 0.1 == pytest.approx(np.sum(e.fine[fine_f < 200.0]) * e.fine_df_hz, rel=1e-3)


@pytest.mark.integration
def test_both_engines_ride_the_paper_wagon_on_random_track_as_the_linear_prediction_says():
    params = load_preset("paper-fra-5")
    settings = RideSettings(duration_s=45.0)
    results = {}
    for engine in ("reference", "exudyn"):
        task = Task(engine, "quarter", "exact", params, kmh_to_m_s(100.0), "ride", settings)
        results[engine] = run_ride(task, None).result
    for r in results.values():
        assert r.status.ok and r.band_check is not None
        assert r.band_check.agree, (r.band_check.z, r.band_check.measured / r.band_check.predicted)
    a, b = (results[e].criteria for e in ("reference", "exudyn"))
    assert np.max(np.abs(a.sperling_wz - b.sperling_wz)) <= 1e-9  # same profile, same equations


@pytest.mark.integration
def test_a_noise_floor_ride_is_perturbed_half_way_through_the_transient_and_validated():
    import dataclasses

    params = load_preset("paper-fra-5")
    settings = RideSettings(duration_s=25.0, transient_s=5.0)
    rides = [run_ride(Task("reference", "quarter", "exact", params, kmh_to_m_s(100.0), "ride",
                           dataclasses.replace(settings, perturbation_index=k)), None).result for k in (0, 1)]
    wz = [r.criteria.sperling_wz for r in rides]
    # the near-linear paper wagon forgets a 1e-6 perturbation: the records differ, but barely
    assert 0.0 < np.max(np.abs(wz[1] - wz[0]) / wz[0]) < 1e-5
    with pytest.raises(ValueError, match="perturbation_index"):
        RideSettings(perturbation_index=-1)
    with pytest.raises(ValueError, match="transient_s"):
        RideSettings(transient_s=0.0, perturbation_index=1)
