"""``ExudynLateralModel``: the lateral kinds (docs/model.md §7, ``model = "wheelset" | "bogie"``) on Exudyn.

The system, per copy of the vehicle (several independent copies share one system for :meth:`ExudynLateralModel.flow`):

* **Bodies**: a ``NodeRigidBody2D`` + ``ObjectRigidBody2D`` per layout body in Exudyn's x-y plane, ``x`` forward,
  ``y`` to the left, the rotation about ``z`` (upward) the yaw: positive when the leading end turns left, as in
  docs/model.md §7.1. Our ``y`` and ``yaw`` are Exudyn's ``y`` and ``phi`` with sign +1. The centre is at
  ``x_c = -s_m`` (the layout's ``s`` grows rearward). The mass matrix is ``diag(m, m, I)``.
* **The longitudinal coordinate held** (docs/model.md §7.1: every body keeps its place in the moving frame): an
  ``ObjectConnectorCoordinate`` from ``x`` to ground, which Exudyn's explicit solvers apply by setting ``x`` and
  ``x_t`` to 0 at the **end** of every step (``CSolverExplicit``, ``EliminateCoordinateConstraints``), not at its
  stages. In exact kinematics the spring-dampers do push along ``x`` (a frame yawed by ``psi`` loads both
  axleboxes of a wheelset longitudinally by ``~ k_px a psi^2``), so inside a step ``x`` would move by
  ``~ h^2 a_x / 4`` and feed the stage forces: measured on the bogie, 8e-15 in one step from a large state and
  7e-13 (7e-11 of the motion) over 1 s against the reference's RK4 (``tests/test_lateral_exudyn.py``). A
  longitudinal inertia :data:`HELD_LONGITUDINAL_INERTIA_KG` on ``x`` alone (the mass matrix stays diagonal, so
  ``y`` and yaw do not see it) makes ``a_x`` vanish at the stages too: the RK44 step is then the reference's RK4
  step to round-off.
* **Suspensions** (docs/model.md §7.4): the layout's longitudinal and lateral element between the same two points
  are one ``ObjectConnectorCartesianSpringDamper`` between ``MarkerBodyPosition`` markers (a ground point on the
  ``ObjectGround``, fixed in the moving frame) with stiffness and damping ``(k_lon, k_lat, 0)``, ``(c_lon, c_lat,
  0)`` and zero free length (offset 0). Its force is ``k (P_upper - P_lower) + c (V_upper - V_lower)`` in global
  (track) axes applied at the marker points: the exact kinematics by construction.
* **Contact** (docs/model.md §7.3): one ``ObjectGenericODE2`` on every node of the system, with no mass but the held
  inertia above, whose ``forceUserFunction`` returns each wheelset's creep resultants ``Y, M``
  (:func:`wagon.creep.wheelset_creep`) plus its flange force (:func:`wagon.creep.flange_force`) on the wheelset's
  ``y`` and yaw. Exudyn passes that function the nodes' coordinates and velocities ``q, q_t`` of the state it is
  evaluating (``CObjectGenericODE2::ComputeODE2LHS`` reads the current configuration, which the explicit solver
  sets to each stage's ``g_i`` before it computes the stage's accelerations), and its time ``t0 + c_i h``: the law
  is evaluated at **every RK stage from the stage state**, and ``V(t) = V0 - rate (t - t_start)`` at the stage's
  time. Evidence (``tests/test_lateral_exudyn.py``): one step from a state on the flange equals the reference's
  RK4 step to 3e-17 (a law held over the step differs by 1e-5 there), 1 s without flange contact to 2e-16 of a
  1e-2 motion, and a decelerating run to 8e-15 of it.

The contact law's implementations (``contact_function``), measured on this 2-core machine (RK44, 1e-4 s, 70 m/s,
the best of 5 interleaved runs; µs per step, one copy / 25 copies in a flow):

* ``"compiled"`` (default): the one definition, :mod:`wagon.creep`, compiled as it stands with ``numba.njit``
  and called once per stage for every wheelset of every copy: wheelset 14.5 / 103, bogie 24.7 / 372;
* ``"python"``: the same callback calling :mod:`wagon.creep` uncompiled (the checked fallback; it gives the same
  trajectories bit for bit): wheelset 18.2 / 332, bogie 38.3 / 848;
* not offered: a symbolic user function (the law recorded with ``exudyn.symbolic``, one ``ObjectGenericODE2``
  per body): wheelset 10.2 / 251, bogie 25.6 / 626. ``CreateSymbolicUserFunction`` records a GenericODE2's
  ``q`` as a vector of length 0 (indexing it fails), and a named symbolic vector of more than 7 entries corrupts
  the heap (Exudyn 1.13.6, measured), so it needs one object per body (3 coordinates), and the many objects of a
  flow cost more than the one compiled callback. The flows (perturbed copies: monodromy, Lyapunov exponents)
  are where the time goes, hence the default.

For scale: the reference's compiled RK4 takes 20 (wheelset) and 33-73 (bogie) µs per step for 25 rows; Exudyn's
bodies and spring-dampers alone take about 2.7 / 56 and 10 / 250 µs per step.

The flange's kink at ``|y| = delta``: Exudyn cannot locate it, so a step straddling it loses order (the reference
lands a step on it, docs/analyses.md §11.4): through flange contact the engine error is ``O(h^2)``, its constant
erratic in ``h`` (it changes sign with where the kink falls in the step). Measured in
``tests/test_lateral_exudyn.py``: the bogie hunting at 70 m/s from y1 = 5 mm, 1 s at 1e-4 s, differs from the
reference by 5.2e-7 of a 0.215 rad/s end state (displacements 5e-9 m of 18 mm), and Exudyn alone converges with
the fitted order 2.15 through flange contact (the reference: 4).

Every call builds its own Exudyn system (about a millisecond), so no Exudyn state survives between calls.
"""

