"""Workload 8: the full 3D wagon's cost beside the half model's, and its shooting per speed.

Rows, each engine's full and half model measured one after the other in this process (only ratios measured
side by side mean anything on a shared machine):

* **per step**: the reference's compiled RK4 (both kinematics) and Exudyn's RK44, ``h = 1e-4 s`` (the engines'
  default grid), from static equilibrium at 100 km/h over :attr:`FullSize.reference_run_s` /
  :attr:`FullSize.exudyn_run_s` of simulated time; us per step and the ratio full / half. The full model runs on
  ``paper-antiphase-rails`` (the rails differ, so it rolls), the half model on ``paper``: it reads one rail and
  refuses unequal ones, and on identical rails the full wagon reduces to it (docs/model.md §2.5).
* **shooting per speed**: :func:`comparison.dynamics.orbits.shoot_orbit` at 100 km/h from a seeded guess, the
  section state after :data:`comparison.dynamics.orbits.DEFAULT_SEED_TRANSIENT_PERIODS` periods from static
  equilibrium (the first route of ``find_orbit``; the seed's cost is in the notes, not in the row). Reference:
  the exact tangent monodromy; Exudyn: central differences over ``1 + 4 n_dof`` copies in one system. Targets
  <= :data:`TARGET_SHOOT_REF_S` and <= :data:`TARGET_SHOOT_EXUDYN_S` per speed; the half model's time is the
  baseline.
* **profiles** of where the time goes (record rows, measured whether or not a target is missed, so that the
  smoke run checks them): the reference's tangent period split into the right-hand side, the exact Jacobian's
  assembly and the product ``J Y`` per RK4 stage (compiled loops over the kernels' own functions), with
  cProfile's share of ``flow_tangent`` in the shooting; Exudyn's cost of a spring-damper on a kinematic-tree
  marker against the engine's rigid-body marker (:mod:`benchmarks.exudyn_tree_marker`), with what the full wagon's
  16 suspension ends would cost on tree markers (the formulation its held-inertia rigid bodies replaced).

At the smoke scale the Exudyn shooting is cut to one Newton iteration (``max_iter=1``, no relaxation) at
300 km/h with RK44 steps of 1 ms (a tenth of the steps of a 100 km/h period at the default 0.1 ms), and every
run is short: its times mean nothing.
"""

from __future__ import annotations

import cProfile
import pstats
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from benchmarks.core import Row, Target, ratio_or_none
from comparison.dynamics.orbits import DEFAULT_SEED_TRANSIENT_PERIODS
from wagon.units import kmh_to_m_s

if TYPE_CHECKING:
    from benchmarks.workloads import Scale

#: Targets: shooting one speed of the full wagon [s], reference and Exudyn.
TARGET_SHOOT_REF_S = 0.5
TARGET_SHOOT_EXUDYN_S = 15.0

#: Presets: the full wagon on unequal rails (it rolls); the half wagon on the identical rails it can read.
FULL_PRESET = "paper-antiphase-rails"
HALF_PRESET = "paper"

#: Speed of the per-step runs and of the reference's shooting [km/h].
SPEED_KMH = 100.0


@dataclass(frozen=True)
class FullSize:
    """Sizes of workload 8.

    Attributes
    ----------
    reference_run_s, exudyn_run_s : float
        Simulated time of each per-step run [s].
    repeats, reference_repeats : int
        Runs per per-step figure of Exudyn and of the reference (its runs take milliseconds, so more of them
        find a quiet moment on a shared machine); the best counts.
    seed_transient_periods : int
        Forcing periods from static equilibrium that make the shooting's guess.
    exudyn_speed_kmh : float
        Speed of Exudyn's shooting [km/h].
    exudyn_max_iter : int or None
        Newton iterations of Exudyn's shooting (``None``: shoot_orbit's default, with its relaxation).
    exudyn_shoot_step_s : float or None
        RK44 step cap of Exudyn's shooting [s] (``None``: the engine's default, 1e-4 s).
    profile_calls : int
        Calls of each kernel in the reference's profile loops.
    profile_repeats : int
        Timed runs of each profile figure (both profiles are cheap); the best counts.
    marker_steps : int
        RK44 steps of each solve of the tree-marker micro-benchmark.
    """

    reference_run_s: float
    exudyn_run_s: float
    repeats: int
    reference_repeats: int
    seed_transient_periods: int
    exudyn_speed_kmh: float
    exudyn_max_iter: int | None
    exudyn_shoot_step_s: float | None
    profile_calls: int
    profile_repeats: int
    marker_steps: int


