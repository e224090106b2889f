"""What one spring-damper on a kinematic tree costs per Exudyn step: ``python -m benchmarks.exudyn_tree_marker``.

The full wagon's car body and bogies are ``ObjectKinematicTree`` bodies (mbs_models/exudyn/spatial.py, docs/model.md
§2.5), and every suspension end on one of them is a ``MarkerKinematicTreeRigid``: 16 such markers per wagon
(the four secondary suspensions have both ends on trees, the eight primary ones one end). A tree marker
recomputes the tree's kinematics each time a connector reads it, so these markers, not the contacts, set the
cost of a full-wagon step.

This micro-benchmark isolates that cost. One body, the full layout's car body, is built as the engine builds it
(:func:`mbs_models.exudyn.spatial._add_tree`), and ``n`` vertical ``ObjectConnectorCartesianSpringDamper`` tie points
of it to ground; the same with the body as a constrained ``NodeRigidBodyRxyz`` rigid body
(:func:`mbs_models.exudyn.spatial._add_rigid_body`, ``MarkerBodyPosition``) gives the cost of an ordinary marker. The
cost per connector per step is the least-squares slope of the best RK44 wall time per step over ``n``; both
bodies are timed in this process, one after the other, so only their difference and ratio mean anything on a
loaded machine. Output is plain text; nothing is written to disk.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from mbs_models.exudyn.builder import reference_heights_m
from mbs_models.exudyn.solver import DEFAULT_SOLVER, ChunkSolver, StepGrid
from mbs_models.exudyn.spatial import _add_rigid_body, _add_tree
from wagon.layout import layout
from wagon.parameters import load_preset

#: Connector counts timed by default: none (the body alone), then up to the full wagon's 16 tree markers.
DEFAULT_COUNTS: tuple[int, ...] = (0, 4, 8, 16)

BODY_KINDS = ("tree", "rigid")


@dataclass(frozen=True)
class MarkerCost:
    """Per-step cost of vertical spring-dampers on one body, by marker kind.

    Attributes
    ----------
    counts : tuple of int
        Connectors timed.
    tree_us, rigid_us : tuple of float
        Best wall time per RK44 step [us] for each count: the body as a kinematic tree, as a rigid body.
    tree_per_connector_us, rigid_per_connector_us : float
        Least-squares slope of those over ``counts`` [us per connector per step].
    steps, repeats : int
        RK44 steps of one timed solve, and solves per figure (the best counts).
    """

    counts: tuple[int, ...]
    tree_us: tuple[float, ...]
    rigid_us: tuple[float, ...]
    tree_per_connector_us: float
    rigid_per_connector_us: float
    steps: int
    repeats: int


def _system(kind: str, n_connectors: int) -> tuple[exu.SystemContainer, exu.MainSystem]:
    """The full layout's car body (``kind``: tree or rigid) with ``n_connectors`` vertical spring-dampers to ground.

    The attachment points are spread over the secondary suspension's longitudinal and lateral positions, and
    each connector has the secondary suspension's stiffness and damping divided by ``n_connectors``, so the body
    oscillates gently about where gravity puts it; neither value changes the cost of a step.
    """
    if kind not in BODY_KINDS:
        raise ValueError(f"kind: expected one of {BODY_KINDS}, got {kind!r}")
    params = load_preset("paper-antiphase-rails")
    lay = layout(params, "full")
    body = lay.body("carbody")
    height = reference_heights_m(params)[body.role]
    gravity = params.environment.gravity_m_per_s2
    attachments = [(s.upper, s) for s in lay.suspensions if not s.upper.is_ground and s.upper.body == body.name]
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    ground_node = mbs.AddNode(eii.NodePointGround())
    ground_coordinate = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
    handle = (_add_tree if kind == "tree" else _add_rigid_body)(mbs, body, height, gravity, ground_coordinate)
    for i in range(n_connectors):
        point, sus = attachments[i % len(attachments)]
        local = [point.s_m, 0.0, point.y_m]
        if kind == "tree":
            marker = mbs.AddMarker(eii.MarkerKinematicTreeRigid(
                objectNumber=handle.object, linkNumber=handle.last_link, localPosition=local))
        else:
            marker = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=handle.object, localPosition=local))
        anchor = mbs.AddMarker(eii.MarkerBodyPosition(
            bodyNumber=ground, localPosition=[body.s_m + point.s_m, 0.0, point.y_m]))
        mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
            markerNumbers=[anchor, marker],
            stiffness=[0.0, sus.stiffness_n_per_m / n_connectors, 0.0],
            damping=[0.0, sus.damping_n_s_per_m / n_connectors, 0.0],
            offset=[0.0, height, 0.0],
        ))
    mbs.Assemble()
    return SC, mbs


def step_us(kind: str, n_connectors: int, steps: int, repeats: int) -> float:
    """Best wall time per RK44 step [us] of one solve of ``steps`` engine-default steps (:func:`_system`)."""
    _sc, mbs = _system(kind, n_connectors)  # the container must outlive the solves
    h = DEFAULT_SOLVER.max_step_s
    chunk = ChunkSolver(DEFAULT_SOLVER, StepGrid(h))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        ok, message = chunk.run(mbs, 0.0, steps * h)
        best = min(best, time.perf_counter() - t0)
        if not ok:
            raise RuntimeError(message)
    return float(best) / steps * 1e6


def marker_cost(counts: tuple[int, ...] = DEFAULT_COUNTS, steps: int = 5_000, repeats: int = 3) -> MarkerCost:
    """Measure :class:`MarkerCost` (tree and rigid body alternately for each count, same machine state)."""
    if len(set(counts)) < 2:
        raise ValueError(f"counts: need at least two distinct connector counts for a slope, got {counts!r}")
    tree, rigid = [], []
    for n in counts:
        tree.append(step_us("tree", n, steps, repeats))
        rigid.append(step_us("rigid", n, steps, repeats))
    x = np.asarray(counts, dtype=float)
    return MarkerCost(
        counts=tuple(int(n) for n in counts),
        tree_us=tuple(tree),
        rigid_us=tuple(rigid),
        tree_per_connector_us=float(np.polyfit(x, tree, 1)[0]),
        rigid_per_connector_us=float(np.polyfit(x, rigid, 1)[0]),
        steps=int(steps),
        repeats=int(repeats),
    )


def format_cost(c: MarkerCost) -> list[str]:
    lines = [f"car body with n vertical spring-dampers to ground, RK44 h = {DEFAULT_SOLVER.max_step_s:g} s, "
             f"{c.steps} steps, best of {c.repeats} [us/step]",
             f"  {'n':>3s} {'tree':>9s} {'rigid':>9s}"]
    lines += [f"  {n:3d} {t:9.2f} {r:9.2f}" for n, t, r in zip(c.counts, c.tree_us, c.rigid_us, strict=True)]
    lines.append(f"  per connector: tree marker {c.tree_per_connector_us:.2f} us/step, rigid-body marker "
                 f"{c.rigid_per_connector_us:.2f} us/step")
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5_000, help="RK44 steps per timed solve")
    parser.add_argument("--repeats", type=int, default=3, help="timed solves per figure; the best counts")
    args = parser.parse_args(argv)
    for text in format_cost(marker_cost(DEFAULT_COUNTS, args.steps, args.repeats)):
        print(text, flush=True)


if __name__ == "__main__":
    main()
