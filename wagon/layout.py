"""One physical description per model kind: bodies, coordinates, attachment points, suspensions, contacts.

A :class:`Layout` is frozen plain data built from :class:`~wagon.parameters.WagonParameters` by the kind's
builder in :data:`LAYOUT_BUILDERS` (docs/model.md §2). Everything else about a model kind derives from it:
the state names and ``n_dof`` (:attr:`Layout.dof_names`, in body order, each body's coordinates in its
order), the contact names and ``n_wheels``, and each wheel's offset along the track. Each engine builds
from the same layout in its own way (``reference_ode.matrices`` assembles ``M, C, K, H, F_g``;
``mbs_models.exudyn.planar`` creates bodies, markers and connectors); neither reads the other's matrices.

Geometry (docs/model.md §1.1): ``s`` is the longitudinal position, growing rearward; ``y`` is lateral,
positive to the left of a person facing the direction of travel; displacements are positive downward. A
point of a body has body coordinates ``(s, y)``: lever arms from the body's reference point, at its
height. With paper (small-angle) kinematics the point moves down by ``z + s theta + y phi``.

Registering a model kind is one entry in :data:`LAYOUT_BUILDERS`: a function ``params -> Layout``. The
engines then build it as far as their builders support the coordinates it uses (each engine's registry
entry lists the kinds it builds; an engine asked for a kind it does not build refuses it by name).

The full 3D wagon (``model = "full"``, 17 DOF, docs/model.md §2.5, :func:`full_layout`) is the half wagon
with ``("z", "pitch", "roll")`` on the car body and bogies and ``("z", "roll")`` on the wheelsets; every
planar suspension becomes a left and a right one (points at ``y = +b`` and ``y = -b``, half the
stiffness and damping each); every wheelset has two contacts ``contactN_left`` / ``contactN_right`` at
``y = +b_0`` / ``-b_0`` on the rails ``"left"`` / ``"right"`` with ``hertz_scale = 0.5`` (two wheels at
equal compression carry the planar wheelset force). Roll and yaw inertias come from the ``[carbody]``,
``[bogie]`` and ``[wheelset]`` keys, the lateral spacings from ``[geometry]``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from wagon.parameters import Lateral, WagonParameters, load_preset
from wagon.random_track import RAILS, Rail

Coordinate = Literal["x", "y", "z", "roll", "pitch", "yaw"]
#: The rigid-body coordinates a body may have (docs/model.md §1.1): longitudinal ``x`` (rearward), lateral ``y``
#: (to the left) and bounce ``z`` (downward) [m] of its reference point, and its roll (about the track's
#: direction), pitch (about the lateral axis) and yaw (about the vertical) [rad]. A body has any subset, in the
#: order its layout builder gives (the state order).
TRANSLATIONS: tuple[str, ...] = ("x", "y", "z")
ROTATIONS: tuple[str, ...] = ("roll", "pitch", "yaw")
COORDINATES: tuple[str, ...] = TRANSLATIONS + ROTATIONS

#: The direction a spring-damper acts in (docs/model.md §2): the vertical suspensions of the wagon, and the
#: lateral and longitudinal ones a model in the horizontal plane needs. A Cartesian spring-damper is one element
#: per direction.
Direction = Literal["vertical", "lateral", "longitudinal"]
DIRECTIONS: tuple[str, ...] = ("vertical", "lateral", "longitudinal")

#: Contact laws (docs/model.md §3.2): the normal law between wheel and rail, and the tangential one (creep).
#: ``"hertz"`` with loss of contact (§3.2); ``"constant-load"`` carries the wheel load ``N0`` whatever the motion
#: (the lateral kinds' knife-edge rails, §7.2). ``"creep"`` is Kalker's linear creep with Vermeulen-Johnson
#: saturation (§7.3).
NORMAL_LAWS: tuple[str, ...] = ("hertz", "constant-load")
TANGENTIAL_LAWS: tuple[str, ...] = ("none", "creep")


@dataclass(frozen=True)
class Plane:
    """A plane a planar layout may lie in (docs/model.md §2): each body's translation and rotation in it, the
    direction its spring-dampers act in, and whether gravity acts in it.

    The wagon's planar kinds lie in the vertical plane (bounce and pitch, vertical suspensions, weight); a model of
    lateral motion lies in the horizontal plane (lateral displacement and yaw, lateral spring-dampers, no weight).
    A planar engine builds either the same way: a point at lever arm ``s`` moves along the plane's direction by
    ``u + s theta`` (small angle) or ``u + s sin theta`` (exact).
    """

    name: str
    translation: str
    rotation: str
    direction: str
    gravity: bool


#: The planes a planar layout may lie in, the wagon's first.
PLANES: tuple[Plane, ...] = (
    Plane("vertical", "z", "pitch", "vertical", gravity=True),
    Plane("horizontal", "y", "yaw", "lateral", gravity=False),
)

#: What a planar engine builds, whichever plane a layout lies in: each plane's translation and rotation, and the
#: direction its spring-dampers act in.
PLANAR_COORDINATES: tuple[str, ...] = tuple(c for plane in PLANES for c in (plane.translation, plane.rotation))
PLANAR_DIRECTIONS: tuple[str, ...] = tuple(plane.direction for plane in PLANES)


def is_rotation(coordinate: str) -> bool:
    """Whether ``coordinate`` (of :data:`COORDINATES`) is an angle [rad] rather than a displacement [m]."""
    if coordinate not in COORDINATES:
        raise ValueError(f"coordinate: expected one of {COORDINATES}, got {coordinate!r}")
    return coordinate in ROTATIONS


def coordinate_of(state_name: str) -> str:
    """The coordinate of a state name ``<body>_<coordinate>`` (or its rate ``..._dot``), e.g. ``carbody_pitch``."""
    coordinate = state_name.removesuffix("_dot").rpartition("_")[2]
    if coordinate not in COORDINATES:
        raise ValueError(f"state name: expected '<body>_<coordinate>' with a coordinate of {COORDINATES}, "
                         f"got {state_name!r}")
    return coordinate

BodyRole = Literal["carbody", "bogie", "wheelset"]
BODY_ROLES: tuple[str, ...] = ("carbody", "bogie", "wheelset")


def _check_finite(path: str, value: float) -> float:
    value = float(value)
    if value != value or value in (float("inf"), float("-inf")):
        raise ValueError(f"{path}: expected a finite number, got {value!r}")
    return value


@dataclass(frozen=True)
class LayoutBody:
    """One rigid body and its generalized coordinates.

    Attributes
    ----------
    name : str
        The state-name prefix (``carbody``, ``bogie1``, ``wheelset2``, ...).
    role : {"carbody", "bogie", "wheelset"}
        What the body is (an engine may place or draw it by role).
    coordinates : tuple of :data:`COORDINATES`
        Its coordinates in state order (distinct, at least one); state names are ``f"{name}_{coordinate}"``.
    s_m : float
        Longitudinal position of its reference point (centre of mass) [m], rearward from the car body centre.
    mass_kg : float
    pitch_inertia_kg_m2, roll_inertia_kg_m2 : float
        About the centre of mass [kg m^2]: > 0 exactly when the body has that coordinate.
    yaw_inertia_kg_m2 : float
        About the centre of mass [kg m^2]: > 0 when the body has a yaw coordinate. Without one it is >= 0 for a
        body in pitch and roll (with exact kinematics it turns about its yaw axis too, docs/model.md §2.5) and
        0 otherwise.
    """

    name: str
    role: BodyRole
    coordinates: tuple[Coordinate, ...]
    s_m: float
    mass_kg: float
    pitch_inertia_kg_m2: float = 0.0
    roll_inertia_kg_m2: float = 0.0
    yaw_inertia_kg_m2: float = 0.0

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("body name: expected a non-empty name")
        if self.role not in BODY_ROLES:
            raise ValueError(f"body {self.name}: role expected one of {BODY_ROLES}, got {self.role!r}")
        coords = tuple(self.coordinates)
        valid = bool(coords) and all(c in COORDINATES for c in coords)
        if not valid or len(set(coords)) < len(coords):
            raise ValueError(f"body {self.name}: coordinates expected distinct ones of {COORDINATES}, got {coords}")
        object.__setattr__(self, "coordinates", coords)
        _check_finite(f"body {self.name}: s_m", self.s_m)
        if not float(self.mass_kg) > 0.0:
            raise ValueError(f"body {self.name}: mass_kg expected > 0, got {self.mass_kg!r}")
        for coordinate, inertia in (("pitch", self.pitch_inertia_kg_m2), ("roll", self.roll_inertia_kg_m2)):
            value = _check_finite(f"body {self.name}: {coordinate}_inertia_kg_m2", inertia)
            if (coordinate in coords) != (value > 0.0):
                raise ValueError(
                    f"body {self.name}: {coordinate}_inertia_kg_m2 expected > 0 exactly when the body has a "
                    f"{coordinate} coordinate, got {inertia!r}"
                )
        yaw = _check_finite(f"body {self.name}: yaw_inertia_kg_m2", self.yaw_inertia_kg_m2)
        if "yaw" in coords:
            if not yaw > 0.0:
                raise ValueError(f"body {self.name}: yaw_inertia_kg_m2 expected > 0 for a body with a yaw coordinate, "
                                 f"got {self.yaw_inertia_kg_m2!r}")
        elif yaw < 0.0 or (yaw > 0.0 and not ("pitch" in coords and "roll" in coords)):
            raise ValueError(
                f"body {self.name}: yaw_inertia_kg_m2 expected >= 0, and 0 unless the body has both pitch and roll, "
                f"got {self.yaw_inertia_kg_m2!r}"
            )

    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(f"{self.name}_{c}" for c in self.coordinates)


@dataclass(frozen=True)
class Point:
    """An attachment point: body coordinates ``(s, y)`` on ``body``, or a point of the fixed ground.

    Attributes
    ----------
    body : str or None
        Name of a :class:`LayoutBody`; ``None`` is the fixed ground (no coordinates).
    s_m : float
        Longitudinal lever arm from the body's reference point [m], rearward; for the ground, the
        absolute position ``s`` of the point.
    y_m : float
        Lateral lever arm [m], positive to the left; 0 for the planar kinds.
    """

    body: str | None
    s_m: float
    y_m: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "s_m", _check_finite("point s_m", self.s_m))
        object.__setattr__(self, "y_m", _check_finite("point y_m", self.y_m))

    @property
    def is_ground(self) -> bool:
        return self.body is None


@dataclass(frozen=True)
class Suspension:
    """A linear spring-damper between two points along one direction; unstressed in the unloaded reference.

    ``upper`` is on a body; ``lower`` is on another body or on the ground. Its compression is the displacement
    of ``upper`` minus that of ``lower`` along ``direction`` (downward, to the left or rearward) [m]. The
    wagon's suspensions are vertical, ``upper`` on the body above; a Cartesian spring-damper is one element per
    direction between the same points.
    """

    name: str
    upper: Point
    lower: Point
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    direction: Direction = "vertical"

    def __post_init__(self) -> None:
        if self.upper.is_ground:
            raise ValueError(f"suspension {self.name}: the upper point must be on a body")
        if self.direction not in DIRECTIONS:
            raise ValueError(f"suspension {self.name}: direction expected one of {DIRECTIONS}, got {self.direction!r}")
        for field, value in (("stiffness_n_per_m", self.stiffness_n_per_m),
                             ("damping_n_s_per_m", self.damping_n_s_per_m)):
            if not _check_finite(f"suspension {self.name}: {field}", value) >= 0.0:
                raise ValueError(f"suspension {self.name}: {field} expected >= 0, got {value!r}")


@dataclass(frozen=True)
class Contact:
    """One wheel-rail contact (docs/model.md §3.2).

    Attributes
    ----------
    name : str
        ``contact1 ...`` (planar), ``contact1_left ...`` (full).
    wheelset : str
        The wheelset body it acts on.
    point : Point
        The contact point on the wheelset, ``(0, 0)`` planar, ``(0, +-b_0)`` full.
    rail : {"vertical", "left", "right"}
        The rail profile the wheel runs on; ``"vertical"`` is the centre line ``(left + right) / 2``
        the planar kinds see.
    offset_m : float
        Distance of the wheel behind the leading wheelset along the track [m], >= 0 (docs/model.md §2.4).
    hertz_scale : float
        Factor on the Hertz law ``F = hertz_scale (delta / G)^(3/2)``: 1 planar, 1/2 for each of a
        full wheelset's two wheels.
    normal_law : {"hertz"}
        The normal force law (:data:`NORMAL_LAWS`), with the geometry above.
    tangential_law : {"none"}
        The tangential (creep) force law (:data:`TANGENTIAL_LAWS`): none in the vertical models.
    """

    name: str
    wheelset: str
    point: Point
    rail: Rail
    offset_m: float
    hertz_scale: float = 1.0
    normal_law: str = "hertz"
    tangential_law: str = "none"

    def __post_init__(self) -> None:
        if self.normal_law not in NORMAL_LAWS:
            raise ValueError(f"contact {self.name}: normal_law expected one of {NORMAL_LAWS}, got {self.normal_law!r}")
        if self.tangential_law not in TANGENTIAL_LAWS:
            raise ValueError(f"contact {self.name}: tangential_law expected one of {TANGENTIAL_LAWS}, got "
                             f"{self.tangential_law!r}")
        if self.point.body != self.wheelset:
            raise ValueError(f"contact {self.name}: the point must be on its wheelset {self.wheelset!r}")
        if self.rail not in RAILS:
            raise ValueError(f"contact {self.name}: rail expected one of {RAILS}, got {self.rail!r}")
        if not _check_finite(f"contact {self.name}: offset_m", self.offset_m) >= 0.0:
            raise ValueError(f"contact {self.name}: offset_m expected >= 0, got {self.offset_m!r}")
        if not _check_finite(f"contact {self.name}: hertz_scale", self.hertz_scale) > 0.0:
            raise ValueError(f"contact {self.name}: hertz_scale expected > 0, got {self.hertz_scale!r}")


@dataclass(frozen=True)
class Flange:
    """A wheelset's flange contact (docs/model.md §7.3): a dead-band lateral spring at the wheelset's centre.

    Its force on the wheelset is ``-k0 (y - delta)`` for ``y > delta``, ``-k0 (y + delta)`` for ``y < -delta`` and
    0 between, ``y`` the wheelset's lateral displacement; no yaw moment, no damping.
    """

    name: str
    wheelset: str
    stiffness_n_per_m: float
    clearance_m: float

    def __post_init__(self) -> None:
        if not _check_finite(f"flange {self.name}: stiffness_n_per_m", self.stiffness_n_per_m) >= 0.0:
            raise ValueError(f"flange {self.name}: stiffness_n_per_m expected >= 0, got {self.stiffness_n_per_m!r}")
        if not _check_finite(f"flange {self.name}: clearance_m", self.clearance_m) > 0.0:
            raise ValueError(f"flange {self.name}: clearance_m expected > 0, got {self.clearance_m!r}")


@dataclass(frozen=True)
class Observables:
    """The state names the analyses read a wagon by (docs/analyses.md), declared by its layout.

    Attributes
    ----------
    floor_bounce, floor_pitch : str
        The car body's bounce and pitch: the floor points' vertical motion (railway criteria, ride spectra).
    bogie_bounce : str
        The leading bogie's bounce: the paper's second reading beside the car body's (its figures, Rosenstein).
    """

    floor_bounce: str
    floor_pitch: str
    bogie_bounce: str


@dataclass(frozen=True)
class Layout:
    """A model kind as bodies (in state order), suspensions and contacts (leading wheel first).

    Validated at construction: unique names, every point on a known body, every contact on a
    wheelset body. The order of ``bodies``, ``suspensions`` and ``contacts`` is the order every
    engine builds in (the state order, the order of summation, the order of ``contact_forces``).
    """

    kind: str
    bodies: tuple[LayoutBody, ...]
    suspensions: tuple[Suspension, ...]
    contacts: tuple[Contact, ...]
    flanges: tuple[Flange, ...] = ()

    def __post_init__(self) -> None:
        for name in ("bodies", "suspensions", "contacts", "flanges"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        names = [b.name for b in self.bodies]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"layout {self.kind}: expected bodies with distinct names, got {names}")
        by_name = {b.name: b for b in self.bodies}
        for sus in self.suspensions:
            for point in (sus.upper, sus.lower):
                if point.body is not None and point.body not in by_name:
                    raise ValueError(f"layout {self.kind}: suspension {sus.name} names unknown body {point.body!r}")
        for f in self.flanges:
            body = by_name.get(f.wheelset)
            if body is None or body.role != "wheelset" or "y" not in body.coordinates:
                raise ValueError(f"layout {self.kind}: flange {f.name} expected on a wheelset in y, got {f.wheelset!r}")
        for group in ("suspensions", "contacts", "flanges"):
            items = [x.name for x in getattr(self, group)]
            if len(set(items)) != len(items):
                raise ValueError(f"layout {self.kind}: expected {group} with distinct names, got {items}")
        for c in self.contacts:
            body = by_name.get(c.wheelset)
            if body is None or body.role != "wheelset":
                raise ValueError(f"layout {self.kind}: contact {c.name} expected on a wheelset, got {c.wheelset!r}")

    # -- what derives from it ---------------------------------------------------------------
    @property
    def dof_names(self) -> tuple[str, ...]:
        """Generalized coordinates in state order (docs/model.md §1.3)."""
        return tuple(n for b in self.bodies for n in b.dof_names)

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def contact_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts)

    @property
    def n_wheels(self) -> int:
        return len(self.contacts)

    @property
    def wheel_offsets_m(self) -> tuple[float, ...]:
        """Each wheel's distance behind the leading wheelset [m], leading first."""
        return tuple(c.offset_m for c in self.contacts)

    @property
    def points(self) -> tuple[Point, ...]:
        """Every suspension end and contact point, in layout order."""
        return (*(p for sus in self.suspensions for p in (sus.upper, sus.lower)), *(c.point for c in self.contacts))

    @property
    def plane(self) -> Plane | None:
        """The :data:`PLANES` entry the layout lies in, or ``None`` when it is not planar.

        A layout lies in a plane when every body has the plane's translation (and at most its rotation besides),
        every spring-damper acts along the plane's direction and every point is on the centre line (``y = 0``).
        Its contacts are wheel-rail ones with one wheel per wheelset (``hertz_scale`` 1), which act vertically:
        only the vertical plane has them. The quarter and half wagons lie in the vertical plane; the full one in
        none.
        """
        if not all(p.y_m == 0.0 for p in self.points) or not all(c.hertz_scale == 1.0 for c in self.contacts):
            return None
        for plane in PLANES:
            if (all(plane.translation in b.coordinates and set(b.coordinates) <= {plane.translation, plane.rotation}
                    for b in self.bodies)
                    and all(s.direction == plane.direction for s in self.suspensions)
                    and (plane.gravity or not self.contacts)):
                return plane
        return None

    @property
    def is_planar(self) -> bool:
        """Whether the layout lies in one of :data:`PLANES` (:attr:`plane`)."""
        return self.plane is not None

    @property
    def weighted(self) -> bool:
        """Whether gravity acts along its bodies' motion: when a body moves vertically (``z``); a layout in the
        horizontal plane (the lateral kinds, a toy in ``y`` and yaw) has no weight to carry."""
        return any("z" in b.coordinates for b in self.bodies)

    def check_supported(self, engine: str, *, coordinates: tuple[str, ...], planar: bool = False,
                        directions: tuple[str, ...] = ("vertical",), normal_laws: tuple[str, ...] = ("hertz",),
                        tangential_laws: tuple[str, ...] = ("none",), flanges: bool = False) -> None:
        """``ValueError`` naming the first thing of this layout that ``engine``'s builder does not build.

        ``coordinates``, ``directions`` and the laws are what the builder supports; ``planar`` says it builds
        only a planar layout (:attr:`is_planar`). An engine calls this before it builds anything, so a layout it
        cannot build is refused by name rather than built wrong.
        """
        for b in self.bodies:
            extra = [c for c in b.coordinates if c not in coordinates]
            if extra:
                raise ValueError(f"model: {engine} supports bodies in {coordinates} only; the {self.kind} layout's "
                                 f"{b.name} has {tuple(extra)}")
        for sus in self.suspensions:
            if sus.direction not in directions:
                raise ValueError(f"model: {engine} supports {' and '.join(directions)} spring-dampers only; the "
                                 f"{self.kind} layout's {sus.name} is {sus.direction}")
        for c in self.contacts:
            if c.normal_law not in normal_laws or c.tangential_law not in tangential_laws:
                raise ValueError(f"model: {engine} supports contacts with normal laws {normal_laws} and tangential "
                                 f"laws {tangential_laws}; the {self.kind} layout's {c.name} has {c.normal_law!r} and "
                                 f"{c.tangential_law!r}")
        if self.flanges and not flanges:
            raise ValueError(f"model: {engine} builds no flange contact; the {self.kind} layout has "
                             f"{self.flanges[0].name}")
        if planar and not self.is_planar:
            raise ValueError(f"model: {engine} is planar; the {self.kind} layout lies in no plane of "
                             f"{tuple(p.name for p in PLANES)} (lateral points, wheel pairs, or bodies or "
                             "spring-dampers out of one plane)")

    @property
    def observables(self) -> Observables:
        """The wagon's readings (:class:`Observables`): the car body's bounce and pitch, the leading bogie's
        bounce; ``ValueError`` for a layout without a car body in bounce and pitch or a bogie in bounce."""
        carbody = next((b for b in self.bodies if b.role == "carbody"), None)
        bogie = next((b for b in self.bodies if b.role == "bogie"), None)
        if carbody is None or bogie is None or not {"z", "pitch"} <= set(carbody.coordinates) \
                or "z" not in bogie.coordinates:
            raise ValueError(f"layout {self.kind}: the wagon readings need a car body in z and pitch and a bogie in z")
        return Observables(f"{carbody.name}_z", f"{carbody.name}_pitch", f"{bogie.name}_z")

    def body(self, name: str) -> LayoutBody:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(f"layout {self.kind}: no body {name!r}")

    def dof_index(self, body: str, coordinate: str) -> int:
        """Index of ``body``'s ``coordinate`` in ``q``, or -1 when the body does not have it."""
        i = 0
        for b in self.bodies:
            if b.name == body:
                return i + b.coordinates.index(coordinate) if coordinate in b.coordinates else -1
            i += len(b.coordinates)
        raise KeyError(f"layout {self.kind}: no body {body!r}")


