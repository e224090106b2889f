"""One MuJoCo step of the wagon beside its floor and beside Exudyn: ``python -m benchmarks.mujoco_step_cost``.

For the quarter, half and full wagons at 100 km/h, RK4 steps of ~1e-4 s from static equilibrium, in one run so that
every figure sees the same machine state (quote ratios, not absolute times):

- **floor**: MuJoCo's step of the same bodies and joints without our forces (gravity only: MuJoCo's own
  kinematics, mass matrix, bias forces and RK4; the callback returns at once on data without the wagon's tables);
- **compiled**: the engine as the study runs it, the numba ``cfunc`` callback at every stage
  (``mbs_models.mujoco.forces.passive_callback``);
- **python**: the same law called back into Python at every stage (``callback="python"``);
- **exudyn**: Exudyn's wagon (RK44, symbolic Hertz law) over the same steps.

Each figure is the best wall time of ``repeats`` runs of ``flow`` over :data:`STEPS` steps (the Python callback over
a tenth of them), divided by the steps. Then the orbit target: the half model's period-1 orbit at 100 km/h with the
central-difference monodromy (what the study runs for an engine without an exact tangent), seed included, on MuJoCo
beside the reference's same computation in the same run (:data:`ORBIT_TARGET_S`). Plain text; nothing is written to
disk.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from comparison.dynamics import orbits
from comparison.pipeline.registry import build_model
from mbs_models.mujoco.engine import MujocoModel
from wagon.model import Model
from wagon.parameters import load_preset
from wagon.units import kmh_to_m_s

SPEED_M_S = kmh_to_m_s(100.0)
#: Steps of each timed run: one forcing period at 100 km/h is ~3456 steps of 1e-4 s.
STEPS = 20_000
KINDS = ("quarter", "half", "full")


def _best_s(run, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def _per_step_us(model: Model, steps: int, repeats: int) -> float:
    y0 = model.static_equilibrium().state()[None, :]
    h = model.track.period(SPEED_M_S) / np.ceil(model.track.period(SPEED_M_S) / model.solver.max_step_s - 1e-9)
    duration = steps * h
    model.flow(y0, 0.0, 10 * h, SPEED_M_S)  # warm: compiled callbacks loaded, caches filled
    return 1e6 * _best_s(lambda: model.flow(y0, 0.0, duration, SPEED_M_S), repeats) / steps


def _floor_us(model: MujocoModel, steps: int, repeats: int) -> float:
    """MuJoCo's step of the model's bodies and joints without our forces.

    The data has no wagon tables in its userdata, so the installed callback returns at its first check (a C call
    of a few nanoseconds per stage): what is left is MuJoCo's own work.
    """
    m = model._scene.model(model.solver.max_step_s)
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=10)
    return 1e6 * _best_s(lambda: mujoco.mj_step(m, d, nstep=steps), repeats) / steps


#: The orbit target: a MuJoCo half-model orbit with central-difference Floquet multipliers at 100 km/h [s].
ORBIT_TARGET_S = 30.0
ORBIT_SPEED_M_S = kmh_to_m_s(100.0)
#: Forcing periods from static equilibrium that make the shooting's first guess (the CLI's default).
SEED_PERIODS = 20


def _orbit_s(engine: str) -> tuple[float, bool, float]:
    """Wall time [s] of the seed and the central-difference shooting of the half model at 100 km/h on ``engine``,
    whether it converged, and its largest multiplier's modulus."""
    m = build_model(engine, load_preset("paper"), "half")
    m.static_equilibrium()
    start = time.perf_counter()
    guess, status, message = orbits.seed_from_static(m, ORBIT_SPEED_M_S, SEED_PERIODS)
    if not status.ok:
        raise RuntimeError(f"{engine}: the seed transient failed: {message}")
    orbit = orbits.shoot_orbit(m, ORBIT_SPEED_M_S, guess, monodromy="fd-central")
    wall = time.perf_counter() - start
    return wall, bool(orbit.converged), float(np.abs(orbit.multipliers[0]))


def orbit_rows() -> None:
    """The orbit target beside the reference's same computation (the baseline of the same run)."""
    print(f"half-model orbit at 100 km/h, central-difference monodromy, seed {SEED_PERIODS} periods included:")
    walls = {}
    for engine in ("reference", "mujoco"):
        wall, converged, mu = _orbit_s(engine)
        walls[engine] = wall
        print(f"  {engine:9} {wall:7.2f} s  {'converged' if converged else 'NOT converged'}  |mu|max {mu:.6f}")
    met = "met" if walls["mujoco"] <= ORBIT_TARGET_S else "NOT met"
    print(f"  mujoco / reference {walls['mujoco'] / walls['reference']:.1f}; target <= {ORBIT_TARGET_S:g} s: {met}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=STEPS)
    parser.add_argument("--no-orbit", action="store_true", help="leave out the orbit target")
    args = parser.parse_args(argv)
    p = load_preset("paper")
    print(f"MuJoCo {mujoco.__version__}: cost per RK4 step [us] at 100 km/h, best of {args.repeats}")
    print(f"{'model':8} {'floor':>8} {'compiled':>9} {'python':>9} {'exudyn':>9}   compiled/floor  python/compiled"
          "  exudyn/compiled")
    for kind in KINDS:
        compiled = build_model("mujoco", p, kind)
        python = build_model("mujoco", p, kind, callback="python")
        floor = _floor_us(compiled, args.steps, args.repeats)
        ours = _per_step_us(compiled, args.steps, args.repeats)
        slow = _per_step_us(python, max(args.steps // 10, 100), args.repeats)
        exu = _per_step_us(build_model("exudyn", p, kind), max(args.steps // (10 if kind == "full" else 1), 100),
                           args.repeats)
        print(f"{kind:8} {floor:8.2f} {ours:9.2f} {slow:9.1f} {exu:9.1f}   {ours / floor:14.2f} {slow / ours:16.1f}"
              f" {exu / ours:16.1f}")
    if not args.no_orbit:
        orbit_rows()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