SIZES = {
    "full": FullSize(reference_run_s=5.0, exudyn_run_s=2.0, repeats=3, reference_repeats=10,
                     seed_transient_periods=DEFAULT_SEED_TRANSIENT_PERIODS,
                     exudyn_speed_kmh=SPEED_KMH, exudyn_max_iter=None, exudyn_shoot_step_s=None,
                     profile_calls=20_000, profile_repeats=5, marker_steps=5_000),
    "smoke": FullSize(reference_run_s=0.05, exudyn_run_s=0.02, repeats=1, reference_repeats=1, seed_transient_periods=1,
                      exudyn_speed_kmh=300.0, exudyn_max_iter=1, exudyn_shoot_step_s=1.0e-3,
                      profile_calls=2_000, profile_repeats=3, marker_steps=500),
}  # fmt: skip


def _model(engine: str, model: str, kinematics: str | None = None, max_step_s: float | None = None):
    """``model`` on its preset (:data:`FULL_PRESET` or :data:`HALF_PRESET`); ``max_step_s`` caps the default step."""
    import dataclasses

    from comparison.pipeline.registry import build_model
    from wagon.parameters import load_preset

    params = load_preset(FULL_PRESET if model == "full" else HALF_PRESET)
    m = build_model(engine, params, model, kinematics=kinematics)
    if max_step_s is None:
        return m
    return build_model(engine, params, model, kinematics=kinematics,
                       solver=dataclasses.replace(m.solver, max_step_s=max_step_s))


def _warm(m, speed_m_s: float) -> None:
    """Compile (or load from numba's cache) a reference model's kernels, or build Exudyn's first system: untimed."""
    from wagon.model import TangentModel

    y0 = m.static_equilibrium().state()
    m.flow(y0[None, :], 0.0, 0.001, speed_m_s)
    if isinstance(m, TangentModel):
        m.flow_tangent(y0, 0.0, 0.001, speed_m_s, np.eye(y0.size))


def _step_us(m, run_s: float, repeats: int) -> float:
    """Best wall time per step [us] of one ``flow`` of ``run_s`` from static equilibrium at :data:`SPEED_KMH`."""
    v = kmh_to_m_s(SPEED_KMH)
    y0 = m.static_equilibrium().state()[None, :]
    _warm(m, v)
    h = m.solver.max_step_s
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = m.flow(y0, 0.0, run_s, v)
        best = min(best, time.perf_counter() - t0)
        if not res.status.ok:
            raise RuntimeError(f"{m!r}: flow over {run_s:g} s failed: {res.message}")
    return float(best) / (run_s / h) * 1e6


def _step_rows(size: FullSize) -> list[Row]:
    rows = []
    for label, engine, kinematics, run_s, how in (
        ("8a per step, reference RK4, paper kinematics", "reference", "paper", size.reference_run_s,
         "reference_ode compiled RK4 (flow)"),
        ("8b per step, reference RK4, exact kinematics", "reference", "exact", size.reference_run_s,
         "reference_ode compiled RK4 (flow)"),
        ("8c per step, Exudyn RK44", "exudyn", None, size.exudyn_run_s,
         "Exudyn RK44, symbolic Hertz user functions (flow, one copy)"),
    ):  # fmt: skip
        half = _model(engine, "half", kinematics)
        full = _model(engine, "full", kinematics)
        repeats = size.reference_repeats if engine == "reference" else size.repeats
        half_us = _step_us(half, run_s, repeats)
        full_us = _step_us(full, run_s, repeats)
        rows.append(Row(
            workload=label, unit="us/step",
            baseline=half_us, baseline_label=f"half model ({half.n_dof} DOF, preset {HALF_PRESET})",
            ours=full_us, ours_label=f"full 3D model ({full.n_dof} DOF, preset {FULL_PRESET}), {how}",
            ratio=ratio_or_none(full_us, half_us), ratio_meaning="full / half (cost ratio)", target=None,
            notes=f"One flow of {run_s:g} s simulated from static equilibrium at {SPEED_KMH:g} km/h, h = "
            f"{full.solver.max_step_s:g} s, best of {repeats}; half and full one after the other in this "
            "process." + (" The system build of each flow is included (as in every flow call)."
                          if engine == "exudyn" else ""),
        ))  # fmt: skip
    return rows


