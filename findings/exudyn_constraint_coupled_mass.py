"""Finding: Exudyn's explicit solvers eliminate a coordinate constraint as if the mass matrix did not couple it.

A rigid body (``NodeRigidBodyRxyz``: rotation ``R_x(a) R_y(b) R_z(c)``, Exudyn's ``y`` up) carries the wagon car
body's inertias and a roll moment. Its ``x`` and ``z`` translations and its yaw ``b`` are held by
``ObjectConnectorCoordinate``s to ground, which leaves bounce, roll ``a`` and pitch ``c`` free. The explicit solvers
compute the unconstrained acceleration ``M^-1 f`` and zero its constrained components. This is exact only when ``M``
does not couple the constrained coordinates to the free ones, and a body turned in both roll and pitch couples roll to
yaw. The exact constrained acceleration solves the free block alone, ``M_ff a_f = f_f``.

Both accelerations come from Exudyn's own mass matrix and right-hand side at one state: 1 mrad pitch, 2 mrad roll,
and rates 0.02 and 0.01 rad/s. One RK44 step of 1e-7 s, whose velocity change over the step is the solver's
acceleration to O(h), shows which one Exudyn integrates.

Run: ``python findings/exudyn_constraint_coupled_mass.py``; prints one JSON line: ``engine``, ``exudyn_version``,
``roll_error`` (``|a_eliminated - a_exact| / |a_exact|`` in roll), ``step_agrees_with`` (``"eliminated"`` or
``"exact"``: which acceleration the step's velocity change matches), ``finding`` and ``study_action`` (in words)
and ``reproduces`` (the roll error above 1e-4 and the step following the eliminated one). Only Exudyn and numpy
are used.
"""

from __future__ import annotations

import json

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

#: The car body of the paper preset (docs/model.md §2.5): mass [kg], inertias about x (roll), y (yaw, upward) and
#: z (pitch) [kg m^2].
MASS_KG = 9.03e5
INERTIA_KG_M2 = (9.03e5, 9.93e7, 9.84e7)
#: The state: roll a, pitch c [rad] and their rates [rad/s].
ROLL, PITCH, ROLL_RATE, PITCH_RATE = 2.0e-3, 1.0e-3, 0.01, 0.02
#: A roll moment [N m], the order of one bogie's secondary suspension on a 2 mrad roll (k1 b_s^2 phi with the
#: paper's k1 = 5.87e6 N/m split over the sides at b_s = 0.85 m: 8.5e3 N m), so that the roll acceleration is a real
#: load's.
ROLL_MOMENT_N_M = 1.0e4
#: Coordinates of NodeRigidBodyRxyz: x, y, z, a (about x), b (about y), c (about z); the held ones and the free.
HELD = (0, 2, 4)
FREE = (1, 3, 5)
ROLL_INDEX = 3
STEP_S = 1.0e-7


def build() -> exu.MainSystem:
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground_node = mbs.AddNode(eii.NodePointGround())
    node = mbs.AddNode(eii.NodeRigidBodyRxyz(referenceCoordinates=[0.0] * 6,
                                             initialCoordinates=[0.0, 0.0, 0.0, ROLL, 0.0, PITCH],
                                             initialVelocities=[0.0, 0.0, 0.0, ROLL_RATE, 0.0, PITCH_RATE]))
    body = mbs.AddObject(eii.ObjectRigidBody(nodeNumber=node, mass=MASS_KG,
                                             inertia=[*INERTIA_KG_M2, 0.0, 0.0, 0.0]))
    mbs.AddLoad(eii.LoadTorqueVector(markerNumber=mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=body)),
                                     loadVector=[ROLL_MOMENT_N_M, 0.0, 0.0]))
    fixed = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
    for coordinate in HELD:
        held = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))
        mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[fixed, held]))
    mbs.Assemble()
    return mbs


def settings(end_s: float) -> exu.SimulationSettings:
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.solverType = exu.DynamicSolverType.RK44
    ss.timeIntegration.automaticStepSize = False
    ss.timeIntegration.adaptiveStep = False
    ss.timeIntegration.startTime = 0.0
    ss.timeIntegration.endTime = end_s
    ss.timeIntegration.numberOfSteps = 1
    return ss


def main() -> None:
    mbs = build()
    solver = exu.MainSolverExplicit()
    solver.InitializeSolver(mbs, settings(STEP_S))
    n = int(mbs.systemData.ODE2Size())
    solver.ComputeMassMatrix(mbs)
    mass = np.asarray(solver.GetSystemMassMatrix())[:n, :n].copy()
    solver.ComputeODE2RHS(mbs)
    force = np.asarray(solver.GetSystemResidual())[:n].copy()
    eliminated = np.linalg.solve(mass, force)
    eliminated[list(HELD)] = 0.0
    exact = np.zeros(n)
    ff = np.ix_(FREE, FREE)
    exact[list(FREE)] = np.linalg.solve(mass[ff], force[list(FREE)])
    roll_error = abs(eliminated[ROLL_INDEX] - exact[ROLL_INDEX]) / abs(exact[ROLL_INDEX])
    stepped = build()
    exu.SolveDynamic(stepped, settings(STEP_S), solverType=exu.DynamicSolverType.RK44)
    v0 = np.array([0.0, 0.0, 0.0, ROLL_RATE, 0.0, PITCH_RATE])
    rate = (np.asarray(stepped.systemData.GetODE2Coordinates_t()) - v0) / STEP_S
    closer = ("eliminated" if abs(rate[ROLL_INDEX] - eliminated[ROLL_INDEX]) < abs(rate[ROLL_INDEX] - exact[ROLL_INDEX])
              else "exact")
    print(json.dumps({
        "engine": "Exudyn", "exudyn_version": exu.__version__, "roll_acceleration_exact": float(exact[ROLL_INDEX]),
        "roll_acceleration_eliminated": float(eliminated[ROLL_INDEX]),
        "roll_acceleration_stepped": float(rate[ROLL_INDEX]), "roll_error": float(roll_error),
        "step_agrees_with": closer,
        "finding": "The explicit solvers eliminate a coordinate constraint by zeroing the constrained components of "
                   "the unconstrained acceleration M^-1 f, which is exact only when M does not couple them to the "
                   "free ones: a rigid body in roll and pitch with its yaw held gets a wrong roll acceleration, "
                   "and the RK44 step follows it.",
        "study_action": "The full wagon's bodies in pitch and roll carry an inertia of 1e30 on their held "
                        "coordinates (an ObjectGenericODE2 on the node, mbs_models/exudyn/spatial.py): the "
                        "eliminated components are then ~f / 1e30 and the free ones the constrained body's.",
        "reproduces": bool(roll_error > 1.0e-4 and closer == "eliminated"),
    }))


if __name__ == "__main__":
    main()