# -- the planar kinds (docs/model.md §2) --------------------------------------------------------


def _carbody(params: WagonParameters) -> LayoutBody:
    cb = params.carbody
    return LayoutBody("carbody", "carbody", ("z", "pitch"), 0.0, cb.mass_kg, cb.pitch_inertia_kg_m2)


def _planar(params: WagonParameters, kind: str, bogie_names: tuple[str, ...]) -> Layout:
    """The car body on ``bogie_names`` (at ``s = -l``, then ``+l``), each bogie on wheelsets at ``-L``, ``+L``.

    One bogie (quarter): the car body's second secondary at ``+l`` rests on fixed ground (docs/model.md §2.1).
    The wheel offsets are ``2 l j + (0 or 2 L)`` for bogie ``j = 0, 1`` (docs/model.md §2.4).
    """
    l = params.secondary_lever_arm_m
    L = params.primary_lever_arm_m
    k1, c1 = params.secondary.stiffness_n_per_m, params.secondary.damping_n_s_per_m
    k2, c2 = params.primary.stiffness_n_per_m, params.primary.damping_n_s_per_m
    bg, ws = params.bogie, params.wheelset
    bogie_s = (-l, l)[: len(bogie_names)]
    bogie_offset = (0.0, 2.0 * l)[: len(bogie_names)]
    bogies = tuple(
        LayoutBody(n, "bogie", ("z", "pitch"), s, bg.mass_kg, bg.pitch_inertia_kg_m2)
        for n, s in zip(bogie_names, bogie_s, strict=True)
    )
    wheelsets: list[LayoutBody] = []
    contacts: list[Contact] = []
    suspensions = [
        Suspension(f"secondary_{n}", Point("carbody", s), Point(n, 0.0), k1, c1)
        for n, s in zip(bogie_names, bogie_s, strict=True)
    ]
    if len(bogie_names) == 1:
        suspensions.append(Suspension("secondary_ground", Point("carbody", l), Point(None, l), k1, c1))
    for bogie, xb, offset in zip(bogie_names, bogie_s, bogie_offset, strict=True):
        for s, behind in ((-L, 0.0), (L, 2.0 * L)):
            name = f"wheelset{len(wheelsets) + 1}"
            wheelsets.append(LayoutBody(name, "wheelset", ("z",), xb + s, ws.mass_kg))
            suspensions.append(Suspension(f"primary_{name}", Point(bogie, s), Point(name, 0.0), k2, c2))
            contacts.append(Contact(f"contact{len(contacts) + 1}", name, Point(name, 0.0), "vertical", offset + behind))
    return Layout(kind, (_carbody(params), *bogies, *wheelsets), tuple(suspensions), tuple(contacts))