from __future__ import annotations

import math

import exudyn as exu
import exudyn.itemInterface as eii
import numba
import numpy as np

from mbs_models.exudyn.copies import ExudynCopies
from mbs_models.exudyn.solver import (
    DEFAULT_SOLVER,
    GRID_TOLERANCE,
    HELD_COORDINATE_INERTIA,
    StepGrid,
    silent_settings,
    solve_chunk,
)
from wagon.creep import flange_force, wheelset_creep
from wagon.layout import LATERAL_KINDS, Layout, Point, layout
from wagon.model import (
    LATERAL_JACOBIAN_STEP,
    MIN_SPEED_KMH,
    NO_WEIGHT_SCALE_N,
    FlowResult,
    LinearModes,
    SolverSettings,
    StaticEquilibrium,
    Status,
    Trajectory,
    WagonShape,
    check_finite_state,
    check_lateral_speed,
    flow_inputs,
    kmh_to_m_s,
    ramp_inputs,
    richardson_jacobian,
    screened_flow,
    simulation_times,
    speedless_modes_error,
    state_rows,
)
from wagon.parameters import WagonParameters
from wagon.track import wagon_track

#: The one integrator: Exudyn's RK44 with the fixed step ``solver.max_step_s`` on the grid ``t0 + k h``, the same
#: tableau and grid as the reference's RK4 (no forcing period to divide).
METHODS = ("rk44",)

#: How the contact law is evaluated (module docstring).
CONTACT_FUNCTIONS = ("compiled", "python")

#: Longitudinal inertia [kg] added to every body's ``x`` (module docstring): with it ``a_x = f_x / M`` is below
#: 1e-26 m/s^2 for any longitudinal spring force of the presets (< 1e4 N), so a stage moves ``x`` by < 1e-33 m,
#: nothing against the 1e-16 m round-off of a lever of 1 m; the body's own mass is lost in the sum, which the held
#: coordinate never reads.
HELD_LONGITUDINAL_INERTIA_KG = HELD_COORDINATE_INERTIA

#: Exudyn's coordinate index in a ``NodeRigidBody2D`` of each layout coordinate the lateral kinds have.
_NODE_COORDINATE = {"y": 1, "yaw": 2}

_creep = numba.njit(cache=True)(wheelset_creep)
_flange = numba.njit(cache=True)(flange_force)


def lateral_settings() -> exu.SimulationSettings:
    """Exudyn's RK44 at fixed steps, silent, for a system with the contact's ``ObjectGenericODE2``.

    ``computeMassMatrixInversePerBody`` stays off: ``CObjectGenericODE2::ComputeMassMatrix`` refuses a per-body
    inverse. The mass matrix is constant, so Exudyn factorises it once (sparse: a diagonal one, O(n) per solve).
    """
    ss = silent_settings()
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ti = ss.timeIntegration
    ti.solverType = exu.DynamicSolverType.RK44
    ti.explicit.computeMassMatrixInversePerBody = False
    ti.explicit.computeEndOfStepAccelerations = False  # would double the cost of each step
    # fixed steps: Exudyn then computes t = t_start + i h (no accumulated round-off)
    ti.automaticStepSize = False
    ti.adaptiveStep = False
    return ss


