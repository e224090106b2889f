"""The wagon's force elements in MuJoCo: one passive-force callback, evaluated at every Runge-Kutta stage.

MuJoCo's RK4 (``mj_RungeKutta``) evaluates the whole forward pipeline at each of its four stages, with ``d.time``
at the stage's time, and calls the global passive-force callback ``mjcb_passive`` inside it; a force written into
``qfrc_applied`` or ``xfrc_applied`` from outside the step would be held over the step instead. So every force
that is not MuJoCo's own (gravity, the rigid bodies' inertia) is computed here, per stage:

- each suspension of the layout: a linear spring-damper along the vertical between two body points (or a body
  point and the ground), compression ``Δ = u_upper - u_lower`` of the points' downward displacements and its rate
  (docs/model.md §3.1, §5);
- each wheel-rail contact: Hertz's law ``F = c (δ/G)^{3/2}`` for ``δ > 0``, else 0, ``δ`` the contact point's
  downward displacement minus the rail's dip under it (docs/model.md §3.2), the dip of the cosine rail or the
  stored random profile's linear interpolant (§3.3);
- the lateral kinds' (docs/model.md §7) Cartesian spring-dampers in the horizontal plane: between two points (or
  a point and the ground, fixed in the moving frame), zero free length, ``F = -(k (P_A - P_B) + c (V_A - V_B))``
  per direction (longitudinal, lateral) on ``A`` and its opposite on ``B`` (§7.4);
- each wheelset's creep law (§7.3): Kalker's linear creep forces with Vermeulen-Johnson saturation, the lateral
  resultant ``Y`` and the yaw moment ``M`` at its centre, and the flange's dead-band spring, at the speed
  ``V(t) = V0 - a (t - t_ramp)`` of the stage's time (the ramp method, docs/analyses.md §11.5).

Each family is a table in the userdata, found through a header slot holding its count and one holding its
offset; a kind's other families are empty (count 0), so the one callback serves every kind.

The laws are written here from docs/model.md, not imported from the other engines, so that MuJoCo's vote is
independent of theirs (tests/test_mujoco.py and tests/test_mujoco_lateral.py check them against ``wagon.contact``,
``wagon.track`` and ``wagon.creep``). The kinematics are MuJoCo's: each point's position is its site's
``site_xpos`` and its velocity the body's spatial velocity ``cvel`` moved to the point, and each force enters as a
body wrench in ``xfrc_applied``, which MuJoCo maps to generalized forces with its own Jacobians in the same stage.
The creep law's inputs are the wheelset's coordinates and rates (docs/model.md §7.3 defines it in them): the rates
are MuJoCo's ``qvel``; the pose is read from its forward kinematics, ``y`` the centre's lateral position
(``xipos``, the slide joint's coordinate exactly: the body sits on the centre line) and ``ψ`` the hinge's angle
from the body's quaternion ``xquat`` (about ``-z``: ``ψ = 2 atan2(-q_z, q_w)``, to round-off), because the pointer
of ``qpos`` cannot be told apart in ``mjData``: it is the first array of the struct's buffer, so the word
``buffer`` holds the same address (measured on 4.2.0; :func:`mjdata_word_offsets` refuses any word it does not
find exactly once).

The callback is a numba ``cfunc`` (a C function pointer, which MuJoCo calls without Python), compiled once and
cached. It reads its element tables from ``d.userdata`` (written by :func:`pack`), so one compiled function
serves every model kind and every copy. It reaches ``d``'s arrays through their pointers in the ``mjData``
struct, whose word offsets are those of the pinned MuJoCo (:data:`MJDATA_WORDS`); :func:`check_mjdata_layout`
verifies them on the installed library before the first use and refuses a library whose layout differs.
"""

from __future__ import annotations

import ctypes
import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import carray, cfunc, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

