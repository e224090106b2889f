"""One builder for the Exudyn vertical wagons: bodies, suspensions and wheel contacts from the layout.

:class:`WagonSystem` walks the layout (its bodies, then its suspensions, then its contacts, in the layout's
order, once per copy) and asks its family for the Exudyn items of each piece:

* :class:`mbs_models.exudyn.planar.PlanarSystem`: a 2D rigid body or a 1D mass per body in the layout's plane,
  a coordinate spring-damper at each wheelset coordinate (docs/model.md §2.1-2.2);
* :class:`mbs_models.exudyn.spatial.SpatialSystem`: a 3D rigid body per body, a Cartesian
  spring-damper at each wheel's contact point (docs/model.md §2.5).

What both share is here, once: the ground, each wheel's Hertz law from the track (its cosine rail, or its rail
of the random track's stored profile, docs/model.md §3.3) as the contact connector's user function, the
linearised contact of ``contact_function="linear"``, the copies' coordinates after assembly and the wheel
forces. Several independent copies of the wagon live in one system (no item couples them), so one integration
carries a state and its perturbations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from mbs_models.exudyn.contact import (
    CONTACT_FUNCTIONS,
    ProfileSegments,
    ProfileWheel,
    WheelContact,
    contact_user_function,
    linear_spring_coefficients,
)
from mbs_models.exudyn.copies import ExudynCopies
from wagon.layout import Contact, Layout, LayoutBody, Suspension
from wagon.parameters import WagonParameters
from wagon.track import CosineRail, CosineTrack, RandomTrack

WagonTrack = CosineTrack | RandomTrack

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


@dataclass(frozen=True)
class LinearContact:
    """Static force, compression and tangent stiffness of each wheel, for ``contact_function="linear"``."""

    static_force_n: tuple[float, ...]
    static_compression_m: tuple[float, ...]
    tangent_stiffness_n_per_m: tuple[float, ...]


@dataclass(frozen=True)
class Ground:
    """The ground's object (for body-position markers) and a marker on a ground coordinate."""

    object: exu.ObjectIndex
    coordinate: exu.MarkerIndex


@dataclass(frozen=True)
class BuiltBody:
    """Exudyn items of one wagon body: its node, its object, and where its coordinates sit in the node."""

    node: exu.NodeIndex
    object: exu.ObjectIndex
    coordinate_index: tuple[int, ...]  # the node's ODE2 coordinate of each of the body's coordinates, state order


@dataclass(frozen=True)
class _CopyHandles:
    """Exudyn indices of one wagon copy (they never leave this package)."""

    coordinates: tuple[int, ...]  # global ODE2 index of each DOF, in state order
    contacts: tuple[exu.ObjectIndex, ...]


