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
(:mod:`wagon.layout`), created in its order; the only thing added here is each
body's height above the rail, for placing and drawing it.

Several independent copies of the wagon can live in one system (no item
couples them), so one integration carries a state and its perturbations.
"""

from __future__ import annotations

from dataclasses import dataclass

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from mbs_models.exudyn.contact import (
    ProfileSegments,
    ProfileWheel,
    WheelContact,
    contact_user_function,
    linear_spring_coefficients,
)
from mbs_models.exudyn.copies import ExudynCopies
from wagon.layout import PLANAR_COORDINATES, PLANAR_DIRECTIONS, Layout, LayoutBody, Point
from wagon.parameters import WagonParameters
from wagon.track import CosineTrack, RandomTrack

PlanarTrack = CosineTrack | RandomTrack

#: Heights of the body centres above the rail in the unloaded reference [m].
#: They only place the bodies for visualisation: every force depends on
#: displacements from this reference, never on the heights themselves.
WHEELSET_HEIGHT_ABOVE_RADIUS_M = 0.0
BOGIE_HEIGHT_ABOVE_AXLE_M = 0.35
CARBODY_HEIGHT_ABOVE_BOGIE_M = 1.2



def reference_heights_m(params: WagonParameters) -> dict[str, float]:
    """Height of each body role's centre above the rail in the unloaded reference [m] (visual only)."""
    y_w = params.wheelset.rolling_radius_m + WHEELSET_HEIGHT_ABOVE_RADIUS_M
    y_b = y_w + BOGIE_HEIGHT_ABOVE_AXLE_M
    y_c = y_b + CARBODY_HEIGHT_ABOVE_BOGIE_M
    return {"wheelset": y_w, "bogie": y_b, "carbody": y_c}


def check_planar(layout: Layout, track: PlanarTrack) -> None:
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


@dataclass(frozen=True)
class LinearContact:
    """Static force, compression and tangent stiffness of each wheel, for ``contact_function="linear"``."""

    static_force_n: tuple[float, ...]
    static_compression_m: tuple[float, ...]
    tangent_stiffness_n_per_m: tuple[float, ...]


@dataclass(frozen=True)
class _CopyHandles:
    """Exudyn indices of one wagon copy (they never leave this package)."""

    coordinates: tuple[int, ...]  # global ODE2 index of each DOF, in state order
    contacts: tuple[exu.ObjectIndex, ...]