#: Word (8-byte) offsets of the ``mjData`` fields the callback reads, for MuJoCo 4.2.0: ``time`` from the struct's
#: start, the array pointers from ``time``. Found by :func:`mjdata_word_offsets` on probe models in which every
#: neighbouring array has a size of its own (arrays of size 0 share their neighbour's address).
MJDATA_WORDS: dict[str, int] = {
    "time": 20082,
    "qvel": 6,
    "xfrc_applied": 14,
    "userdata": 20,
    "xquat": 26,
    "xipos": 28,
    "site_xpos": 36,
    "subtree_com": 43,
    "cvel": 84,
}
TIME_WORD = MJDATA_WORDS["time"]
QVEL_WORD = TIME_WORD + MJDATA_WORDS["qvel"]
XFRC_WORD = TIME_WORD + MJDATA_WORDS["xfrc_applied"]
USERDATA_WORD = TIME_WORD + MJDATA_WORDS["userdata"]
XQUAT_WORD = TIME_WORD + MJDATA_WORDS["xquat"]
XIPOS_WORD = TIME_WORD + MJDATA_WORDS["xipos"]
SITE_XPOS_WORD = TIME_WORD + MJDATA_WORDS["site_xpos"]
SUBTREE_COM_WORD = TIME_WORD + MJDATA_WORDS["subtree_com"]
CVEL_WORD = TIME_WORD + MJDATA_WORDS["cvel"]
#: Words of ``mjData`` the callback views (enough to hold every pointer above).
MJDATA_SPAN = TIME_WORD + max(MJDATA_WORDS.values()) + 1

#: ``d.userdata[0]`` of a wagon's data: the callback leaves any other MuJoCo model in the process alone.
MAGIC = 7.31e13

# userdata header slots: the vertical families (springs, contacts) ...
H_MAGIC, H_SIZE, H_NBODY, H_NSITE, H_NSPRING, H_NCONTACT, H_SPEED, H_FLAT, H_HERTZ_G, H_DX = range(10)
H_SPRINGS, H_CONTACTS, H_FORCES = 10, 11, 12
# ... the speed law's rate and origin (V(t) = V0 - a (t - t_ramp), V0 in H_SPEED), the length of qvel, and the
# lateral families (Cartesian spring-dampers, wheelsets' creep and flange), each its count and table offset, and
# where the wheelsets' forces are recorded
H_DECELERATION, H_T_RAMP, H_NV = 13, 14, 15
H_NCARTESIAN, H_CARTESIANS, H_NWHEELSET, H_WHEELSETS, H_WHEELSET_FORCES = 16, 17, 18, 19, 20
HEADER = 21
SPRING_COLUMNS = 6  # upper site, upper body, lower site, lower body (0: the world), k [N/m], c [N s/m]
CONTACT_COLUMNS = 9  # site, body, Hertz scale, offset s_i [m], rail kind, start [m], depth [m], wavelength [m],
#                      or for a profile: first userdata index of its table, number of points
RAIL_COSINE, RAIL_PROFILE = 0.0, 1.0
CARTESIAN_COLUMNS = 8  # site A, body A, site B, body B (0: the world), k_x, c_x, k_y, c_y (MuJoCo's x and y)
WHEELSET_COLUMNS = 11  # body, qvel index of y, of yaw, r0 [m], l [m], conicity, f11 [N], f22 [N], mu N0 [N],
#                        flange stiffness k0 [N/m], clearance delta [m]
WHEELSET_OUTPUTS = 5  # F_x,L, F_x,R, F_y,L, F_y,R [N] (track axes: forward, left), the flange force [N]


@dataclass(frozen=True)
class SpringRow:
    """One vertical spring-damper: MuJoCo site and body ids of its two points (lower body 0: the ground)."""

    upper_site: int
    upper_body: int
    lower_site: int
    lower_body: int
    stiffness_n_per_m: float
    damping_n_s_per_m: float


@dataclass(frozen=True)
class ContactRow:
    """One Hertz contact at a wheel's site, and the rail under it (a cosine rail or a sampled profile)."""

    site: int
    body: int
    hertz_scale: float
    offset_m: float
    rail_start_m: float = 0.0
    rail_depth_m: float = 0.0
    rail_wavelength_m: float = 1.0
    profile_m: np.ndarray | None = None


