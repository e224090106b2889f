"""Finding: in Exudyn a connector on a kinematic-tree marker costs several times one on a rigid-body marker.

One body, the wagon's car body (docs/model.md §2.5), is built two ways, as the study's full-wagon model builds
its bodies (``mbs_models/exudyn/spatial.py``): as an ``ObjectKinematicTree`` on a ``NodeGenericODE2`` with the
joints ``PrismaticY`` (bounce), ``RevoluteX`` (roll), ``RevoluteZ`` (pitch), massless links before the last one,
which holds the body, and its connectors on ``MarkerKinematicTreeRigid``; and as a ``NodeRigidBodyRxyz`` +
``ObjectRigidBody`` with ``x``, ``z`` and yaw held by ``ObjectConnectorCoordinate``s and its connectors on
``MarkerBodyPosition``. ``N`` vertical ``ObjectConnectorCartesianSpringDamper``s tie points along the body to
ground. Both builds take the same RK44 steps (end-of-step accelerations off, as the study runs them), timed with
``time.perf_counter``, best of a few repeats, the two builds alternating so that they share the machine's state.
The cost per connector per step is the time with ``N`` connectors minus the time with none, over ``N`` and the
steps, so the body's own cost (the tree's mass matrix, the rigid body's constraints) drops out.

The points lie on the body's centre line and roll starts at rest, so roll stays 0: the rigid build's held
coordinates then have no acceleration and its constraint elimination is exact (``exudyn_constraint_*.py`` show
what happens otherwise). The two builds integrate the same equations, and their end states are compared: they
agree to round-off (measured: bitwise), so the timings are of equal work. The tree's roll joint is still there
and evaluated, as in the wagon's trees.

Why: ``CMarkerKinematicTreeRigid::ComputeMarkerData`` calls ``CObjectKinematicTree::ComputeRigidBodyMarkerDataKT``,
which recomputes the transformations and velocities of the whole tree (``ComputeTreeTransformations``) for
every marker at every evaluation (Exudyn 1.11's source, ``main/src/Objects/CObjectKinematicTree.cpp``); Exudyn's
documentation of ``MarkerKinematicTreeRigid`` says it is "less efficient to attach many markers to a kinematic
tree", without a figure. A rigid-body marker reads its node's position and rotation.

Measured (Exudyn 1.13.6, a 2-core machine shared with other work, 16 connectors, 1000 steps, three runs): 9.6 to
10.0 us per connector per step on the tree against 1.29 to 1.39 on the rigid body, a ratio of 7.2 to 7.5. With
2000 steps the ratio was 7.1 to 7.3; under a load of 4 on the two cores both costs nearly doubled and the ratio
stayed 7.3; three runs at once gave 7.8 to 11.2. The finding ``reproduces`` while the ratio exceeds 3: under half
the lowest ratio measured, so that machine noise cannot flip it, and still a cost that decides how a model is
built. (A 2-link tree, bounce and pitch alone, measured 4.4: the cost grows with the tree's links.)

Run: ``python findings/exudyn_kinematic_tree_marker_cost.py``; prints one JSON line: ``engine``,
``exudyn_version``, ``connectors``, ``steps``, ``step_s``, ``repeats``, ``tree_us_per_connector_step`` and
``rigid_us_per_connector_step`` (the costs), ``ratio`` (tree over rigid), ``state_difference`` (the two builds'
end states apart, relative to the state's size), ``finding``, ``study_action`` and ``reproduces`` (the ratio
above 3 with the end states agreeing to 1e-9). Only Exudyn and numpy are used; it runs in about 2 s.
"""

from __future__ import annotations

import json
import time

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

#: The car body of the paper preset (docs/model.md §2.5): mass [kg], inertias about x (roll), y (yaw, upward) and
#: z (pitch) [kg m^2].
MASS_KG = 9.03e5
INERTIA_KG_M2 = (9.03e5, 9.93e7, 9.84e7)
#: Connectors: as many as the full wagon has suspension ends on its trees, with the secondary suspension's
#: stiffness and a light damping shared among them (neither changes the cost of a step).
CONNECTORS = 16
STIFFNESS_N_PER_M = 5.87e6
DAMPING_N_S_PER_M = 2.25e4
#: Longitudinal span of the attachment points [m], about the bogie centres' spacing.
SPAN_M = 9.0
#: Start: bounce [m] and pitch [rad], their rates; roll and its rate 0 (module docstring).
BOUNCE_M, PITCH_RAD, BOUNCE_RATE_M_S, PITCH_RATE_RAD_S = 0.01, 1.0e-3, 0.1, 0.01
STEP_S = 1.0e-4
STEPS = 1000
REPEATS = 5
#: The finding's threshold on the cost ratio, and the agreement the two builds' end states must reach (module
#: docstring).
RATIO_THRESHOLD = 3.0
AGREEMENT = 1.0e-9
BUILDS = ("tree", "rigid")


