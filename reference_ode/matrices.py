"""The reference's compiled form of a layout, and the paper's matrices ``M, C, K, H, F_g`` (docs/model.md §2-§3).

The wagon is described once, by its kind's layout (:mod:`wagon.layout`); :func:`topology` turns it into
coordinate indices of bodies and spring-dampers, the small-angle matrices of the paper follow from it by
:func:`assemble`, and the exact-kinematics right-hand side uses the same list. A point at lever arm
``s`` on a body with coordinates ``(z, theta)`` moves down by ``s theta`` (paper) or ``s sin theta``
(exact); ``s`` grows rearward and the leading element is at ``s < 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wagon.layout import PLANAR_COORDINATES, PLANAR_DIRECTIONS, Layout, layout
from wagon.parameters import WagonParameters

#: Body index of the fixed ground in :class:`SpringDamper` (it has no coordinates).
GROUND = -1


@dataclass(frozen=True)
class RigidBody:
    """A body in its plane's translation (and rotation, when ``pitch_dof >= 0``): bounce and pitch in the vertical
    plane, lateral displacement and yaw in the horizontal one (:class:`wagon.layout.Plane`).

    Attributes
    ----------
    name : str
    z_dof : int
        Index of its translation [m] in ``q`` (bounce in the wagon).
    pitch_dof : int
        Index of its rotation [rad] in ``q``, or -1 for a body in translation only (a wheelset).
    mass_kg, pitch_inertia_kg_m2 : float
        Mass and the inertia of its rotation about the centre of mass (0 when ``pitch_dof < 0``).
    """

    name: str
    z_dof: int
    pitch_dof: int
    mass_kg: float
    pitch_inertia_kg_m2: float


@dataclass(frozen=True)
class SpringDamper:
    """A linear vertical spring-damper between a point of body ``a`` and a point of body ``b`` (or ground).

    Attributes
    ----------
    name : str
    body_a : int
        Index into :attr:`Topology.bodies` of the upper body.
    lever_a_m : float
        Lever arm ``s_a`` of the attachment point on ``a`` [m].
    body_b : int
        Index of the lower body, or :data:`GROUND`.
    lever_b_m : float
        Lever arm ``s_b`` on ``b`` [m] (0 for ground or a wheelset).
    stiffness_n_per_m, damping_n_s_per_m : float
    """

    name: str
    body_a: int
    lever_a_m: float
    body_b: int
    lever_b_m: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float


@dataclass(frozen=True)
class Topology:
    """Bodies, suspension elements and the wheelset coordinate of each wheel-rail contact, as indices."""

    model: str
    bodies: tuple[RigidBody, ...]
    elements: tuple[SpringDamper, ...]
    #: ``q`` index of the wheelset of each contact, leading first, shape (n_wheels,)
    wheel_dofs: tuple[int, ...]
    n_dof: int
    #: Whether gravity acts along the bodies' translation (the vertical plane; not the horizontal one)
    weighted: bool = True



def topology(params: WagonParameters, model: str) -> Topology:
    """The layout of ``model`` (:func:`wagon.layout.layout`) as coordinate indices, in the layout's order.

    Each body becomes a :class:`RigidBody` with its ``z`` and (if it has one) ``pitch`` index, each
    suspension a :class:`SpringDamper` from its upper body (``body_a``) to its lower body or
    :data:`GROUND` (``body_b``), each contact the ``z`` index of its wheelset. The order of bodies and
    elements is the layout's, so the order of summation in :func:`assemble` is fixed by it.

    Raises
    ------
    ValueError
        For an unknown kind, or a layout with coordinates, lateral points or wheel loads this
        engine's planar equations do not have (e.g. roll).
    """
    return topology_of(layout(params, model))


def topology_of(lay: Layout) -> Topology:
    """:func:`topology` of a given layout (see there)."""
    # each body's translation and rotation in its layout's plane (wagon.layout.PLANES: bounce and pitch in the
    # vertical plane, lateral displacement and yaw in the horizontal one)
    lay.check_supported("the reference engine (planar equations)", coordinates=PLANAR_COORDINATES, planar=True,
                        directions=PLANAR_DIRECTIONS)
    plane = lay.plane
    u, rot = plane.translation, plane.rotation
    index = {b.name: i for i, b in enumerate(lay.bodies)}
    bodies = tuple(
        RigidBody(
            b.name, lay.dof_index(b.name, u), lay.dof_index(b.name, rot), b.mass_kg,
            getattr(b, f"{rot}_inertia_kg_m2") if rot in b.coordinates else 0.0,
        )
        for b in lay.bodies
    )
    elements = tuple(
        SpringDamper(
            sus.name,
            index[sus.upper.body],
            sus.upper.s_m,
            GROUND if sus.lower.is_ground else index[sus.lower.body],
            # the ground has no coordinates: its point's position never enters the equations
            0.0 if sus.lower.is_ground else sus.lower.s_m,
            sus.stiffness_n_per_m,
            sus.damping_n_s_per_m,
        )
        for sus in lay.suspensions
    )
    wheel_dofs = tuple(lay.dof_index(c.wheelset, "z") for c in lay.contacts)
    return Topology(model=lay.kind, bodies=bodies, elements=elements, wheel_dofs=wheel_dofs, n_dof=lay.n_dof,
                    weighted=lay.weighted)


def element_direction(topo: Topology, element: SpringDamper) -> np.ndarray:
    """Small-angle direction ``w`` with ``Delta = w . q``, shape (n_dof,).

    ``Delta = (z_a + s_a theta_a) - (z_b + s_b theta_b)`` is the spring's
    compression [m] (positive when ``a`` moves down relative to ``b``).
    """
    w = np.zeros(topo.n_dof)
    a = topo.bodies[element.body_a]
    w[a.z_dof] += 1.0
    if a.pitch_dof >= 0:
        w[a.pitch_dof] += element.lever_a_m
    if element.body_b != GROUND:
        b = topo.bodies[element.body_b]
        w[b.z_dof] -= 1.0
        if b.pitch_dof >= 0:
            w[b.pitch_dof] -= element.lever_b_m
    return w


@dataclass(frozen=True)
class Matrices:
    """The paper's Eq. (1) matrices: ``M q'' + C q' + K q = F_g - H F_w``.

    Attributes
    ----------
    M, C, K : ndarray, shape (n_dof, n_dof)
        Mass [kg, kg m^2], damping [N s/m ...] and stiffness [N/m ...] matrices.
    H : ndarray, shape (n_dof, n_wheels)
        ``H[j, i] = 1`` when contact ``i`` acts on coordinate ``j`` (its wheelset).
    Fg : ndarray, shape (n_dof,)
        Weights ``m g`` [N] on translational rows, 0 on pitch rows.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    H: np.ndarray
    Fg: np.ndarray


