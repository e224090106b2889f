"""A wagon layout as a MuJoCo model (MJCF): bodies with exactly the layout's joints, sites at every force point.

Frame (docs/model.md §1.1, §2.5): MuJoCo's ``x`` is the longitudinal ``s`` (rearward), ``y`` the lateral one (to
the left) and ``z`` points down, a right-handed frame in which gravity is ``(0, 0, +g)`` and every coordinate of
the layout is a MuJoCo joint coordinate with the same sign and unit:

- ``z``: a slide joint along ``+z`` (down);
- ``roll``: a hinge about ``+x`` (the left side goes down);
- ``pitch``: a hinge about ``-y`` (the rear goes down).

A body with roll and pitch turns by roll, then pitch about the rolled lateral axis (``R = R_x(φ) R_y(θ)``,
§2.5): MuJoCo composes a body's joints in the order they are declared, so the hinges are declared roll first
whatever the layout's order of coordinates, and :attr:`Scene.qpos_index` maps the state order onto MuJoCo's.

Nothing else is in the model: no geometry, no contacts or constraints (disabled), no joint springs, damping or
armature, the explicit RK4 at a fixed step, no automatic reset of an unstable state (the engine reports it). The
suspensions and wheel-rail contacts are forces of the passive callback (:mod:`mbs_models.mujoco.forces`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mbs_models.mujoco.forces import ContactRow, SpringRow, compile_xml, pack
from wagon.layout import Layout, LayoutBody, Point
from wagon.parameters import WagonParameters
from wagon.track import CosineTrack, RandomTrack

#: The coordinates the vertical kinds' builder gives a body (the lateral kinds': mbs_models.mujoco.lateral).
COORDINATES: tuple[str, ...] = ("z", "roll", "pitch")
#: Each coordinate's joint (type, axis) in the frame above, in the order a body declares them: the slides first,
#: so that their axes stay the track's whatever the body's angles, then roll before pitch (docs/model.md §2.5:
#: ``R = R_x(φ) R_y(θ)``); yaw about the upward axis ``-z``, the leading end (at ``-x``) turning left (§7.1).
JOINTS: dict[str, tuple[str, str]] = {
    "y": ("slide", "0 1 0"), "z": ("slide", "0 0 1"),
    "roll": ("hinge", "1 0 0"), "pitch": ("hinge", "0 -1 0"), "yaw": ("hinge", "0 0 -1"),
}


def _principal_inertias(body: LayoutBody) -> tuple[float, float, float]:
    """``(I_roll, I_pitch, I_yaw)`` about the body axes [kg m^2] for MuJoCo's ``diaginertia``.

    MuJoCo's compiler wants three positive principal inertias that satisfy the triangle inequality. An axis
    about which the body cannot turn (not one of its coordinates, and yaw unless it has pitch and roll) has no
    inertia in the layout (0), and the body's angular velocity never has a component along it, so its value
    cannot enter the motion: it is given the body's largest inertia (1 kg m^2 for a body without rotation).
    """
    given = (body.roll_inertia_kg_m2, body.pitch_inertia_kg_m2, body.yaw_inertia_kg_m2)
    stand_in = max(max(given), 1.0)
    return tuple(float(i) if i > 0.0 else stand_in for i in given)  # type: ignore[return-value]


@dataclass(frozen=True)
class Scene:
    """A compiled wagon: the MJCF text, the state-to-qpos map and the callback's userdata template.

    Attributes
    ----------
    xml : str
    qpos_index : ndarray of int, shape (n_dof,)
        MuJoCo's index (``qpos`` and ``qvel`` alike: every joint has one coordinate) of each state coordinate.
    userdata : ndarray
        The force elements' tables (:func:`mbs_models.mujoco.forces.pack`), copied into every ``MjData``.
    """

    xml: str
    qpos_index: np.ndarray
    userdata: np.ndarray

    def model(self, step_s: float) -> mujoco.MjModel:
        """A fresh ``MjModel`` integrating with RK4 at the fixed step ``step_s`` [s]."""
        m = compile_xml(self.xml)
        m.opt.timestep = step_s
        return m

    def data(self, m: mujoco.MjModel) -> mujoco.MjData:
        d = mujoco.MjData(m)
        d.userdata[:] = self.userdata
        return d


class Points:
    """The force points of a model, each a site named in declaration order (``p0``, ``p1``, ...)."""

    def __init__(self) -> None:
        self.declared: list[tuple[str, Point]] = []

    def site(self, point: Point) -> str:
        name = f"p{len(self.declared)}"
        self.declared.append((name, point))
        return name


def mjcf(layout: Layout, points: Points, gravity_m_per_s2: float) -> str:
    """The MJCF of ``layout``'s bodies with exactly their coordinates as joints (:data:`JOINTS`) and ``points`` as
    sites, ``{nuserdata}`` left to fill in: the module docstring's model, for any kind."""
    lines = [
        f'<mujoco model="wagon-{layout.kind}">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="false"/>',
        '  <size nuserdata="{nuserdata}"/>',
        f'  <option integrator="RK4" gravity="0 0 {gravity_m_per_s2!r}">',
        '    <flag contact="disable" constraint="disable" autoreset="disable" warmstart="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    for name, point in points.declared:
        if point.is_ground:
            lines.append(f'    <site name="{name}" pos="{point.s_m!r} {point.y_m!r} 0"/>')
    for body in layout.bodies:
        lines.append(f'    <body name="{body.name}" pos="{body.s_m!r} 0 0">')
        for coordinate in (c for c in JOINTS if c in body.coordinates):
            kind, axis = JOINTS[coordinate]
            lines.append(f'      <joint name="{body.name}_{coordinate}" type="{kind}" axis="{axis}"/>')
        ixx, iyy, izz = _principal_inertias(body)
        lines.append(f'      <inertial pos="0 0 0" mass="{body.mass_kg!r}" diaginertia="{ixx!r} {iyy!r} {izz!r}"/>')
        for name, point in points.declared:
            if point.body == body.name:
                lines.append(f'      <site name="{name}" pos="{point.s_m!r} {point.y_m!r} 0"/>')
        lines.append("    </body>")
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines)