@dataclass(frozen=True)
class CartesianRow:
    """One Cartesian spring-damper in the horizontal plane between sites ``a`` and ``b`` (body 0: the ground),
    zero free length; stiffness and damping along MuJoCo's ``x`` (longitudinal) and ``y`` (lateral)."""

    site_a: int
    body_a: int
    site_b: int
    body_b: int
    k_x: float
    c_x: float
    k_y: float
    c_y: float


@dataclass(frozen=True)
class WheelsetRow:
    """One wheelset's creep law and flange (docs/model.md §7.2-7.3): its body, the ``qvel`` indices of its ``y``
    and yaw, and the law's constants."""

    body: int
    dof_y: int
    dof_yaw: int
    rolling_radius_m: float
    half_gauge_m: float
    conicity: float
    f11_n: float
    f22_n: float
    mu_n0_n: float
    flange_stiffness_n_per_m: float
    flange_clearance_m: float


def pack(n_body: int, n_site: int, hertz_g: float, dx_m: float, springs: tuple[SpringRow, ...],
         contacts: tuple[ContactRow, ...], *, n_v: int = 0, cartesians: tuple[CartesianRow, ...] = (),
         wheelsets: tuple[WheelsetRow, ...] = ()) -> np.ndarray:
    """The ``d.userdata`` of a wagon: header, spring rows, contact rows, contact-force outputs, profile tables,
    Cartesian rows, wheelset rows and the wheelsets' force outputs; ``n_v`` is MuJoCo's ``nv`` (the callback's
    view of ``qvel``, which the wheelset rows index).

    The speed and the flat-track flag are set per solve (:func:`set_speed`, :func:`set_speed_law`).
    """
    for w in wheelsets:
        if not (0 <= w.dof_y < n_v and 0 <= w.dof_yaw < n_v):
            raise ValueError(f"wheelsets: qvel indices {w.dof_y}, {w.dof_yaw} outside nv = {n_v}")
    profiles = [c.profile_m for c in contacts if c.profile_m is not None]
    springs_at = HEADER
    contacts_at = springs_at + SPRING_COLUMNS * len(springs)
    forces_at = contacts_at + CONTACT_COLUMNS * len(contacts)
    tables_at = forces_at + len(contacts)
    cartesians_at = tables_at + sum(p.size for p in profiles)
    wheelsets_at = cartesians_at + CARTESIAN_COLUMNS * len(cartesians)
    outputs_at = wheelsets_at + WHEELSET_COLUMNS * len(wheelsets)
    size = outputs_at + WHEELSET_OUTPUTS * len(wheelsets)
    ud = np.zeros(size)
    ud[H_MAGIC], ud[H_SIZE], ud[H_NBODY], ud[H_NSITE] = MAGIC, size, n_body, n_site
    ud[H_NSPRING], ud[H_NCONTACT], ud[H_SPEED], ud[H_FLAT] = len(springs), len(contacts), 1.0, 1.0
    ud[H_HERTZ_G], ud[H_DX] = hertz_g, dx_m
    ud[H_SPRINGS], ud[H_CONTACTS], ud[H_FORCES] = springs_at, contacts_at, forces_at
    ud[H_DECELERATION], ud[H_T_RAMP], ud[H_NV] = 0.0, 0.0, n_v
    ud[H_NCARTESIAN], ud[H_CARTESIANS] = len(cartesians), cartesians_at
    ud[H_NWHEELSET], ud[H_WHEELSETS], ud[H_WHEELSET_FORCES] = len(wheelsets), wheelsets_at, outputs_at
    for j, c in enumerate(cartesians):
        ud[cartesians_at + CARTESIAN_COLUMNS * j: cartesians_at + CARTESIAN_COLUMNS * (j + 1)] = (
            c.site_a, c.body_a, c.site_b, c.body_b, c.k_x, c.c_x, c.k_y, c.c_y)
    for j, w in enumerate(wheelsets):
        ud[wheelsets_at + WHEELSET_COLUMNS * j: wheelsets_at + WHEELSET_COLUMNS * (j + 1)] = (
            w.body, w.dof_y, w.dof_yaw, w.rolling_radius_m, w.half_gauge_m, w.conicity, w.f11_n, w.f22_n,
            w.mu_n0_n, w.flange_stiffness_n_per_m, w.flange_clearance_m)
    for j, s in enumerate(springs):
        ud[springs_at + SPRING_COLUMNS * j: springs_at + SPRING_COLUMNS * (j + 1)] = (
            s.upper_site, s.upper_body, s.lower_site, s.lower_body, s.stiffness_n_per_m, s.damping_n_s_per_m)
    table = tables_at
    for i, c in enumerate(contacts):
        row = contacts_at + CONTACT_COLUMNS * i
        ud[row: row + 4] = c.site, c.body, c.hertz_scale, c.offset_m
        if c.profile_m is None:
            ud[row + 4: row + 8] = RAIL_COSINE, c.rail_start_m, c.rail_depth_m, c.rail_wavelength_m
        else:
            ud[row + 4: row + 7] = RAIL_PROFILE, table, c.profile_m.size
            ud[table: table + c.profile_m.size] = c.profile_m
            table += c.profile_m.size
    return ud