@dataclass(frozen=True)
class _Shot:
    """One timed shooting: wall [s], the seed's wall [s], the orbit, and flow_tangent's cProfile share."""

    wall_s: float
    seed_s: float
    converged: bool
    iterations: int
    residual: float
    mu_max: float
    tangent_calls: int
    tangent_s: float


def _shoot(m, speed_kmh: float, seed_periods: int, max_iter: int | None, monodromy: str, profile: bool) -> _Shot:
    """Seed, then time ``shoot_orbit`` (under cProfile when ``profile``: its share in ``flow_tangent``)."""
    from comparison.dynamics import orbits

    v = kmh_to_m_s(speed_kmh)
    _warm(m, v)
    t0 = time.perf_counter()
    guess, status, message = orbits.seed_from_static(m, v, seed_periods)
    seed_s = time.perf_counter() - t0
    if not status.ok:
        raise RuntimeError(f"{m!r}: seed transient at {speed_kmh:g} km/h failed: {message}")
    options = {} if max_iter is None else {"max_iter": max_iter, "relax_periods": 0}
    profiler = cProfile.Profile() if profile else None
    t0 = time.perf_counter()
    if profiler is not None:
        profiler.enable()
    orbit = orbits.shoot_orbit(m, v, guess, monodromy=monodromy, **options)
    if profiler is not None:
        profiler.disable()
    wall = time.perf_counter() - t0
    calls, tangent_s = 0, 0.0
    if profiler is not None:
        for (_file, _line, name), (_cc, nc, _tt, ct, _callers) in pstats.Stats(profiler).stats.items():
            if name == "flow_tangent":
                calls, tangent_s = calls + nc, tangent_s + ct
    mu = float(np.abs(orbit.multipliers[0])) if orbit.multipliers.size else float("nan")
    return _Shot(wall, seed_s, bool(orbit.converged), int(orbit.iterations), float(orbit.residual), mu, calls,
                 tangent_s)


def _shot_text(s: _Shot) -> str:
    return (f"{'converged' if s.converged else 'NOT converged'} in {s.iterations} Newton iteration(s), residual "
            f"{s.residual:.2g}, |mu_max| {s.mu_max:.4f}; seed {s.seed_s:.3g} s (not counted)")


