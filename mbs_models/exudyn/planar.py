"""The planar quarter/half wagon (docs/model.md §2.1, §2.2) as an Exudyn multibody system.

Modelling choices (each is what makes the Exudyn wagon the exact-kinematics
wagon of docs/model.md §5):

* **Axes.** Exudyn ``x`` points rearward (``x = s``), ``y`` up. Our vertical
  coordinates are positive downward from the unloaded reference, so
  ``z = -(y - y_ref)``; a body point at rearward lever arm ``s`` sits at
  ``y + s sin(phi)`` and must move down by ``s sin(theta)``, hence
  ``theta = -phi``. Every coordinate therefore maps as ``q_ours = -q_exudyn``.
* **Car body, bogies**: ``NodeRigidBody2D`` + ``ObjectRigidBody2D`` (x, y, phi)
  with ``x`` fixed to ground by an ``ObjectConnectorCoordinate`` (bounce and
  pitch only). Explicit solvers eliminate this ground constraint.
* **Wheelsets**: ``Node1D`` + ``ObjectMass1D`` whose one coordinate is rotated
  onto the global ``y`` axis.
* **Suspensions**: ``ObjectConnectorCartesianSpringDamper`` between the two
  body points, stiffness and damping only in ``y``. Its force is
  ``k (dy - dy_ref) + c d(dy)/dt`` along global ``y``, applied at the marker
  points: linear in the vertical offset of the points, which move by
  ``s sin(theta)``, with moment arm ``s cos(theta)`` - exactly the planar
  kinematics of the exact-kinematics reference, with no small-angle
  approximation and no spurious horizontal force (the ``x`` stiffness is zero).
  (An ``ObjectConnectorSpringDamper`` would act along the line between the
  points, which tilts as the bodies pitch: not the paper's vertical spring.)
* **Gravity**: a ``LoadForceVector`` ``(0, -m g, 0)`` at each body's centre.
* **The plane** (:class:`wagon.layout.Plane`): the wagon lies in the vertical plane. A layout in the horizontal
  plane (lateral displacement ``y`` and yaw, lateral spring-dampers) is built the same way with Exudyn's ``y``
  as the lateral axis: a point at ``s`` moves by ``s sin(psi)`` laterally, the same map ``q_ours = -q_exudyn``
  holds, and there is no weight.
* **Wheel-rail contact**: ``ObjectConnectorCoordinateSpringDamper`` from
  ground to each wheelset coordinate with the Hertz law as a spring-force
  user function (:mod:`mbs_models.exudyn.contact`); on a random track the symbolic
  law reads its profile segments from variables a pre-step user function sets.

The bodies, suspensions and contacts are those of the model kind's layout
(:mod:`wagon.layout`), created in its order by the builder this family plugs into
(:class:`mbs_models.exudyn.builder.WagonSystem`, which also places each body at its
height above the rail, for drawing it).
"""

from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from mbs_models.exudyn.builder import BuiltBody, Ground, WagonSystem, WagonTrack
from wagon.layout import PLANAR_COORDINATES, PLANAR_DIRECTIONS, Contact, Layout, LayoutBody, Point, Suspension
from wagon.track import CosineRail, CosineTrack, RandomTrack


def check_planar(layout: Layout, track: WagonTrack) -> None:
    """``ValueError`` unless this planar system can build ``layout`` under ``track`` (bounce and pitch, one rail)."""
    # each body's translation and rotation in its layout's plane, built alike in Exudyn's x-y plane (module docstring)
    layout.check_supported("the Exudyn planar wagon", coordinates=PLANAR_COORDINATES, planar=True,
                           directions=PLANAR_DIRECTIONS)
    plane = layout.plane
    shapes = ((plane.translation, plane.rotation), (plane.translation,))
    for b in layout.bodies:
        # the builder's bodies: a 2D rigid body in translation and rotation, or a 1D mass in translation
        if b.coordinates not in shapes:
            raise ValueError(f"model: the Exudyn planar wagon has bodies in {shapes[0]} or {shapes[1]}; the "
                             f"{layout.kind} layout's {b.name} has {b.coordinates}")
    if isinstance(track, RandomTrack):
        if any(r != "vertical" for r in track.wheel_rails):
            raise ValueError(f"track: the planar Exudyn wagon's wheels read the centre line, got {track.wheel_rails}")
        return
    if not isinstance(track, CosineTrack):
        raise ValueError(f"track.kind: the Exudyn engine runs the cosine or the random track, got {track.kind!r}")
    track.centre_line()  # one rail profile for every planar wheel