def build(kind: str, n_connectors: int) -> tuple[exu.SystemContainer, exu.MainSystem]:
    """The body as a kinematic tree or a rigid body with ``n_connectors`` vertical spring-dampers to ground."""
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    if kind == "tree":
        node = mbs.AddNode(eii.NodeGenericODE2(
            referenceCoordinates=[0.0] * 3, initialCoordinates=[BOUNCE_M, 0.0, PITCH_RAD],
            initialCoordinates_t=[BOUNCE_RATE_M_S, 0.0, PITCH_RATE_RAD_S], numberOfODE2Coordinates=3))
        body = mbs.AddObject(eii.ObjectKinematicTree(
            nodeNumber=node, baseOffset=[0.0, 0.0, 0.0], gravity=[0.0, 0.0, 0.0],
            jointTypes=[exu.JointType.PrismaticY, exu.JointType.RevoluteX, exu.JointType.RevoluteZ],
            linkParents=[-1, 0, 1], jointTransformations=exu.Matrix3DList([np.eye(3)] * 3),
            jointOffsets=exu.Vector3DList([[0.0, 0.0, 0.0]] * 3),
            linkInertiasCOM=exu.Matrix3DList([np.zeros((3, 3))] * 2 + [np.diag(INERTIA_KG_M2)]),
            linkCOMs=exu.Vector3DList([[0.0, 0.0, 0.0]] * 3), linkMasses=[0.0, 0.0, MASS_KG]))

        def marker(local: list[float]) -> exu.MarkerIndex:
            return mbs.AddMarker(eii.MarkerKinematicTreeRigid(objectNumber=body, linkNumber=2, localPosition=local))
    else:
        # NodeRigidBodyRxyz: x, y, z, a (roll, about x), b (yaw, about y), c (pitch, about z)
        node = mbs.AddNode(eii.NodeRigidBodyRxyz(
            referenceCoordinates=[0.0] * 6, initialCoordinates=[0.0, BOUNCE_M, 0.0, 0.0, 0.0, PITCH_RAD],
            initialVelocities=[0.0, BOUNCE_RATE_M_S, 0.0, 0.0, 0.0, PITCH_RATE_RAD_S]))
        body = mbs.AddObject(eii.ObjectRigidBody(nodeNumber=node, mass=MASS_KG,
                                                 inertia=[*INERTIA_KG_M2, 0.0, 0.0, 0.0]))
        fixed = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=mbs.AddNode(eii.NodePointGround()), coordinate=0))
        for coordinate in (0, 2, 4):
            held = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))
            mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[fixed, held]))

        def marker(local: list[float]) -> exu.MarkerIndex:
            return mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=local))
    for i in range(n_connectors):
        local = [SPAN_M * (i / max(n_connectors - 1, 1) - 0.5), 0.0, 0.0]
        anchor = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground, localPosition=local))
        mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
            markerNumbers=[anchor, marker(local)],
            stiffness=[0.0, STIFFNESS_N_PER_M / n_connectors, 0.0],
            damping=[0.0, DAMPING_N_S_PER_M / n_connectors, 0.0]))
    mbs.Assemble()
    return sc, mbs


def settings() -> exu.SimulationSettings:
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ti = ss.timeIntegration
    ti.verboseMode = 0
    ti.solverType = exu.DynamicSolverType.RK44
    ti.automaticStepSize = False
    ti.adaptiveStep = False
    ti.explicit.computeEndOfStepAccelerations = False
    ti.startTime = 0.0
    ti.endTime = STEPS * STEP_S
    ti.numberOfSteps = STEPS
    return ss


def end_state(kind: str, mbs: exu.MainSystem) -> np.ndarray:
    """Bounce, roll, pitch and their rates at the end of the last solve, in either build's coordinates."""
    q = np.asarray(mbs.systemData.GetODE2Coordinates())
    v = np.asarray(mbs.systemData.GetODE2Coordinates_t())
    if kind == "rigid":
        q, v = q[[1, 3, 5]], v[[1, 3, 5]]
    return np.concatenate([q, v])


def main() -> None:
    systems = {(kind, n): build(kind, n) for n in (0, CONNECTORS) for kind in BUILDS}  # containers kept alive
    ss = settings()
    solvers = {key: exu.MainSolverExplicit() for key in systems}
    best = dict.fromkeys(systems, np.inf)
    for _ in range(REPEATS):
        for key, (_sc, mbs) in systems.items():  # each solve starts again from the initial state
            start = time.perf_counter()
            if not solvers[key].SolveSystem(mbs, ss):
                raise RuntimeError(f"Exudyn's solve of the {key[0]} build with {key[1]} connectors failed")
            best[key] = min(best[key], time.perf_counter() - start)
    per_connector = {kind: (best[kind, CONNECTORS] - best[kind, 0]) / (CONNECTORS * STEPS) * 1e6 for kind in BUILDS}
    tree, rigid = (end_state(kind, systems[kind, CONNECTORS][1]) for kind in BUILDS)
    state_difference = float(np.max(np.abs(tree - rigid)) / np.max(np.abs(rigid)))
    ratio = per_connector["tree"] / per_connector["rigid"]
    print(json.dumps({
        "engine": "Exudyn", "exudyn_version": exu.__version__, "connectors": CONNECTORS, "steps": STEPS,
        "step_s": STEP_S, "repeats": REPEATS, "tree_us_per_connector_step": per_connector["tree"],
        "rigid_us_per_connector_step": per_connector["rigid"], "ratio": ratio, "state_difference": state_difference,
        "finding": "A connector on a kinematic-tree marker (MarkerKinematicTreeRigid) costs several times the same "
                   "connector on a rigid-body marker (MarkerBodyPosition): each tree marker recomputes the whole "
                   "tree's kinematics at every evaluation. Measured on one body built both ways, with end states "
                   "that agree, so both do the same work.",
        "study_action": "The full wagon builds its car body and bogies as rigid bodies whose held coordinates carry "
                        "an inertia of 1e30 (mbs_models/exudyn/spatial.py), exact where a plain constrained rigid "
                        "body is not (exudyn_constraint_coupled_mass.py), instead of the kinematic trees it used "
                        "before; benchmarks workload 8h (python -m benchmarks.exudyn_tree_marker) measures what "
                        "their suspension ends would cost on tree markers.",
        "reproduces": bool(ratio > RATIO_THRESHOLD and state_difference < AGREEMENT),
    }))


if __name__ == "__main__":
    main()
