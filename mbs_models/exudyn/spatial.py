"""The wagon in 3D as an Exudyn multibody system: the full wagon of docs/model.md §2.5.

Modelling choices (each is what makes this the exact-kinematics wagon of docs/model.md §2.5, so that
Exudyn vs reference/exact is pure engine error):

* **Axes.** Exudyn ``x`` points rearward (``x = s``), ``y`` up and ``z = x × y`` to the left of a person
  facing the direction of travel, so a body point ``(s, y)`` of the layout has local position
  ``[s, 0, y]``. Our vertical coordinates are positive downward (``z = -u_y``). Each body turns by
  ``R = R_x(a) R_z(b)`` (roll about the longitudinal axis, then pitch about the rolled lateral axis,
  docs/model.md §2.5); a point then moves up by ``s sin(b) cos(a) - y sin(a)``, while ours moves down by
  ``s sin(theta) cos(phi) + y sin(phi)``: so ``theta = -b`` and ``phi = +a``. Bounce and pitch flip
  sign, roll does not (:data:`SIGN`); the planar system's uniform flip is the special case without
  roll. The same signs hold for a rigid body node's angles ``a`` (first) and ``b`` (third).
* **Bodies**: ``NodeRigidBodyRxyz`` + ``ObjectRigidBody`` (rotation ``R_x(a) R_y(yaw) R_z(b)``), every
  coordinate the body lacks (``x``, lateral ``z``, yaw, and ``a`` or ``b`` where the body lacks roll or pitch)
  fixed to ground by an ``ObjectConnectorCoordinate``, which the explicit solvers eliminate.
* **Bodies in pitch and roll** (car body, bogies) carry their own inertia tensor ``diag(J_roll, J_yaw, J_pitch)``
  (body axes), and an ``ObjectGenericODE2`` on the node adds the inertia
  :data:`mbs_models.exudyn.solver.HELD_COORDINATE_INERTIA` (1e30) to each held coordinate. Why: Exudyn's explicit
  solvers "eliminate" ground constraints by computing the *unconstrained* acceleration ``M^-1 f`` and zeroing
  its constrained components (``CSolverExplicitTimeInt::EliminateCoordinateConstraints``). That is exact only
  when ``M`` does not couple the constrained coordinates to the free ones, which holds with at most one free
  rotation (``M`` is then block diagonal) but not for a body in pitch and roll: ``M_roll,yaw = (J_roll - J_yaw)
  sin b cos b``. Measured with the car body's inertias at 1 mrad pitch, 2 mrad roll and rates of 0.02 and
  0.01 rad/s, the roll acceleration of the plain constrained rigid body is wrong by 2.6e-3 (relative; 1.2e-4 at
  rest), a thousand times the engine tolerance (``findings/exudyn_constraint_coupled_mass.py``). With the held
  inertia the unconstrained acceleration of a held coordinate is ``~f / 1e30`` and the free ones are the
  constrained body's ``M_ff^-1 f_f`` (the Schur complement ``M_ff - M_fh M_hh^-1 M_hf`` is ``M_ff`` to 1e-30):
  the constrained mass matrix, ``J_roll cos^2 b + J_yaw sin^2 b`` in roll (the yaw inertia enters through the
  roll-pitch coupling, docs/model.md §2.5), to round-off (``tests/test_full_exudyn.py``). The ``ObjectGenericODE2``
  refuses Exudyn's per-body mass inverse, so these systems factorise their sparse mass matrix at each stage
  (:meth:`SpatialSystem.inverts_mass_per_body`).

  The formulation it replaced, an ``ObjectKinematicTree`` per body holding exactly its coordinates, is exact too
  (the two agree to 1e-13 over 0.1 s, and each agrees with the reference as well), but every suspension end on a
  tree is a ``MarkerKinematicTreeRigid`` that recomputes the tree's kinematics at each evaluation
  (``findings/exudyn_kinematic_tree_marker_cost.py``): a full-wagon period at 100 km/h took 0.55 s on trees and
  takes 0.26 s on these bodies (one copy; 38 s and 17 s for the 69 copies of a central-difference monodromy).
* **Suspensions**: ``ObjectConnectorCartesianSpringDamper`` between the two attachment points
  (``MarkerBodyPosition``), stiffness and damping only along global
  ``y`` (vertical): the force is linear in the vertical offset of the points and acts vertically at the
  displaced points, the exact kinematics of §2.5 with no spurious horizontal force (as in
  :mod:`mbs_models.exudyn.planar`).
* **Gravity**: a ``LoadForceVector`` ``(0, -m g, 0)`` at each body's centre.
* **Wheel-rail contact**: an ``ObjectConnectorCartesianSpringDamper`` from a ground point at the wheel's
  reference contact point to the wheel's contact point on the wheelset, zero stiffness, with the Hertz law
  of its rail (left or right) on the vertical components as a spring-force user function
  (:func:`mbs_models.exudyn.contact.contact_user_function`, ``vertical=True``): the vertical displacement of the contact
  point is ``-(z + y sin(phi))``, the compression of §2.5. On the random track each wheel reads its own rail of
  the stored profile (left or right, :meth:`wagon.random_track.TrackProfile.rail_m`) through the planar
  system's technique: symbolic variables holding the profile segments around the wheel, set by a pre-step
  function (:class:`mbs_models.exudyn.contact.ProfileSegments`, docs/model.md §3.3).

Bodies, suspensions and contacts are those of the layout (:mod:`wagon.layout`), created in its order. Any
layout whose bodies use ``z``, ``pitch`` and ``roll`` builds here (the half layout too, which the tests use
to check this system against :class:`mbs_models.exudyn.planar.PlanarSystem`); the engine builds a layout with roll
or lateral points here and the planar kinds with :mod:`mbs_models.exudyn.planar`. Several independent copies of
the wagon can live in one system, so one integration carries a state and its perturbations.
"""