def assemble(params: WagonParameters, model: str) -> Matrices:
    """Assemble ``M, C, K, H, F_g`` of ``model`` from its layout (small-angle kinematics).

    Each spring-damper adds ``k w w^T`` to ``K`` and ``c w w^T`` to ``C`` with
    ``w`` from :func:`element_direction`; the result is the paper's Eqs. (8)-(9)
    for the quarter model.
    """
    return assemble_topology(topology(params, model), params.environment.gravity_m_per_s2)


def assemble_topology(topo: Topology, gravity_m_per_s2: float) -> Matrices:
    """:func:`assemble` of a given topology (see there), in the order of its bodies and elements."""
    n = topo.n_dof
    g = gravity_m_per_s2
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    Fg = np.zeros(n)
    for body in topo.bodies:
        M[body.z_dof, body.z_dof] = body.mass_kg
        Fg[body.z_dof] = body.mass_kg * g if topo.weighted else 0.0
        if body.pitch_dof >= 0:
            M[body.pitch_dof, body.pitch_dof] = body.pitch_inertia_kg_m2
    for element in topo.elements:
        w = element_direction(topo, element)
        K += element.stiffness_n_per_m * np.outer(w, w)
        C += element.damping_n_s_per_m * np.outer(w, w)
    H = np.zeros((n, len(topo.wheel_dofs)))
    for i, dof in enumerate(topo.wheel_dofs):
        H[dof, i] = 1.0
    for a in (M, C, K, H, Fg):
        a.setflags(write=False)
    return Matrices(M=M, C=C, K=K, H=H, Fg=Fg)