@numba.njit(cache=True)
def _compiled_forces(q, q_t, slots, law, speed, out):
    """Each wheelset's ``Y + F_fl`` and ``M`` into ``out`` at its ``y`` and yaw slots (``slots[w]``: the ``y``
    entry of ``q``); ``law`` (n_wheelsets, 8): ``r0, l, lambda, f11, f22, mu N0, k0, delta``. Returns ``out``."""
    for w in range(slots.size):
        i = slots[w]
        res = _creep(q[i], q[i + 1], q_t[i], q_t[i + 1], speed, law[w, 0], law[w, 1], law[w, 2], law[w, 3],
                     law[w, 4], law[w, 5])
        out[i] = res[0] + _flange(q[i], law[w, 6], law[w, 7])[0]
        out[i + 1] = res[1]
    return out


def _python_forces(q, q_t, slots, law, speed, out):
    """:func:`_compiled_forces` with :mod:`wagon.creep` uncompiled."""
    for w, i in enumerate(slots):
        res = wheelset_creep(q[i], q[i + 1], q_t[i], q_t[i + 1], speed, *law[w][:6])
        out[i] = res[0] + flange_force(q[i], law[w][6], law[w][7])[0]
        out[i + 1] = res[1]
    return out


@numba.njit(cache=True)
def _compiled_record(y, yd, law, speed, wheels, flanges):
    """Each wheelset's wheels' ``(F_x, F_y)`` into ``wheels`` (n_wheelsets, 2, 2: left, right) and its flange force
    into ``flanges`` (n_wheelsets,), from ``y, yd`` (n_wheelsets, 2): its ``(y, psi)`` and rates."""
    for w in range(y.shape[0]):
        res = _creep(y[w, 0], y[w, 1], yd[w, 0], yd[w, 1], speed, law[w, 0], law[w, 1], law[w, 2], law[w, 3],
                     law[w, 4], law[w, 5])
        wheels[w, 0, 0], wheels[w, 1, 0], wheels[w, 0, 1], wheels[w, 1, 1] = res[10], res[11], res[12], res[13]
        flanges[w] = _flange(y[w, 0], law[w, 6], law[w, 7])[0]


def _python_record(y, yd, law, speed, wheels, flanges):
    """:func:`_compiled_record` with :mod:`wagon.creep` uncompiled."""
    for w in range(y.shape[0]):
        res = wheelset_creep(y[w, 0], y[w, 1], yd[w, 0], yd[w, 1], speed, *law[w][:6])
        wheels[w, 0, 0], wheels[w, 1, 0], wheels[w, 0, 1], wheels[w, 1, 1] = res[10], res[11], res[12], res[13]
        flanges[w] = flange_force(y[w, 0], law[w][6], law[w][7])[0]


def check_lateral_layout(lay: Layout) -> None:
    """``ValueError`` naming what of ``lay`` this builder does not build (bodies in ``y`` and yaw, horizontal
    spring-dampers, constant-load creep contacts with a flange on every wheelset)."""
    lay.check_supported("the Exudyn lateral model", coordinates=tuple(_NODE_COORDINATE),
                        directions=("longitudinal", "lateral"), normal_laws=("constant-load",),
                        tangential_laws=("creep",), flanges=True)
    flanged = {f.wheelset for f in lay.flanges}
    for c in lay.contacts:
        if c.wheelset not in flanged:
            raise ValueError(f"model: the Exudyn lateral model applies the creep law per flanged wheelset; the "
                             f"{lay.kind} layout's {c.name} is on {c.wheelset}, which has no flange")
    for b in lay.bodies:
        if b.name in flanged and b.coordinates != ("y", "yaw"):
            raise ValueError(f"model: the Exudyn lateral model's wheelsets are in ('y', 'yaw'); the {lay.kind} "
                             f"layout's {b.name} has {b.coordinates}")