def _shooting_rows(size: FullSize) -> tuple[list[Row], dict[str, _Shot]]:
    rows = []
    shots: dict[str, _Shot] = {}
    for kinematics in ("paper", "exact"):
        half = _shoot(_model("reference", "half", kinematics), SPEED_KMH, size.seed_transient_periods, None,
                      "tangent", profile=False)
        full = _shoot(_model("reference", "full", kinematics), SPEED_KMH, size.seed_transient_periods, None,
                      "tangent", profile=True)
        shots[kinematics] = full
        rows.append(Row(
            workload=f"8{'d' if kinematics == 'paper' else 'e'} shooting, reference/{kinematics}, full model",
            unit="s/speed",
            baseline=half.wall_s, baseline_label="half model, the same shooting",
            ours=full.wall_s, ours_label="shoot_orbit, exact tangent monodromy (RK4 with the tangent flow)",
            ratio=ratio_or_none(full.wall_s, half.wall_s), ratio_meaning="full / half (cost ratio)",
            target=Target("ours", "<=", TARGET_SHOOT_REF_S, f"<= {TARGET_SHOOT_REF_S:g} s"),
            notes=f"{SPEED_KMH:g} km/h, guess: the section state after {size.seed_transient_periods} periods from "
            f"static equilibrium. Full: {_shot_text(full)}; {full.tangent_calls} tangent periods, "
            f"{full.tangent_s:.3g} s of the wall in flow_tangent (cProfile). Half: {_shot_text(half)}.",
        ))  # fmt: skip
    v_kmh = size.exudyn_speed_kmh
    step = size.exudyn_shoot_step_s
    half_m, full_m = _model("exudyn", "half", max_step_s=step), _model("exudyn", "full", max_step_s=step)
    half = _shoot(half_m, v_kmh, size.seed_transient_periods, size.exudyn_max_iter, "fd-central", profile=False)
    full = _shoot(full_m, v_kmh, size.seed_transient_periods, size.exudyn_max_iter, "fd-central", profile=False)
    cut = ("" if size.exudyn_max_iter is None else
           f" Cut to {size.exudyn_max_iter} Newton iteration(s) at this scale (max_iter={size.exudyn_max_iter}, no "
           "relaxation: the initial monodromy and one step with its own), so the time is not one speed's.")
    if step is not None:
        cut += f" RK44 step {step:g} s instead of the engine's default only to keep it short."
    rows.append(Row(
        workload="8f shooting, Exudyn, full model",
        unit="s/speed",
        baseline=half.wall_s, baseline_label=f"half model, the same shooting ({1 + 4 * half_m.n_dof} copies)",
        ours=full.wall_s,
        ours_label=f"shoot_orbit, central-difference monodromy over {1 + 4 * full_m.n_dof} copies in one system, RK44",
        ratio=ratio_or_none(full.wall_s, half.wall_s), ratio_meaning="full / half (cost ratio)",
        target=Target("ours", "<=", TARGET_SHOOT_EXUDYN_S, f"<= {TARGET_SHOOT_EXUDYN_S:g} s"),
        notes=f"{v_kmh:g} km/h, guess: the section state after {size.seed_transient_periods} periods from static "
        f"equilibrium. Full: {_shot_text(full)}. Half: {_shot_text(half)}.{cut}",
    ))  # fmt: skip
    return rows, shots


# -- the reference's tangent period, timed by parts -------------------------------------------------------


def _best_ns(fn, args: tuple, n_calls: int, repeats: int) -> float:
    fn(*args[:-1], 1)  # compile or load from numba's cache, untimed
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t0)
    return float(best) / n_calls * 1e9


def _tangent_profile_row(size: FullSize, shots: dict[str, _Shot]) -> Row:
    """Row 8g: one RK4 step of the full model's tangent flow (exact kinematics) split by part [ns]."""
    m = _model("reference", "full", "exact")
    v = kmh_to_m_s(SPEED_KMH)
    y = m.static_equilibrium().state()
    n2 = y.size
    sy = m._system
    h = m.step_size(v)
    # a state in contact (static) at a time past every wheel's entry: the same branches as on the orbit
    t0 = 2.0
    Y = np.eye(n2)
    from benchmarks.tangent_parts import loop_jacobian, loop_rhs, loop_stage
    from reference_ode import packing

    calls, repeats = size.profile_calls, size.profile_repeats
    rhs_ns = _best_ns(loop_rhs, (sy, y, t0, h, v, calls), calls, repeats)
    jac_ns = _best_ns(loop_jacobian, (sy, y, t0, h, v, calls), calls, repeats)
    stage_ns = _best_ns(loop_stage, (m._field_and_jacobian, packing.with_speed(m._packed, v), y, Y, t0, h, calls),
                        calls, repeats)
    product_ns = stage_ns - rhs_ns - jac_ns
    period_s = m.track.period(v)
    m.flow_tangent(y, 0.0, 0.001, v, Y)  # compiled or loaded, untimed
    steps = max(1, round(size.reference_run_s / h / 10))
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        m.flow_tangent(y, 0.0, steps * h, v, Y)
        best = min(best, time.perf_counter() - start)
    step_ns = float(best) / steps * 1e9
    update_ns = step_ns - 4.0 * stage_ns
    period_ms = step_ns * round(period_s / h) * 1e-6
    shot = shots["exact"]
    missed = shot.wall_s > TARGET_SHOOT_REF_S
    share = (f"Shooting (row 8e): {shot.tangent_calls} tangent periods, {shot.tangent_s:.3g} of its {shot.wall_s:.3g} "
             f"s in flow_tangent (cProfile), target {'MISSED' if missed else 'met'} "
             f"({shot.wall_s / TARGET_SHOOT_REF_S:.2f}x the {TARGET_SHOOT_REF_S:g} s). ")

    def pct(x: float) -> str:
        return f"{100.0 * x / step_ns:.0f} %"

    return Row(
        workload="8g profile: reference tangent period, full/exact",
        unit="ms/period", baseline=None, baseline_label="",
        ours=period_ms,
        ours_label=f"flow_tangent over one {SPEED_KMH:g} km/h period ({round(period_s / h)} RK4 steps, Q of "
        f"{n2} x {n2})",
        ratio=None, ratio_meaning="", target=None,
        notes=share + f"Per RK4 step {step_ns:.0f} ns (flow_tangent over {steps} steps, best of {repeats}) = "
        f"4 stages x [right-hand side {rhs_ns:.0f} ns + exact Jacobian assembly {jac_ns:.0f} ns + product J Y "
        f"{product_ns:.0f} ns] + the RK4 update of y and Q {update_ns:.0f} ns; shares of the step: right-hand "
        f"side {pct(4 * rhs_ns)}, Jacobian assembly {pct(4 * jac_ns)}, product {pct(4 * product_ns)}, update "
        f"{pct(update_ns)}. The parts: compiled loops of {calls} calls of full_kernels.rhs, _jacobian and "
        "the tangent RK4's stage (field_and_jacobian + the product) at the static state, best of "
        f"{repeats}; the product is the stage minus the other two.",
    )  # fmt: skip