def quarter_layout(params: WagonParameters) -> Layout:
    """Quarter wagon (6 DOF): car body on the bogie at ``s = -l`` and on ground at ``+l``; bogie on two wheelsets."""
    return _planar(params, "quarter", ("bogie",))


def half_layout(params: WagonParameters) -> Layout:
    """Half wagon (10 DOF): car body on bogie1 at ``s = -l`` and bogie2 at ``+l``; each bogie on two wheelsets."""
    return _planar(params, "half", ("bogie1", "bogie2"))


def full_layout(params: WagonParameters) -> Layout:
    """Full 3D wagon (17 DOF, docs/model.md §2.5): the half wagon with a left and a right side.

    Bodies in the half wagon's order; the car body and bogies in ``(z, pitch, roll)``, the wheelsets in
    ``(z, roll)``. Each planar suspension of :func:`half_layout` becomes ``<name>_left`` at ``y = +b`` and
    ``<name>_right`` at ``y = -b`` with half its stiffness and damping (secondary ``b = b_s``, primary
    ``b = b_p``), so that equal compressions on both sides give the planar force. Wheelset ``N`` has
    ``contactN_left`` at ``(0, +b_0)`` on the left rail and ``contactN_right`` at ``(0, -b_0)`` on the right
    rail, each with ``hertz_scale = 1/2`` and the planar wheel's offset along the track.
    """
    geo = params.geometry
    half = half_layout(params)
    roles = {"carbody": params.carbody, "bogie": params.bogie}
    bodies = []
    for b in half.bodies:
        if b.role == "wheelset":
            bodies.append(LayoutBody(b.name, b.role, ("z", "roll"), b.s_m, b.mass_kg,
                                     roll_inertia_kg_m2=params.wheelset.roll_inertia_kg_m2))
        else:
            src = roles[b.role]
            bodies.append(LayoutBody(b.name, b.role, ("z", "pitch", "roll"), b.s_m, b.mass_kg, b.pitch_inertia_kg_m2,
                                     src.roll_inertia_kg_m2, src.yaw_inertia_kg_m2))
    sides = (("left", 1.0), ("right", -1.0))
    suspensions = []
    for sus in half.suspensions:
        # a primary suspension carries a bogie on a wheelset; every other one is a secondary
        primary = not sus.lower.is_ground and half.body(sus.lower.body).role == "wheelset"
        b = geo.primary_lateral_semi_spacing_m if primary else geo.secondary_lateral_semi_spacing_m
        for side, sign in sides:
            suspensions.append(Suspension(
                f"{sus.name}_{side}",
                Point(sus.upper.body, sus.upper.s_m, sign * b),
                Point(sus.lower.body, sus.lower.s_m, sign * b),
                0.5 * sus.stiffness_n_per_m,
                0.5 * sus.damping_n_s_per_m,
            ))
    contacts = [
        Contact(f"{c.name}_{side}", c.wheelset, Point(c.wheelset, 0.0, sign * geo.contact_half_gauge_m), side,
                c.offset_m, hertz_scale=0.5)
        for c in half.contacts
        for side, sign in sides
    ]
    return Layout("full", tuple(bodies), tuple(suspensions), tuple(contacts))


