"""What one spring-damper on a kinematic tree costs per Exudyn step: ``python -m benchmarks.exudyn_tree_marker``.

The full wagon's car body and bogies (in pitch and roll) need a formulation whose held coordinates do not spoil the
free ones under Exudyn's explicit constraint elimination (``findings/exudyn_constraint_coupled_mass.py``). Two are
exact: an ``ObjectKinematicTree`` holding exactly the body's coordinates, with every suspension end on a
``MarkerKinematicTreeRigid`` (16 per wagon), and the engine's choice, a ``NodeRigidBodyRxyz`` rigid body whose
held coordinates carry :data:`mbs_models.exudyn.solver.HELD_COORDINATE_INERTIA`
(:func:`mbs_models.exudyn.spatial._add_rigid_body`, ``MarkerBodyPosition``; docs/model.md §2.5). A tree marker
recomputes the tree's kinematics each time a connector reads it, which made the tree's markers most of a
full-wagon step; this benchmark measures that cost against the rigid body's, the reason for the engine's choice.

One body, the full layout's car body, is built both ways, and ``n`` vertical ``ObjectConnectorCartesianSpringDamper``
tie points of it to ground. The tree is built here (:func:`_add_tree`, the formulation the engine used before).
The cost per connector per step is the least-squares slope of the best RK44 wall time per step over ``n``; both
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

from mbs_models.exudyn.builder import BuiltBody, reference_heights_m
from mbs_models.exudyn.solver import DEFAULT_SOLVER, ChunkSolver, StepGrid
from mbs_models.exudyn.spatial import _add_rigid_body
from wagon.layout import LayoutBody, layout
from wagon.parameters import load_preset

#: Connector counts timed by default: none (the body alone), then up to the full wagon's 16 tree markers.
DEFAULT_COUNTS: tuple[int, ...] = (0, 4, 8, 16)

BODY_KINDS = ("tree", "rigid")

#: The tree's joint of each coordinate, in the order it chains them: bounce, then roll, then pitch about the rolled
#: lateral axis (``R = R_x(phi) R_z(-theta)``, docs/model.md §2.5), the rigid body's rotation with its yaw held.
_JOINTS = {"z": exu.JointType.PrismaticY, "roll": exu.JointType.RevoluteX, "pitch": exu.JointType.RevoluteZ}


def _add_tree(mbs: exu.MainSystem, body: LayoutBody, height_m: float, gravity: float) -> BuiltBody:
    """The body as a kinematic tree in its own coordinates: massless links carry the joints before the last one,
    which holds the body's mass and inertia ``diag(J_roll, J_yaw, J_pitch)`` (Exudyn's body axes)."""
    joints = [c for c in _JOINTS if c in body.coordinates]
    n = len(joints)
    node = mbs.AddNode(eii.NodeGenericODE2(referenceCoordinates=[0.0] * n, initialCoordinates=[0.0] * n,
                                           initialCoordinates_t=[0.0] * n, numberOfODE2Coordinates=n))
    inertia = np.diag([body.roll_inertia_kg_m2, body.yaw_inertia_kg_m2, body.pitch_inertia_kg_m2])
    tree = mbs.AddObject(eii.ObjectKinematicTree(
        nodeNumber=node, baseOffset=[body.s_m, height_m, 0.0], gravity=[0.0, -gravity, 0.0],
        jointTypes=[_JOINTS[c] for c in joints], linkParents=list(range(-1, n - 1)),
        jointTransformations=exu.Matrix3DList([np.eye(3)] * n), jointOffsets=exu.Vector3DList([[0.0, 0.0, 0.0]] * n),
        linkInertiasCOM=exu.Matrix3DList([np.zeros((3, 3))] * (n - 1) + [inertia]),
        linkCOMs=exu.Vector3DList([[0.0, 0.0, 0.0]] * n), linkMasses=[0.0] * (n - 1) + [body.mass_kg],
    ))
    return BuiltBody(node, tree, tuple(joints.index(c) for c in body.coordinates))


@dataclass(frozen=True)
class MarkerCost:
    """Per-step cost of vertical spring-dampers on one body, by marker kind.

    Attributes
    ----------
    counts : tuple of int
        Connectors timed.
    tree_us, rigid_us : tuple of float
        Best wall time per RK44 step [us] for each count: the body as a kinematic tree, as the engine's rigid body.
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
    if kind == "tree":
        handle = _add_tree(mbs, body, height, gravity)
    else:
        handle = _add_rigid_body(mbs, body, height, gravity, ground_coordinate)
    for i in range(n_connectors):
        point, sus = attachments[i % len(attachments)]
        local = [point.s_m, 0.0, point.y_m]
        if kind == "tree":
            marker = mbs.AddMarker(eii.MarkerKinematicTreeRigid(
                objectNumber=handle.object, linkNumber=len(handle.coordinate_index) - 1, localPosition=local))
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
    # the rigid car body's held inertia (an ObjectGenericODE2) refuses a per-body mass inverse
    chunk = ChunkSolver(DEFAULT_SOLVER, StepGrid(h), mass_inverse_per_body=kind == "tree")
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