class Probe:
    """A draft MJCF compiled once to read MuJoCo's ids of its sites, bodies and joints."""

    def __init__(self, draft: str) -> None:
        self.model = compile_xml(draft.replace("{nuserdata}", "1"))

    def site(self, name: str) -> int:
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)

    def body(self, name: str | None) -> int:
        """A body's id; 0 (the world) for the ground (``None``)."""
        return 0 if name is None else mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)

    def dof(self, body: str, coordinate: str) -> int:
        """MuJoCo's index (``qpos`` and ``qvel`` alike: slides and hinges have one coordinate) of a coordinate."""
        return int(self.model.jnt_dofadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT,
                                                             f"{body}_{coordinate}")])

    def qpos_index(self, layout: Layout) -> np.ndarray:
        """:attr:`Scene.qpos_index` of ``layout``: MuJoCo's index of each state coordinate."""
        return np.array([self.dof(b.name, c) for b in layout.bodies for c in b.coordinates], dtype=np.intp)


def build_scene(params: WagonParameters, layout: Layout, track: CosineTrack | RandomTrack) -> Scene:
    """The MJCF of ``layout`` and the tables of its suspensions and contacts on ``track``."""
    g = params.environment.gravity_m_per_s2 if layout.weighted else 0.0
    points = Points()
    spring_sites = [(points.site(s.upper), points.site(s.lower)) for s in layout.suspensions]
    contact_sites = [points.site(c.point) for c in layout.contacts]
    draft = mjcf(layout, points, g)
    probe = Probe(draft)
    site_id = probe.site

    def body_id(point: Point) -> int:
        return probe.body(point.body)

    springs = tuple(
        SpringRow(site_id(up), body_id(s.upper), site_id(low), body_id(s.lower), s.stiffness_n_per_m,
                  s.damping_n_s_per_m)
        for s, (up, low) in zip(layout.suspensions, spring_sites, strict=True)
    )
    contacts = tuple(
        _contact_row(c.hertz_scale, offset, rail, track, site_id(name), body_id(c.point))
        for c, name, offset, rail in zip(layout.contacts, contact_sites, track.wheel_offsets_m, track.wheel_rails,
                                         strict=True)
    )
    dx = track.profile.dx_m if isinstance(track, RandomTrack) else 1.0
    userdata = pack(probe.model.nbody, probe.model.nsite, params.hertz_coefficient, dx, springs, contacts)
    return Scene(draft.replace("{nuserdata}", str(userdata.size)), probe.qpos_index(layout), userdata)


def _contact_row(scale: float, offset_m: float, rail: str, track: CosineTrack | RandomTrack, site: int,
                 body: int) -> ContactRow:
    """A contact's row with the rail it reads: the planar wheels the centre line, the full wagon's their side."""
    if isinstance(track, RandomTrack):
        return ContactRow(site, body, scale, offset_m, profile_m=np.asarray(track.profile.rail_m(rail), dtype=float))
    cosine = track.centre_line() if rail == "vertical" else {"left": track.left, "right": track.right}[rail]
    return ContactRow(site, body, scale, offset_m, cosine.start_m, cosine.depth_m, cosine.wavelength_m)