def set_speed(userdata: np.ndarray, speed_m_s: float, flat_track: bool) -> None:
    """Write the run's speed [m/s] and whether the track is flat (statics, modes) into a wagon's userdata."""
    userdata[H_SPEED] = speed_m_s
    userdata[H_FLAT] = 1.0 if flat_track else 0.0


def set_speed_law(userdata: np.ndarray, speed_m_s: float, deceleration_m_s2: float = 0.0,
                  t_ramp_s: float = 0.0) -> None:
    """Write the speed law ``V(t) = speed - deceleration (t - t_ramp)`` [m/s] that the creep law reads at each
    stage's time (docs/analyses.md §11.5) into a wagon's userdata."""
    userdata[H_SPEED], userdata[H_DECELERATION], userdata[H_T_RAMP] = speed_m_s, deceleration_m_s2, t_ramp_s


def contact_forces(userdata: np.ndarray) -> np.ndarray:
    """The wheel-rail forces [N] of the callback's last evaluation (after ``mj_forward``: of that state)."""
    at, n = int(userdata[H_FORCES]), int(userdata[H_NCONTACT])
    return userdata[at: at + n].copy()


def wheelset_forces(userdata: np.ndarray) -> np.ndarray:
    """Each wheelset's ``(F_x,L, F_x,R, F_y,L, F_y,R, F_flange)`` [N] of the callback's last evaluation, shape
    (n_wheelsets, 5)."""
    at, n = int(userdata[H_WHEELSET_FORCES]), int(userdata[H_NWHEELSET])
    return userdata[at: at + WHEELSET_OUTPUTS * n].reshape(n, WHEELSET_OUTPUTS).copy()


@njit(cache=True)
def rail_dip(ud: np.ndarray, row: int, x_m: float) -> float:
    """The rail's dip [m] (positive down) under a wheel at ``x`` along the track: 0 before the section."""
    if ud[row + 4] == RAIL_COSINE:
        u = x_m - ud[row + 5]
        if u < 0.0:
            return 0.0
        return 0.5 * ud[row + 6] * (1.0 - math.cos(2.0 * math.pi * u / ud[row + 7]))
    if x_m < 0.0:
        return 0.0
    first, n = int(ud[row + 5]), int(ud[row + 6])
    u = x_m / ud[H_DX]
    last = n - 1
    if u > last:
        return math.nan  # past the profile's end: the engine checks a run's reach before it starts
    j = min(int(math.floor(u)), last - 1)
    return ud[first + j] + (u - j) * (ud[first + j + 1] - ud[first + j])


@njit(cache=True)
def hertz(delta_m: float, scale: float, g: float) -> float:
    """Hertz's normal force [N], ``scale (δ/G)^{3/2}`` in contact and 0 once it opens (docs/model.md §3.2)."""
    if delta_m <= 0.0:
        return 0.0
    return scale * (delta_m / g) ** 1.5