class WagonSystem(ExudynCopies):
    """An assembled Exudyn system holding ``n_copies`` independent wagons of ``layout`` (module docstring).

    Owns the ``SystemContainer``, the ``MainSystem`` and the symbolic functions' expression trees (which must
    outlive the system). Built fresh for each computation, so nothing mutable survives between model calls.

    A family implements the hooks: :meth:`check`, :meth:`signs`, :meth:`rails`, :meth:`add_body`,
    :meth:`add_suspension`, :meth:`add_contact_connector` and :meth:`wheel_force`, and sets
    :attr:`VERTICAL_CONTACT` and :attr:`TAG`; it may override :meth:`inverts_mass_per_body`.
    """

    #: The wheel's law on the vertical components of a Cartesian spring-damper (True) or on a coordinate
    #: spring-damper (False): ``contact_user_function``'s ``vertical``.
    VERTICAL_CONTACT: ClassVar[bool]
    #: Prefix of the names of the random track's symbolic variables, unique per system with ``id(self)``.
    TAG: ClassVar[str]

    def __init__(
        self,
        params: WagonParameters,
        layout: Layout,
        track: WagonTrack,
        *,
        n_copies: int,
        contact_function: str,
        speed_m_s: float,
        flat_track: bool,
        linear_contact: LinearContact | None = None,
    ) -> None:
        if contact_function not in CONTACT_FUNCTIONS:
            raise ValueError(f"contact_function: expected {', '.join(CONTACT_FUNCTIONS)}, got {contact_function!r}")
        if contact_function == "linear" and linear_contact is None:
            raise ValueError("contact_function='linear' needs the static contact state (linear_contact)")
        self.check(layout, track)
        self.layout = layout
        self.n_dof = layout.n_dof
        #: Whether Exudyn's explicit solvers may invert this system's mass matrix body by body
        #: (``mbs_models.exudyn.solver.dynamic_settings``).
        self.mass_inverse_per_body = self.inverts_mass_per_body(layout)
        #: Our sign of each DOF against Exudyn's, in state order.
        self.coordinate_signs = self.signs(layout)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self._keep_alive: list[object] = []
        mbs = self.mbs
        ground_object = mbs.AddObject(eii.ObjectGround())
        ground_node = mbs.AddNode(eii.NodePointGround())
        ground = Ground(ground_object, mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0)))
        # flat track (statics, linearisation) is the cosine law at depth 0 on either kind of track
        profile = isinstance(track, RandomTrack) and not flat_track
        rails = None if isinstance(track, RandomTrack) else self.rails(layout, track)
        # each wheel's law, the same in every copy: its rail of the stored profile, or its cosine rail
        laws: tuple[WheelContact | ProfileWheel, ...] = tuple(
            self._profile_wheel(track, i, speed_m_s, params) if profile
            else self._cosine_wheel(track, i, None if rails is None else rails[i], speed_m_s, flat_track, params)
            for i in range(layout.n_wheels)
        )
        self._segments: ProfileSegments | None = None
        if profile and contact_function == "symbolic":
            self._segments = ProfileSegments(laws, tag=f"{self.TAG}{id(self):x}")
            mbs.SetPreStepUserFunction(self._segments.pre_step)
            self._keep_alive.append(self._segments)
        heights = reference_heights_m(params)
        gravity = params.environment.gravity_m_per_s2

        copies: list[tuple[dict[str, BuiltBody], list[exu.ObjectIndex]]] = []
        for _ in range(n_copies):
            bodies = {b.name: self.add_body(b, heights[b.role], gravity, ground) for b in layout.bodies}
            for sus in layout.suspensions:
                self.add_suspension(sus, bodies, heights, ground)
            contacts: list[exu.ObjectIndex] = []
            for i, contact in enumerate(layout.contacts):
                if contact_function == "linear":
                    assert linear_contact is not None
                    co = self.add_contact_connector(contact, bodies, heights, ground, linear_spring_coefficients(
                        linear_contact.static_force_n[i],
                        linear_contact.static_compression_m[i],
                        linear_contact.tangent_stiffness_n_per_m[i],
                    ))
                else:
                    co = self.add_contact_connector(contact, bodies, heights, ground, None)
                    uf = contact_user_function(mbs, co, contact_function, laws[i], segments=self._segments, index=i,
                                               vertical=self.VERTICAL_CONTACT)
                    self._keep_alive.append(uf)
                    mbs.SetObjectParameter(co, "springForceUserFunction", uf)
                contacts.append(co)
            copies.append((bodies, contacts))

        mbs.Assemble()
        handles = []
        for bodies, contacts in copies:
            coords: list[int] = []
            for b in layout.bodies:
                ltg = list(mbs.systemData.GetNodeLTGODE2(bodies[b.name].node))
                coords += [ltg[i] for i in bodies[b.name].coordinate_index]
            handles.append(_CopyHandles(coordinates=tuple(coords), contacts=tuple(contacts)))
        self._handles = tuple(handles)
        self._index = np.array([h.coordinates for h in handles], dtype=int)  # (k, n_dof)
        self.n_ode2 = int(mbs.systemData.ODE2Size())

    @staticmethod
    def inverts_mass_per_body(layout: Layout) -> bool:
        """Whether the bodies' mass matrices may be inverted one by one: yes, unless a family adds an item that
        couples mass across a node's coordinates outside its body (``mbs_models.exudyn.solver.dynamic_settings``)."""
        return True

    def _cosine_wheel(self, track: WagonTrack, i: int, rail: CosineRail | None, speed_m_s: float, flat_track: bool,
                      params: WagonParameters) -> WheelContact:
        """Contact ``i`` on its cosine ``rail`` (``None``: a random track on flat ground, the law at depth 0)."""
        return WheelContact(
            # the wheel enters its rail's dip at V t = s_i + x_r (s + 0.0 == s exactly); the random section
            # starts at x = 0 (flat_track: the law at depth 0)
            offset_m=track.wheel_offsets_m[i] + (rail.start_m if rail is not None else 0.0),
            speed_m_s=speed_m_s,
            depth_m=0.0 if flat_track or rail is None else rail.depth_m,
            wavelength_m=rail.wavelength_m if rail is not None else 1.0,
            hertz_coefficient=params.hertz_coefficient,
            hertz_scale=self.layout.contacts[i].hertz_scale,
        )

    def _profile_wheel(self, track: RandomTrack, i: int, speed_m_s: float, params: WagonParameters) -> ProfileWheel:
        """Contact ``i`` on its rail of the random track's stored profile (the grid values the reference reads)."""
        return ProfileWheel(
            offset_m=track.wheel_offsets_m[i],
            speed_m_s=speed_m_s,
            dx_m=track.profile.dx_m,
            values_m=track.profile.rail_m(track.wheel_rails[i]),
            hertz_coefficient=params.hertz_coefficient,
            hertz_scale=self.layout.contacts[i].hertz_scale,
        )

    def contact_forces(self) -> np.ndarray:
        """Wheel-rail forces [N] of the current state as Exudyn computes them, shape (k, n_wheels)."""
        out = np.empty((self.n_copies, self.layout.n_wheels))
        for j, h in enumerate(self._handles):
            for i, co in enumerate(h.contacts):
                out[j, i] = self.wheel_force(self.mbs.GetObjectOutput(co, exu.OutputVariableType.Force))
        return out

    # -- the family's hooks ------------------------------------------------------------------------------------

    @staticmethod
    def check(layout: Layout, track: WagonTrack) -> None:
        """``ValueError`` unless this family can build ``layout`` under ``track``."""
        raise NotImplementedError

    @staticmethod
    def signs(layout: Layout) -> np.ndarray:
        """Our coordinate over Exudyn's, for each DOF in state order, shape (n_dof,)."""
        raise NotImplementedError

    @staticmethod
    def rails(layout: Layout, track: CosineTrack) -> tuple[CosineRail, ...]:
        """The cosine rail each contact runs on."""
        raise NotImplementedError

    def add_body(self, body: LayoutBody, height_m: float, gravity: float, ground: Ground) -> BuiltBody:
        """The body's node and object, its weight, and whatever holds the coordinates it lacks."""
        raise NotImplementedError

    def add_suspension(
        self, sus: Suspension, bodies: dict[str, BuiltBody], heights: dict[str, float], ground: Ground
    ) -> None:
        """The spring-damper between the suspension's two points (or a point and the ground)."""
        raise NotImplementedError

    def add_contact_connector(
        self, contact: Contact, bodies: dict[str, BuiltBody], heights: dict[str, float], ground: Ground,
        linear: tuple[float, float] | None,
    ) -> exu.ObjectIndex:
        """The wheel's connector to ground: the linear spring ``(k, offset)``, or one whose law is set after."""
        raise NotImplementedError

    @staticmethod
    def wheel_force(output: object) -> float:
        """The wheel-rail force [N] from the contact connector's ``Force`` output."""
        raise NotImplementedError
