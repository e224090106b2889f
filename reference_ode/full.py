"""The reference's form of a spatial layout (the full 3D wagon, docs/model.md §2.5): indices, matrices, system.

A layout whose bodies roll or whose points lie off the centre line (``y != 0``) is built here instead of
by the planar :mod:`reference_ode.matrices`. Each body has up to three coordinates ``(z, theta, phi)``
(bounce, pitch, roll); a point ``(s, y)`` of it moves down by

- paper (small-angle) kinematics: ``u = z + s theta + y phi``;
- exact kinematics (roll then pitch, ``R = R_x(phi) R_y(theta)``): ``u = z + s sin(theta) cos(phi) + y sin(phi)``.

The equations of motion are Lagrange's equations of these constrained rigid bodies. Their kinetic energy
is ``T = 1/2 m z'^2 + 1/2 (I_x cos^2 theta + I_z sin^2 theta) phi'^2 + 1/2 I_y theta'^2`` (body-frame angular
velocity ``(phi' cos theta, theta', phi' sin theta)`` up to signs, inertia tensor diagonal in body axes), so
the mass matrix is diagonal with the configuration-dependent roll entry
``M_phi = I_x cos^2 theta + I_z sin^2 theta``, and the velocity terms are

    I_y theta'' + (I_x - I_z) sin theta cos theta phi'^2 = Q_theta
    M_phi phi'' + 2 (I_z - I_x) sin theta cos theta theta' phi' = Q_phi

with ``Q`` the generalized forces of gravity, the suspensions and the contacts (``Q_j = -F du/dq_j`` for a
downward compression force ``F`` at a point moving down by ``u``). With paper kinematics ``M`` is constant
(``M_phi = I_x``) and there are no velocity terms: ``M q'' + C q' + K q = F_g - H F_w`` with the matrices of
:func:`assemble_full`. The derivation is checked against ``sympy.physics.mechanics`` in
tests/test_full_reference.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reference_ode import full_kernels
from reference_ode.matrices import Matrices
from wagon.layout import Layout, Point
from wagon.parameters import WagonParameters
from wagon.track import CosineTrack, RandomTrack, Track

#: The coordinates of a body, in the order of a row of :attr:`FullTopology.body_dof`.
COORDS = ("z", "pitch", "roll")


@dataclass(frozen=True)
class FullTopology:
    """A spatial layout as coordinate indices and parameters (all arrays read-only).

    Attributes
    ----------
    model : str
    n_dof : int
    body_names : tuple of str
    body_dof : ndarray of int64, shape (nb, 3)
        ``q`` indices of each body's ``(z, pitch, roll)``, -1 where absent.
    body_par : ndarray, shape (nb, 4)
        Mass [kg] and pitch, roll, yaw inertias [kg m^2] about the centre of mass.
    el_dof : ndarray of int64, shape (ne, 6)
        Per suspension: ``(z, pitch, roll)`` of the upper body, then of the lower one (-1: absent or ground).
    el_par : ndarray, shape (ne, 6)
        Per suspension: ``(s_a, y_a, s_b, y_b, k, c)`` [m, m, m, m, N/m, N s/m].
    wheel_dof : ndarray of int64, shape (nw, 3)
        ``(z, pitch, roll)`` of each contact's wheelset.
    wheel_par : ndarray, shape (nw, 3)
        ``(s, y, hertz_scale)`` of each contact point.
    """

    model: str
    n_dof: int
    body_names: tuple[str, ...]
    body_dof: np.ndarray
    body_par: np.ndarray
    el_dof: np.ndarray
    el_par: np.ndarray
    wheel_dof: np.ndarray
    wheel_par: np.ndarray


def _dofs(lay: Layout, point: Point) -> list[int]:
    if point.is_ground:
        return [-1, -1, -1]
    return [lay.dof_index(point.body, c) for c in COORDS]


def topology_of(lay: Layout) -> FullTopology:
    """The index form of a spatial layout, in the layout's order (bodies, suspensions, contacts)."""
    lay.check_supported("the reference engine (3D equations)", coordinates=COORDS)
    body_dof = np.array([[lay.dof_index(b.name, c) for c in COORDS] for b in lay.bodies], dtype=np.int64)
    body_par = np.array(
        [[b.mass_kg, b.pitch_inertia_kg_m2, b.roll_inertia_kg_m2, b.yaw_inertia_kg_m2] for b in lay.bodies], dtype=float
    )
    el_dof = np.array([_dofs(lay, s.upper) + _dofs(lay, s.lower) for s in lay.suspensions], dtype=np.int64)
    el_par = np.array(
        [
            # the ground has no coordinates: its point's position never enters the equations
            [s.upper.s_m, s.upper.y_m, 0.0 if s.lower.is_ground else s.lower.s_m,
             0.0 if s.lower.is_ground else s.lower.y_m, s.stiffness_n_per_m, s.damping_n_s_per_m]
            for s in lay.suspensions
        ],
        dtype=float,
    ).reshape(len(lay.suspensions), 6)
    el_dof = el_dof.reshape(len(lay.suspensions), 6)
    wheel_dof = np.array([_dofs(lay, c.point) for c in lay.contacts], dtype=np.int64).reshape(len(lay.contacts), 3)
    wheel_par = np.array([[c.point.s_m, c.point.y_m, c.hertz_scale] for c in lay.contacts], dtype=float).reshape(
        len(lay.contacts), 3
    )
    for a in (body_dof, body_par, el_dof, el_par, wheel_dof, wheel_par):
        a.setflags(write=False)
    return FullTopology(lay.kind, lay.n_dof, tuple(b.name for b in lay.bodies), body_dof, body_par, el_dof, el_par,
                        wheel_dof, wheel_par)