#: Rotation of a ``Mass1D``'s local axis onto global ``y`` (+90 deg about ``z``).
_LOCAL_X_TO_GLOBAL_Y = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]


class PlanarSystem(WagonSystem):
    """``n_copies`` independent planar wagons in one Exudyn system (module docstring; the builder's family)."""

    VERTICAL_CONTACT = False
    TAG = "p"

    check = staticmethod(check_planar)

    @staticmethod
    def signs(layout: Layout) -> np.ndarray:
        return np.full(layout.n_dof, -1.0)  # q_ours = -q_exudyn for every coordinate (module docstring)

    @staticmethod
    def rails(layout: Layout, track: CosineTrack) -> tuple[CosineRail, ...]:
        return (track.centre_line(),) * layout.n_wheels

    def _is_rigid(self, body: LayoutBody) -> bool:
        return self.layout.plane.rotation in body.coordinates

    def add_body(self, body: LayoutBody, height_m: float, gravity: float, ground: Ground) -> BuiltBody:
        mbs = self.mbs
        if self._is_rigid(body):
            node = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[body.s_m, height_m, 0.0]))
            obj = mbs.AddObject(eii.ObjectRigidBody2D(
                mass=body.mass_kg, inertia=getattr(body, f"{self.layout.plane.rotation}_inertia_kg_m2"),
                nodeNumber=node))
            # Translation and rotation in the plane only: the longitudinal coordinate is fixed to ground.
            mx = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
            mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[ground.coordinate, mx]))
            index: tuple[int, ...] = (1, 2)
        else:
            node = mbs.AddNode(eii.Node1D(referenceCoordinates=[0.0]))
            obj = mbs.AddObject(eii.ObjectMass1D(mass=body.mass_kg, nodeNumber=node,
                                                 referencePosition=[body.s_m, height_m, 0.0],
                                                 referenceRotation=_LOCAL_X_TO_GLOBAL_Y))
            index = (0,)
        if self.layout.weighted:
            centre = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=obj, localPosition=[0.0, 0.0, 0.0]))
            mbs.AddLoad(eii.LoadForceVector(markerNumber=centre, loadVector=[0.0, -body.mass_kg * gravity, 0.0]))
        return BuiltBody(node, obj, index)

    def add_suspension(
        self, sus: Suspension, bodies: dict[str, BuiltBody], heights: dict[str, float], ground: Ground
    ) -> None:
        mbs = self.mbs

        def position(point: Point) -> np.ndarray:
            """Reference position ``(x, y)`` of a body point (Exudyn axes: ``x = s``, ``y`` up)."""
            body = self.layout.body(point.body)
            return np.array([body.s_m + point.s_m, heights[body.role]])

        # Markers [upper, lower] between bodies; [ground, upper] on ground (the ground marker second
        # in creation order): the order every stored result was computed with.
        p_first, p_second = (sus.lower, sus.upper) if sus.lower.is_ground else (sus.upper, sus.lower)
        m1 = mbs.AddMarker(
            eii.MarkerBodyPosition(bodyNumber=bodies[p_second.body].object, localPosition=[p_second.s_m, 0, 0])
        )
        p1 = position(p_second)
        if p_first.is_ground:
            p0 = np.array([p_first.s_m, 0.0])
            m0 = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground.object, localPosition=[p0[0], p0[1], 0]))
        else:
            p0 = position(p_first)
            m0 = mbs.AddMarker(
                eii.MarkerBodyPosition(bodyNumber=bodies[p_first.body].object, localPosition=[p_first.s_m, 0, 0])
            )
        d = p1 - p0  # reference offset: the spring is unstressed in the unloaded reference
        mbs.AddObject(eii.ObjectConnectorCartesianSpringDamper(
            markerNumbers=[m0, m1],
            stiffness=[0.0, sus.stiffness_n_per_m, 0.0],
            damping=[0.0, sus.damping_n_s_per_m, 0.0],
            offset=[float(d[0]), float(d[1]), 0.0],
        ))

    def add_contact_connector(
        self, contact: Contact, bodies: dict[str, BuiltBody], heights: dict[str, float], ground: Ground,
        linear: tuple[float, float] | None,
    ) -> exu.ObjectIndex:
        mw = self.mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=bodies[contact.wheelset].node, coordinate=0))
        if linear is not None:
            k, offset = linear
            return self.mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(
                markerNumbers=[ground.coordinate, mw], stiffness=k, offset=offset))
        return self.mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(markerNumbers=[ground.coordinate, mw]))

    @staticmethod
    def wheel_force(output: object) -> float:
        # the connector's force is -F_w (it returns minus the force it applies to the wheelset)
        return -float(output)