class PlanarSystem(ExudynCopies):
    """An assembled Exudyn system holding ``n_copies`` independent wagons.

    Owns the ``SystemContainer``, the ``MainSystem`` and the symbolic
    functions' expression trees (which must outlive the system). Built fresh
    for each computation, so nothing mutable survives between model calls.
    """

    def __init__(
        self,
        params: WagonParameters,
        layout: Layout,
        track: PlanarTrack,
        *,
        n_copies: int,
        contact_function: str,
        speed_m_s: float,
        flat_track: bool,
        linear_contact: LinearContact | None = None,
    ) -> None:
        if contact_function == "linear" and linear_contact is None:
            raise ValueError("contact_function='linear' needs the static contact state (linear_contact)")
        check_planar(layout, track)
        self.layout = layout
        self.n_dof = layout.n_dof
        # our coordinate over Exudyn's, for each DOF: -1 everywhere (module docstring)
        self.coordinate_signs = np.full(self.n_dof, -1.0)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self._keep_alive: list[object] = []
        mbs = self.mbs
        ground = mbs.AddObject(eii.ObjectGround())
        ground_node = mbs.AddNode(eii.NodePointGround())
        ground_coordinate = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
        gravity = params.environment.gravity_m_per_s2
        # flat track (statics, linearisation) is the cosine law at depth 0 on either kind of track
        profile = isinstance(track, RandomTrack) and not flat_track
        rail = None if isinstance(track, RandomTrack) else track.centre_line()
        depth = 0.0 if flat_track or rail is None else rail.depth_m
        self._segments: ProfileSegments | None = None
        if profile and contact_function == "symbolic":
            wheels = tuple(self._profile_wheel(track, i, speed_m_s, params) for i in range(layout.n_wheels))
            self._segments = ProfileSegments(wheels, tag=f"p{id(self):x}")
            mbs.SetPreStepUserFunction(self._segments.pre_step)
            self._keep_alive.append(self._segments)
        heights = reference_heights_m(params)

        def position(point: Point) -> np.ndarray:
            """Reference position ``(x, y)`` of a body point (Exudyn axes: ``x = s``, ``y`` up)."""
            body = layout.body(point.body)
            return np.array([body.s_m + point.s_m, heights[body.role]])

        plane = layout.plane

        def is_rigid(body: LayoutBody) -> bool:
            return plane.rotation in body.coordinates

        copies: list[tuple[dict[str, exu.NodeIndex], list[exu.ObjectIndex]]] = []
        for _ in range(n_copies):
            nodes: dict[str, exu.NodeIndex] = {}
            bodies: dict[str, exu.ObjectIndex] = {}
            for b in layout.bodies:
                if is_rigid(b):
                    node = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[b.s_m, heights[b.role], 0.0]))
                    body = mbs.AddObject(eii.ObjectRigidBody2D(
                        mass=b.mass_kg, inertia=getattr(b, f"{plane.rotation}_inertia_kg_m2"), nodeNumber=node))
                    # Translation and rotation in the plane only: the longitudinal coordinate is fixed to ground.
                    mx = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
                    mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[ground_coordinate, mx]))
                else:
                    node = mbs.AddNode(eii.Node1D(referenceCoordinates=[0.0]))
                    body = mbs.AddObject(
                        eii.ObjectMass1D(
                            mass=b.mass_kg,
                            nodeNumber=node,
                            referencePosition=[b.s_m, heights[b.role], 0.0],
                            referenceRotation=_LOCAL_X_TO_GLOBAL_Y,
                        )
                    )
                nodes[b.name] = node
                bodies[b.name] = body
                if layout.weighted:
                    centre = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
                    mbs.AddLoad(eii.LoadForceVector(markerNumber=centre, loadVector=[0.0, -b.mass_kg * gravity, 0.0]))

            for sus in layout.suspensions:
                # Markers [upper, lower] between bodies; [ground, upper] on ground (the ground marker second
                # in creation order): the order every stored result was computed with.
                p_first, p_second = (sus.lower, sus.upper) if sus.lower.is_ground else (sus.upper, sus.lower)
                m1 = mbs.AddMarker(
                    eii.MarkerBodyPosition(bodyNumber=bodies[p_second.body], localPosition=[p_second.s_m, 0, 0])
                )
                p1 = position(p_second)
                if p_first.is_ground:
                    p0 = np.array([p_first.s_m, 0.0])
                    m0 = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground, localPosition=[p0[0], p0[1], 0]))
                else:
                    p0 = position(p_first)
                    m0 = mbs.AddMarker(
                        eii.MarkerBodyPosition(bodyNumber=bodies[p_first.body], localPosition=[p_first.s_m, 0, 0])
                    )
                d = p1 - p0  # reference offset: the spring is unstressed in the unloaded reference
                mbs.AddObject(
                    eii.ObjectConnectorCartesianSpringDamper(
                        markerNumbers=[m0, m1],
                        stiffness=[0.0, sus.stiffness_n_per_m, 0.0],
                        damping=[0.0, sus.damping_n_s_per_m, 0.0],
                        offset=[float(d[0]), float(d[1]), 0.0],
                    )
                )

            contacts: list[exu.ObjectIndex] = []
            for i, contact in enumerate(layout.contacts):
                mw = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=nodes[contact.wheelset], coordinate=0))
                wheel = WheelContact(
                    # the wheel enters the rail's dip at V t = s_i + x_r (s + 0.0 == s exactly)
                    offset_m=track.wheel_offsets_m[i] + (rail.start_m if rail is not None else 0.0),
                    speed_m_s=speed_m_s,
                    depth_m=depth,
                    wavelength_m=rail.wavelength_m if rail is not None else 1.0,
                    hertz_coefficient=params.hertz_coefficient,
                )
                if contact_function == "linear":
                    assert linear_contact is not None
                    k, offset = linear_spring_coefficients(
                        linear_contact.static_force_n[i],
                        linear_contact.static_compression_m[i],
                        linear_contact.tangent_stiffness_n_per_m[i],
                    )
                    co = mbs.AddObject(
                        eii.ObjectConnectorCoordinateSpringDamper(
                            markerNumbers=[ground_coordinate, mw], stiffness=k, offset=offset
                        )
                    )
                else:
                    co = mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(markerNumbers=[ground_coordinate, mw]))
                    uf = contact_user_function(
                        mbs, co, contact_function, self._profile_wheel(track, i, speed_m_s, params) if profile
                        else wheel, segments=self._segments, index=i)
                    self._keep_alive.append(uf)
                    mbs.SetObjectParameter(co, "springForceUserFunction", uf)
                contacts.append(co)
            copies.append((nodes, contacts))

        mbs.Assemble()
        handles = []
        for nodes, contacts in copies:
            coords: list[int] = []
            for b in layout.bodies:
                ltg = list(mbs.systemData.GetNodeLTGODE2(nodes[b.name]))
                coords += [ltg[1], ltg[2]] if is_rigid(b) else [ltg[0]]
            handles.append(_CopyHandles(coordinates=tuple(coords), contacts=tuple(contacts)))
        self._handles = tuple(handles)
        self._index = np.array([h.coordinates for h in handles], dtype=int)  # (k, n_dof)
        self.n_ode2 = int(mbs.systemData.ODE2Size())

    @staticmethod
    def _profile_wheel(track: RandomTrack, i: int, speed_m_s: float, params: WagonParameters) -> ProfileWheel:
        """Wheel ``i`` on the random track's stored profile (its rail's grid values, as the reference reads them)."""
        return ProfileWheel(
            offset_m=track.wheel_offsets_m[i],
            speed_m_s=speed_m_s,
            dx_m=track.profile.dx_m,
            values_m=track.profile.rail_m(track.wheel_rails[i]),
            hertz_coefficient=params.hertz_coefficient,
        )

    def contact_forces(self) -> np.ndarray:
        """Wheel-rail forces [N] of the current state as Exudyn computes them, shape (k, n_wheels).

        The connector's force is ``-F_w`` (it returns minus the force it applies to the wheelset).
        """
        out = np.empty((self.n_copies, self.layout.n_wheels))
        for j, h in enumerate(self._handles):
            for i, co in enumerate(h.contacts):
                out[j, i] = -float(self.mbs.GetObjectOutput(co, exu.OutputVariableType.Force))
        return out