@njit(cache=True)
def _point(site_xpos, subtree_com, cvel, site: int, body: int) -> tuple[float, float]:
    """Downward position and velocity [m, m/s] of a site: ``v = v_c + ω × (p - c)`` at the body's subtree centre."""
    pz = site_xpos[3 * site + 2]
    if body == 0:
        return pz, 0.0
    rx = site_xpos[3 * site] - subtree_com[3 * body]
    ry = site_xpos[3 * site + 1] - subtree_com[3 * body + 1]
    wx, wy = cvel[6 * body], cvel[6 * body + 1]
    return pz, cvel[6 * body + 5] + wx * ry - wy * rx


@njit(cache=True)
def _push(xfrc, xipos, site_xpos, site: int, body: int, fz: float) -> None:
    """Add a vertical force ``fz`` [N] at a site to its body's wrench at the centre of mass (``xfrc_applied``)."""
    if body == 0:
        return
    rx = site_xpos[3 * site] - xipos[3 * body]
    ry = site_xpos[3 * site + 1] - xipos[3 * body + 1]
    xfrc[6 * body + 2] += fz
    xfrc[6 * body + 3] += ry * fz  # (r × f)_x with f = (0, 0, fz)
    xfrc[6 * body + 4] -= rx * fz


#: Where Vermeulen-Johnson's cubic ``u(β) = β - β²/3 + β³/27`` reaches full sliding, ``u(3) = 1`` (docs/model.md §7.3).
FULL_SLIDING = 3.0


@njit(cache=True)
def saturation(beta: float) -> float:
    """Vermeulen-Johnson's ``u(β) / β`` (docs/model.md §7.3): ``1 - β/3 + β²/27`` below full sliding, ``1/β``
    from it on; 1 at ``β = 0`` (no division), C¹ at ``β = 3`` (value 1/3, slope -1/9 on both sides)."""
    if beta < FULL_SLIDING:
        return 1.0 - beta / 3.0 + beta * beta / 27.0
    return 1.0 / beta


@njit(cache=True)
def creep(y: float, psi: float, y_dot: float, psi_dot: float, speed: float, r0: float, l: float,
          conicity: float, f11: float, f22: float, mu_n0: float) -> tuple[float, float, float, float]:
    """Each wheel's saturated creep force ``(F_x,L, F_x,R, F_y,L, F_y,R)`` [N], track axes (forward, left), of a
    wheelset at ``(y, ψ, ẏ, ψ̇)`` and speed ``V`` (docs/model.md §7.3): per wheel ``σ`` (+1 left, -1 right) the
    creepages ``ξ_x = -σ (λ y / r0 + l ψ̇ / V)``, ``ξ_y = ẏ / V - ψ``, Kalker's ``F_lin = (-f11 ξ_x, -f22 ξ_y)``
    and ``F = F_lin u(β) / β``, ``β = |F_lin| / (μ N0)``."""
    fy_lin = -f22 * (y_dot / speed - psi)
    rolling = conicity * y / r0 + l * psi_dot / speed  # ξ_x = -σ rolling
    fx_left = -f11 * -rolling  # σ = +1
    fx_right = -f11 * rolling  # σ = -1
    s_left = saturation(math.hypot(fx_left, fy_lin) / mu_n0)
    s_right = saturation(math.hypot(fx_right, fy_lin) / mu_n0)
    return s_left * fx_left, s_right * fx_right, s_left * fy_lin, s_right * fy_lin


@njit(cache=True)
def flange(y: float, stiffness: float, clearance: float) -> float:
    """The flange's dead-band spring on the wheelset [N] (docs/model.md §7.3): ``-k0 (y - δ)`` beyond ``+δ``,
    ``-k0 (y + δ)`` beyond ``-δ``, 0 between."""
    if y > clearance:
        return -stiffness * (y - clearance)
    if y < -clearance:
        return -stiffness * (y + clearance)
    return 0.0