# -- the lateral kinds (docs/model.md §7) -------------------------------------------------------


def _lateral(params: WagonParameters, kind: str) -> Lateral:
    """The ``[lateral]`` section a lateral kind is built from; ``ValueError`` naming it when absent."""
    if params.lateral is None:
        raise ValueError(f"lateral: the {kind} model needs a [lateral] section (e.g. preset cooperrider), the "
                         f"parameter set {params.name!r} has none")
    return params.lateral


def _cartesian(name: str, upper: Point, lower: Point, lon: tuple[float, float],
               lat: tuple[float, float]) -> tuple[Suspension, Suspension]:
    """A Cartesian spring-damper between two points (docs/model.md §7.5): one element per direction in the
    horizontal plane, ``lon`` and ``lat`` each ``(stiffness, damping)``."""
    return (Suspension(f"{name}_longitudinal", upper, lower, *lon, direction="longitudinal"),
            Suspension(f"{name}_lateral", upper, lower, *lat, direction="lateral"))


def _wheelset_parts(lat: Lateral, name: str, s_m: float, frame: str | None, frame_s_m: float, offset_m: float
                    ) -> tuple[LayoutBody, list[Suspension], list[Contact], Flange]:
    """One wheelset at ``s_m`` (rearward) in ``(y, yaw)``: its two axlebox elements to ``frame`` (a body, or the
    moving frame for ``None``) at ``frame_s_m`` on it, its two creep contacts at ``(0, +-l)`` and its flange."""
    body = LayoutBody(name, "wheelset", ("y", "yaw"), s_m, lat.wheelset_mass_kg,
                      yaw_inertia_kg_m2=lat.wheelset_yaw_inertia_kg_m2)
    d = lat.primary_semi_spacing_m
    lon = (lat.primary_longitudinal_stiffness_n_per_m, lat.primary_longitudinal_damping_n_s_per_m)
    side_lat = (0.5 * lat.primary_lateral_stiffness_n_per_m, 0.5 * lat.primary_lateral_damping_n_s_per_m)
    suspensions: list[Suspension] = []
    contacts: list[Contact] = []
    number = name.removeprefix("wheelset")
    for side, sign in (("left", 1.0), ("right", -1.0)):
        lower = Point(frame, frame_s_m, sign * d) if frame is not None else Point(None, frame_s_m, sign * d)
        suspensions.extend(_cartesian(f"primary{number}_{side}", Point(name, 0.0, sign * d), lower, lon, side_lat))
        contacts.append(Contact(f"contact{number}_{side}", name, Point(name, 0.0, sign * lat.contact_half_gauge_m),
                                side, offset_m, normal_law="constant-load", tangential_law="creep"))
    flange = Flange(f"flange{number}", name, lat.flange_stiffness_n_per_m, lat.flange_clearance_m)
    return body, suspensions, contacts, flange