class LateralSystem(ExudynCopies):
    """An assembled Exudyn system of ``n_copies`` independent lateral vehicles (module docstring).

    Parameters
    ----------
    lay : Layout
        A lateral kind's layout (:func:`check_lateral_layout`).
    params : WagonParameters
        With its ``[lateral]`` section (the creep law's coefficients).
    n_copies : int
    speed_m_s, deceleration_m_s2, t_start_s : float
        The speed law ``V(t) = speed - deceleration (t - t_start)`` [m/s] the contact reads at each stage's time.
    contact_function : {"compiled", "python"}
    longitudinal_inertia_kg : float
        :data:`HELD_LONGITUDINAL_INERTIA_KG`; 0 leaves ``x`` to Exudyn's constraint elimination alone (to measure
        what the inertia removes).
    """

    def __init__(self, lay: Layout, params: WagonParameters, *, n_copies: int, speed_m_s: float,
                 deceleration_m_s2: float = 0.0, t_start_s: float = 0.0, contact_function: str = "compiled",
                 longitudinal_inertia_kg: float = HELD_LONGITUDINAL_INERTIA_KG) -> None:
        check_lateral_layout(lay)
        if contact_function not in CONTACT_FUNCTIONS:
            raise ValueError(f"contact_function: expected one of {', '.join(CONTACT_FUNCTIONS)}, got "
                             f"{contact_function!r}")
        lat = params.lateral
        if lat is None:
            raise ValueError(f"lateral: the {lay.kind} model needs a [lateral] section")
        self.layout = lay
        self.n_dof = lay.n_dof
        self.coordinate_signs = np.ones(self.n_dof)
        self._segments = None  # no track profile: ExudynCopies.prime_track is a no-op
        self.SC = exu.SystemContainer()
        self.mbs = mbs = self.SC.AddSystem()
        self._keep_alive: list[object] = []
        ground = mbs.AddObject(eii.ObjectGround())
        ground_node = mbs.AddNode(eii.NodePointGround())
        ground_coordinate = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
        wheelsets = [f.wheelset for f in lay.flanges]
        body_index = {b.name: i for i, b in enumerate(lay.bodies)}
        # the layout's longitudinal and lateral element between the same two points: one Cartesian spring-damper
        # (the same law, module docstring), in the layout's order of first appearance
        elements: dict[tuple[Point, Point], list[float]] = {}
        for sus in lay.suspensions:
            row = elements.setdefault((sus.upper, sus.lower), [0.0, 0.0, 0.0, 0.0])
            axis = 0 if sus.direction == "longitudinal" else 1
            row[axis] += sus.stiffness_n_per_m
            row[2 + axis] += sus.damping_n_s_per_m

        all_nodes: list[exu.NodeIndex] = []
        handles = []
        for _ in range(n_copies):
            nodes: dict[str, exu.NodeIndex] = {}
            bodies: dict[str, exu.ObjectIndex] = {}
            for b in lay.bodies:
                node = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[-b.s_m, 0.0, 0.0]))
                bodies[b.name] = mbs.AddObject(eii.ObjectRigidBody2D(mass=b.mass_kg, inertia=b.yaw_inertia_kg_m2,
                                                                    nodeNumber=node))
                mx = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
                mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[ground_coordinate, mx]))
                nodes[b.name] = node

            def marker(point: Point, bodies: dict[str, exu.ObjectIndex] = bodies) -> exu.MarkerIndex:
                # body coordinates forward e = -s_m, left d = y_m; a ground point's s_m is its place in the frame
                body = ground if point.body is None else bodies[point.body]
                return mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=[-point.s_m, point.y_m,
                                                                                             0.0]))

            for (upper, lower), (k_lon, k_lat, c_lon, c_lat) in elements.items():
                # markers [lower, upper]: Exudyn's displacement P_upper - P_lower, the layout's compression sense
                mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
                    markerNumbers=[marker(lower), marker(upper)], stiffness=[k_lon, k_lat, 0.0],
                    damping=[c_lon, c_lat, 0.0], offset=[0.0, 0.0, 0.0]))
            all_nodes += [nodes[b.name] for b in lay.bodies]
            handles.append(nodes)

        # the contact: one GenericODE2 on every node (its coordinates consecutive, 3 per node, in node order)
        n_bodies = len(lay.bodies)
        n_generic = 3 * len(all_nodes)
        self._slots = np.array([3 * (c * n_bodies + body_index[w]) + 1 for c in range(n_copies) for w in wheelsets],
                               dtype=np.int64)
        creep = [lat.rolling_radius_m, lat.contact_half_gauge_m, lat.conicity, lat.longitudinal_creep_coefficient_n,
                 lat.lateral_creep_coefficient_n, lat.friction_coefficient * lat.wheel_load_n]
        self._law = np.array([creep + [f.stiffness_n_per_m, f.clearance_m] for f in lay.flanges], dtype=float)
        system_law = np.tile(self._law, (n_copies, 1))
        self._contact_function = contact_function
        speed0, rate, t_start = float(speed_m_s), float(deceleration_m_s2), float(t_start_s)
        self._speed_law = (speed0, rate, t_start)
        out = np.zeros(n_generic)  # x entries stay 0: the law writes only the wheelsets' y and yaw
        slots = self._slots
        if contact_function == "compiled":
            def contact_forces_uf(mbs, t, itemNumber, q, q_t):  # noqa: ARG001 (Exudyn's signature)
                speed = speed0 - rate * (t - t_start)
                return _compiled_forces(np.asarray(q), np.asarray(q_t), slots, system_law, speed, out)
        else:
            py_law = system_law.tolist()
            py_slots = slots.tolist()

            def contact_forces_uf(mbs, t, itemNumber, q, q_t):  # noqa: ARG001 (Exudyn's signature)
                return _python_forces(q, q_t, py_slots, py_law, speed0 - rate * (t - t_start), out)

        inertia = float(longitudinal_inertia_kg)
        mass = exu.MatrixContainer()
        # triplets (row, column, value) on every node's x; none when 0 (then the object has no mass at all)
        mass.SetWithSparseMatrix([[3 * k, 3 * k, inertia] for k in range(len(all_nodes))] if inertia else [],
                                 n_generic, n_generic, False)
        self._contact = mbs.AddObject(eii.ObjectGenericODE2(nodeNumbers=all_nodes, massMatrix=mass,
                                                            forceUserFunction=contact_forces_uf))
        self._keep_alive.append(contact_forces_uf)
        mbs.Assemble()
        index = []
        for nodes in handles:
            coords: list[int] = []
            for b in lay.bodies:
                ltg = list(mbs.systemData.GetNodeLTGODE2(nodes[b.name]))
                coords += [ltg[_NODE_COORDINATE[c]] for c in b.coordinates]
            index.append(coords)
        self._handles = tuple(handles)
        self._index = np.array(index, dtype=int)  # (k, n_dof)
        self.n_ode2 = int(mbs.systemData.ODE2Size())
        # each wheelset's (y, yaw) columns in our state, and each contact's (wheelset, side: 0 left, 1 right)
        self._wheelset_columns = np.array([[lay.dof_index(w, "y"), lay.dof_index(w, "yaw")] for w in wheelsets])
        self._wheels = [(wheelsets.index(c.wheelset), 0 if c.point.y_m > 0.0 else 1) for c in lay.contacts]

    def advance(self, t0: float, duration: float, step_s: float) -> tuple[bool, str]:
        """Integrate every copy from its initial state at ``t0`` over ``duration`` [s] with RK44 on the grid
        ``t0 + k step_s`` and a last partial step (the reference's flow); the end state becomes the initial and
        current one. Returns ``(ok, message)``."""
        n_steps = int(math.floor(duration / step_s + GRID_TOLERANCE))
        t_grid = t0 + n_steps * step_s
        chunks = [(t0, t_grid, n_steps)] if n_steps else []
        if duration - n_steps * step_s > GRID_TOLERANCE * step_s:
            chunks.append((t_grid, t0 + duration, 1))
        runner = _Runner()
        for t_a, t_b, steps in chunks:
            ok, message = runner.run(self.mbs, t_a, t_b, steps)
            if not ok:
                return False, message
            self.carry_over()  # the end of the grid's steps is the start of the partial one
        return True, ""

    def speed_at(self, t: float) -> float:
        """``V(t)`` [m/s] of this system's speed law."""
        speed0, rate, t_start = self._speed_law
        return speed0 - rate * (t - t_start)

    def contact_record(self, ys: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The contact law at states ``ys`` (k, 2 n_dof) and time ``t`` [s]: each wheel's ``(F_x, F_y)`` [N], shape
        (k, n_wheels, 2), in the layout's contact order, and each wheelset's flange force [N], (k, n_wheelsets)."""
        ys = np.atleast_2d(np.asarray(ys, dtype=float))
        n_ws = self._law.shape[0]
        record = _compiled_record if self._contact_function == "compiled" else _python_record
        law = self._law if self._contact_function == "compiled" else self._law.tolist()
        wheels = np.empty((ys.shape[0], self.layout.n_wheels, 2))
        flanges = np.empty((ys.shape[0], n_ws))
        per_wheelset = np.empty((n_ws, 2, 2))
        cols = self._wheelset_columns
        for r, y in enumerate(ys):
            record(np.ascontiguousarray(y[cols]), np.ascontiguousarray(y[self.n_dof + cols]), law, self.speed_at(t),
                   per_wheelset, flanges[r])
            for i, (w, side) in enumerate(self._wheels):
                wheels[r, i] = per_wheelset[w, side]
        return wheels, flanges


class ODE2Evaluator:
    """Exudyn's own ODE2 right-hand side ``f(t, q, q')`` and accelerations ``M^-1 f`` of a system's current state.

    As :class:`mbs_models.exudyn.solver.ODE2Accelerations`, with :func:`lateral_settings` (the contact's GenericODE2
    refuses the per-body mass inverse that the vertical systems use): a second explicit solver object,
    initialised once on the system, that never steps. The mass matrix is constant (every item's is), so it is
    read once. The held ``x`` coordinates come out with ``f_x / M`` (:data:`HELD_LONGITUDINAL_INERTIA_KG`);
    :meth:`accelerations` returns every coordinate, callers select theirs.

    Parameters
    ----------
    mbs : exudyn.MainSystem
        Assembled, with its initial and current configuration equal (initialising reads the initial one and
        resets the system time to 0: set the time after).
    """

    def __init__(self, mbs: exu.MainSystem) -> None:
        self._engine = exu.MainSolverExplicit()
        self._engine.InitializeSolver(mbs, lateral_settings())
        self._n_ode2 = int(mbs.systemData.ODE2Size())
        self._engine.ComputeMassMatrix(mbs)
        self.mass = np.asarray(self._engine.GetSystemMassMatrix()).copy()

    def forces(self, mbs: exu.MainSystem) -> np.ndarray:
        """The ODE2 right-hand side (n_ode2,) at the current state and time [N, N m]."""
        self._engine.ComputeODE2RHS(mbs)
        return np.asarray(self._engine.GetSystemResidual())[: self._n_ode2].copy()

    def accelerations(self, mbs: exu.MainSystem) -> np.ndarray:
        """``M^-1 f`` (n_ode2,) at the current state and time [m/s^2, rad/s^2]."""
        return np.linalg.solve(self.mass, self.forces(mbs))


class _Runner:
    """One Exudyn RK44 solve per chunk ``[t_a, t_b]`` in ``n`` fixed steps (as
    :class:`mbs_models.exudyn.solver.ChunkSolver`, with :func:`lateral_settings`); one solver object serves every
    chunk (``SolveSystem`` re-initialises it)."""

    def __init__(self) -> None:
        self.settings = lateral_settings()
        self._engine = exu.MainSolverExplicit()

    def run(self, mbs: exu.MainSystem, t_a: float, t_b: float, n_steps: int) -> tuple[bool, str]:
        return solve_chunk(self._engine, self.settings, mbs, t_a, t_b, n_steps)


class ExudynLateralModel(WagonShape):
    """A wheelset or a bogie of docs/model.md §7 as an Exudyn multibody system (exact kinematics).

    Implements :class:`wagon.model.Model` and :class:`wagon.model.AutonomousModel`. Pure: every call builds its own
    system from the construction arguments and its own arguments.

    Parameters
    ----------
    params : WagonParameters
        With a ``[lateral]`` section.
    model : {"wheelset", "bogie"}
    solver : SolverSettings
        ``method = "rk44"``; ``max_step_s`` is the fixed step (no forcing period to divide).
    contact_function : {"compiled", "python"}
        How the contact law is evaluated (module docstring).
    """

    engine = "exudyn"
    kinematics = "exact"

    def __init__(self, params: WagonParameters, model: str = "bogie", solver: SolverSettings = DEFAULT_SOLVER,
                 contact_function: str = "compiled") -> None:
        if model not in LATERAL_KINDS:
            raise ValueError(f"model: the Exudyn lateral model builds {' and '.join(LATERAL_KINDS)}, got {model!r}")
        if solver.method not in METHODS:
            raise ValueError(f"solver.method: the Exudyn engine's lateral kinds support {' or '.join(METHODS)}, got "
                             f"{solver.method!r}")
        if contact_function not in CONTACT_FUNCTIONS:
            raise ValueError(f"contact_function: the Exudyn lateral model offers {', '.join(CONTACT_FUNCTIONS)}, got "
                             f"{contact_function!r}")
        self.params = params
        self.model = model
        self.solver = solver
        self.contact_function = contact_function
        self.layout: Layout = layout(params, model)
        check_lateral_layout(self.layout)
        self.track = wagon_track(params, self.layout)  # straight, perfect track (docs/model.md §7)

    def __repr__(self) -> str:
        return (f"ExudynLateralModel(model={self.model!r}, params={self.params.name!r}, solver={self.solver!r}, "
                f"contact_function={self.contact_function!r})")

    # -- systems ----------------------------------------------------------------------------
    def _system(self, n_copies: int, speed: float, deceleration: float = 0.0, t_start: float = 0.0) -> LateralSystem:
        return LateralSystem(self.layout, self.params, n_copies=n_copies, speed_m_s=speed,
                             deceleration_m_s2=deceleration, t_start_s=t_start, contact_function=self.contact_function)

    def _state(self, y: np.ndarray, name: str = "y0") -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if y.shape != (2 * self.n_dof,):
            raise ValueError(f"{name}: expected shape ({2 * self.n_dof},), got {y.shape}")
        return y

    @property
    def step_s(self) -> float:
        """The RK44 step [s]: ``solver.max_step_s``."""
        return float(self.solver.max_step_s)

    # -- pointwise evaluations -------------------------------------------------------------
    def _rates(self, ys: np.ndarray, speed: float) -> np.ndarray:
        """``dy/dt`` of every row of ``ys`` (k, 2 n_dof): Exudyn's own accelerations, all rows in one system."""
        ps = self._system(ys.shape[0], speed)
        ps.set_state(ys)
        evaluator = ODE2Evaluator(ps.mbs)
        ps.set_time(0.0)
        accelerations = ps.accelerations_ours(evaluator.accelerations(ps.mbs))
        return np.concatenate([ys[:, self.n_dof:], accelerations], axis=1)

    def vector_field(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``dy/dt``, shape (2 n_dof,), at constant speed: Exudyn's ``M^-1 f`` at the state (rule A2)."""
        y = self._state(y, "y")
        return self._rates(y[None, :], check_lateral_speed(speed_m_s))[0]

    def vector_fields(self, ys: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``dy/dt`` of every row of ``ys``, shape (k, 2 n_dof), all rows in one system (rule A2)."""
        return self._rates(state_rows(ys, self.n_dof), check_lateral_speed(speed_m_s))

    def vector_field_jacobian_fd(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``d vector_field / d y``, shape (2 n_dof, 2 n_dof), by central differences of Exudyn's vector field
        (:func:`wagon.model.richardson_jacobian`, step :data:`wagon.model.LATERAL_JACOBIAN_STEP`); all 8 n_dof states in
        one system."""
        y = self._state(y, "y")
        speed = check_lateral_speed(speed_m_s)
        return richardson_jacobian(lambda ys: self._rates(ys, speed), y, LATERAL_JACOBIAN_STEP)

    def creep_forces(self, y: np.ndarray, speed_m_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Each wheel's creep force ``(F_x, F_y)`` [N], shape (n_wheels, 2), and each wheelset's flange force [N],
        shape (n_wheelsets,): the contact record of docs/model.md §7.3, from the law this model applies."""
        y = self._state(y, "y")
        ps = self._system(1, check_lateral_speed(speed_m_s))
        wheels, flanges = ps.contact_record(y[None, :], 0.0)
        return wheels[0], flanges[0]

    def equilibrium(self, speed_m_s: float) -> np.ndarray:
        """The centred steady motion, ``y = psi = 0`` for every body (straight, perfect track; rule A1)."""
        check_lateral_speed(speed_m_s)
        return np.zeros(2 * self.n_dof)

    # -- statics and linearisation ---------------------------------------------------------
    def static_equilibrium(self) -> StaticEquilibrium:
        """The centred state: every spring-damper unstressed (zero free length), every creepage zero; each wheel
        carries the constant load ``N0``. The residual is Exudyn's ODE2 right-hand side there [N, N m] over
        :data:`wagon.model.NO_WEIGHT_SCALE_N` (no weight in the horizontal plane), exactly 0."""
        ps = self._system(1, kmh_to_m_s(MIN_SPEED_KMH))
        y = np.zeros(2 * self.n_dof)
        ps.set_state(y[None, :])
        forces = ODE2Evaluator(ps.mbs).forces(ps.mbs)
        residual = float(np.max(np.abs(forces[ps.dof_index[0]]))) / NO_WEIGHT_SCALE_N
        loads = np.full(self.n_wheels, float(self.params.lateral.wheel_load_n))
        return StaticEquilibrium(q=y[: self.n_dof], contact_forces=loads, residual=residual)

    def linear_modes(self) -> LinearModes:
        """Not defined without a speed: the creep forces' damping is ``1 / V`` (use :meth:`linear_modes_at`)."""
        raise speedless_modes_error(self.model)

    def linear_modes_at(self, speed_m_s: float) -> LinearModes:
        """The modes of the centred motion at ``speed_m_s``: eigenpairs of :meth:`vector_field_jacobian_fd` there."""
        return LinearModes.of_state_matrix(self.vector_field_jacobian_fd(self.equilibrium(speed_m_s), speed_m_s),
                                           self.n_dof)

    # -- integration -----------------------------------------------------------------------
    def _trajectory(self, y0: np.ndarray, t_eval: np.ndarray, t0: float, ps: LateralSystem) -> Trajectory:
        """States at ``t_eval`` from ``y0`` at ``t0`` on the grid ``t0 + k h`` (as ``ExudynModel.simulate``): an
        output between grid points is a partial step from the last one, from which the grid resumes."""
        n = self.n_dof
        h = self.step_s
        grid = StepGrid(h)
        runner = _Runner()
        ys = np.empty((t_eval.size, 2 * n))
        forces = np.empty((t_eval.size, self.n_wheels))
        accelerations = np.empty((t_eval.size, n))
        status, message = check_finite_state(y0)
        ps.set_state(y0[None, :])
        y = ps.get_state()
        k_prev = 0
        t_prev = float(t0)
        done = 0
        if status.ok:
            evaluator = ODE2Evaluator(ps.mbs)  # evaluates each sample's state; never steps
            for j, t in enumerate(t_eval):
                k_end = max(k_prev, math.floor((t - t0) / h + GRID_TOLERANCE))
                if k_end > k_prev:
                    t_end = float(t0) + k_end * h
                    ok, message = runner.run(ps.mbs, t_prev, t_end, grid.steps(t_end - t_prev))
                    if not ok:
                        status = Status.SOLVER_FAILURE
                        break
                    y = ps.carry_over()  # the end of this chunk is the start of the next
                    status, message = check_finite_state(y)
                    if not status.ok:
                        break
                    k_prev, t_prev = k_end, t_end
                y_out = y
                if t - t_prev > GRID_TOLERANCE * h:
                    ok, message = runner.run(ps.mbs, t_prev, float(t), 1)  # one partial step
                    if not ok:
                        status = Status.SOLVER_FAILURE
                        break
                    y_out = ps.get_state()
                    status, message = check_finite_state(y_out)
                    if not status.ok:
                        break
                ps.set_time(float(t))  # the solver's end time t_a + n h can differ from t by round-off
                ys[j] = y_out[0]
                forces[j] = ps.contact_record(y_out, float(t))[0][0, :, 1]
                accelerations[j] = ps.accelerations_ours(evaluator.accelerations(ps.mbs))[0]
                done = j + 1
        return Trajectory(t=t_eval[:done].copy(), y=ys[:done], contact_forces=forces[:done],
                          accelerations=accelerations[:done], status=status, state_names=self.state_names,
                          message=message)

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        """States at exactly ``t_eval`` (sorted, ``>= t0``) from ``y0`` at ``t0`` at constant speed (rule 4);
        ``contact_forces`` each wheel's lateral creep force ``F_y`` [N], left wheel of wheelset 1 first."""
        speed = check_lateral_speed(speed_m_s)
        y0 = self._state(y0)
        t_eval = simulation_times(t_eval, float(t0))
        return self._trajectory(y0, t_eval, float(t0), self._system(1, speed))

    def simulate_ramp(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                      deceleration_m_s2: float) -> Trajectory:
        """States at ``t_eval`` from ``y0`` at ``t_eval[0]`` with ``V(t) = speed - deceleration (t - t_eval[0])``
        in the contact law, evaluated at each stage's time (rule A4)."""
        t_eval, speed, rate = ramp_inputs(t_eval, speed_m_s, deceleration_m_s2)
        y0 = self._state(y0)
        t0 = float(t_eval[0])
        return self._trajectory(y0, t_eval, t0, self._system(1, speed, rate, t0))

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        """Each row of ``y0s`` (k, 2 n_dof) from ``t0`` over ``duration`` (rule 6): the rows are independent copies
        in one Exudyn system, integrated together (no item couples them); a row that blows up is NaN."""
        speed = check_lateral_speed(speed_m_s)
        y0s = flow_inputs(y0s, t0, duration, self.n_dof)
        status, message = check_finite_state(y0s)
        if not status.ok or duration == 0.0:
            return FlowResult(y=y0s.copy(), status=status, message=message)
        ps = self._system(y0s.shape[0], speed)
        ps.set_state(y0s)
        ok, message = ps.advance(float(t0), float(duration), self.step_s)
        if not ok:
            return FlowResult(y=ps.get_state(), status=Status.SOLVER_FAILURE, message=message)
        y = ps.get_state()
        return screened_flow(y)


def build_lateral_model(params: WagonParameters, model: str, solver: SolverSettings | None = None,
                        contact_function: str | None = None) -> ExudynLateralModel:
    """:class:`ExudynLateralModel` with the defaults: ``solver`` :data:`mbs_models.exudyn.solver.DEFAULT_SOLVER`,
    ``contact_function`` ``"compiled"``."""
    return ExudynLateralModel(params, model, solver if solver is not None else DEFAULT_SOLVER,
                              contact_function if contact_function is not None else CONTACT_FUNCTIONS[0])


__all__ = ["CONTACT_FUNCTIONS", "ExudynLateralModel", "LateralSystem", "ODE2Evaluator", "build_lateral_model",
           "check_lateral_speed", "lateral_settings"]