def _direction(n: int, dofs: np.ndarray, s: float, y: float, sign: float, w: np.ndarray) -> None:
    """Add ``sign`` times the small-angle gradient of ``u = z + s theta + y phi`` to ``w``."""
    for dof, lever in zip(dofs, (1.0, s, y), strict=True):
        if dof >= 0:
            w[dof] += sign * lever


def assemble_full(topo: FullTopology, gravity_m_per_s2: float) -> Matrices:
    """The small-angle ``M, C, K, H, F_g`` of a spatial topology (paper kinematics).

    ``M = diag(m, I_y, I_x)`` per body; each suspension adds ``k w w^T`` to ``K`` and ``c w w^T`` to ``C``
    with ``w`` the gradient of its compression; column ``i`` of ``H`` is ``hertz_scale``-free: the gradient
    of contact ``i``'s compression (1 on its wheelset's ``z``, ``y_i`` on its roll), so that ``H F_w`` is
    the contacts' generalized force for wheel forces ``F_w``.
    """
    n = topo.n_dof
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    Fg = np.zeros(n)
    for dofs, (mass, pitch, roll, _yaw) in zip(topo.body_dof, topo.body_par, strict=True):
        M[dofs[0], dofs[0]] = mass
        Fg[dofs[0]] = mass * gravity_m_per_s2
        if dofs[1] >= 0:
            M[dofs[1], dofs[1]] = pitch
        if dofs[2] >= 0:
            M[dofs[2], dofs[2]] = roll
    for dofs, (s_a, y_a, s_b, y_b, k, c) in zip(topo.el_dof, topo.el_par, strict=True):
        w = np.zeros(n)
        _direction(n, dofs[:3], s_a, y_a, 1.0, w)
        _direction(n, dofs[3:], s_b, y_b, -1.0, w)
        K += k * np.outer(w, w)
        C += c * np.outer(w, w)
    H = np.zeros((n, topo.wheel_dof.shape[0]))
    for i, (dofs, (s, y, _scale)) in enumerate(zip(topo.wheel_dof, topo.wheel_par, strict=True)):
        _direction(n, dofs, s, y, 1.0, H[:, i])
    for a in (M, C, K, H, Fg):
        a.setflags(write=False)
    return Matrices(M=M, C=C, K=K, H=H, Fg=Fg)