from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from mbs_models.exudyn.builder import BuiltBody, Ground, WagonSystem, WagonTrack
from mbs_models.exudyn.solver import HELD_COORDINATE_INERTIA, silent_settings
from wagon.layout import Contact, Layout, LayoutBody, Point, Suspension
from wagon.track import CosineRail, CosineTrack, RandomTrack

#: Index of each of our coordinates among a ``NodeRigidBodyRxyz``'s ``[u_x, u_y, u_z, a, yaw, b]``.
_RXYZ_INDEX = {"z": 1, "roll": 3, "pitch": 5}

#: Our coordinate = SIGN * Exudyn's joint coordinate (module docstring): down is -y, pitch is -b, roll is +a.
SIGN: dict[str, float] = {"z": -1.0, "pitch": -1.0, "roll": 1.0}

#: Central-difference steps of :meth:`SpatialSystem.linear_matrices`: coordinates [m, rad] (1e-5 of the
#: 0.7 mm Hertz compression) and velocities [m/s, rad/s] (any size: f is at most quadratic in them).
LINEARISATION_STEP_M = 1.0e-8
LINEARISATION_STEP_VELOCITY = 1.0e-3


def contact_rails(layout: Layout, track: CosineTrack) -> tuple[CosineRail, ...]:
    """The cosine rail each contact runs on; ``ValueError`` for a centre-line wheel on unequal rails."""
    named = {"left": track.left, "right": track.right}
    return tuple(named[c.rail] if c.rail in named else track.centre_line() for c in layout.contacts)


def check_spatial(layout: Layout, track: WagonTrack) -> None:
    """``ValueError`` unless this system can build ``layout`` under ``track`` (cosine or random, known coordinates).

    On the random track every contact reads a rail of the stored profile (``left``, ``right``, or the centre line
    a planar layout built here reads); on the cosine track a centre-line wheel needs identical rails.
    """
    layout.check_supported("the Exudyn 3D wagon", coordinates=tuple(_RXYZ_INDEX))
    if isinstance(track, RandomTrack):
        return
    if not isinstance(track, CosineTrack):
        raise ValueError(f"track.kind: the Exudyn engine runs the cosine or the random track, got {track.kind!r}")
    contact_rails(layout, track)


def is_coupled(body: LayoutBody) -> bool:
    """Whether ``body``'s mass matrix couples its held coordinates to its free ones (both pitch and roll).

    With a single rotation the rigid body's mass matrix does not couple the held coordinates to the free
    ones, so Exudyn's explicit elimination of the constraints is exact alone (module docstring); with pitch
    and roll the held yaw couples to roll, and the held coordinates carry :data:`HELD_COORDINATE_INERTIA`.
    """
    return "pitch" in body.coordinates and "roll" in body.coordinates