@njit(cache=True)
def _point_xy(site_xpos, subtree_com, cvel, site: int, body: int) -> tuple[float, float, float, float]:
    """Horizontal position and velocity ``(p_x, p_y, v_x, v_y)`` of a site: ``v = v_c + ω × (p - c)``."""
    px, py = site_xpos[3 * site], site_xpos[3 * site + 1]
    if body == 0:
        return px, py, 0.0, 0.0
    rx = px - subtree_com[3 * body]
    ry = py - subtree_com[3 * body + 1]
    rz = site_xpos[3 * site + 2] - subtree_com[3 * body + 2]
    wx, wy, wz = cvel[6 * body], cvel[6 * body + 1], cvel[6 * body + 2]
    return px, py, cvel[6 * body + 3] + wy * rz - wz * ry, cvel[6 * body + 4] + wz * rx - wx * rz


@njit(cache=True)
def _push_xy(xfrc, xipos, site_xpos, site: int, body: int, fx: float, fy: float) -> None:
    """Add a horizontal force ``(fx, fy)`` [N] at a site to its body's wrench at the centre of mass."""
    if body == 0:
        return
    rx = site_xpos[3 * site] - xipos[3 * body]
    ry = site_xpos[3 * site + 1] - xipos[3 * body + 1]
    rz = site_xpos[3 * site + 2] - xipos[3 * body + 2]
    xfrc[6 * body] += fx
    xfrc[6 * body + 1] += fy
    xfrc[6 * body + 3] -= rz * fy  # r × f with f = (fx, fy, 0)
    xfrc[6 * body + 4] += rz * fx
    xfrc[6 * body + 5] += rx * fy - ry * fx


@njit(cache=True)
def _horizontal(ud, t, site_xpos, subtree_com, xipos, xquat, cvel, qvel, xfrc) -> None:
    """The lateral families: Cartesian spring-dampers, then each wheelset's creep and flange forces."""
    at = int(ud[H_CARTESIANS])
    for j in range(int(ud[H_NCARTESIAN])):
        row = at + CARTESIAN_COLUMNS * j
        sa, ba, sb, bb = int(ud[row]), int(ud[row + 1]), int(ud[row + 2]), int(ud[row + 3])
        ax, ay, vax, vay = _point_xy(site_xpos, subtree_com, cvel, sa, ba)
        bx, by, vbx, vby = _point_xy(site_xpos, subtree_com, cvel, sb, bb)
        fx = -(ud[row + 4] * (ax - bx) + ud[row + 5] * (vax - vbx))
        fy = -(ud[row + 6] * (ay - by) + ud[row + 7] * (vay - vby))
        _push_xy(xfrc, xipos, site_xpos, sa, ba, fx, fy)
        _push_xy(xfrc, xipos, site_xpos, sb, bb, -fx, -fy)
    n = int(ud[H_NWHEELSET])
    if n == 0:
        return
    at, out = int(ud[H_WHEELSETS]), int(ud[H_WHEELSET_FORCES])
    speed = ud[H_SPEED] - ud[H_DECELERATION] * (t - ud[H_T_RAMP])
    for j in range(n):
        row = at + WHEELSET_COLUMNS * j
        body = int(ud[row])
        y = xipos[3 * body + 1]
        psi = 2.0 * math.atan2(-xquat[4 * body + 3], xquat[4 * body])  # the hinge turns about -z
        fxl, fxr, fyl, fyr = creep(y, psi, qvel[int(ud[row + 1])], qvel[int(ud[row + 2])], speed, ud[row + 3],
                                   ud[row + 4], ud[row + 5], ud[row + 6], ud[row + 7], ud[row + 8])
        f_flange = flange(y, ud[row + 9], ud[row + 10])
        o = out + WHEELSET_OUTPUTS * j
        ud[o], ud[o + 1], ud[o + 2], ud[o + 3], ud[o + 4] = fxl, fxr, fyl, fyr, f_flange
        # at the centre (the centre of mass): Y + F_fl along MuJoCo's y (left); the yaw moment
        # M = l (F_x,R - F_x,L) turns about the upward axis, -z, so its torque about z is -M
        xfrc[6 * body + 1] += fyl + fyr + f_flange
        xfrc[6 * body + 5] -= ud[row + 4] * (fxr - fxl)


