"""The lateral kinds' equations of motion (docs/model.md §7), compiled, from their layout.

Every body moves in the horizontal plane in ``(y, yaw)`` with its longitudinal position held in the frame moving
at the speed ``V``; its mass matrix is ``diag(m, I)`` (no gyroscopic terms: the wheelsets' spin is not a
coordinate and its gyroscopic moment is neglected, docs/model.md §7.2). The generalized forces are

- each spring-damper's force along its direction ``u`` (longitudinal ``(1, 0)`` or lateral ``(0, 1)``, track
  axes forward and left), ``F = -(k Delta + c Delta_dot) u`` with ``Delta = (P_A - P_B) . u`` between its points,
  giving the body the lateral force ``F_y`` and the yaw moment ``r_x F_y - r_y F_x``. A body point ``(e, d)``
  (forward, left of the body's centre) sits at ``(x_c + r_x, y + r_y)`` with ``r = R(psi)(e, d)`` (exact
  kinematics) or at ``(x_c + e - d psi, y + e psi + d)`` with the moment's ``r = (e, d)`` (paper kinematics: these
  are that kinematics' virtual-work forces, so it is exactly the linear model);
- each wheelset's creep resultants ``Y, M`` (:func:`wagon.creep.wheelset_creep`) and its flange's force.

The flange is the one kink (``reference_ode.integrate``): its two surfaces ``y - delta = 0`` and
``-y - delta = 0`` have region flags, and the force is that of the flagged region, ``-k0 (y - delta)`` (left flange
struck), ``-k0 (y + delta)`` (right) or 0, the same law as :func:`wagon.creep.flange_force` on its own side.

The parameter array (packed by :func:`pack`): ``[m, flags (m), header, bodies, elements, wheelsets]`` with
``m = 2 n_wheelsets`` kinks; the header ``[V0, deceleration, t_ramp, exact, n_dof, n_bodies, n_elements,
n_wheelsets]`` (the speed ``V(t) = V0 - deceleration (t - t_ramp)``); per body ``[i_y, i_psi, x_c, m, I]``; per
element ``[i_yA, i_psiA, x_cA, e_A, d_A, i_yB, i_psiB, x_cB, e_B, d_B, k_x, c_x, k_y, c_y]`` (index -1 for the
moving frame, whose point is ``(x_cB + e_B, d_B)``; a layout's longitudinal and lateral element between the same
points are one row, the Cartesian spring-damper they are); per wheelset ``[i_y, i_psi, r0, l, lambda, f11, f22,
mu N0, k0, delta, first kink]``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from reference_ode.integrate import FIELD_SIGNATURE, set_flags
from wagon.creep import flange_force, wheelset_creep
from wagon.layout import Layout
from wagon.parameters import WagonParameters

_creep = numba.njit(cache=True, inline="always")(wheelset_creep)
_flange = numba.njit(cache=True)(flange_force)

HEADER = 8
BODY = 5
ELEMENT = 14
WHEELSET = 11


def pack(layout: Layout, params: WagonParameters, exact: bool) -> np.ndarray:
    """The parameter array of ``layout`` (module docstring); speed fields 0 (set per call by :func:`set_speed`)."""
    lat = params.lateral
    if lat is None:
        raise ValueError(f"lateral: the {layout.kind} model needs a [lateral] section")
    index = {}
    i = 0
    for b in layout.bodies:
        index[b.name] = (i + b.coordinates.index("y") if "y" in b.coordinates else -1,
                         i + b.coordinates.index("yaw") if "yaw" in b.coordinates else -1)
        i += len(b.coordinates)
    n_ws = len(layout.flanges)
    m = 2 * n_ws
    x_c = {b.name: -b.s_m for b in layout.bodies}  # forward position of each centre (the layout's s is rearward)
    rows: list[float] = [float(m)] + [0.0] * m
    rows += [0.0, 0.0, 0.0, 1.0 if exact else 0.0, float(layout.n_dof), float(len(layout.bodies)),
             float(len(layout.suspensions)), float(n_ws)]
    for b in layout.bodies:
        inertia = b.yaw_inertia_kg_m2 if "yaw" in b.coordinates else 0.0
        rows += [*map(float, index[b.name]), x_c[b.name], b.mass_kg, inertia]
    pairs: dict[tuple, list[float]] = {}  # (upper, lower) -> [kx, cx, ky, cy], in layout order
    for sus in layout.suspensions:
        if sus.direction not in ("longitudinal", "lateral"):
            raise ValueError(f"model: the lateral reference builds horizontal spring-dampers only; {sus.name} is "
                             f"{sus.direction}")
        laws = pairs.setdefault((sus.upper, sus.lower), [0.0, 0.0, 0.0, 0.0])
        at = 2 if sus.direction == "lateral" else 0
        laws[at] += sus.stiffness_n_per_m
        laws[at + 1] += sus.damping_n_s_per_m
    rows[1 + m + 6] = float(len(pairs))
    for (upper, lower), laws in pairs.items():
        for point in (upper, lower):
            if point.body is None:
                rows += [-1.0, -1.0, -point.s_m, 0.0, point.y_m]
            else:
                rows += [*map(float, index[point.body]), x_c[point.body], -point.s_m, point.y_m]
        rows += laws
    for w, flange in enumerate(layout.flanges):
        iy, ip = index[flange.wheelset]
        rows += [float(iy), float(ip), lat.rolling_radius_m, lat.contact_half_gauge_m, lat.conicity,
                 lat.longitudinal_creep_coefficient_n, lat.lateral_creep_coefficient_n,
                 lat.friction_coefficient * lat.wheel_load_n, flange.stiffness_n_per_m, flange.clearance_m,
                 float(2 * w)]
    return np.array(rows, dtype=float)


def set_speed(p: np.ndarray, speed_m_s: float, deceleration_m_s2: float = 0.0, t_ramp_s: float = 0.0) -> np.ndarray:
    """A copy of ``p`` with the speed law ``V(t) = speed - deceleration (t - t_ramp)``."""
    out = p.copy()
    h = 1 + int(p[0])
    out[h], out[h + 1], out[h + 2] = speed_m_s, deceleration_m_s2, t_ramp_s
    return out


@numba.njit(cache=True, inline="always")
def _end(y, nd, iy, ip, xc, e, d, exact):
    """Position, velocity and moment lever of a body point: ``(Px, Py, Vx, Vy, rx, ry, psi_dot)``."""
    psi = y[ip] if ip >= 0 else 0.0
    pd = y[nd + ip] if ip >= 0 else 0.0
    yy = y[iy] if iy >= 0 else 0.0
    yd = y[nd + iy] if iy >= 0 else 0.0
    if exact:
        c = math.cos(psi)
        s = math.sin(psi)
        rx = e * c - d * s
        ry = e * s + d * c
        return xc + rx, yy + ry, -pd * ry, yd + pd * rx, rx, ry, pd
    return xc + e - d * psi, yy + e * psi + d, -d * pd, yd + e * pd, e, d, pd


@numba.njit(cache=True)
def _wheelset_row(y, p, r, nd, speed):
    """:func:`wagon.creep.wheelset_creep` of the wheelset whose parameter row starts at ``p[r]``."""
    iy = int(p[r])
    ip = int(p[r + 1])
    return _creep(y[iy], y[ip], y[nd + iy], y[nd + ip], speed, p[r + 2], p[r + 3], p[r + 4], p[r + 5], p[r + 6],
                  p[r + 7])


@numba.njit(cache=True)
def evaluate(t, y, p, out, J, want_jacobian):
    """``dy/dt`` into ``out`` (2 n_dof) and, if ``want_jacobian``, ``d(dy/dt)/dy`` into ``J``; module docstring."""
    m = int(p[0])
    h = 1 + m
    speed = p[h] - p[h + 1] * (t - p[h + 2])
    exact = p[h + 3] > 0.5
    nd = int(p[h + 4])
    nb = int(p[h + 5])
    ne = int(p[h + 6])
    nw = int(p[h + 7])
    n = 2 * nd
    # the generalized forces accumulate in out[nd:] and are divided by the masses at the end (no scratch array)
    if want_jacobian:
        for i in range(n):
            for j in range(n):
                J[i, j] = 0.0
        for i in range(nd):
            J[i, nd + i] = 1.0
    for i in range(nd):
        out[i] = y[nd + i]
        out[nd + i] = 0.0
    o = h + HEADER + BODY * nb
    for k in range(ne):
        r = o + ELEMENT * k
        kx, cx, ky, cy = p[r + 10], p[r + 11], p[r + 12], p[r + 13]
        ends = ((int(p[r]), int(p[r + 1]), p[r + 2], p[r + 3], p[r + 4], 1.0),
                (int(p[r + 5]), int(p[r + 6]), p[r + 7], p[r + 8], p[r + 9], -1.0))
        ax, ay, avx, avy, arx, ary, apd = _end(y, nd, ends[0][0], ends[0][1], ends[0][2], ends[0][3], ends[0][4],
                                               exact)
        bx, by, bvx, bvy, brx, bry, bpd = _end(y, nd, ends[1][0], ends[1][1], ends[1][2], ends[1][3], ends[1][4],
                                               exact)
        # the force on the upper end A, in track axes; B gets its opposite
        fx = -(kx * (ax - bx) + cx * (avx - bvx))
        fy = -(ky * (ay - by) + cy * (avy - bvy))
        for e_ in range(2):
            iy, ip, sgn = ends[e_][0], ends[e_][1], ends[e_][5]
            rx = arx if e_ == 0 else brx
            ry = ary if e_ == 0 else bry
            if iy >= 0:
                out[nd + iy] += sgn * fy
            if ip >= 0:
                out[nd + ip] += sgn * (rx * fy - ry * fx)
        if want_jacobian:
            for e_ in range(2):
                iy, ip, sgn = ends[e_][0], ends[e_][1], ends[e_][5]
                rx = arx if e_ == 0 else brx
                ry = ary if e_ == 0 else bry
                pd = apd if e_ == 0 else bpd
                # d(P_x, P_y, V_x, V_y)/d(psi, psi_dot) of this end's point (exact; paper: r unrotated, no psi in V)
                vx_psi = -pd * rx if exact else 0.0
                vy_psi = -pd * ry if exact else 0.0
                # d(fx, fy) / d(y, psi, y_dot, psi_dot) of this end
                dfx = (0.0, -sgn * (kx * -ry + cx * vx_psi), 0.0, -sgn * cx * -ry)
                dfy = (-sgn * ky, -sgn * (ky * rx + cy * vy_psi), -sgn * cy, -sgn * cy * rx)
                cols = (iy, ip, nd + iy if iy >= 0 else -1, nd + ip if ip >= 0 else -1)
                for f_ in range(2):
                    fy_, fp_, fs = ends[f_][0], ends[f_][1], ends[f_][5]
                    frx = arx if f_ == 0 else brx
                    fry = ary if f_ == 0 else bry
                    for j in range(4):
                        c = cols[j]
                        if c < 0:
                            continue
                        if fy_ >= 0:
                            J[nd + fy_, c] += fs * dfy[j]
                        if fp_ >= 0:
                            J[nd + fp_, c] += fs * (frx * dfy[j] - fry * dfx[j])
                if exact and ip >= 0:
                    # the moment arm turns with the body: d(r_x fy - r_y fx)/dpsi_own = -r_y fy - r_x fx
                    J[nd + ip, ip] += sgn * (-ry * fy - rx * fx)
    ow = o + ELEMENT * ne
    for w in range(nw):
        r = ow + WHEELSET * w
        iy = int(p[r])
        ip = int(p[r + 1])
        res = _wheelset_row(y, p, r, nd, speed)
        k0 = p[r + 8]
        clearance = p[r + 9]
        kink = int(p[r + 10])
        left = p[1 + kink] > 0.5
        right = p[2 + kink] > 0.5
        flange = 0.0
        if left:
            flange -= k0 * (y[iy] - clearance)
        if right:
            flange -= k0 * (y[iy] + clearance)
        out[nd + iy] += res[0] + flange
        out[nd + ip] += res[1]
        if want_jacobian:
            cols = (iy, ip, nd + iy, nd + ip)
            for j in range(4):
                J[nd + iy, cols[j]] += res[2 + j]
                J[nd + ip, cols[j]] += res[6 + j]
            J[nd + iy, iy] -= k0 * ((1.0 if left else 0.0) + (1.0 if right else 0.0))
    for b in range(nb):
        r = h + HEADER + BODY * b
        iy = int(p[r])
        ip = int(p[r + 1])
        if iy >= 0:
            out[nd + iy] /= p[r + 3]
            if want_jacobian:
                for j in range(n):
                    J[nd + iy, j] /= p[r + 3]
        if ip >= 0:
            out[nd + ip] /= p[r + 4]
            if want_jacobian:
                for j in range(n):
                    J[nd + ip, j] /= p[r + 4]


@numba.njit(cache=True)
def creep_forces(t, y, p, out):
    """Each wheel's creep force ``(F_x, F_y)`` [N] into ``out``, shape (2 n_wheelsets, 2), a wheelset's left wheel
    first; returns each wheelset's flange force [N], shape (n_wheelsets,), by :func:`wagon.creep.flange_force`'s
    law (:func:`wagon.creep.flange_force`, the state's own side of each surface)."""
    m = int(p[0])
    h = 1 + m
    speed = p[h] - p[h + 1] * (t - p[h + 2])
    nd = int(p[h + 4])
    nb = int(p[h + 5])
    ne = int(p[h + 6])
    nw = int(p[h + 7])
    ow = h + HEADER + BODY * nb + ELEMENT * ne
    flanges = np.zeros(nw)
    for w in range(nw):
        r = ow + WHEELSET * w
        iy = int(p[r])
        res = _wheelset_row(y, p, r, nd, speed)
        out[2 * w, 0], out[2 * w, 1] = res[10], res[12]
        out[2 * w + 1, 0], out[2 * w + 1, 1] = res[11], res[13]
        flanges[w] = _flange(y[iy], p[r + 8], p[r + 9])[0]
    return flanges


@numba.njit(cache=True)
def record(kink, t, ys, p0, forces, accelerations):
    """Each sample's wheels' lateral creep forces ``F_y`` (k, n_wheels) and accelerations (k, n_dof), from the state
    alone (each sample's region flags its own side of every kink). ``kink`` is :data:`kinks`, passed as a
    first-class function: referenced as a global, the cfunc would keep numba from caching this function."""
    n = ys.shape[1]
    nd = n // 2
    m = int(p0[0])
    p = p0.copy()
    g = np.empty((2, max(m, 1)))
    rate = np.empty(n)
    wheel = np.empty((forces.shape[1], 2))
    dummy = np.empty((1, 1))
    for k in range(ys.shape[0]):
        set_flags(kink, m, t[k], ys[k], p, g)
        creep_forces(t[k], ys[k], p, wheel)
        forces[k, :] = wheel[:, 1]
        evaluate(t[k], ys[k], p, rate, dummy, False)
        accelerations[k, :] = rate[nd:]


@numba.njit(cache=True)
def _length(p_ptr):
    """The parameter array's length, read from its header (a compiled field is passed a pointer only)."""
    m = int(numba.carray(p_ptr, 1)[0])
    h = 1 + m
    head = numba.carray(p_ptr, h + HEADER)
    return h + HEADER + BODY * int(head[h + 5]) + ELEMENT * int(head[h + 6]) + WHEELSET * int(head[h + 7])


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def rhs(t, y_ptr, p_ptr, out_ptr, n):
    y = numba.carray(y_ptr, n)
    p = numba.carray(p_ptr, _length(p_ptr))
    out = numba.carray(out_ptr, n)
    evaluate(t, y, p, out, numba.carray(out_ptr, (1, 1)), False)  # J unused: no scratch to allocate


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def jacobian(t, y_ptr, p_ptr, out_ptr, n):
    """The field then its Jacobian, row-major, into ``out`` (``n + n * n`` values: ``reference_ode.integrate``)."""
    y = numba.carray(y_ptr, n)
    p = numba.carray(p_ptr, _length(p_ptr))
    evaluate(t, y, p, numba.carray(out_ptr, n), numba.carray(out_ptr, n + n * n)[n:].reshape((n, n)), True)


@numba.njit(cache=True)
def kinks_of(t, y, p, out):
    """The flanges' surfaces into ``out``: ``y_j - delta_j`` (left flange) and ``-y_j - delta_j`` (right)."""
    m = int(p[0])
    h = 1 + m
    nb = int(p[h + 5])
    ne = int(p[h + 6])
    nw = int(p[h + 7])
    ow = h + HEADER + BODY * nb + ELEMENT * ne
    for w in range(nw):
        r = ow + WHEELSET * w
        iy = int(p[r])
        kink = int(p[r + 10])
        out[kink] = y[iy] - p[r + 9]
        out[kink + 1] = -y[iy] - p[r + 9]


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def kinks(t, y_ptr, p_ptr, out_ptr, n):
    """:func:`kinks_of` as the integrator's kink function."""
    p = numba.carray(p_ptr, _length(p_ptr))
    kinks_of(t, numba.carray(y_ptr, n), p, numba.carray(out_ptr, max(int(p[0]), 1)))


# -- stepping across the kinks: the field an integrator without event location evaluates --------------------------
# Exudyn's and MuJoCo's fixed-step RK4 evaluate the flange law at each stage on the stage state's own side of the
# kink and never split a step (docs/analyses.md §11.4). These three functions give the reference that integrator:
# the field and its Jacobian flag every stage from its own state, and the kink function reads every surface as lying
# on its flagged side, so ``reference_ode.integrate`` never sees a crossing to locate. The reference then differs
# from those engines by engine error alone, and from its located self by what stepping across the kinks costs.


@numba.njit(cache=True)
def flag_own_side(y, p):
    """Set the region flags ``p[1 : 1 + m]`` from the state's own side of every flange surface."""
    m = int(p[0])
    h = 1 + m
    ow = h + HEADER + BODY * int(p[h + 5]) + ELEMENT * int(p[h + 6])
    for w in range(int(p[h + 7])):
        r = ow + WHEELSET * w
        iy = int(p[r])
        kink = int(p[r + 10])
        p[1 + kink] = 1.0 if y[iy] - p[r + 9] > 0.0 else 0.0
        p[2 + kink] = 1.0 if -y[iy] - p[r + 9] > 0.0 else 0.0


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def rhs_stepped(t, y_ptr, p_ptr, out_ptr, n):
    """:data:`rhs` with each evaluation's flags its own state's."""
    y = numba.carray(y_ptr, n)
    p = numba.carray(p_ptr, _length(p_ptr))
    flag_own_side(y, p)
    evaluate(t, y, p, numba.carray(out_ptr, n), numba.carray(out_ptr, (1, 1)), False)


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def jacobian_stepped(t, y_ptr, p_ptr, out_ptr, n):
    """:data:`jacobian` with each evaluation's flags its own state's: the tangent of the stepped map wherever no
    stage lies on a surface (there the map is not differentiable)."""
    y = numba.carray(y_ptr, n)
    p = numba.carray(p_ptr, _length(p_ptr))
    flag_own_side(y, p)
    evaluate(t, y, p, numba.carray(out_ptr, n), numba.carray(out_ptr, n + n * n)[n:].reshape((n, n)), True)


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def kinks_unlocated(t, y_ptr, p_ptr, out_ptr, n):
    """Every surface read as lying on its flagged side (+1 where flagged, else -1): no crossing to locate."""
    p = numba.carray(p_ptr, _length(p_ptr))
    m = int(p[0])
    out = numba.carray(out_ptr, max(m, 1))
    for i in range(m):
        out[i] = 1.0 if p[1 + i] > 0.5 else -1.0
