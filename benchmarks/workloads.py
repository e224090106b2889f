"""Workloads 1-6 of the benchmark suite, each returning its table rows.

Every ratio is measured side by side in the same process run (baseline and
ours one after the other, same machine state). Sizes come from a
:class:`Scale`: :data:`FULL` (the sizes the targets are stated for) or :data:`SMOKE` (a few
seconds, to check that the script runs; its times mean nothing).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.core import Row, Target, ratio_or_none
from benchmarks.workload_executor import workload_executor
from benchmarks.workload_full import workload_full
from benchmarks.workload_hunting import workload_hunting
from comparison.pipeline.registry import trajectory_solver
from wagon.units import KMH_PER_M_S, kmh_to_m_s

#: The paper's quarter-model bifurcation diagram took 16,247 s (Yang, Wang & Zhao 2022,
#: Section 3); a different code and machine: quoted as context only.
PAPER_DIAGRAM_S = 16_247.0

#: Targets of workloads 1-6.
TARGET_BRUTE_SPEEDUP = 100.0
TARGET_DIAGRAM_S = 60.0
#: The sweep a user runs (``wagon-study sweep --speeds 40:300:1 --transient-periods 100
#: --samples 100``, 2 workers) in at most 20 s, at least 150x faster per speed than the scipy baseline.
TARGET_CLI_SWEEP_S = 20.0
TARGET_CLI_SPEEDUP = 150.0
TARGET_SHOOT_REF_S = 0.2
TARGET_SHOOT_EXUDYN_S = 5.0
TARGET_FLOOR_RATIO = 1.3
TARGET_PARALLEL_SPEEDUP = 1.7
TARGET_RERENDER_S = 10.0

#: Tolerances of the scipy baseline (:mod:`benchmarks.baseline`: DOP853, rtol 1e-8) and of the accuracy truth
#: (rtol 1e-12).
BASELINE_RTOL = 1.0e-8
#: 1e-10 m is 1e-7 of the ~1 mm motions, so rtol governs the baseline's error.
BASELINE_ATOL = 1.0e-10
TRUTH_RTOL = 1.0e-12
#: Our DOP853's tolerance. Its step controller uses Hairer's constants, not scipy's, so at the
#: baseline's own rtol 1e-8 it was measured 3 % less accurate than the baseline at 300 km/h
#: (9.7e-10 vs 9.4e-10 of the motion). The target asks for equal or better accuracy, so ours runs
#: tighter; the accuracy condition is still measured and checked in every run.
OURS_RTOL = trajectory_solver("reference").rtol
#: 1e-14 m: far below any difference compared here (1e-12 m and up).
TRUTH_ATOL = 1.0e-14


@dataclass(frozen=True)
class Scale:
    """Sizes of the workloads.

    Attributes
    ----------
    name : {"full", "smoke"}
    diagram_speeds_kmh : tuple of float
        Speeds of the brute-force diagram (workload 1) and the shooting sweep (workload 2, reference).
    transient_periods, sampled_periods : int
        Brute force: periods discarded, then stroboscopic samples (the paper: 100 + 100).
    baseline_speeds_kmh : tuple of float
        Speeds at which the scipy baseline and the accuracy truth run.
    baseline_periods : int
        Periods the baseline is timed over (its cost is extrapolated to the full run).
    exudyn_shoot_chains_kmh : tuple of tuple of float
        Short continuation chains of consecutive speeds on which Exudyn's shooting is timed.
    contact_steps : int
        RK44 steps timed for each Exudyn contact function (the Python one: a tenth).
    lyapunov_periods_reference, lyapunov_periods_tangent, lyapunov_periods_exudyn : int
        Periods timed per Lyapunov method (scaled to 1000).
    parallel_speeds : int
        Speeds of the 1- vs 2-worker sweep (workload 5).
    report : bool
        Run workload 6 (``wagon-study report``).
    report_timeout_s : float
        Longest one ``wagon-study report`` run may take before it is stopped and reported as such [s].
    """

    name: str
    diagram_speeds_kmh: tuple[float, ...]
    transient_periods: int
    sampled_periods: int
    baseline_speeds_kmh: tuple[float, ...]
    baseline_periods: int
    exudyn_shoot_chains_kmh: tuple[tuple[float, ...], ...]
    contact_steps: int
    lyapunov_periods_reference: int
    lyapunov_periods_tangent: int
    lyapunov_periods_exudyn: int
    parallel_speeds: int
    report: bool
    report_timeout_s: float = 900.0


#: 261 speeds 40, 41, ..., 300 km/h (the paper's diagram).
PAPER_SPEEDS_KMH = tuple(float(v) for v in np.linspace(40.0, 300.0, 261))

FULL = Scale(
    name="full",
    diagram_speeds_kmh=PAPER_SPEEDS_KMH,
    transient_periods=100,
    sampled_periods=100,
    baseline_speeds_kmh=(40.0, 170.0, 300.0),
    baseline_periods=10,
    exudyn_shoot_chains_kmh=((40.0, 41.0), (170.0, 171.0), (299.0, 300.0)),
    contact_steps=20_000,
    lyapunov_periods_reference=50,
    lyapunov_periods_tangent=20,
    lyapunov_periods_exudyn=5,
    parallel_speeds=80,
    report=True,
)

SMOKE = Scale(
    name="smoke",
    diagram_speeds_kmh=(150.0, 200.0, 250.0, 300.0),
    transient_periods=5,
    sampled_periods=5,
    baseline_speeds_kmh=(300.0,),
    baseline_periods=1,
    exudyn_shoot_chains_kmh=((300.0,),),
    contact_steps=500,
    lyapunov_periods_reference=2,
    lyapunov_periods_tangent=1,
    lyapunov_periods_exudyn=1,
    parallel_speeds=4,
    report=False,
)

SCALES = {"full": FULL, "smoke": SMOKE}


def _params():
    from wagon.parameters import load_preset

    return load_preset("paper")


def _reference(solver=None):
    from comparison.pipeline.registry import build_model

    return build_model("reference", _params(), "quarter", kinematics="paper", solver=solver)


def _warm_reference() -> None:
    """Compile (or load from numba's cache) every reference kernel the workloads call, untimed."""
    m = _reference()
    y0 = m.static_equilibrium().state()
    v = kmh_to_m_s(300.0)
    m.flow(y0[None, :], 0.0, 0.01, v)
    m.simulate(y0, np.array([0.0, 0.01]), v)
    m.flow_tangent(y0, 0.0, 0.01, v, np.eye(y0.size))


def _bifurcation_settings(scale: Scale):
    from comparison.pipeline.runners import BifurcationSettings

    # The paper's workload: stroboscopic samples only (1 sample per period), no contact re-run,
    # so ours computes what the baseline computes.
    return BifurcationSettings(
        mode="fixed",
        transient_periods=scale.transient_periods,
        n_samples=scale.sampled_periods,
        samples_per_period=1,
        contact=False,
    )


def _sweep_wall_s(speeds_kmh: tuple[float, ...], scale: Scale, workers: int, solver=None) -> tuple[float, int, int]:
    """Wall time [s] of the brute-force sweep over ``speeds_kmh`` into an empty store; (wall, n_ok, n_tasks).

    ``solver`` (``SolverSettings`` or ``None``: the engine's default) is set on every task.
    """
    from comparison.pipeline.store import ResultStore
    from comparison.pipeline.sweep import plan_speed_sweep, run_tasks

    _, tasks = plan_speed_sweep(
        [kmh_to_m_s(v) for v in speeds_kmh],
        engine="reference",
        model="quarter",
        kinematics="paper",
        params=_params(),
        bifurcation=_bifurcation_settings(scale),
        continuation="off",
    )
    if solver is not None:
        tasks = [dataclasses.replace(task, solver=solver) for task in tasks]
    with tempfile.TemporaryDirectory(prefix="wagon-bench-") as tmp:
        t0 = time.perf_counter()
        report = run_tasks(tasks, ResultStore(tmp), workers=workers, progress=False)
        wall = time.perf_counter() - t0
    n_ok = report.n_computed - report.n_failed - report.n_errors
    return wall, n_ok, len(tasks)


def _rel_error(q: np.ndarray, q_true: np.ndarray, q_static: np.ndarray) -> float:
    """``max |q - q_true| / max |q_true - q_static|`` over samples and coordinates (displacements)."""
    return float(np.max(np.abs(q - q_true)) / np.max(np.abs(q_true - q_static)))


# -- workload 1 --------------------------------------------------------------------------------------


def workload_brute_force(scale: Scale) -> list[Row]:
    """Reference brute force vs scipy DOP853 on a plain-Python RHS; the whole diagram on 2 workers.

    Ours is the compiled DOP853 (``method="dop853-numba"``) at the baseline's tolerances, so the
    two do the same computation; the fixed-step RK4 the sweeps default to is a row for the record.
    """
    from benchmarks.baseline import baseline_samples
    from comparison.dynamics.bifurcation import brute_force
    from reference_ode import dop853
    from wagon.model import SolverSettings

    _warm_reference()
    params = _params()
    ours_solver = SolverSettings(method="dop853-numba", rtol=OURS_RTOL, atol=BASELINE_ATOL)
    ours_model = _reference(ours_solver)
    rk4_model = _reference()
    truth_model = _reference(SolverSettings(method="dop853", rtol=TRUTH_RTOL, atol=TRUTH_ATOL))
    eq = ours_model.static_equilibrium()
    y0, q_static = eq.state(), eq.q
    ours_model.simulate(y0, np.array([0.0, 0.01]), kmh_to_m_s(300.0))  # compile (or load) the DOP853 loops, untimed
    total_periods = scale.transient_periods + scale.sampled_periods
    n = ours_model.n_dof
    base_s, ours_s, rk4_s = [], [], []
    err_base, err_ours, err_rk4 = [], [], []
    calls, ours_calls, us_call, ns_call, ns_step = [], [], [], [], []
    for kmh in scale.baseline_speeds_kmh:
        v = kmh_to_m_s(kmh)
        T = params.track.irregularity_wavelength_m / v
        for model, times in ((ours_model, ours_s), (rk4_model, rk4_s)):
            t0 = time.perf_counter()
            res = brute_force(
                model,
                v,
                transient_periods=scale.transient_periods,
                n_samples=scale.sampled_periods,
                samples_per_period=1,
            )
            times.append(time.perf_counter() - t0)
            if not res.status.ok:
                raise RuntimeError(
                    f"reference brute force ({model.solver.method}) failed at {kmh:g} km/h: {res.message}"
                )
        # profile: wall per RK4 step and per compiled-DOP853 RHS call (statics and sampling included)
        ns_step.append(rk4_s[-1] / (total_periods * T / rk4_model.step_size(v)) * 1e9)
        # Baseline and accuracy on the first `baseline_periods` Poincare sections from static equilibrium.
        ts = T * np.arange(1, scale.baseline_periods + 1)
        t0 = time.perf_counter()
        yb, n_calls, ok = baseline_samples(params, "quarter", v, y0, ts, rtol=BASELINE_RTOL, atol=BASELINE_ATOL)
        wall_b = time.perf_counter() - t0
        base_s.append(wall_b * total_periods / scale.baseline_periods)
        us_call.append(wall_b / n_calls * 1e6)
        calls.append(n_calls / scale.baseline_periods)
        counted = dop853.run(ours_model._field, ours_model._packed, ours_model._system.offsets, y0, 0.0, ts, v,
                              OURS_RTOL, BASELINE_ATOL)
        ours_calls.append(counted.n_rhs / scale.baseline_periods)
        ns_call.append(ours_s[-1] / (ours_calls[-1] * total_periods) * 1e9)
        truth = truth_model.simulate(y0, ts, v)
        ours = ours_model.simulate(y0, ts, v)
        rk4 = rk4_model.simulate(y0, ts, v)
        if not (ok and truth.status.ok and ours.status.ok and rk4.status.ok):
            raise RuntimeError(f"accuracy runs failed at {kmh:g} km/h")
        err_base.append(_rel_error(yb[:, :n], truth.y[:, :n], q_static))
        err_ours.append(_rel_error(ours.y[:, :n], truth.y[:, :n], q_static))
        err_rk4.append(_rel_error(rk4.y[:, :n], truth.y[:, :n], q_static))
    base_mean, ours_mean, rk4_mean = float(np.mean(base_s)), float(np.mean(ours_s)), float(np.mean(rk4_s))
    speedup = ratio_or_none(base_mean, ours_mean)
    e_b, e_o, e_r = max(err_base), max(err_ours), max(err_rk4)
    accurate = e_o <= e_b
    speeds = ", ".join(f"{v:g}" for v in scale.baseline_speeds_kmh)
    accuracy = (
        f"Accuracy: displacements at the first {scale.baseline_periods} Poincare sections vs DOP853 rtol "
        f"{TRUTH_RTOL:g} atol {TRUTH_ATOL:g} (scipy, compiled RHS, restarted at wheel entries), max error / max "
        f"motion over the speeds"
    )
    notes_a = (
        f"Speeds {speeds} km/h; {total_periods} periods each from static equilibrium ({scale.transient_periods} "
        f"discarded, {scale.sampled_periods} stroboscopic samples). Ours: reference_ode.dop853 (numba, "
        f"Hairer's DOP853 error control) at rtol {OURS_RTOL:g} (baseline {BASELINE_RTOL:g}), atol {BASELINE_ATOL:g}, "
        f"steps ending on each sample and wheel entry; measured over the whole run. The baseline timed over "
        f"the first {scale.baseline_periods} periods and extrapolated linearly to {total_periods} "
        f"({np.mean(calls):.0f} RHS calls per period; ours {np.mean(ours_calls):.0f}). {accuracy}: ours "
        f"{e_o:.2g}, baseline {e_b:.2g} ({'ours equal or better' if accurate else 'ours LESS accurate'}). Per "
        "speed: "
        + "; ".join(
            f"{v:g} km/h base {b:.3g} s ours {o:.3g} s ({b / o:.0f}x), error ours {eo:.2g} base {eb:.2g}"
            for v, b, o, eo, eb in zip(scale.baseline_speeds_kmh, base_s, ours_s, err_ours, err_base, strict=True)
        )
        + f". Profile: ours {np.mean(ns_call):.0f} ns per compiled RHS call all included; the baseline "
        f"{np.mean(us_call):.1f} us per plain-Python RHS call (solve_ivp overhead included). Met requires the "
        "speed-up AND ours at least as accurate."
    )
    row_a = Row(
        workload="1a brute force per speed",
        unit="s/speed",
        baseline=base_mean,
        baseline_label=f"scipy DOP853 rtol {BASELINE_RTOL:g}, plain-Python RHS (extrapolated)",
        ours=ours_mean,
        ours_label=f"reference_ode compiled DOP853 (dop853-numba), rtol {OURS_RTOL:g}",
        ratio=speedup,
        ratio_meaning="baseline / ours (speed-up)",
        target=Target("ratio", ">=", TARGET_BRUTE_SPEEDUP, f">= {TARGET_BRUTE_SPEEDUP:g}x, equal accuracy"),
        notes=notes_a,
        condition_met=accurate,
    )
    row_rk4 = Row(
        workload="1a' brute force per speed, RK4 (record)",
        unit="s/speed",
        baseline=base_mean,
        baseline_label=f"scipy DOP853 rtol {BASELINE_RTOL:g}, plain-Python RHS (extrapolated)",
        ours=rk4_mean,
        ours_label="reference_ode compiled RK4, h <= 1e-4 s (the sweeps' default)",
        ratio=ratio_or_none(base_mean, rk4_mean),
        ratio_meaning="baseline / ours (speed-up)",
        target=None,
        notes=(
            f"Same runs as 1a with the fixed-step RK4. {accuracy}: RK4 {e_r:.2g}, baseline {e_b:.2g} "
            f"({'equal or better' if e_r <= e_b else 'LESS accurate than the baseline'}). Per speed: "
            + "; ".join(
                f"{v:g} km/h {o:.3g} s, error {e:.2g}"
                for v, o, e in zip(scale.baseline_speeds_kmh, rk4_s, err_rk4, strict=True)
            )
            + f". Profile: {np.mean(ns_step):.0f} ns per RK4 step (4 compiled RHS evaluations)."
        ),
    )
    wall, n_ok, n_tasks = _sweep_wall_s(scale.diagram_speeds_kmh, scale, workers=2, solver=ours_solver)
    row_b = Row(
        workload=f"1b whole diagram, {n_tasks} speeds",
        unit="s",
        baseline=PAPER_DIAGRAM_S,
        baseline_label="the paper's reported time (other code and machine: context only)",
        ours=wall,
        ours_label=(
            f"comparison.pipeline.sweep.run_tasks, 2 spawn workers, empty store, compiled DOP853 rtol {OURS_RTOL:g}"
            " (as 1a)"
        ),
        ratio=ratio_or_none(PAPER_DIAGRAM_S, wall),
        ratio_meaning="paper / ours (context, not like for like)",
        target=Target("ours", "<=", TARGET_DIAGRAM_S, f"<= {TARGET_DIAGRAM_S:g} s"),
        notes=(
            f"{n_ok}/{n_tasks} speeds ok; integrator: reference_ode dop853-numba at rtol {OURS_RTOL:g}, "
            f"atol {BASELINE_ATOL:g} (set on every task; the sweeps' default is RK4, row 1a'); wall time "
            "includes starting the workers and writing every result."
        ),
    )
    rows_cli = _cli_sweep_rows(scale, base_mean, e_o, e_r, e_b, accurate)
    return [row_a, row_rk4, row_b, *rows_cli]


def _speeds_arg(speeds_kmh: tuple[float, ...]) -> str:
    """The ``--speeds`` text of a grid: ``START:STOP:STEP`` when evenly spaced, else a comma list."""
    steps = np.diff(speeds_kmh)
    if len(speeds_kmh) > 2 and np.allclose(steps, steps[0]):
        return f"{speeds_kmh[0]:g}:{speeds_kmh[-1]:g}:{steps[0]:g}"
    return ",".join(f"{v:g}" for v in speeds_kmh)


def _run_cli(args: list[str]) -> tuple[float, float | None, str]:
    """Wall time [s] of one ``wagon-study`` subprocess, the task runner's own wall time it prints, and its output."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "reports.cli", *args], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        tail = (proc.stderr.strip() or proc.stdout.strip())[-300:]
        raise RuntimeError(f"wagon-study {' '.join(args)} exited {proc.returncode}: {tail}")
    found = [w for w in proc.stdout.replace(";", " ").split(" s wall")[:-1]]
    tasks_wall = float(found[-1].split()[-1]) if found else None
    return wall, tasks_wall, proc.stdout


def _cli_sweep_rows(scale: Scale, base_per_speed: float, e_ours: float, e_rk4: float, e_base: float,
                    accurate: bool) -> list[Row]:
    """Rows 1c/1c': the sweep command a user runs, as a subprocess, default integrator and RK4 (the old default)."""
    n = len(scale.diagram_speeds_kmh)
    common = ["sweep", "--speeds", _speeds_arg(scale.diagram_speeds_kmh), "--transient-periods",
              str(scale.transient_periods), "--samples", str(scale.sampled_periods), "--workers", "2", "--no-progress"]
    startup, _, _ = _run_cli(["params", "--list"])  # interpreter start and the CLI's imports
    measured = {}
    for label, extra in (("default", []), ("rk4", ["--integrator", "rk4"])):
        with tempfile.TemporaryDirectory(prefix="wagon-bench-cli-") as tmp:
            measured[label] = _run_cli([*common, "--out", str(Path(tmp) / "out"), *extra])
    (wall, tasks_wall, _), (wall_rk4, tasks_rk4, _) = measured["default"], measured["rk4"]
    command = "wagon-study " + " ".join(common) + " --out <tmp>"
    breakdown = (
        f"{wall:.3g} s = start-up and imports {startup:.2g} s (wagon-study params --list) + task runner "
        f"{tasks_wall:.3g} s (worker start, numba cache load, integration, store writes) + the rest "
        f"{wall - startup - (tasks_wall or 0.0):.2g} s (planning, reading the store back, poincare.csv and "
        "summary.csv)"
        if tasks_wall is not None else f"{wall:.3g} s"
    )
    per_speed = wall / n
    return [
        Row(
            workload=f"1c the sweep command, {n} speeds",
            unit="s",
            baseline=base_per_speed * n,
            baseline_label="1a's scipy DOP853 baseline per speed x speeds (serial, extrapolated)",
            ours=wall,
            ours_label="subprocess wall of the command, default integrator (brute force: "
            f"{trajectory_solver('reference').method} rtol {OURS_RTOL:g})",
            ratio=ratio_or_none(base_per_speed, per_speed),
            ratio_meaning="baseline per speed / command wall per speed",
            target=Target("ours", "<=", TARGET_CLI_SWEEP_S,
                          f"<= {TARGET_CLI_SWEEP_S:g} s and >= {TARGET_CLI_SPEEDUP:g}x per speed, baseline accuracy"),
            notes=(
                f"{command}. Breakdown: {breakdown}. Per speed {per_speed:.3g} s vs baseline {base_per_speed:.3g} s "
                f"({base_per_speed / per_speed:.0f}x; target {TARGET_CLI_SPEEDUP:g}x). Accuracy as 1a (same "
                f"integrator): {e_ours:.2g} of the motion vs the baseline's {e_base:.2g}."
            ),
            condition_met=accurate and base_per_speed / per_speed >= TARGET_CLI_SPEEDUP,
        ),
        Row(
            workload=f"1c' the sweep command with --integrator rk4 (before), {n} speeds",
            unit="s",
            baseline=wall_rk4,
            baseline_label="the same command with the fixed-step RK4, h <= 1e-4 s (the default before)",
            ours=wall,
            ours_label="the default integrator (row 1c)",
            ratio=ratio_or_none(wall_rk4, wall),
            ratio_meaning="before / after (speed-up)",
            target=None,
            notes=(
                f"RK4: task runner {tasks_rk4:.3g} s; its accuracy {e_rk4:.2g} of the motion (1a'), the "
                f"default's {e_ours:.2g}. Both run the brute force columns only (no orbits or exponents)."
                if tasks_rk4 is not None else "RK4 run: no task-runner time in its output"
            ),
        ),
    ]


# -- workload 2 --------------------------------------------------------------------------------------


def workload_shooting(scale: Scale) -> list[Row]:
    """Settled diagram by shooting with Floquet multipliers: reference (all speeds) and Exudyn (subset)."""
    from comparison.dynamics.orbits import continue_orbits
    from comparison.pipeline.registry import build_model

    _warm_reference()
    speeds = np.array(scale.diagram_speeds_kmh) / KMH_PER_M_S
    t0 = time.perf_counter()
    cont = continue_orbits(_reference(), speeds, locate=False)
    ref_wall = time.perf_counter() - t0
    ref_per = ref_wall / speeds.size
    n_conv = sum(o.converged for o in cont.orbits)
    rows = [
        Row(
            workload="2a shooting, reference",
            unit="s/speed",
            baseline=None,
            baseline_label="",
            ours=ref_per,
            ours_label="continue_orbits, tangent monodromy (exact Floquet multipliers)",
            ratio=None,
            ratio_meaning="",
            target=Target("ours", "<=", TARGET_SHOOT_REF_S, f"<= {TARGET_SHOOT_REF_S:g} s"),
            notes=f"All {speeds.size} speeds in one natural continuation (first seeded by 20 periods from static), "
            f"{ref_wall:.1f} s in all; {n_conv}/{speeds.size} converged; bifurcation location off.",
        )
    ]
    exu = build_model("exudyn", _params(), "quarter")
    exu.static_equilibrium()  # imports and first system build, untimed
    t0 = time.perf_counter()
    n_exu, n_exu_conv = 0, 0
    for chain in scale.exudyn_shoot_chains_kmh:
        c = continue_orbits(exu, np.array(chain) / KMH_PER_M_S, locate=False)
        n_exu += len(chain)
        n_exu_conv += sum(o.converged for o in c.orbits)
    exu_per = (time.perf_counter() - t0) / n_exu
    chains = "; ".join(", ".join(f"{v:g}" for v in ch) for ch in scale.exudyn_shoot_chains_kmh)
    rows.append(
        Row(
            workload="2b shooting, Exudyn",
            unit="s/speed",
            baseline=None,
            baseline_label="",
            ours=exu_per,
            ours_label="continue_orbits, central-difference monodromy over 25 copies, RK44",
            ratio=None,
            ratio_meaning="",
            target=Target("ours", "<=", TARGET_SHOOT_EXUDYN_S, f"<= {TARGET_SHOOT_EXUDYN_S:g} s"),
            notes=f"Measured on a subset and extrapolated per speed: chains [{chains}] km/h, each seeded by 20 "
            f"periods from static (counted); {n_exu_conv}/{n_exu} converged. The subset weights low speeds "
            "(more steps per period) more than the uniform 40-300 km/h grid, so the estimate is pessimistic. "
            f"Estimated 261-speed diagram: {exu_per * 261:.0f} s.",
        )
    )
    return rows


# -- workload 3 --------------------------------------------------------------------------------------


def workload_contact_floor(scale: Scale) -> list[Row]:
    """Exudyn per simulated second: symbolic Hertz and Python user function vs the built-in linear spring."""
    from benchmarks.exudyn_step_cost import SPEED_M_S, step_cost_us

    T = _params().track.irregularity_wavelength_m / SPEED_M_S
    steps_per_s = math.ceil(T / 1e-4) / T  # measure.py's grid: h = T / ceil(T / 1e-4)
    repeats = 3 if scale.name == "full" else 1
    linear = step_cost_us("quarter", "linear", scale.contact_steps, repeats) * 1e-6 * steps_per_s
    symbolic = step_cost_us("quarter", "symbolic", scale.contact_steps, repeats) * 1e-6 * steps_per_s
    python = step_cost_us("quarter", "python", max(1, scale.contact_steps // 10), repeats) * 1e-6 * steps_per_s
    how = (
        f"benchmarks.exudyn_step_cost.step_cost_us: one Exudyn RK44 solve of {scale.contact_steps} steps of ~1e-4 s "
        f"(Python function: {max(1, scale.contact_steps // 10)}) at 100 km/h, best of {repeats}, scaled to 1 s "
        "of simulated time."
    )
    rows = [
        Row(
            workload="3a Exudyn symbolic Hertz vs linear floor",
            unit="s/sim-s",
            baseline=linear,
            baseline_label="built-in linear spring contact (no user function)",
            ours=symbolic,
            ours_label="symbolic Hertz user function",
            ratio=ratio_or_none(symbolic, linear),
            ratio_meaning="ours / floor (cost ratio)",
            target=Target("ratio", "<=", TARGET_FLOOR_RATIO, f"<= {TARGET_FLOOR_RATIO:g}"),
            notes=how,
        ),
        Row(
            workload="3b Exudyn Python user function vs floor",
            unit="s/sim-s",
            baseline=linear,
            baseline_label="built-in linear spring contact",
            ours=python,
            ours_label="Hertz law as a Python user function",
            ratio=ratio_or_none(python, linear),
            ratio_meaning="ours / floor (cost ratio)",
            target=None,
            notes="For the record. " + how,
        ),
    ]
    return rows + _exudyn_step_rows(scale, repeats)


#: The engine before its per-step cost changes (those of :mod:`mbs_models.exudyn.solver`: the per-body sparse mass
#: solve instead of the dense one, one solver object reused by every chunk), quarter wagon: ours / floor of the
#: same process for ``simulate`` with a sample every 40 steps, and the cost of one chunk [us]. Measured with
#: the new ``exudyn_step_cost.py`` run on the old engine: the last revision of ``mbs_models`` before those changes
#: extracted with ``git archive`` into /tmp/old, then ``PYTHONPATH=/tmp/old:. python -m benchmarks.exudyn_step_cost``
#: (best of 5-9 on a shared, loaded 2-core machine: 1.41-1.55 and 52-86 us over four runs; the
#: engine now measures 1.39-1.46 and 29-57 us the same way). The in-process row 3c needs no constant.
BEFORE_CHUNKED_RATIO = 1.53
BEFORE_CHUNK_US = 75.0


def _exudyn_step_rows(scale: Scale, repeats: int) -> list[Row]:
    """Exudyn per step: ours vs the floor, before/after the per-step cost changes (:data:`BEFORE_CHUNKED_RATIO`).

    From :func:`benchmarks.exudyn_step_cost.breakdown`.
    """
    from benchmarks.exudyn_step_cost import CHUNK_STEPS, breakdown

    b = breakdown("quarter", scale.contact_steps, repeats)
    how = (
        f"benchmarks.exudyn_step_cost.breakdown('quarter', {scale.contact_steps}, {repeats}): RK44 ~1e-4 s at 100 "
        f"km/h, best of {repeats}, all in this process. Floor: built-in linear contact, no sensors, one solve."
    )
    return [
        Row(
            workload=f"3c Exudyn per step and copy, flow of {b.n_copies} copies: ours vs floor",
            unit="us/step/copy",
            baseline=b.copies_floor_us,
            baseline_label=f"floor: {b.n_copies} copies, linear contact, one solve",
            ours=b.copies_us,
            ours_label=f"symbolic Hertz, {b.n_copies} copies (per-body sparse mass solve)",
            ratio=ratio_or_none(b.copies_us, b.copies_floor_us),
            ratio_meaning="ours / floor (cost ratio)",
            target=None,
            notes=(
                f"Before (dense O(n^2) mass solve, same run): {b.copies_dense_us:.2f} us/step/copy, "
                f"{b.copies_dense_us / b.copies_floor_us:.2f}x floor; after {b.copies_us / b.copies_floor_us:.2f}x. "
                f"One copy: floor {b.floor_us:.2f} us/step, symbolic {b.symbolic_us:.2f}. " + how
            ),
        ),
        Row(
            workload=f"3d Exudyn simulate, a sample every {CHUNK_STEPS} steps: ours vs floor",
            unit="us/step",
            baseline=b.floor_us,
            baseline_label="floor: 1 copy, linear contact, one solve",
            ours=b.chunked_us,
            ours_label="symbolic Hertz, simulate (one solve per sample interval)",
            ratio=ratio_or_none(b.chunked_us, b.floor_us),
            ratio_meaning="ours / floor (cost ratio)",
            target=None,
            notes=(
                f"Per chunk {b.chunk_overhead_us:.1f} us (simulate minus one flow of the same steps); symbolic "
                f"function alone {b.symbolic_us / b.floor_us:.2f}x floor. Before the per-step cost changes "
                f"(measured separately, see BEFORE_CHUNKED_RATIO): {BEFORE_CHUNKED_RATIO:.2f}x floor, "
                f"{BEFORE_CHUNK_US:.0f} us per chunk. " + how
            ),
        ),
    ]


# -- workload 4 --------------------------------------------------------------------------------------


def workload_lyapunov(scale: Scale) -> list[Row]:
    """Cost per 1000 periods at 100 km/h: Benettin on both engines, tangent QR on the reference."""
    from comparison.dynamics.lyapunov import lyapunov_spectrum_tangent, mle_benettin
    from comparison.pipeline.registry import build_model

    _warm_reference()
    v = kmh_to_m_s(100.0)
    ref = _reference()
    exu = build_model("exudyn", _params(), "quarter")
    y_ref = ref.static_equilibrium().state()
    y_exu = exu.static_equilibrium().state()

    def per_1000(fn, model, y0, n_periods: int) -> tuple[float, str]:
        t0 = time.perf_counter()
        res = fn(model, v, y0, t0=0.0, transient_periods=0, n_periods=n_periods, n_blocks=1)
        wall = time.perf_counter() - t0
        return wall * 1000.0 / n_periods, res.status.value

    rows = []
    for label, fn, model, y0, n_p, how in (
        (
            "4a Lyapunov Benettin, reference",
            mle_benettin,
            ref,
            y_ref,
            scale.lyapunov_periods_reference,
            "two trajectories, renormalised every period",
        ),
        (
            "4b Lyapunov Benettin, Exudyn",
            mle_benettin,
            exu,
            y_exu,
            scale.lyapunov_periods_exudyn,
            "two trajectories (two copies in one Exudyn system), renormalised every period",
        ),
        (
            "4c Lyapunov tangent QR, reference",
            lyapunov_spectrum_tangent,
            ref,
            y_ref,
            scale.lyapunov_periods_tangent,
            "full 12-exponent spectrum, exact Jacobian, QR every period",
        ),
    ):
        cost, status = per_1000(fn, model, y0, n_p)
        rows.append(
            Row(
                workload=label,
                unit="s/1000 periods",
                baseline=None,
                baseline_label="",
                ours=cost,
                ours_label=how,
                ratio=None,
                ratio_meaning="",
                target=None,
                notes=f"Measured over {n_p} periods at 100 km/h (no transient, status {status}) and scaled "
                "linearly to 1000 periods.",
            )
        )
    return rows


# -- workload 5 --------------------------------------------------------------------------------------


def workload_parallel(scale: Scale) -> list[Row]:
    """The same brute-force sweep on 1 and on 2 worker processes (numba cache warmed first)."""
    _warm_reference()
    speeds = tuple(float(v) for v in np.linspace(40.0, 300.0, scale.parallel_speeds))
    one, ok1, n = _sweep_wall_s(speeds, scale, workers=1)
    two, ok2, _ = _sweep_wall_s(speeds, scale, workers=2)
    return [
        Row(
            workload=f"5 parallel sweep, {n} speeds",
            unit="s",
            baseline=one,
            baseline_label="1 worker (in process)",
            ours=two,
            ours_label="2 spawn workers",
            ratio=ratio_or_none(one, two),
            ratio_meaning="1-worker / 2-worker wall (speed-up)",
            target=Target("ratio", ">=", TARGET_PARALLEL_SPEEDUP, f">= {TARGET_PARALLEL_SPEEDUP:g}x"),
            notes=f"Brute force {scale.transient_periods}+{scale.sampled_periods} periods per speed, 40-300 km/h, "
            f"empty store each time; ok {ok1}/{n} and {ok2}/{n}. The 2-worker time includes spawning the "
            "workers (import + numba cache load in each). On a machine shared with other jobs the second "
            "core is not fully ours.",
        )
    ]


# -- workload 6 --------------------------------------------------------------------------------------


def report_available() -> bool:
    return importlib.util.find_spec("reports.cli_report") is not None


def _time_report(extra: list[str], cwd: Path, timeout_s: float) -> tuple[float | None, str]:
    """Wall time [s] of one ``wagon-study report`` subprocess, or ``None`` and why."""
    command = [sys.executable, "-m", "reports.cli", "report", "--no-progress", "--workers", "2", *extra]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(command, cwd=cwd, capture_output=True, text=True, check=False, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return None, f"not available: stopped after {timeout_s:g} s (--report-timeout)"
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [""])[-1]
        return None, f"exit {proc.returncode}: {last}"
    return wall, ""


def workload_report(scale: Scale) -> list[Row]:
    """Wall time of ``wagon-study report`` (default and ``--quick``) from an empty and from a full store."""
    rerender = Target("ours", "<=", TARGET_RERENDER_S, f"<= {TARGET_RERENDER_S:g} s")
    names = [
        ("6a report --quick, empty store", None),
        ("6b report --quick, rerender", rerender),
        ("6c report, empty store", None),
        ("6d report, rerender", rerender),
    ]
    if not scale.report or not report_available():
        why = (
            "not run at this scale"
            if not scale.report
            else "not available: reports.cli_report (wagon-study report) does not exist in this checkout"
        )
        return [
            Row(
                workload=w,
                unit="s",
                baseline=None,
                baseline_label="",
                ours=None,
                ours_label="wagon-study report",
                ratio=None,
                ratio_meaning="",
                target=t,
                notes=why,
            )
            for w, t in names
        ]
    rows = []
    with tempfile.TemporaryDirectory(prefix="wagon-bench-report-") as tmp:
        for quick, pair in ((True, names[0:2]), (False, names[2:4])):
            out = Path(tmp) / ("quick" if quick else "default")
            extra = (["--quick"] if quick else []) + ["--out", str(out)]
            for (w, t), kind in zip(pair, ("empty", "full"), strict=True):
                if kind == "full" and rows[-1].ours is None:
                    value, err = None, "not available: the empty-store run did not finish"
                else:
                    value, err = _time_report(extra, Path(tmp), scale.report_timeout_s)
                flag = " --quick" if quick else ""
                what = (
                    "first run: computes every task"
                    if kind == "empty"
                    else "second run: reuses every stored result and renders again"
                )
                rows.append(
                    Row(
                        workload=w,
                        unit="s",
                        baseline=None,
                        baseline_label="",
                        ours=value,
                        ours_label=f"wagon-study report{flag} ({kind} store)",
                        ratio=None,
                        ratio_meaning="",
                        target=t,
                        notes=f"Subprocess wall time of 'wagon-study report{flag} --workers 2 --no-progress "
                        f"--out <tmp>', {what}. {err}".strip(),
                    )
                )
    return rows


WORKLOADS = {
    1: ("reference brute-force bifurcation vs scipy", workload_brute_force),
    2: ("settled diagram by shooting", workload_shooting),
    3: ("Exudyn contact cost vs its linear floor", workload_contact_floor),
    4: ("Lyapunov exponent cost", workload_lyapunov),
    5: ("parallel scaling", workload_parallel),
    6: ("wagon-study report", workload_report),
    7: ("executors: local pool vs Dask", workload_executor),
    8: ("full 3D wagon beside the half one", workload_full),
    9: ("hunting: root locus, cycles, branch", workload_hunting),
}
