"""Compiled (numba) right-hand sides, Jacobians and fixed-step RK4 loops.

Everything here works on a :class:`System`, a named tuple of arrays built once
per model by :func:`reference_ode.rhs.make_system`, and writes into arrays the
caller provides, so the step loops allocate nothing. The wheel-rail law and the
irregularity are the shared definitions of ``wagon.contact`` and
``wagon.track``, compiled here, not re-typed.

State ``y = [q, v]`` (shape ``(2 n,)``), first-order system ``y' = f(t, y)``:
``q' = v``, ``v' = M^-1 (Q(t, q, v))`` with the diagonal mass matrix ``M``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from wagon.contact import hertz_force, hertz_stiffness
from wagon.model import BLOWUP_BOUND
from wagon.track import irregularity

_hertz_force = numba.njit(cache=True)(hertz_force)
_hertz_stiffness = numba.njit(cache=True)(hertz_stiffness)
_irregularity = numba.njit(cache=True)(irregularity)

#: ``System.kinematics`` codes.
PAPER = 0
EXACT = 1

#: Status codes returned by the loops (mapped to ``wagon.model.Status`` by the caller).
OK = 0
BLOWUP = 1

#: Fraction of a step below which an output time counts as lying on the grid:
#: far above the rounding of ``t0 + k h`` (1e-16 relative) and far below any step.
GRID_TOL = 1.0e-6


class System(NamedTuple):
    """Compiled description of one wagon model (all SI).

    Attributes
    ----------
    kinematics : int
        :data:`PAPER` (small-angle matrices) or :data:`EXACT` (``s sin theta``).
    minv : ndarray, shape (n,)
        Inverse of the diagonal mass matrix [1/kg, 1/(kg m^2)].
    gacc : ndarray, shape (n,)
        ``M^-1 F_g`` [m/s^2], zero on pitch rows.
    mc, mk : ndarray, shape (n, n)
        ``M^-1 C`` [1/s] and ``M^-1 K`` [1/s^2] (used by paper kinematics).
    wheel_dof : ndarray of int64, shape (nw,)
        Coordinate of the wheelset of each contact.
    offsets : ndarray, shape (nw,)
        Distance of each wheel behind the leading one [m].
    hertz_g : float
        Hertz coefficient ``G`` [m/N^(2/3)].
    depth, wavelength : float
        Irregularity depth ``a`` and wavelength ``d`` [m]; ``depth = 0`` is flat track.
    el_dof : ndarray of int64, shape (ne, 4)
        Per spring-damper: ``(z_a, theta_a, z_b, theta_b)`` coordinate indices, -1 where absent.
    el_par : ndarray, shape (ne, 4)
        Per spring-damper: ``(s_a, s_b, k, c)``.
    """

    kinematics: int
    minv: np.ndarray
    gacc: np.ndarray
    mc: np.ndarray
    mk: np.ndarray
    wheel_dof: np.ndarray
    offsets: np.ndarray
    hertz_g: float
    depth: float
    wavelength: float
    el_dof: np.ndarray
    el_par: np.ndarray


@numba.njit(cache=True)
def compression(sy, t, y, speed, i):
    """Compression ``delta_i = z_wi - eta_i(t)`` [m] of contact ``i``."""
    return y[sy.wheel_dof[i]] - _irregularity(t, speed, sy.offsets[i], sy.depth, sy.wavelength)


@numba.njit(cache=True)
def rhs(sy, t, y, speed, out):
    """``out[:] = f(t, y)``, shape (2n,); allocation-free."""
    n = sy.minv.shape[0]
    for i in range(n):
        out[i] = y[n + i]
    if sy.kinematics == PAPER:
        for i in range(n):
            acc = sy.gacc[i]
            for j in range(n):
                acc -= sy.mc[i, j] * y[n + j] + sy.mk[i, j] * y[j]
            out[n + i] = acc
    else:
        for i in range(n):
            out[n + i] = sy.gacc[i]
        for e in range(sy.el_dof.shape[0]):
            za, tha, zb, thb = sy.el_dof[e, 0], sy.el_dof[e, 1], sy.el_dof[e, 2], sy.el_dof[e, 3]
            s_a, s_b, k, c = sy.el_par[e, 0], sy.el_par[e, 1], sy.el_par[e, 2], sy.el_par[e, 3]
            delta = y[za]
            rate = y[n + za]
            wa = 0.0
            wb = 0.0
            if tha >= 0:
                wa = s_a * math.cos(y[tha])
                delta += s_a * math.sin(y[tha])
                rate += wa * y[n + tha]
            if zb >= 0:
                delta -= y[zb]
                rate -= y[n + zb]
            if thb >= 0:
                wb = s_b * math.cos(y[thb])
                delta -= s_b * math.sin(y[thb])
                rate -= wb * y[n + thb]
            f = k * delta + c * rate
            out[n + za] -= sy.minv[za] * f
            if tha >= 0:
                out[n + tha] -= sy.minv[tha] * f * wa
            if zb >= 0:
                out[n + zb] += sy.minv[zb] * f
            if thb >= 0:
                out[n + thb] += sy.minv[thb] * f * wb
    for i in range(sy.wheel_dof.shape[0]):
        d = sy.wheel_dof[i]
        out[n + d] -= sy.minv[d] * _hertz_force(compression(sy, t, y, speed, i), sy.hertz_g)


@numba.njit(cache=True)
def contact_forces(sy, t, y, speed, out):
    """Wheel-rail forces [N] into ``out``, shape (nw,)."""
    for i in range(sy.wheel_dof.shape[0]):
        out[i] = _hertz_force(compression(sy, t, y, speed, i), sy.hertz_g)


@numba.njit(cache=True)
def jacobian(sy, t, y, speed, out):
    """Exact ``df/dy`` into ``out``, shape (2n, 2n); Hertz stiffness from ``wagon.contact``."""
    n = sy.minv.shape[0]
    out[:, :] = 0.0
    for i in range(n):
        out[i, n + i] = 1.0
    if sy.kinematics == PAPER:
        for i in range(n):
            for j in range(n):
                out[n + i, j] = -sy.mk[i, j]
                out[n + i, n + j] = -sy.mc[i, j]
    else:
        dof = np.empty(4, dtype=np.int64)
        w = np.zeros(4)
        u = np.zeros(4)
        gdiag = np.zeros(4)
        for e in range(sy.el_dof.shape[0]):
            for r in range(4):
                dof[r] = sy.el_dof[e, r]
                w[r] = 0.0
                u[r] = 0.0
                gdiag[r] = 0.0
            s_a, s_b, k, c = sy.el_par[e, 0], sy.el_par[e, 1], sy.el_par[e, 2], sy.el_par[e, 3]
            delta = 0.0
            w[0] = 1.0
            w[2] = -1.0
            delta += y[dof[0]]
            if dof[1] >= 0:
                th = y[dof[1]]
                w[1] = s_a * math.cos(th)
                u[1] = -s_a * math.sin(th) * y[n + dof[1]]
                gdiag[1] = -s_a * math.sin(th)
                delta += s_a * math.sin(th)
            if dof[2] >= 0:
                delta -= y[dof[2]]
            if dof[3] >= 0:
                th = y[dof[3]]
                w[3] = -s_b * math.cos(th)
                u[3] = s_b * math.sin(th) * y[n + dof[3]]
                gdiag[3] = s_b * math.sin(th)
                delta -= s_b * math.sin(th)
            rate = 0.0
            for r in range(4):
                if dof[r] >= 0:
                    rate += w[r] * y[n + dof[r]]
            f = k * delta + c * rate
            # Q_r = -f w_r:  dQ_r/dq_s = -w_r (k w_s + c u_s) - f dw_r/dq_s,  dQ_r/dv_s = -c w_r w_s
            for r in range(4):
                if dof[r] < 0:
                    continue
                mr = sy.minv[dof[r]]
                for s in range(4):
                    if dof[s] < 0:
                        continue
                    out[n + dof[r], dof[s]] -= mr * w[r] * (k * w[s] + c * u[s])
                    out[n + dof[r], n + dof[s]] -= mr * c * w[r] * w[s]
                out[n + dof[r], dof[r]] -= mr * f * gdiag[r]
    for i in range(sy.wheel_dof.shape[0]):
        d = sy.wheel_dof[i]
        out[n + d, d] -= sy.minv[d] * _hertz_stiffness(compression(sy, t, y, speed, i), sy.hertz_g)


@numba.njit(cache=True)
def is_blowup(y):
    """True when ``y`` holds a non-finite entry or one beyond ``BLOWUP_BOUND``."""
    for i in range(y.shape[0]):
        v = y[i]
        if not (abs(v) <= BLOWUP_BOUND):  # also catches NaN
            return True
    return False


@numba.njit(cache=True)
def rk4_step(sy, t, y, h, speed, k1, k2, k3, k4, tmp, out):
    """One classical RK4 step from ``(t, y)`` of size ``h`` into ``out`` (may alias neither input)."""
    m = y.shape[0]
    rhs(sy, t, y, speed, k1)
    for i in range(m):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    rhs(sy, t + 0.5 * h, tmp, speed, k2)
    for i in range(m):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    rhs(sy, t + 0.5 * h, tmp, speed, k3)
    for i in range(m):
        tmp[i] = y[i] + h * k3[i]
    rhs(sy, t + h, tmp, speed, k4)
    for i in range(m):
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@numba.njit(cache=True)
def simulate_rk4(sy, y0, t0, h, t_eval, speed, out_y, out_f):
    """RK4 on the grid ``t0 + k h``; states at ``t_eval`` (sorted, >= t0) into ``out_y``.

    An output off the grid is reached by a partial step from the last grid
    point into a scratch array, so the grid itself is never disturbed.

    Returns
    -------
    n_ok : int
        Number of valid leading rows of ``out_y`` / ``out_f``.
    status : int
        :data:`OK` or :data:`BLOWUP`.
    """
    m = y0.shape[0]
    y = y0.copy()
    ynew = np.empty(m)
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    tmp = np.empty(m)
    tol = GRID_TOL * h
    k = 0
    if is_blowup(y):
        return 0, BLOWUP
    for j in range(t_eval.shape[0]):
        te = t_eval[j]
        while t0 + (k + 1) * h <= te + tol:
            rk4_step(sy, t0 + k * h, y, h, speed, k1, k2, k3, k4, tmp, ynew)
            k += 1
            if is_blowup(ynew):
                return j, BLOWUP
            y[:] = ynew
        tg = t0 + k * h
        dt = te - tg
        if dt > tol:
            rk4_step(sy, tg, y, dt, speed, k1, k2, k3, k4, tmp, ynew)
            if is_blowup(ynew):
                return j, BLOWUP
            out_y[j, :] = ynew
        else:
            out_y[j, :] = y
        contact_forces(sy, te, out_y[j], speed, out_f[j])
    return t_eval.shape[0], OK


@numba.njit(cache=True)
def flow_rk4(sy, y0s, t0, h, n_steps, last_dt, speed, out):
    """Flow each row of ``y0s`` (k, 2n) over ``n_steps`` steps of ``h`` then one of ``last_dt`` (if > 0).

    Returns ``status`` of shape (k,): :data:`OK` or :data:`BLOWUP` per row;
    a failed row of ``out`` is NaN.
    """
    nrow, m = y0s.shape
    status = np.zeros(nrow, dtype=np.int64)
    y = np.empty(m)
    ynew = np.empty(m)
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    tmp = np.empty(m)
    for r in range(nrow):
        y[:] = y0s[r]
        bad = is_blowup(y)
        step = 0
        while step < n_steps and not bad:
            rk4_step(sy, t0 + step * h, y, h, speed, k1, k2, k3, k4, tmp, ynew)
            step += 1
            bad = is_blowup(ynew)
            y[:] = ynew
        if not bad and last_dt > 0.0:
            rk4_step(sy, t0 + n_steps * h, y, last_dt, speed, k1, k2, k3, k4, tmp, ynew)
            bad = is_blowup(ynew)
            y[:] = ynew
        if bad:
            status[r] = BLOWUP
            out[r, :] = np.nan
        else:
            out[r, :] = y
    return status


@numba.njit(cache=True)
def _tangent_stage(sy, t, y, Y, speed, J, ky, KY):
    rhs(sy, t, y, speed, ky)
    jacobian(sy, t, y, speed, J)
    m, p = Y.shape
    for i in range(m):
        for c in range(p):
            acc = 0.0
            for j in range(m):
                acc += J[i, j] * Y[j, c]
            KY[i, c] = acc


@numba.njit(cache=True)
def flow_tangent_rk4(sy, y0, Q0, t0, h, n_steps, last_dt, speed):
    """RK4 on the state and its variational equations ``Q' = J(t, y) Q`` together.

    RK4 applied to the augmented system gives exactly the derivative of the
    discrete RK4 map, so ``Q1`` is the Jacobian of the same flow
    :func:`flow_rk4` computes.

    Returns
    -------
    y1 : ndarray, shape (2n,)
    Q1 : ndarray, shape (2n, p)
    status : int
    """
    m = y0.shape[0]
    p = Q0.shape[1]
    y = y0.copy()
    Y = Q0.copy()
    J = np.empty((m, m))
    ty = np.empty(m)
    TY = np.empty((m, p))
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    K1 = np.empty((m, p))
    K2 = np.empty((m, p))
    K3 = np.empty((m, p))
    K4 = np.empty((m, p))
    total = n_steps + (1 if last_dt > 0.0 else 0)
    for step in range(total):
        if step < n_steps:
            t = t0 + step * h
            hh = h
        else:
            t = t0 + n_steps * h
            hh = last_dt
        _tangent_stage(sy, t, y, Y, speed, J, k1, K1)
        for i in range(m):
            ty[i] = y[i] + 0.5 * hh * k1[i]
            for c in range(p):
                TY[i, c] = Y[i, c] + 0.5 * hh * K1[i, c]
        _tangent_stage(sy, t + 0.5 * hh, ty, TY, speed, J, k2, K2)
        for i in range(m):
            ty[i] = y[i] + 0.5 * hh * k2[i]
            for c in range(p):
                TY[i, c] = Y[i, c] + 0.5 * hh * K2[i, c]
        _tangent_stage(sy, t + 0.5 * hh, ty, TY, speed, J, k3, K3)
        for i in range(m):
            ty[i] = y[i] + hh * k3[i]
            for c in range(p):
                TY[i, c] = Y[i, c] + hh * K3[i, c]
        _tangent_stage(sy, t + hh, ty, TY, speed, J, k4, K4)
        for i in range(m):
            y[i] += hh / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            for c in range(p):
                Y[i, c] += hh / 6.0 * (K1[i, c] + 2.0 * K2[i, c] + 2.0 * K3[i, c] + K4[i, c])
        if is_blowup(y) or not np.all(np.isfinite(Y)):
            return y, Y, BLOWUP
    return y, Y, OK