def wheelset_layout(params: WagonParameters) -> Layout:
    """One wheelset (2 DOF, docs/model.md §7.1): ``wheelset1`` in ``(y, yaw)`` on its primary suspension to the
    moving frame's points ``(0, +-d_p)``, with two creep contacts and a flange."""
    body, suspensions, contacts, flange = _wheelset_parts(_lateral(params, "wheelset"), "wheelset1", 0.0, None,
                                                          0.0, 0.0)
    return Layout("wheelset", (body,), tuple(suspensions), tuple(contacts), (flange,))


def bogie_layout(params: WagonParameters) -> Layout:
    """A Cooperrider-type bogie (6 DOF, docs/model.md §7.1): ``wheelset1`` leading at ``e = +a`` and ``wheelset2``
    at ``-a`` (``s = -a, +a`` rearward), then the frame ``bogie`` at the origin, all in ``(y, yaw)``.

    Each wheelset's axlebox elements join its points ``(0, +-d_p)`` to the frame's ``(e_j, +-d_p)``; the secondary
    elements join the frame's ``(0, +-d_s)`` to the car body's points above the bogie centre, fixed in the moving
    frame (the car body has no motion of its own).
    """
    lat = _lateral(params, "bogie")
    a = lat.semi_wheelbase_m
    bodies: list[LayoutBody] = []
    suspensions: list[Suspension] = []
    contacts: list[Contact] = []
    flanges: list[Flange] = []
    for name, s_m, offset in (("wheelset1", -a, 0.0), ("wheelset2", a, 2.0 * a)):
        body, sus, con, flange = _wheelset_parts(lat, name, s_m, "bogie", s_m, offset)
        bodies.append(body)
        suspensions.extend(sus)
        contacts.extend(con)
        flanges.append(flange)
    bodies.append(LayoutBody("bogie", "bogie", ("y", "yaw"), 0.0, lat.bogie_mass_kg,
                             yaw_inertia_kg_m2=lat.bogie_yaw_inertia_kg_m2))
    d = lat.secondary_semi_spacing_m
    lon = (lat.secondary_longitudinal_stiffness_n_per_m, lat.secondary_longitudinal_damping_n_s_per_m)
    side_lat = (0.5 * lat.secondary_lateral_stiffness_n_per_m, 0.5 * lat.secondary_lateral_damping_n_s_per_m)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        suspensions.extend(_cartesian(f"secondary_{side}", Point("bogie", 0.0, sign * d), Point(None, 0.0, sign * d),
                                      lon, side_lat))
    return Layout("bogie", tuple(bodies), tuple(suspensions), tuple(contacts), tuple(flanges))


