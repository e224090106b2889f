"""Workload 9: the hunting analysis's cost (docs/analyses.md §11) against the targets of the lateral kinds.

Rows, on the ``cooperrider`` bogie (exact kinematics):

* **9a** the reference's root locus over 200 speeds (target <= 1 s);
* **9b** one cycle by shooting: the reference shoots the branch's last cycle from its neighbour on the branch, the
  continuation's own situation (target <= 0.1 s);
* **9c** the reference's branch of 100 cycles from the Hopf point through the fold (target <= 20 s);
* **9d** Exudyn's branch, central-difference monodromies over ``1 + 4 n_dof`` copies (target <= 2 min): timed
  over the first points and extrapolated to 100 in the notes, since the whole branch takes minutes
  (measured 9 min 29 s on 2 cores); the row's value is the extrapolation.

At the smoke scale every size is cut to seconds; its times mean nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from benchmarks.core import Row, Target

if TYPE_CHECKING:
    from benchmarks.workloads import Scale

TARGET_LOCUS_S = 1.0
TARGET_CYCLE_S = 0.1
TARGET_BRANCH_REF_S = 20.0
TARGET_BRANCH_EXUDYN_S = 120.0
#: The branch's first step and the points the targets are stated for.
BRANCH_DS = 0.5
BRANCH_POINTS = 100


@dataclass(frozen=True)
class HuntingSize:
    """Sizes of workload 9: locus speeds, reference branch points, Exudyn's timed points."""

    locus_speeds: int
    reference_points: int
    exudyn_points: int


SIZES = {"full": HuntingSize(200, BRANCH_POINTS, 6), "smoke": HuntingSize(20, 4, 2)}


def workload_hunting(scale: Scale) -> list[Row]:
    from comparison.dynamics.autonomous import continue_cycles, cycle_from_hopf, hopf_point, root_locus, shoot_cycle
    from comparison.pipeline.registry import build_model
    from wagon.parameters import load_preset

    size = SIZES[scale.name]
    params = load_preset("cooperrider")
    ref = build_model("reference", params, "bogie", kinematics="exact")
    ref.flow(np.zeros((1, 12)), 0.0, 0.01, 40.0)  # compiled code loaded, untimed
    speeds = np.linspace(20.0, 100.0, size.locus_speeds)
    t0 = time.perf_counter()
    root_locus(ref, speeds)
    locus_s = time.perf_counter() - t0
    hopf = hopf_point(ref, 45.0, 46.0)
    start = cycle_from_hopf(ref, hopf, 1.0e-4)

    def branch(model, points: int, monodromy: str = "auto"):
        return continue_cycles(model, start, ds=BRANCH_DS, n_points=points, v_min=20.0, v_max=100.0, hopf=hopf,
                               state_scale=1.0e-3, monodromy=monodromy)

    t0 = time.perf_counter()
    ref_branch = branch(ref, size.reference_points)
    ref_branch_s = time.perf_counter() - t0
    # the continuation's own situation: a neighbouring cycle of the branch as the guess at this cycle's speed
    guess, target = ref_branch.cycles[-2], ref_branch.cycles[-1]
    t0 = time.perf_counter()
    again = shoot_cycle(ref, target.speed, guess.state, guess.period_s)
    cycle_s = time.perf_counter() - t0
    exu = build_model("exudyn", params, "bogie")
    exu.flow(np.zeros((1, 12)), 0.0, 0.001, 40.0)  # imports and a first system, untimed
    t0 = time.perf_counter()
    exu_branch = branch(exu, size.exudyn_points, "fd-central")
    exu_s = time.perf_counter() - t0
    exu_per_point = exu_s / max(len(exu_branch.cycles), 1)
    return [
        Row("9a root locus, reference", "s", None, "", locus_s, f"{size.locus_speeds} speeds, exact Jacobian", None,
            "", Target("ours", "<=", TARGET_LOCUS_S, f"<= {TARGET_LOCUS_S:g} s")),
        Row("9b one cycle by shooting, reference", "s", None, "", cycle_s,
            "shoot_cycle from the neighbouring cycle of the branch, tangent monodromy", None, "",
            Target("ours", "<=", TARGET_CYCLE_S, f"<= {TARGET_CYCLE_S:g} s"),
            notes=f"{again.iterations} Newton iterations, {again.status.value}, "
                  f"residual {again.residual:.1e}"),
        Row("9c branch through the fold, reference", "s", None, "",
            ref_branch_s * BRANCH_POINTS / size.reference_points,
            f"continue_cycles, {size.reference_points} points, ds {BRANCH_DS:g}, tangent monodromy", None, "",
            Target("ours", "<=", TARGET_BRANCH_REF_S, f"<= {TARGET_BRANCH_REF_S:g} s"),
            notes=f"{ref_branch_s:.1f} s for {len(ref_branch.cycles)} points ({ref_branch.stop_reason}), "
                  f"{len(ref_branch.folds)} fold(s) located; scaled to {BRANCH_POINTS} points"),
        Row("9d branch through the fold, Exudyn", "s", None, "", exu_per_point * BRANCH_POINTS,
            f"continue_cycles, central-difference monodromy, {size.exudyn_points} points timed", None, "",
            Target("ours", "<=", TARGET_BRANCH_EXUDYN_S, f"<= {TARGET_BRANCH_EXUDYN_S:g} s"),
            notes=f"{exu_s:.1f} s for {len(exu_branch.cycles)} points from the Hopf point, extrapolated to "
                  f"{BRANCH_POINTS} (the points near the Hopf point are cheaper than those on the flange: "
                  "optimistic)"),
    ]