def _add_rigid_body(
    mbs: exu.MainSystem, body: LayoutBody, height_m: float, gravity: float, ground: exu.MarkerIndex
) -> BuiltBody:
    """The body as ``NodeRigidBodyRxyz`` + ``ObjectRigidBody``, every coordinate it lacks fixed to ground.

    A body in pitch and roll (:func:`is_coupled`) has its own inertia tensor ``diag(J_roll, J_yaw, J_pitch)``
    in Exudyn's body axes (x longitudinal, y vertical, z lateral), and an ``ObjectGenericODE2`` on its node
    adds :data:`HELD_COORDINATE_INERTIA` to each held coordinate (module docstring). A body with one rotation
    or none gives the held axes the free axis' inertia (any positive value would do: its mass matrix does not
    couple them to the free coordinates; equal values make it diagonal); a body without rotation takes
    1 kg m^2.
    """
    own = {_RXYZ_INDEX[c] for c in body.coordinates}
    held = [k for k in range(6) if k not in own]
    coupled = is_coupled(body)
    if coupled:
        inertia = [body.roll_inertia_kg_m2, body.yaw_inertia_kg_m2, body.pitch_inertia_kg_m2]
    else:
        turning = [getattr(body, f"{c}_inertia_kg_m2") for c in body.coordinates if c != "z"]
        spare = turning[0] if turning else 1.0
        inertia = [body.roll_inertia_kg_m2 if "roll" in body.coordinates else spare, spare,
                   body.pitch_inertia_kg_m2 if "pitch" in body.coordinates else spare]
    node = mbs.AddNode(eii.NodeRigidBodyRxyz(referenceCoordinates=[body.s_m, height_m, 0.0, 0.0, 0.0, 0.0]))
    obj = mbs.AddObject(eii.ObjectRigidBody(mass=body.mass_kg, inertia=[*inertia, 0.0, 0.0, 0.0], nodeNumber=node))
    if coupled:
        mass = np.zeros((6, 6))
        mass[held, held] = HELD_COORDINATE_INERTIA
        mbs.AddObject(eii.ObjectGenericODE2(nodeNumbers=[node], massMatrix=mass, stiffnessMatrix=np.zeros((6, 6)),
                                            dampingMatrix=np.zeros((6, 6))))
    for k in held:  # explicit solvers eliminate these ground constraints
        mk = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=k))
        mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[ground, mk]))
    centre = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=obj, localPosition=[0.0, 0.0, 0.0]))
    mbs.AddLoad(eii.LoadForceVector(markerNumber=centre, loadVector=[0.0, -body.mass_kg * gravity, 0.0]))
    return BuiltBody(node, obj, tuple(_RXYZ_INDEX[c] for c in body.coordinates))


