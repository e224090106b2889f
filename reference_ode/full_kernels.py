"""Compiled (numba) right-hand side and exact Jacobian of a spatial wagon (docs/model.md §2.5).

The full 3D wagon's equations (:mod:`reference_ode.full`) on a :class:`FullSystem`, beside the planar
kernels of :mod:`reference_ode.kernels` and with the same entry points and signatures (``rhs``,
``jacobian``, ``contact_forces``, ``contact_forces_at``, ``accelerations``, ``pack`` and the packed fields
``field``, ``field_afn``, ``field_and_jacobian``), so :class:`reference_ode.model.ReferenceModel` runs either
through one code path, on the integrators every family shares.
What the two share comes from there: the status codes, the output-grid tolerance, the blow-up test, the
compiled Hertz law of ``wagon.contact`` and each wheel's rail input (``kernels._wheel_eta``: the cosine formula
or the stored random profile of ``wagon.track``).

State ``y = [q, v]`` (shape ``(2 n,)``); ``q' = v``, ``v' = M(q)^-1 P(t, q, v)`` with ``M`` diagonal and
``P`` the generalized forces plus, with exact kinematics, the velocity terms of Lagrange's equations.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from reference_ode import packing
from reference_ode.integrate import FIELD_SIGNATURE
from reference_ode.kernels import BLOWUP, COSINE, EXACT, GRID_TOL, OK, PAPER, PROFILE, _wheel_eta, is_blowup
from wagon.contact import hertz_force, hertz_stiffness

_hertz_force = numba.njit(cache=True, inline="always")(hertz_force)
_hertz_stiffness = numba.njit(cache=True, inline="always")(hertz_stiffness)

__all__ = ["BLOWUP", "COSINE", "EXACT", "GRID_TOL", "OK", "PAPER", "PROFILE", "FullSystem", "is_blowup"]


class FullSystem(NamedTuple):
    """Compiled description of a spatial wagon (all SI; fields of :class:`reference_ode.full.FullTopology`).

    Attributes
    ----------
    kinematics : int
        :data:`PAPER` (``z + s theta + y phi``) or :data:`EXACT` (``z + s sin theta cos phi + y sin phi``).
    minv : ndarray, shape (n,)
        ``1 / diag(M)`` at ``q = 0``.
    gravity : float
        [m/s^2].
    body_dof, body_par : ndarray, shapes (nb, 3) int64 and (nb, 4)
        ``(z, pitch, roll)`` indices; mass and pitch, roll, yaw inertias.
    el_dof, el_par : ndarray, shapes (ne, 6) int64 and (ne, 6)
        Suspensions: upper then lower ``(z, pitch, roll)``; ``(s_a, y_a, s_b, y_b, k, c)``.
    wheel_dof, wheel_par : ndarray, shapes (nw, 3) int64 and (nw, 3)
        Contacts: the wheelset's ``(z, pitch, roll)``; ``(s, y, hertz_scale)``.
    hertz_g : float
        Hertz coefficient ``G`` [m/N^(2/3)].
    offsets, depths : ndarray, shape (nw,)
        Where each wheel enters its rail's irregularity [m] (``s_i + x_r``) and that rail's depth [m]
        (:data:`COSINE`; a random track's wheels enter at ``s_i`` and the depths are unused).
    wavelength : float
        [m], one for both rails (:data:`COSINE`).
    track_kind : int
        :data:`COSINE` (``wagon.track.irregularity`` per wheel) or :data:`PROFILE` (``wagon.track.profile_irregularity``
        on ``table``: the random track's stored left and right rails).
    table_dx : float
        Grid step of ``table`` [m] (:data:`PROFILE`).
    table : ndarray, shape (n_rails, n_points)
        Rail profiles [m] at ``x_j = j table_dx``, one row per rail the wheels read (:data:`PROFILE`; all zero
        on flat track, unused by :data:`COSINE`).
    wheel_rail : ndarray of int64, shape (nw,)
        Row of ``table`` each wheel reads.
    """

    kinematics: int
    minv: np.ndarray
    gravity: float
    body_dof: np.ndarray
    body_par: np.ndarray
    el_dof: np.ndarray
    el_par: np.ndarray
    wheel_dof: np.ndarray
    wheel_par: np.ndarray
    hertz_g: float
    offsets: np.ndarray
    depths: np.ndarray
    wavelength: float
    track_kind: int
    table_dx: float
    table: np.ndarray
    wheel_rail: np.ndarray


@numba.njit(cache=True, inline="always")
def _track(kind, offsets, depths, wavelength, table_dx, table, wheel_rail, t, speed, eta):
    """``eta[i] = eta_i(t)`` [m] for every wheel on its own rail (the planar kernels' ``_wheel_eta``)."""
    for i in range(offsets.shape[0]):
        eta[i] = _wheel_eta(kind, offsets[i], depths[i], wavelength, table_dx, table, wheel_rail[i], t, speed)


@numba.njit(cache=True, inline="always")
def _point(kin, y, n, dz, dth, dph, s, lat):
    """Downward displacement of body point ``(s, lat)`` and its derivatives.

    Returns ``(u, u', du/dtheta, du/dphi, d2u/dtheta2, d2u/dtheta dphi, d2u/dphi2)``; an absent angle
    (index -1) is 0 and its derivatives are not used by the caller.
    """
    th = y[dth] if dth >= 0 else 0.0
    ph = y[dph] if dph >= 0 else 0.0
    u = y[dz]
    rate = y[n + dz]
    if kin == PAPER:
        u += s * th + lat * ph
        g_t = s
        g_p = lat
        h_tt = 0.0
        h_tp = 0.0
        h_pp = 0.0
    else:
        st = math.sin(th)
        ct = math.cos(th)
        sp = math.sin(ph)
        cp = math.cos(ph)
        u += s * st * cp + lat * sp
        g_t = s * ct * cp
        g_p = -s * st * sp + lat * cp
        h_tt = -s * st * cp
        h_tp = -s * ct * sp
        h_pp = -s * st * cp - lat * sp
    if dth >= 0:
        rate += g_t * y[n + dth]
    if dph >= 0:
        rate += g_p * y[n + dph]
    return u, rate, g_t, g_p, h_tt, h_tp, h_pp


@numba.njit(cache=True, inline="always")
def _accel(kin, gravity, body_dof, body_par, el_dof, el_par, wheel_dof, wheel_par, hertz_g, y, eta, P, out):
    """``out = f(y)`` given the rail heights ``eta`` (nw,); ``P`` (n,) is scratch; allocation-free."""
    n = P.shape[0]
    for i in range(n):
        out[i] = y[n + i]
        P[i] = 0.0
    for b in range(body_dof.shape[0]):
        P[body_dof[b, 0]] += body_par[b, 0] * gravity
    for e in range(el_dof.shape[0]):
        za, ta, pa, zb, tb, pb = el_dof[e, 0], el_dof[e, 1], el_dof[e, 2], el_dof[e, 3], el_dof[e, 4], el_dof[e, 5]
        ua, ra, gta, gpa, _, _, _ = _point(kin, y, n, za, ta, pa, el_par[e, 0], el_par[e, 1])
        delta = ua
        rate = ra
        gtb = 0.0
        gpb = 0.0
        if zb >= 0:
            ub, rb, gtb, gpb, _, _, _ = _point(kin, y, n, zb, tb, pb, el_par[e, 2], el_par[e, 3])
            delta -= ub
            rate -= rb
        f = el_par[e, 4] * delta + el_par[e, 5] * rate
        P[za] -= f
        if ta >= 0:
            P[ta] -= f * gta
        if pa >= 0:
            P[pa] -= f * gpa
        if zb >= 0:
            P[zb] += f
            if tb >= 0:
                P[tb] += f * gtb
            if pb >= 0:
                P[pb] += f * gpb
    for i in range(wheel_dof.shape[0]):
        z, t, p = wheel_dof[i, 0], wheel_dof[i, 1], wheel_dof[i, 2]
        u, _, gt, gp, _, _, _ = _point(kin, y, n, z, t, p, wheel_par[i, 0], wheel_par[i, 1])
        F = wheel_par[i, 2] * _hertz_force(u - eta[i], hertz_g)
        P[z] -= F
        if t >= 0:
            P[t] -= F * gt
        if p >= 0:
            P[p] -= F * gp
    for b in range(body_dof.shape[0]):
        z, t, p = body_dof[b, 0], body_dof[b, 1], body_dof[b, 2]
        out[n + z] = P[z] / body_par[b, 0]
        if t >= 0 and p >= 0 and kin == EXACT:
            iy, ix, iz = body_par[b, 1], body_par[b, 2], body_par[b, 3]
            st = math.sin(y[t])
            ct = math.cos(y[t])
            sc = st * ct
            td = y[n + t]
            pd = y[n + p]
            out[n + t] = (P[t] - (ix - iz) * sc * pd * pd) / iy
            out[n + p] = (P[p] - 2.0 * (iz - ix) * sc * td * pd) / (ix * ct * ct + iz * st * st)
        else:
            if t >= 0:
                out[n + t] = P[t] / body_par[b, 1]
            if p >= 0:
                out[n + p] = P[p] / body_par[b, 2]


@numba.njit(cache=True)
def rhs(sy, t, y, speed, out):
    """``out[:] = f(t, y)``, shape (2n,)."""
    eta = np.empty(sy.offsets.shape[0])
    P = np.empty(sy.minv.shape[0])
    _track(sy.track_kind, sy.offsets, sy.depths, sy.wavelength, sy.table_dx, sy.table, sy.wheel_rail, t, speed, eta)
    _accel(sy.kinematics, sy.gravity, sy.body_dof, sy.body_par, sy.el_dof, sy.el_par, sy.wheel_dof, sy.wheel_par,
           sy.hertz_g, y, eta, P, out)


# The field as one compiled function of a packed parameter array (``reference_ode.packing``), for the integrators
# that serve every family (``reference_ode.integrate``'s RK4, ``reference_ode.dop853``). The slots of ``pack``:
_KINEMATICS, _GRAVITY, _HERTZ_G, _WAVELENGTH, _TRACK_KIND, _TABLE_DX = range(6)
(_MINV, _BODY_DOF, _BODY_PAR, _EL_DOF, _EL_PAR, _WHEEL_DOF, _WHEEL_PAR, _OFFSETS, _DEPTHS, _TABLE, _WHEEL_RAIL, _ETA,
 _ETA_AT, _P, _DPQ, _DPV, _MQ) = range(17)


def pack(sy: FullSystem) -> np.ndarray:
    """``sy`` as the parameter array of this module's fields (speed 0: set per call, ``packing.with_speed``)."""
    n = sy.minv.shape[0]
    return packing.pack(
        (float(sy.kinematics), sy.gravity, sy.hertz_g, sy.wavelength, float(sy.track_kind), sy.table_dx),
        (sy.minv, sy.body_dof, sy.body_par, sy.el_dof, sy.el_par, sy.wheel_dof, sy.wheel_par, sy.offsets, sy.depths,
         sy.table, sy.wheel_rail, np.zeros(sy.offsets.shape[0]), np.full(1, np.nan), np.zeros(n), np.zeros((n, n)),
         np.zeros((n, n)), np.zeros(n)),
    )


@numba.njit(cache=True, inline="always")
def _packed_system(p_ptr):
    """The :class:`FullSystem` whose arrays are views of ``p`` (:func:`pack`)."""
    return FullSystem(int(packing.scalar(p_ptr, _KINEMATICS)), packing.vector(p_ptr, _MINV),
                      packing.scalar(p_ptr, _GRAVITY), packing.int_matrix(p_ptr, _BODY_DOF),
                      packing.matrix(p_ptr, _BODY_PAR), packing.int_matrix(p_ptr, _EL_DOF),
                      packing.matrix(p_ptr, _EL_PAR), packing.int_matrix(p_ptr, _WHEEL_DOF),
                      packing.matrix(p_ptr, _WHEEL_PAR), packing.scalar(p_ptr, _HERTZ_G),
                      packing.vector(p_ptr, _OFFSETS), packing.vector(p_ptr, _DEPTHS),
                      packing.scalar(p_ptr, _WAVELENGTH), int(packing.scalar(p_ptr, _TRACK_KIND)),
                      packing.scalar(p_ptr, _TABLE_DX), packing.matrix(p_ptr, _TABLE),
                      packing.int_vector(p_ptr, _WHEEL_RAIL))


# The field reads its arrays straight from ``p`` (not through :func:`_packed_system`): an evaluation is then the
# arithmetic alone (``reference_ode.packing``).
@numba.njit(cache=True, inline="always")
def _field(t, y_ptr, p_ptr, out_ptr, n):
    eta = packing.vector(p_ptr, _ETA)
    at = packing.vector(p_ptr, _ETA_AT)
    if t != at[0]:  # the rail heights at the scratch's time are these (``kernels._packed_track``)
        _track(int(packing.scalar(p_ptr, _TRACK_KIND)), packing.vector(p_ptr, _OFFSETS),
               packing.vector(p_ptr, _DEPTHS), packing.scalar(p_ptr, _WAVELENGTH), packing.scalar(p_ptr, _TABLE_DX),
               packing.matrix(p_ptr, _TABLE), packing.int_vector(p_ptr, _WHEEL_RAIL), t, packing.speed(p_ptr), eta)
        at[0] = t
    _accel(int(packing.scalar(p_ptr, _KINEMATICS)), packing.scalar(p_ptr, _GRAVITY),
           packing.int_matrix(p_ptr, _BODY_DOF), packing.matrix(p_ptr, _BODY_PAR), packing.int_matrix(p_ptr, _EL_DOF),
           packing.matrix(p_ptr, _EL_PAR), packing.int_matrix(p_ptr, _WHEEL_DOF), packing.matrix(p_ptr, _WHEEL_PAR),
           packing.scalar(p_ptr, _HERTZ_G), numba.carray(y_ptr, n), eta, packing.vector(p_ptr, _P),
           numba.carray(out_ptr, n))


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def field(t, y_ptr, p_ptr, out_ptr, n):
    """``f(t, y)`` on a packed :class:`FullSystem` (:func:`pack`), IEEE arithmetic (the RK4's)."""
    _field(t, y_ptr, p_ptr, out_ptr, n)


# ``fastmath={"afn"}``, the adaptive integrator's (``reference_ode.dop853``).
@numba.cfunc(FIELD_SIGNATURE, cache=True, fastmath={"afn"})
def field_afn(t, y_ptr, p_ptr, out_ptr, n):
    """:func:`field` with approximate library functions (the compiled DOP853's)."""
    _field(t, y_ptr, p_ptr, out_ptr, n)


@numba.njit(cache=True)
def contact_forces(sy, t, y, speed, out):
    """Wheel-rail forces [N] into ``out``, shape (nw,): ``hertz_scale (delta_i / G)^(3/2)``."""
    n = sy.minv.shape[0]
    for i in range(sy.wheel_dof.shape[0]):
        u, _, _, _, _, _, _ = _point(sy.kinematics, y, n, sy.wheel_dof[i, 0], sy.wheel_dof[i, 1], sy.wheel_dof[i, 2],
                                     sy.wheel_par[i, 0], sy.wheel_par[i, 1])
        eta = _wheel_eta(sy.track_kind, sy.offsets[i], sy.depths[i], sy.wavelength, sy.table_dx, sy.table,
                         sy.wheel_rail[i], t, speed)
        out[i] = sy.wheel_par[i, 2] * _hertz_force(u - eta, sy.hertz_g)


@numba.njit(cache=True)
def contact_forces_at(sy, t, ys, speed, out):
    """Wheel-rail forces [N] of each sampled state into ``out``, shape (k, nw); ``t`` (k,), ``ys`` (k, 2n)."""
    for i in range(ys.shape[0]):
        contact_forces(sy, t[i], ys[i], speed, out[i])


@numba.njit(cache=True)
def accelerations(sy, t, ys, speed, out):
    """``q''`` of each sampled state into ``out``, shape (k, n) (``t`` (k,), ``ys`` (k, 2n))."""
    n = sy.minv.shape[0]
    f = np.empty(2 * n)
    for i in range(ys.shape[0]):
        rhs(sy, t[i], ys[i], speed, f)
        out[i, :] = f[n:]


@numba.njit(cache=True, inline="always")
def _side(kin, y, n, z, t, p, s, lat, sign, k, dof, w, hess, drate, base):
    """Fill slots ``base .. base+2`` of an element's local arrays for one end; returns ``(u, u')``."""
    u, rate, gt, gp, htt, htp, hpp = _point(kin, y, n, z, t, p, s, lat)
    dof[base] = z
    dof[base + 1] = t
    dof[base + 2] = p
    w[base] = sign
    w[base + 1] = sign * gt
    w[base + 2] = sign * gp
    vt = y[n + t] if t >= 0 else 0.0
    vp = y[n + p] if p >= 0 else 0.0
    hess[base + 1, base + 1] = sign * htt
    hess[base + 1, base + 2] = sign * htp
    hess[base + 2, base + 1] = sign * htp
    hess[base + 2, base + 2] = sign * hpp
    drate[base] = 0.0
    drate[base + 1] = sign * (htt * vt + htp * vp)
    drate[base + 2] = sign * (htp * vt + hpp * vp)
    return u, rate


@numba.njit(cache=True)
def _jacobian(sy, t, y, speed, out, P, dPq, dPv, mq):
    """Exact ``df/dy`` into ``out`` (2n, 2n); ``P``, ``mq`` (n,) and ``dPq``, ``dPv`` (n, n) are scratch.

    ``P`` is the generalized force (velocity terms included), ``dPq = dP/dq``, ``dPv = dP/dv``; then
    ``dv'/dq = (dP/dq - P dM/dq / M) / M`` row by row (``M`` diagonal, only the roll entry of a pitching body
    depends on ``q``, through its pitch).
    """
    kin = sy.kinematics
    n = sy.minv.shape[0]
    out[:, :] = 0.0
    dPq[:, :] = 0.0
    dPv[:, :] = 0.0
    for i in range(n):
        out[i, n + i] = 1.0
        P[i] = 0.0
    for b in range(sy.body_dof.shape[0]):
        P[sy.body_dof[b, 0]] += sy.body_par[b, 0] * sy.gravity
    dof = np.empty(6, dtype=np.int64)
    w = np.zeros(6)
    hess = np.zeros((6, 6))
    drate = np.zeros(6)
    for e in range(sy.el_dof.shape[0]):
        ed = sy.el_dof[e]
        ep = sy.el_par[e]
        k, c = ep[4], ep[5]
        hess[:, :] = 0.0
        ua, ra = _side(kin, y, n, ed[0], ed[1], ed[2], ep[0], ep[1], 1.0, k, dof, w, hess, drate, 0)
        delta = ua
        rate = ra
        if ed[3] >= 0:
            ub, rb = _side(kin, y, n, ed[3], ed[4], ed[5], ep[2], ep[3], -1.0, k, dof, w, hess, drate, 3)
            delta -= ub
            rate -= rb
        else:
            for r in range(3, 6):
                dof[r] = -1
        f = k * delta + c * rate
        # P_r = -f w_r:  dP_r/dq_s = -w_r (k w_s + c drate_s) - f hess_rs,  dP_r/dv_s = -c w_r w_s
        for r in range(6):
            dr = dof[r]
            if dr < 0:
                continue
            P[dr] -= f * w[r]
            for s in range(6):
                ds = dof[s]
                if ds < 0:
                    continue
                dPq[dr, ds] -= w[r] * (k * w[s] + c * drate[s]) + f * hess[r, s]
                dPv[dr, ds] -= c * w[r] * w[s]
    for i in range(sy.wheel_dof.shape[0]):
        hess[:, :] = 0.0
        wd = sy.wheel_dof[i]
        u, _ = _side(kin, y, n, wd[0], wd[1], wd[2], sy.wheel_par[i, 0], sy.wheel_par[i, 1], 1.0, 0.0, dof, w, hess,
                     drate, 0)
        delta = u - _wheel_eta(sy.track_kind, sy.offsets[i], sy.depths[i], sy.wavelength, sy.table_dx, sy.table,
                               sy.wheel_rail[i], t, speed)
        scale = sy.wheel_par[i, 2]
        F = scale * _hertz_force(delta, sy.hertz_g)
        kh = scale * _hertz_stiffness(delta, sy.hertz_g)
        for r in range(3):
            dr = dof[r]
            if dr < 0:
                continue
            P[dr] -= F * w[r]
            for s in range(3):
                ds = dof[s]
                if ds >= 0:
                    dPq[dr, ds] -= kh * w[r] * w[s] + F * hess[r, s]
    for b in range(sy.body_dof.shape[0]):
        z, tt, p = sy.body_dof[b, 0], sy.body_dof[b, 1], sy.body_dof[b, 2]
        mq[z] = sy.body_par[b, 0]
        if tt >= 0:
            mq[tt] = sy.body_par[b, 1]
        if p >= 0:
            mq[p] = sy.body_par[b, 2]
        if tt >= 0 and p >= 0 and kin == EXACT:
            ix, iz = sy.body_par[b, 2], sy.body_par[b, 3]
            st = math.sin(y[tt])
            ct = math.cos(y[tt])
            sc = st * ct
            c2 = ct * ct - st * st
            td = y[n + tt]
            pd = y[n + p]
            # the velocity terms moved to the force side: G_t = -(Ix - Iz) sc pd^2, G_p = -2 (Iz - Ix) sc td pd
            P[tt] -= (ix - iz) * sc * pd * pd
            dPq[tt, tt] -= (ix - iz) * c2 * pd * pd
            dPv[tt, p] -= 2.0 * (ix - iz) * sc * pd
            P[p] -= 2.0 * (iz - ix) * sc * td * pd
            dPq[p, tt] -= 2.0 * (iz - ix) * c2 * td * pd
            dPv[p, tt] -= 2.0 * (iz - ix) * sc * pd
            dPv[p, p] -= 2.0 * (iz - ix) * sc * td
            mq[p] = ix * ct * ct + iz * st * st
            # d(P/M)/dtheta gains -P dM/dtheta / M^2 with dM/dtheta = 2 (Iz - Ix) sc
            out[n + p, tt] -= P[p] * 2.0 * (iz - ix) * sc / (mq[p] * mq[p])
    for i in range(n):
        inv = 1.0 / mq[i]
        for j in range(n):
            out[n + i, j] += dPq[i, j] * inv
            out[n + i, n + j] = dPv[i, j] * inv


@numba.njit(cache=True)
def jacobian_scratch(n):
    """Work arrays of :func:`_jacobian` for ``n`` DOF: ``(P, dPq, dPv, mq)``, shapes (n,), (n, n), (n, n), (n,)."""
    return np.empty(n), np.empty((n, n)), np.empty((n, n)), np.empty(n)


@numba.njit(cache=True)
def jacobian(sy, t, y, speed, out):
    """Exact ``df/dy`` into ``out``, shape (2n, 2n)."""
    P, dPq, dPv, mq = jacobian_scratch(sy.minv.shape[0])
    _jacobian(sy, t, y, speed, out, P, dPq, dPv, mq)


# Defined last: a cfunc compiles where it is defined, so the functions it calls must exist above it.
@numba.cfunc(FIELD_SIGNATURE, cache=True)
def field_and_jacobian(t, y_ptr, p_ptr, out_ptr, n):
    """The field then its exact Jacobian, row-major (``n + n n`` values: ``reference_ode.integrate``), by
    :func:`rhs` and :func:`_jacobian` on the packed :class:`FullSystem` (its scratch in ``p`` too)."""
    sy = _packed_system(p_ptr)
    speed = packing.speed(p_ptr)
    y = numba.carray(y_ptr, n)
    out = numba.carray(out_ptr, n + n * n)
    rhs(sy, t, y, speed, out[:n])
    _jacobian(sy, t, y, speed, out[n:].reshape((n, n)), packing.vector(p_ptr, _P), packing.matrix(p_ptr, _DPQ),
              packing.matrix(p_ptr, _DPV), packing.vector(p_ptr, _MQ))
