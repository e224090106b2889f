"""Inputs bounded where they are parsed, with the bound in the message; absurd equilibria refused.

Each case was a defect on a fresh clone: a ``--params`` that never ends grew memory without limit and a FIFO
blocked; ``ride --fs 1e12`` asked for 80 TiB; counts had no cap; a huge wavelength passed the speed floor;
two speeds 1e-11 km/h apart gave two rows of one label; ``bench --report-timeout -1`` was accepted; a rolling
radius of 1e-30 m gave 1.86 m of Hertz compression, reported as an equilibrium.
"""

from __future__ import annotations

import os
import stat
import threading

import pytest
from cli_helpers import one_error_line, run_cli

from reports.cli_common import MAX_COUNT, MAX_OUTPUT_ROWS, SPEED_RESOLUTION_KMH
from wagon.parameters import MAX_COSINE_WAVELENGTH_M, MAX_PARAMS_FILE_BYTES, ParameterError, load_params_file


def test_a_params_device_is_refused_without_reading_it(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mknod needs root")
    zero = tmp_path / "zero.toml"
    os.mknod(zero, 0o666 | stat.S_IFCHR, os.makedev(1, 5))  # the zero device's numbers: it never ends
    with pytest.raises(ParameterError, match="is not a regular file"):
        load_params_file(zero)


def test_a_params_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    result: list[BaseException] = []
    reader = threading.Thread(target=lambda: _catch(result, fifo), daemon=True)
    reader.start()
    reader.join(timeout=10)
    assert not reader.is_alive(), "reading a FIFO as --params blocked"
    assert isinstance(result[0], ParameterError) and "not a regular file" in str(result[0])


def _catch(out: list, path) -> None:
    try:
        load_params_file(path)
    except BaseException as exc:  # noqa: BLE001 - handed to the test
        out.append(exc)


def test_a_params_file_too_large_is_refused_with_the_bound(tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_PARAMS_FILE_BYTES + 1))
    with pytest.raises(ParameterError, match=f"expected at most {MAX_PARAMS_FILE_BYTES}"):
        load_params_file(big)


def test_a_byte_order_mark_is_named(tmp_path):
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbfextends = 'paper'\n")
    with pytest.raises(ParameterError, match="byte-order mark"):
        load_params_file(bom)


def test_ride_sampling_rate_is_bounded_before_allocating(capsys, no_compute):
    code, _, err = run_cli(capsys, "ride", "--set", "track.kind=random", "--duration", "11", "--transient", "0",
                           "--fs", "1e12")
    assert code == 2
    assert one_error_line(err).startswith(f"wagon-study ride: error: fs: expected at most {MAX_OUTPUT_ROWS} samples")


@pytest.mark.parametrize(
    "argv",
    [["lyapunov", "--speed", "100", "--periods", "1000000000"],
     ["sweep", "--speeds", "100", "--samples", "99999999", "--out", "sw"],
     ["orbit", "--speed", "100", "--transient-periods", "2000000"]],
    ids=lambda a: a[0],
)
def test_counts_have_a_cap_named_in_the_message(argv, capsys, tmp_path, monkeypatch, no_compute):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, *argv)
    assert code == 2 and f"(at most {MAX_COUNT})" in one_error_line(err)


def test_a_wavelength_beyond_track_geometry_is_refused(capsys, no_compute):
    code, _, err = run_cli(capsys, "orbit", "--speed", "100", "--set", "track.irregularity_wavelength_m=1e9")
    assert code == 2
    assert f"track.irregularity_wavelength_m: expected at most {MAX_COSINE_WAVELENGTH_M:g} m" in one_error_line(err)


def test_speeds_the_outputs_cannot_tell_apart_are_refused(capsys, tmp_path, monkeypatch, no_compute):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, "sweep", "--speeds", "100,100.00000000001", "--out", "x08")
    assert code == 2
    assert f"expected speeds at least {SPEED_RESOLUTION_KMH:g} km/h apart" in one_error_line(err)


def test_bench_report_timeout_must_be_positive(capsys, tmp_path):
    code, _, err = run_cli(capsys, "bench", "--smoke", "--only", "1", "--report-timeout", "-1",
                           "--out", str(tmp_path / "b.json"))
    assert code == 2 and "report-timeout: expected a positive number" in one_error_line(err)


def test_an_absurd_hertz_compression_is_no_equilibrium(capsys):
    code, _, err = run_cli(capsys, "static", "--model", "half", "--set", "wheelset.rolling_radius_m=1e-30")
    assert code == 1
    assert "Hertz compression 1.86 m is beyond the bound" in one_error_line(err)


# -- the Python API checks what the command line checks ---------------------------------------------


@pytest.mark.parametrize("speed", [1e-9, 1e9, 0.0, float("nan")])
def test_the_api_refuses_a_speed_the_command_line_refuses(speed):
    """``shoot_orbit(model, 1e-9, guess)`` hung (a period of 1e10 s); at 1e9 m/s it reported a "converged" orbit
    whose period (1e-8 s) is below the integrator's step."""
    import numpy as np

    from comparison.dynamics.orbits import shoot_orbit
    from reference_ode import build_model
    from wagon.parameters import load_preset

    model = build_model(load_preset("paper"), "quarter")
    with pytest.raises(ValueError, match="^speed: expected"):
        shoot_orbit(model, speed, np.zeros(2 * 6))


@pytest.mark.parametrize("params", [None, {"carbody": {"mass_kg": 1.0}}], ids=["none", "dict"])
def test_the_api_refuses_parameters_that_are_not_wagon_parameters(params):
    from comparison.pipeline.registry import build_model

    with pytest.raises(TypeError, match="^params: expected a WagonParameters"):
        build_model("reference", params, "quarter")