def _marker_row(size: FullSize, full_step_us: float | None) -> Row:
    """Row 8h: Exudyn's cost per spring-damper on a kinematic-tree marker (benchmarks.exudyn_tree_marker)."""
    from benchmarks.exudyn_tree_marker import marker_cost
    from mbs_models.exudyn.spatial import is_coupled
    from wagon.layout import layout
    from wagon.parameters import load_preset

    c = marker_cost(steps=size.marker_steps, repeats=size.profile_repeats)
    lay = layout(load_preset(FULL_PRESET), "full")
    trees = {b.name for b in lay.bodies if is_coupled(b)}
    n_tree = sum(1 for s in lay.suspensions for p in (s.upper, s.lower) if not p.is_ground and p.body in trees)
    predicted = n_tree * c.tree_per_connector_us
    table = "; ".join(f"n={n}: tree {t:.1f}, rigid {r:.1f}" for n, t, r in zip(c.counts, c.tree_us, c.rigid_us,
                                                                              strict=True))
    share = ("" if full_step_us is None else
             f" The full wagon has {n_tree} suspension ends on the car body and bogies: on tree markers they would "
             f"cost {predicted:.0f} us, against its {full_step_us:.0f} us step on rigid bodies (row 8c).")
    return Row(
        workload="8h profile: Exudyn spring-damper on a kinematic-tree marker",
        unit="us/step/connector",
        baseline=c.rigid_per_connector_us,
        baseline_label="the same connector on the engine's rigid body (held inertia)",
        ours=c.tree_per_connector_us, ours_label="MarkerKinematicTreeRigid (the car body as a kinematic tree)",
        ratio=ratio_or_none(c.tree_per_connector_us, c.rigid_per_connector_us),
        ratio_meaning="tree / rigid-body marker (cost ratio)", target=None,
        notes=f"benchmarks.exudyn_tree_marker.marker_cost: the full layout's car body with n vertical spring-dampers "
        f"to ground, RK44 h = 1e-4 s, {c.steps} steps, best of {c.repeats}; slope over n [us/step]: {table}.{share}",
    )  # fmt: skip


def workload_full(scale: Scale) -> list[Row]:
    """The full wagon beside the half one: per step on each engine, shooting per speed, and the profiles."""
    size = SIZES[scale.name]
    steps = _step_rows(size)
    shooting, shots = _shooting_rows(size)
    rows = [*steps, *shooting, _tangent_profile_row(size, shots), _marker_row(size, steps[2].ours)]
    return rows