@njit(cache=True)
def evaluate(ud, t, site_xpos, subtree_com, xipos, xquat, cvel, qvel, xfrc) -> None:
    """Every force element of a wagon at time ``t`` [s] into ``xfrc`` (shape (nbody*6,), overwritten)."""
    xfrc[:] = 0.0
    _horizontal(ud, t, site_xpos, subtree_com, xipos, xquat, cvel, qvel, xfrc)
    at = int(ud[H_SPRINGS])
    for j in range(int(ud[H_NSPRING])):
        row = at + SPRING_COLUMNS * j
        su, bu, sl, bl = int(ud[row]), int(ud[row + 1]), int(ud[row + 2]), int(ud[row + 3])
        zu, vu = _point(site_xpos, subtree_com, cvel, su, bu)
        zl, vl = _point(site_xpos, subtree_com, cvel, sl, bl)
        force = ud[row + 4] * (zu - zl) + ud[row + 5] * (vu - vl)  # compression pushes the upper point up
        _push(xfrc, xipos, site_xpos, su, bu, -force)
        _push(xfrc, xipos, site_xpos, sl, bl, force)
    at, out = int(ud[H_CONTACTS]), int(ud[H_FORCES])
    speed, flat, g = ud[H_SPEED], ud[H_FLAT] != 0.0, ud[H_HERTZ_G]
    for i in range(int(ud[H_NCONTACT])):
        row = at + CONTACT_COLUMNS * i
        site, body = int(ud[row]), int(ud[row + 1])
        z, _ = _point(site_xpos, subtree_com, cvel, site, body)
        dip = 0.0 if flat else rail_dip(ud, row, speed * t - ud[row + 3])
        force = hertz(z - dip, ud[row + 2], g)
        ud[out + i] = force
        _push(xfrc, xipos, site_xpos, site, body, -force)