class SpatialSystem(WagonSystem):
    """``n_copies`` independent 3D wagons in one Exudyn system (module docstring; the builder's family)."""

    VERTICAL_CONTACT = True
    TAG = "s"

    check = staticmethod(check_spatial)
    rails = staticmethod(contact_rails)

    @staticmethod
    def signs(layout: Layout) -> np.ndarray:
        return np.array([SIGN[c] for b in layout.bodies for c in b.coordinates])

    @staticmethod
    def inverts_mass_per_body(layout: Layout) -> bool:
        # the held inertia's ObjectGenericODE2 refuses a per-body inverse (solver.dynamic_settings)
        return not any(is_coupled(b) for b in layout.bodies)

    def add_body(self, body: LayoutBody, height_m: float, gravity: float, ground: Ground) -> BuiltBody:
        return _add_rigid_body(self.mbs, body, height_m, gravity, ground.coordinate)

    def _position(self, point: Point, heights: dict[str, float]) -> np.ndarray:
        """Reference position ``(x, y, z)`` of a body point (Exudyn axes)."""
        body = self.layout.body(point.body)
        return np.array([body.s_m + point.s_m, heights[body.role], point.y_m])

    def _marker(self, point: Point, bodies: dict[str, BuiltBody], ground: Ground) -> exu.MarkerIndex:
        local = [point.s_m, 0.0, point.y_m]
        if point.is_ground:
            return self.mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground.object, localPosition=local))
        return self.mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=bodies[point.body].object, localPosition=local))

    def add_suspension(
        self, sus: Suspension, bodies: dict[str, BuiltBody], heights: dict[str, float], ground: Ground
    ) -> None:
        # Markers [upper, lower] between bodies; [ground, upper] on ground, as in the planar system.
        p_first, p_second = (sus.lower, sus.upper) if sus.lower.is_ground else (sus.upper, sus.lower)
        m0, m1 = self._marker(p_first, bodies, ground), self._marker(p_second, bodies, ground)
        p0 = np.array([p_first.s_m, 0.0, p_first.y_m]) if p_first.is_ground else self._position(p_first, heights)
        d = self._position(p_second, heights) - p0  # reference offset: unstressed in the unloaded reference
        self.mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
            markerNumbers=[m0, m1],
            stiffness=[0.0, sus.stiffness_n_per_m, 0.0],
            damping=[0.0, sus.damping_n_s_per_m, 0.0],
            offset=[float(v) for v in d],
        ))

    def add_contact_connector(
        self, contact: Contact, bodies: dict[str, BuiltBody], heights: dict[str, float], ground: Ground,
        linear: tuple[float, float] | None,
    ) -> exu.ObjectIndex:
        # Ground at the wheel's reference contact point: the connector's y displacement is the
        # contact point's upward displacement, -(z + y sin(phi)).
        p = self._position(contact.point, heights)
        mg = self.mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground.object, localPosition=[float(v) for v in p]))
        mw = self._marker(contact.point, bodies, ground)
        if linear is not None:
            k, offset = linear
            return self.mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
                markerNumbers=[mg, mw], stiffness=[0.0, k, 0.0], damping=[0.0, 0.0, 0.0], offset=[0.0, offset, 0.0],
            ))
        return self.mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
            markerNumbers=[mg, mw], stiffness=[0.0, 0.0, 0.0], damping=[0.0, 0.0, 0.0]
        ))

    @staticmethod
    def wheel_force(output: object) -> float:
        # the connector's force is (0, -F_w, 0) (it returns minus the force it applies to the wheel)
        return -float(output[1])

    def linear_matrices(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``M, K, D`` of our coordinates about state ``y`` (2 n_dof,) of copy 0, from Exudyn's own equations.

        ``M`` is Exudyn's mass matrix; ``K = -df/dq`` and ``D = -df/dv`` are central differences of Exudyn's
        ODE2 right-hand side ``f``. Not ``mbs.ComputeLinearizedSystem``: its forward differences with the
        velocity step ``1e-7 * minimumCoordinateSize = 1e-11`` lose the car body's pitch damping to round-off
        of moments ~1e6 N m (measured 2e-4 relative on the full wagon). Central differences cancel the
        velocity-quadratic terms exactly, so the velocity step can be large; the coordinate step
        :data:`LINEARISATION_STEP_M` keeps the Hertz law's truncation ``(h / delta)^2`` below 1e-9.
        """
        y = np.asarray(y, dtype=float)
        n = self.n_dof
        solver = exu.MainSolverExplicit()
        settings = silent_settings()
        settings.timeIntegration.solverType = exu.DynamicSolverType.RK44
        idx = self._index[0]
        signs = self.coordinate_signs

        def rhs(state: np.ndarray) -> np.ndarray:
            ys = np.repeat(state[None, :], self.n_copies, axis=0)
            self.set_state(ys)
            solver.InitializeSolver(self.mbs, settings)
            solver.ComputeODE2RHS(self.mbs)
            return signs * np.asarray(solver.GetSystemResidual())[: self.n_ode2][idx]

        jac = np.empty((n, 2 * n))
        for j in range(2 * n):
            h = LINEARISATION_STEP_M if j < n else LINEARISATION_STEP_VELOCITY
            up, down = y.copy(), y.copy()
            up[j] += h
            down[j] -= h
            jac[:, j] = (rhs(up) - rhs(down)) / (2.0 * h)
        self.set_state(np.repeat(y[None, :], self.n_copies, axis=0))
        solver.InitializeSolver(self.mbs, settings)
        solver.ComputeMassMatrix(self.mbs)
        mass = np.asarray(solver.GetSystemMassMatrix())[np.ix_(idx, idx)] * np.outer(signs, signs)
        return mass, -jac[:, :n], -jac[:, n:]