LayoutBuilder = Callable[[WagonParameters], Layout]

#: The model kinds, each with its one layout builder: registering a kind is one entry here.
LAYOUT_BUILDERS: dict[str, LayoutBuilder] = {
    "quarter": quarter_layout,
    "half": half_layout,
    "full": full_layout,
    "wheelset": wheelset_layout,
    "bogie": bogie_layout,
}

#: The kinds of lateral dynamics (docs/model.md §7): built from the ``[lateral]`` section, which the others refuse.
LATERAL_KINDS: tuple[str, ...] = ("wheelset", "bogie")

#: The preset a kind's names and counts are read from when they cannot depend on values (:func:`kind_layout`):
#: a lateral kind needs a ``[lateral]`` section, which the default preset has not.
NAMING_PRESETS: dict[str, str] = {"wheelset": "cooperrider-wheelset", "bogie": "cooperrider"}

#: The model kinds every engine may build (engines list theirs in comparison.pipeline.registry).
MODEL_KINDS: tuple[str, ...] = tuple(LAYOUT_BUILDERS)


def layout(params: WagonParameters, kind: str) -> Layout:
    """The layout of model ``kind`` for ``params``; ``ValueError`` naming ``model`` for an unknown kind.

    Every engine builds its model from this, so it is where the Python API refuses parameters that are not a
    :class:`wagon.parameters.WagonParameters` (``TypeError`` naming ``params``; a dict or ``None`` once failed
    deep inside with an ``AttributeError``).
    """
    if not isinstance(params, WagonParameters):
        raise TypeError(
            f"params: expected a WagonParameters (wagon.parameters.load_preset, resolve_parameters), "
            f"got {type(params).__name__}"
        )
    try:
        builder = LAYOUT_BUILDERS[kind]
    except (KeyError, TypeError):
        raise ValueError(f"model: expected one of {tuple(LAYOUT_BUILDERS)}, got {kind!r}") from None
    if params.lateral is not None and kind not in LATERAL_KINDS:
        raise ValueError(f"lateral: the {kind} model has no lateral dynamics and refuses a [lateral] section (read by "
                         f"{' and '.join(LATERAL_KINDS)} only); parameter set {params.name!r} has one")
    built = builder(params)
    if built.kind != kind:
        raise ValueError(f"model: the builder of {kind!r} returned a layout of kind {built.kind!r}")
    return built


@functools.cache
def _naming_parameters(preset: str) -> WagonParameters:
    """The parameter set names and counts are read from: they depend on the structure, never on values."""
    return load_preset(preset)


def kind_layout(kind: str) -> Layout:
    """The layout of ``kind`` built from its naming preset (:data:`NAMING_PRESETS`, else the default one): for
    what does not depend on parameter values (state and contact names, ``n_dof``, ``n_wheels``)."""
    return layout(_naming_parameters(NAMING_PRESETS.get(kind, "paper")), kind)