@intrinsic
def _address_as_pointer(typingctx, address):
    """An integer address as a ``void*`` (what ``numba.carray`` views)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(address), codegen


@cfunc(types.void(types.voidptr, types.voidptr), cache=True, nopython=True)
def passive_callback(m, d):  # pragma: no cover - called by MuJoCo, not by Python
    words = carray(d, (MJDATA_SPAN,), np.int64)
    if words[USERDATA_WORD] == 0:
        return
    head = carray(_address_as_pointer(words[USERDATA_WORD]), (HEADER,), np.float64)
    if head[H_MAGIC] != MAGIC:
        return  # not a wagon's data
    ud = carray(_address_as_pointer(words[USERDATA_WORD]), (int(head[H_SIZE]),), np.float64)
    nbody, nsite, nv = int(head[H_NBODY]), int(head[H_NSITE]), int(head[H_NV])
    t = carray(d, (MJDATA_SPAN,), np.float64)[TIME_WORD]
    evaluate(
        ud, t,
        carray(_address_as_pointer(words[SITE_XPOS_WORD]), (3 * nsite,), np.float64),
        carray(_address_as_pointer(words[SUBTREE_COM_WORD]), (3 * nbody,), np.float64),
        carray(_address_as_pointer(words[XIPOS_WORD]), (3 * nbody,), np.float64),
        carray(_address_as_pointer(words[XQUAT_WORD]), (4 * nbody,), np.float64),
        carray(_address_as_pointer(words[CVEL_WORD]), (6 * nbody,), np.float64),
        carray(_address_as_pointer(words[QVEL_WORD]), (nv,), np.float64),
        carray(_address_as_pointer(words[XFRC_WORD]), (6 * nbody,), np.float64),
    )


def python_callback(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """The same callback in plain Python (``evaluate``'s Python source on MuJoCo's arrays): the slow reference route.

    Installed instead of the compiled one by ``callback="python"`` to measure what compiling saves.
    """
    ud = d.userdata
    if ud.size < HEADER or ud[H_MAGIC] != MAGIC:
        return
    evaluate.py_func(ud, d.time, d.site_xpos.reshape(-1), d.subtree_com.reshape(-1), d.xipos.reshape(-1),
                     d.xquat.reshape(-1), d.cvel.reshape(-1), d.qvel, d.xfrc_applied.reshape(-1))


CALLBACKS = ("compiled", "python")


def install(callback: str) -> None:
    """Make ``callback`` MuJoCo's passive-force callback in this process (a global of the library).

    The wagon's callback stays installed: it acts only on data whose userdata starts with :data:`MAGIC`, so any
    other MuJoCo model of the process runs as without it.
    """
    if callback not in CALLBACKS:
        raise ValueError(f"callback: expected one of {', '.join(CALLBACKS)}, got {callback!r}")
    check_mjdata_layout()
    mujoco.set_mjcb_passive(passive_callback.ctypes if callback == "compiled" else python_callback)


def compile_xml(xml: str) -> mujoco.MjModel:
    """MuJoCo's model of the MJCF ``xml``, compiled with the compiled callback installed.

    Compiling runs MuJoCo's pipeline (``mj_setConst``), and the Python bindings cannot call a Python callback for
    a model they do not own yet (it fails with "Python exception raised"); the compiled callback leaves the
    compiler's data alone (no wagon tables in it yet).
    """
    install("compiled")
    return mujoco.MjModel.from_xml_string(xml)


_PROBE_XML = """<mujoco><size nuserdata="5"/><worldbody><light pos="0 0 3"/><camera pos="0 0 3"/>
<body mocap="true"><geom size=".1"/></body>
<body><joint name="j" type="slide"/><geom size=".1"/><site name="s"/><site/><camera pos="0 0 1"/>
<light pos="0 0 1"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody>
<actuator><general joint="j" dyntype="integrator" gainprm="1"/></actuator>
<sensor><framepos objtype="site" objname="s"/></sensor></mujoco>"""
_TIME_SENTINEL = 1.234567e-200


def mjdata_word_offsets() -> dict[str, int]:
    """The offsets of :data:`MJDATA_WORDS` as found on the installed MuJoCo; ``RuntimeError`` when ambiguous.

    A probe ``mjData`` whose every array has a size: ``time`` is the one word holding a sentinel written into
    it, and each array's pointer the one word after it holding the array's address.
    """
    m = mujoco.MjModel.from_xml_string(_PROBE_XML)
    d = mujoco.MjData(m)
    d.time = _TIME_SENTINEL
    raw = ctypes.string_at(d._address, 8 * (TIME_WORD + 400))
    doubles, words = np.frombuffer(raw, np.float64), np.frombuffer(raw, np.int64)
    times = np.flatnonzero(doubles == _TIME_SENTINEL)
    if times.size != 1:
        raise RuntimeError(f"mujoco {mujoco.__version__}: mjData.time not found once in the struct ({times.size}x)")
    t = int(times[0])
    found = {"time": t}
    for name in MJDATA_WORDS:
        if name == "time":
            continue
        hits = np.flatnonzero(words[t:] == getattr(d, name).ctypes.data)
        if hits.size != 1:
            raise RuntimeError(f"mujoco {mujoco.__version__}: mjData.{name} not found once after time ({hits.size}x)")
        found[name] = int(hits[0])
    return found


@functools.cache
def check_mjdata_layout() -> None:
    """``RuntimeError`` naming the version when the installed MuJoCo's ``mjData`` is not the pinned one's layout.

    Checked once per process (cached), before the compiled callback first runs.
    """
    found = mjdata_word_offsets()
    if found != MJDATA_WORDS:
        raise RuntimeError(
            f"mujoco {mujoco.__version__}: its mjData layout {found} differs from the one the wagon's compiled "
            f"callback reads {MJDATA_WORDS} (mbs_models/mujoco/forces.py): install the pinned version "
            "(pip install -e '.[mujoco]')"
        )