def rails_of(track: Track, *, flat: bool) -> dict:
    """The :class:`full_kernels.FullSystem` fields of the forcing: each wheel on its own rail.

    Cosine track: each wheel's entry offset ``s_i + x_r`` [m] and depth [m] on its rail, and the common
    wavelength [m]; the compiled kernels evaluate :func:`wagon.track.irregularity` per wheel. Random track:
    the stored profile's left and right rails as the rows of ``table`` and each wheel's row in ``wheel_rail``;
    the kernels evaluate :func:`wagon.track.profile_irregularity` on them (the same values
    :meth:`wagon.random_track.TrackProfile.rail_m` gives Exudyn). Every wheel must read the left or the right
    rail (a spatial model has no centre-line wheel); cosine rails must share one wavelength (a periodic
    forcing). ``flat=True`` zeroes the depths or the table.
    """
    if not isinstance(track, (CosineTrack, RandomTrack)):
        raise ValueError(
            f"track.kind: the reference engine's full model runs the cosine or the random track, got {track.kind!r}"
        )
    if any(r not in ("left", "right") for r in track.wheel_rails):
        raise ValueError(f"track: a spatial model's wheels run on the left or right rail, got {track.wheel_rails!r}")
    n_wheels = len(track.wheel_rails)
    if isinstance(track, RandomTrack):
        rails = sorted(set(track.wheel_rails))
        table = np.array([track.profile.rail_m(r) for r in rails], dtype=float)
        return {
            # the random section starts at x = 0 on both rails: a wheel enters it at V t = s_i
            "offsets": np.asarray(track.wheel_offsets_m, dtype=float),
            "depths": np.zeros(n_wheels),
            "wavelength": 1.0,
            "track_kind": full_kernels.PROFILE,
            "table_dx": track.profile.dx_m,
            "table": np.zeros_like(table) if flat else table,
            "wheel_rail": np.array([rails.index(r) for r in track.wheel_rails], dtype=np.int64),
        }
    if track.left.wavelength_m != track.right.wavelength_m:
        raise ValueError("track: the reference engine's full model needs rails of one wavelength")
    named = {"left": track.left, "right": track.right}
    rails = [named[r] for r in track.wheel_rails]
    # a wheel at s_i on a rail starting at x_r enters it at V t = s_i + x_r (s + 0.0 == s exactly)
    offsets = np.array([s + r.start_m for s, r in zip(track.wheel_offsets_m, rails, strict=True)], dtype=float)
    depths = np.array([r.depth_m for r in rails], dtype=float)
    return {
        "offsets": offsets,
        "depths": np.zeros_like(depths) if flat else depths,
        "wavelength": float(track.left.wavelength_m),
        "track_kind": full_kernels.COSINE,
        "table_dx": 1.0,
        "table": np.zeros((1, 2)),
        "wheel_rail": np.zeros(n_wheels, dtype=np.int64),
    }


def system_of(
    topo: FullTopology, track: Track, params: WagonParameters, kinematics: str, *, flat: bool = False
) -> full_kernels.FullSystem:
    """The compiled description of a spatial topology under ``track`` (``flat=True``: flat rails)."""
    mats = assemble_full(topo, params.environment.gravity_m_per_s2)
    return full_kernels.FullSystem(
        kinematics=full_kernels.PAPER if kinematics == "paper" else full_kernels.EXACT,
        # M^-1 at q = 0: the static Newton iteration scales its residual by it (reference_ode.model)
        minv=1.0 / np.diag(mats.M),
        gravity=float(params.environment.gravity_m_per_s2),
        body_dof=np.ascontiguousarray(topo.body_dof),
        body_par=np.ascontiguousarray(topo.body_par),
        el_dof=np.ascontiguousarray(topo.el_dof),
        el_par=np.ascontiguousarray(topo.el_par),
        wheel_dof=np.ascontiguousarray(topo.wheel_dof),
        wheel_par=np.ascontiguousarray(topo.wheel_par),
        hertz_g=float(params.hertz_coefficient),
        **rails_of(track, flat=flat),
    )
