"""Finding: Exudyn's explicit RK44 holds a constrained coordinate only at the end of each step, not at its stages.

A planar rigid body (``NodeRigidBody2D``) has its ``x`` coordinate held at 0 by an ``ObjectConnectorCoordinate``
to ground and a Cartesian spring between one of its points ``(e, d)`` and the ground point where that point sits
when the body is centred. Turned by ``phi``, the spring pulls the body along ``x``, which the constraint must
carry. The exact system has two coordinates, ``y`` and ``phi``. One RK4 step of it, written out here in numpy,
is compared with Exudyn's RK44 step of the constrained body, the same tableau. Exudyn sets ``x`` and its rate to 0
only when the step ends, so the stages see ``x`` drift by about ``h^2 a_x / 4`` and the step's ``y`` and ``phi``
differ from the exact ones by far more than round-off. Giving ``x`` a huge mass (``--held-mass``) makes ``a_x``
vanish at the stages, and the difference falls to round-off. That is the workaround the study uses
(``mbs_models/exudyn/lateral.py``).

Run: ``python findings/exudyn_constraint_at_stages.py [--held-mass KG]``; prints one JSON line: ``engine``,
``exudyn_version``, ``difference`` (max over ``y, phi, y_dot, phi_dot`` of ``|Exudyn - exact|``, SI),
``round_off`` (the comparison's floor), ``x_after`` (Exudyn's ``x`` at the step's end), ``finding`` and
``study_action`` (in words) and ``reproduces`` (``difference > 100 round_off``). Only Exudyn and numpy are used.
"""

from __future__ import annotations

import argparse
import json
import math

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

#: The body and its spring (SI): a wheelset's mass and yaw inertia, an axlebox spring at (e, d) from its centre.
MASS_KG = 1022.0
INERTIA_KG_M2 = 678.0
POINT_M = (1.074, 0.62)
STIFFNESS_N_PER_M = (3.646e6, 9.115e5)
#: The state the step starts from: a large yaw, so that the spring's pull along x is large.
Y0_M, PHI0_RAD, YDOT0_M_S, PHIDOT0_RAD_S = 0.01, 0.05, 0.1, 0.5
STEP_S = 1.0e-4


def exact_step(y0: np.ndarray, h: float) -> np.ndarray:
    """One classical RK4 step of the two-coordinate system ``(y, phi)`` with ``x = 0`` held exactly."""
    e, d = POINT_M
    kx, ky = STIFFNESS_N_PER_M

    def rate(s: np.ndarray) -> np.ndarray:
        y, phi, yd, phid = s
        rx, ry = e * math.cos(phi) - d * math.sin(phi), e * math.sin(phi) + d * math.cos(phi)
        fx, fy = -kx * (rx - e), -ky * (y + ry - d)  # the spring's force on the body, zero free length
        return np.array([yd, phid, fy / MASS_KG, (rx * fy - ry * fx) / INERTIA_KG_M2])

    k1 = rate(y0)
    k2 = rate(y0 + 0.5 * h * k1)
    k3 = rate(y0 + 0.5 * h * k2)
    k4 = rate(y0 + h * k3)
    return y0 + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def exudyn_step(h: float, held_mass_kg: float) -> tuple[np.ndarray, float]:
    """Exudyn's RK44 step of the body with ``x`` held by a coordinate constraint: ``(y, phi, y_dot, phi_dot)`` and
    ``x`` at the step's end. ``held_mass_kg > 0`` adds that mass on ``x`` alone (a diagonal mass matrix still)."""
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    ground_node = mbs.AddNode(eii.NodePointGround())
    node = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, 0.0],
                                           initialCoordinates=[0.0, Y0_M, PHI0_RAD],
                                           initialVelocities=[0.0, YDOT0_M_S, PHIDOT0_RAD_S]))
    body = mbs.AddObject(eii.ObjectRigidBody2D(nodeNumber=node, mass=MASS_KG,
                                               inertia=INERTIA_KG_M2))
    held = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
    fixed = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
    mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[fixed, held]))
    if held_mass_kg > 0.0:
        mbs.AddObject(eii.ObjectGenericODE2(nodeNumbers=[node], massMatrix=exu.MatrixContainer(
            np.diag([held_mass_kg, 0.0, 0.0])), stiffnessMatrix=exu.MatrixContainer(np.zeros((3, 3)))))
    at_ground = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground, localPosition=[*POINT_M, 0.0]))
    at_body = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=[*POINT_M, 0.0]))
    mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(markerNumbers=[at_ground, at_body],
                                                           stiffness=[*STIFFNESS_N_PER_M, 0.0],
                                                           damping=[0.0, 0.0, 0.0]))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.solverType = exu.DynamicSolverType.RK44
    ss.timeIntegration.explicit.computeMassMatrixInversePerBody = False
    ss.timeIntegration.automaticStepSize = False
    ss.timeIntegration.adaptiveStep = False
    ss.timeIntegration.startTime = 0.0
    ss.timeIntegration.endTime = h
    ss.timeIntegration.numberOfSteps = 1
    exu.SolveDynamic(mbs, ss, solverType=exu.DynamicSolverType.RK44)
    q = np.asarray(mbs.systemData.GetODE2Coordinates())
    v = np.asarray(mbs.systemData.GetODE2Coordinates_t())
    return np.array([q[1], q[2], v[1], v[2]]), float(q[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--held-mass", type=float, default=0.0, help="mass on x alone [kg] (the workaround: 1e30)")
    args = parser.parse_args()
    start = np.array([Y0_M, PHI0_RAD, YDOT0_M_S, PHIDOT0_RAD_S])
    exact = exact_step(start, STEP_S)
    got, x_after = exudyn_step(STEP_S, args.held_mass)
    difference = float(np.max(np.abs(got - exact)))
    # the comparison's floor: a few ulps of the largest state component, times the stages' sums
    round_off = 16.0 * np.finfo(float).eps * float(np.max(np.abs(exact)))
    print(json.dumps({
        "engine": "Exudyn", "exudyn_version": exu.__version__, "held_mass_kg": args.held_mass, "step_s": STEP_S,
        "difference": difference, "round_off": round_off, "x_after": x_after,
        "finding": "The explicit RK44 holds a coordinate constraint (ObjectConnectorCoordinate) only at the end of "
                   "each step, not at its stages: one step of a planar body with x held, turned against a spring "
                   "that pulls it along x, differs from the exact constrained step by far more than round-off.",
        "study_action": "The lateral kinds give x a huge mass on that coordinate alone (mbs_models/exudyn/lateral.py), "
                        "which makes its acceleration vanish at the stages: the step then matches the exact one to "
                        "round-off (the --held-mass 1e30 run of this script).",
        "reproduces": bool(difference > 100.0 * round_off),
    }))


if __name__ == "__main__":
    main()
