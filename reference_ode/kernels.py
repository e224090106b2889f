"""Compiled (numba) right-hand sides and Jacobians of the planar wagons, and the vertical wagons' sample loop.

Everything here works on a :class:`System`, a named tuple of arrays built once
per model by :func:`reference_ode.model.make_system`, or on the same system packed
into one parameter array (:func:`pack`) for the compiled fields the integrators take
(``field_paper``, ``field_exact`` and their ``_afn`` twins, ``field_and_jacobian``:
``reference_ode.integrate``, ``reference_ode.dop853``). The wheel-rail law and the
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

from reference_ode import packing
from reference_ode.integrate import FIELD_SIGNATURE, is_blowup, rk4_step
from wagon.contact import hertz_force, hertz_stiffness
from wagon.track import irregularity, profile_irregularity

_hertz_force = numba.njit(cache=True, inline="always")(hertz_force)
_hertz_stiffness = numba.njit(cache=True, inline="always")(hertz_stiffness)
_irregularity = numba.njit(cache=True, inline="always")(irregularity)
_profile_irregularity = numba.njit(cache=True, inline="always")(profile_irregularity)

#: ``System.kinematics`` codes.
PAPER = 0
EXACT = 1

#: ``System.track_kind`` codes: the cosine formula, or a sampled profile interpolated linearly.
COSINE = 0
PROFILE = 1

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
        Irregularity depth ``a`` and wavelength ``d`` [m]; ``depth = 0`` is flat track (:data:`COSINE`).
    track_kind : int
        :data:`COSINE` (``wagon.track.irregularity`` with ``depth``, ``wavelength``) or :data:`PROFILE`
        (``wagon.track.profile_irregularity`` on ``table``: the random track's stored profile).
    table_dx : float
        Grid step of ``table`` [m] (:data:`PROFILE`).
    table : ndarray, shape (n_rails, n_points)
        Profile values [m] at ``x_j = j table_dx``, one row per rail the wheels read (:data:`PROFILE`;
        all zero on flat track and unused by :data:`COSINE`).
    wheel_rail : ndarray of int64, shape (nw,)
        Row of ``table`` each wheel reads.
    el_dof : ndarray of int64, shape (ne, 4)
        Per spring-damper: ``(z_a, theta_a, z_b, theta_b)`` coordinate indices, -1 where absent.
    el_par : ndarray, shape (ne, 4)
        Per spring-damper: ``(s_a, s_b, k, c)``.
    lin_row, lin_col : ndarray of int64, shape (nnz,)
        Positions of the nonzeros of ``M^-1 K`` or ``M^-1 C``.
    lin_k, lin_c : ndarray, shape (nnz,)
        ``M^-1 K`` and ``M^-1 C`` at those positions.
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
    track_kind: int
    table_dx: float
    table: np.ndarray
    wheel_rail: np.ndarray
    el_dof: np.ndarray
    el_par: np.ndarray
    lin_row: np.ndarray
    lin_col: np.ndarray
    lin_k: np.ndarray
    lin_c: np.ndarray


@numba.njit(cache=True, inline="always")
def _wheel_eta(kind, offset, depth, wavelength, table_dx, table, rail, t, speed):
    """``eta_i(t)`` [m] of one wheel: the cosine formula or the stored profile (``wagon.track``)."""
    if kind == PROFILE:
        return _profile_irregularity(t, speed, offset, table_dx, table[rail])
    return _irregularity(t, speed, offset, depth, wavelength)


@numba.njit(cache=True, inline="always")
def _track(kind, offsets, depth, wavelength, table_dx, table, wheel_rail, t, speed, eta):
    """``eta[i] = eta_i(t)`` [m] for every wheel (:func:`_wheel_eta`)."""
    for i in range(offsets.shape[0]):
        eta[i] = _wheel_eta(kind, offsets[i], depth, wavelength, table_dx, table, wheel_rail[i], t, speed)


@numba.njit(cache=True, inline="always")
def _accel_paper(minv, gacc, lin_row, lin_col, lin_k, lin_c, wheel_dof, hertz_g, y, eta, out):
    """``out = f(y)`` for paper kinematics given the rail heights ``eta`` (nw,); allocation-free.

    The fields of :class:`System` come as separate arrays: reading an array out
    of a named tuple inside the step loop costs a reference-count round trip
    each time (measured: about twice the cost of the whole right-hand side).
    """
    n = minv.shape[0]
    for i in range(n):
        out[i] = y[n + i]
        out[n + i] = gacc[i]
    # M^-1 C and M^-1 K are sparse: loop over their stored nonzeros only
    for e in range(lin_row.shape[0]):
        j = lin_col[e]
        out[n + lin_row[e]] -= lin_k[e] * y[j] + lin_c[e] * y[n + j]
    for i in range(wheel_dof.shape[0]):
        d = wheel_dof[i]
        out[n + d] -= minv[d] * _hertz_force(y[d] - eta[i], hertz_g)


@numba.njit(cache=True, inline="always")
def _accel_exact(minv, gacc, el_dof, el_par, wheel_dof, hertz_g, y, eta, out):
    """``out = f(y)`` for exact planar kinematics (``s sin theta``), given ``eta``; allocation-free."""
    n = minv.shape[0]
    for i in range(n):
        out[i] = y[n + i]
        out[n + i] = gacc[i]
    for e in range(el_dof.shape[0]):
        za, tha, zb, thb = el_dof[e, 0], el_dof[e, 1], el_dof[e, 2], el_dof[e, 3]
        s_a, s_b, k, c = el_par[e, 0], el_par[e, 1], el_par[e, 2], el_par[e, 3]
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
        out[n + za] -= minv[za] * f
        if tha >= 0:
            out[n + tha] -= minv[tha] * f * wa
        if zb >= 0:
            out[n + zb] += minv[zb] * f
        if thb >= 0:
            out[n + thb] += minv[thb] * f * wb
    for i in range(wheel_dof.shape[0]):
        d = wheel_dof[i]
        out[n + d] -= minv[d] * _hertz_force(y[d] - eta[i], hertz_g)


@numba.njit(cache=True)
def rhs(sy, t, y, speed, out):
    """``out[:] = f(t, y)``, shape (2n,) (pointwise use; the loops call the inlined core)."""
    eta = np.empty(sy.offsets.shape[0])
    _track(sy.track_kind, sy.offsets, sy.depth, sy.wavelength, sy.table_dx, sy.table, sy.wheel_rail, t, speed, eta)
    if sy.kinematics == PAPER:
        _accel_paper(sy.minv, sy.gacc, sy.lin_row, sy.lin_col, sy.lin_k, sy.lin_c, sy.wheel_dof, sy.hertz_g,
                     y, eta, out)
    else:
        _accel_exact(sy.minv, sy.gacc, sy.el_dof, sy.el_par, sy.wheel_dof, sy.hertz_g, y, eta, out)


# The field as one compiled function of a packed parameter array (``reference_ode.packing``), for the integrators
# that serve every family (``reference_ode.integrate``'s RK4, ``reference_ode.dop853``). The slots of ``pack``:
_KINEMATICS, _HERTZ_G, _DEPTH, _WAVELENGTH, _TRACK_KIND, _TABLE_DX = range(6)
(_MINV, _GACC, _MC, _MK, _LIN_ROW, _LIN_COL, _LIN_K, _LIN_C, _WHEEL_DOF, _OFFSETS, _TABLE, _WHEEL_RAIL, _EL_DOF,
 _EL_PAR, _ETA, _ETA_AT) = range(16)


def pack(sy: System) -> np.ndarray:
    """``sy`` as the parameter array of this module's fields (speed 0: set per call, ``packing.with_speed``)."""
    return packing.pack(
        (float(sy.kinematics), sy.hertz_g, sy.depth, sy.wavelength, float(sy.track_kind), sy.table_dx),
        (sy.minv, sy.gacc, sy.mc, sy.mk, sy.lin_row, sy.lin_col, sy.lin_k, sy.lin_c, sy.wheel_dof, sy.offsets,
         sy.table, sy.wheel_rail, sy.el_dof, sy.el_par, np.zeros(sy.offsets.shape[0]), np.full(1, np.nan)),
    )


@numba.njit(cache=True, inline="always")
def _packed_system(p_ptr):
    """The :class:`System` whose arrays are views of ``p`` (:func:`pack`)."""
    return System(int(packing.scalar(p_ptr, _KINEMATICS)), packing.vector(p_ptr, _MINV), packing.vector(p_ptr, _GACC),
                  packing.matrix(p_ptr, _MC), packing.matrix(p_ptr, _MK), packing.int_vector(p_ptr, _WHEEL_DOF),
                  packing.vector(p_ptr, _OFFSETS), packing.scalar(p_ptr, _HERTZ_G), packing.scalar(p_ptr, _DEPTH),
                  packing.scalar(p_ptr, _WAVELENGTH), int(packing.scalar(p_ptr, _TRACK_KIND)),
                  packing.scalar(p_ptr, _TABLE_DX), packing.matrix(p_ptr, _TABLE),
                  packing.int_vector(p_ptr, _WHEEL_RAIL), packing.int_matrix(p_ptr, _EL_DOF),
                  packing.matrix(p_ptr, _EL_PAR), packing.int_vector(p_ptr, _LIN_ROW),
                  packing.int_vector(p_ptr, _LIN_COL), packing.vector(p_ptr, _LIN_K), packing.vector(p_ptr, _LIN_C))


@numba.njit(cache=True, inline="always")
def _packed_track(t, p_ptr):
    """The rail height of every wheel at ``t`` in ``p``'s scratch, which it returns.

    Computed only when ``t`` differs from the time the scratch holds (``_ETA_AT``): RK4's second and third
    stages share their time, as a step's first stage often does the last one's before it, and a rail height
    depends on the time alone (docs/model.md §3), so the same value comes back to the bit.
    """
    eta = packing.vector(p_ptr, _ETA)
    at = packing.vector(p_ptr, _ETA_AT)
    if t != at[0]:
        _track(int(packing.scalar(p_ptr, _TRACK_KIND)), packing.vector(p_ptr, _OFFSETS),
               packing.scalar(p_ptr, _DEPTH), packing.scalar(p_ptr, _WAVELENGTH), packing.scalar(p_ptr, _TABLE_DX),
               packing.matrix(p_ptr, _TABLE), packing.int_vector(p_ptr, _WHEEL_RAIL), t, packing.speed(p_ptr), eta)
        at[0] = t
    return eta


# The fields read their arrays straight from ``p`` (not through :func:`_packed_system`): an evaluation is then
# the arithmetic alone (``reference_ode.packing``).
@numba.njit(cache=True, inline="always")
def _field_paper(t, y_ptr, p_ptr, out_ptr, n):
    # every view before the rail heights are written into p: the header is then read once
    minv, gacc = packing.vector(p_ptr, _MINV), packing.vector(p_ptr, _GACC)
    lin_row, lin_col = packing.int_vector(p_ptr, _LIN_ROW), packing.int_vector(p_ptr, _LIN_COL)
    lin_k, lin_c = packing.vector(p_ptr, _LIN_K), packing.vector(p_ptr, _LIN_C)
    wheel_dof, hertz_g = packing.int_vector(p_ptr, _WHEEL_DOF), packing.scalar(p_ptr, _HERTZ_G)
    eta = _packed_track(t, p_ptr)
    _accel_paper(minv, gacc, lin_row, lin_col, lin_k, lin_c, wheel_dof, hertz_g, numba.carray(y_ptr, n), eta,
                 numba.carray(out_ptr, n))


@numba.njit(cache=True, inline="always")
def _field_exact(t, y_ptr, p_ptr, out_ptr, n):
    minv, gacc = packing.vector(p_ptr, _MINV), packing.vector(p_ptr, _GACC)
    el_dof, el_par = packing.int_matrix(p_ptr, _EL_DOF), packing.matrix(p_ptr, _EL_PAR)
    wheel_dof, hertz_g = packing.int_vector(p_ptr, _WHEEL_DOF), packing.scalar(p_ptr, _HERTZ_G)
    eta = _packed_track(t, p_ptr)
    _accel_exact(minv, gacc, el_dof, el_par, wheel_dof, hertz_g, numba.carray(y_ptr, n), eta, numba.carray(out_ptr, n))


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def field_paper(t, y_ptr, p_ptr, out_ptr, n):
    """``f(t, y)`` of paper kinematics on a packed :class:`System` (:func:`pack`), IEEE arithmetic (the RK4's)."""
    _field_paper(t, y_ptr, p_ptr, out_ptr, n)


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def field_exact(t, y_ptr, p_ptr, out_ptr, n):
    """``f(t, y)`` of exact planar kinematics on a packed :class:`System`, IEEE arithmetic (the RK4's)."""
    _field_exact(t, y_ptr, p_ptr, out_ptr, n)


# ``fastmath={"afn"}``, the adaptive integrator's (``reference_ode.dop853``): the Hertz law's ``r ** 1.5`` as
# ``r * sqrt(r)``, equal to rounding.
@numba.cfunc(FIELD_SIGNATURE, cache=True, fastmath={"afn"})
def field_paper_afn(t, y_ptr, p_ptr, out_ptr, n):
    """:func:`field_paper` with approximate library functions (the compiled DOP853's)."""
    _field_paper(t, y_ptr, p_ptr, out_ptr, n)


@numba.cfunc(FIELD_SIGNATURE, cache=True, fastmath={"afn"})
def field_exact_afn(t, y_ptr, p_ptr, out_ptr, n):
    """:func:`field_exact` with approximate library functions (the compiled DOP853's)."""
    _field_exact(t, y_ptr, p_ptr, out_ptr, n)


@numba.njit(cache=True, inline="always")
def compression(sy, t, y, speed, i):
    """Compression ``delta_i = z_wi - eta_i(t)`` [m] of contact ``i``."""
    return y[sy.wheel_dof[i]] - _wheel_eta(sy.track_kind, sy.offsets[i], sy.depth, sy.wavelength, sy.table_dx,
                                           sy.table, sy.wheel_rail[i], t, speed)


@numba.njit(cache=True)
def contact_forces(sy, t, y, speed, out):
    """Wheel-rail forces [N] into ``out``, shape (nw,)."""
    for i in range(sy.wheel_dof.shape[0]):
        out[i] = _hertz_force(compression(sy, t, y, speed, i), sy.hertz_g)


@numba.njit(cache=True)
def accelerations(sy, t, ys, speed, out):
    """``q''`` of each sampled state: the second half of ``f(t_i, y_i)`` into ``out``, shape (k, n).

    ``t`` shape (k,), ``ys`` shape (k, 2n): the samples of a run, evaluated after it (the run is untouched).
    """
    n = sy.minv.shape[0]
    f = np.empty(2 * n)
    for i in range(ys.shape[0]):
        rhs(sy, t[i], ys[i], speed, f)
        out[i, :] = f[n:]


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
def contact_forces_at(sy, t, ys, speed, out):
    """Wheel-rail forces [N] of each sampled state into ``out``, shape (k, nw); ``t`` (k,), ``ys`` (k, 2n)."""
    for i in range(ys.shape[0]):
        contact_forces(sy, t[i], ys[i], speed, out[i])


@numba.njit(cache=True)
def _advance(f, p, t_start, h, n_steps, y, work):
    """``n_steps`` RK4 steps of ``h`` from ``t_start`` on ``y`` (in place), the steps at ``t_start + j h``; True
    on blow-up. ``work``: scratch, shape (6, 2n)."""
    k1, k2, k3, k4, tmp, nxt = work[0], work[1], work[2], work[3], work[4], work[5]
    for j in range(n_steps):
        rk4_step(f, t_start + j * h, y, p, h, nxt, k1, k2, k3, k4, tmp)
        y[:] = nxt
        if is_blowup(y):
            return True
    return False


@numba.njit(cache=True)
def flow_rows(f, p, y0s, t0, h, n_steps, last_dt, out):
    """Each row of ``y0s`` (k, 2n) over ``n_steps`` RK4 steps of ``h`` then one of ``last_dt`` (if > 0), the field
    ``f`` on its packed system ``p``. Returns the per-row codes (k,), :data:`OK` or :data:`BLOWUP`; a failed row
    of ``out`` is NaN.

    A smooth field's own loop: ``reference_ode.integrate.flow_rows`` takes the same steps with its kink search
    around each (measured 35-50 % slower on the planar wagons, for no kink to find).
    """
    nrow, m = y0s.shape
    codes = np.zeros(nrow, dtype=np.int64)
    y = np.empty(m)
    work = np.empty((6, m))
    for r in range(nrow):
        y[:] = y0s[r]
        bad = is_blowup(y) or _advance(f, p, t0, h, n_steps, y, work)
        if not bad and last_dt > 0.0:
            bad = _advance(f, p, t0 + n_steps * h, last_dt, 1, y, work)
        if bad:
            codes[r] = BLOWUP
            out[r, :] = np.nan
        else:
            out[r, :] = y
    return codes


@numba.njit(cache=True)
def simulate(f, p, y0, t0, h, t_eval, out_y):
    """RK4 of the compiled field ``f`` on its packed system ``p`` (``reference_ode.integrate``'s stepper) on the
    grid ``t0 + k h``; the states at ``t_eval`` (sorted, >= t0) into ``out_y``.

    Each output's steps are counted from the last grid point ``t0 + k h`` before it, the samples of a long run
    being a grid of their own (``n T`` on the forcing grid); an output off the grid is reached by a partial
    step from the last grid point on a copy, so the grid itself is never disturbed.

    Returns
    -------
    n_ok : int
        Number of valid leading rows of ``out_y``.
    status : int
        :data:`OK` or :data:`BLOWUP`.
    """
    m = y0.shape[0]
    y = y0.copy()
    part = np.empty(m)
    work = np.empty((6, m))
    k = 0
    if is_blowup(y):
        return 0, BLOWUP
    for j in range(t_eval.shape[0]):
        te = t_eval[j]
        k_target = int(math.floor((te - t0) / h + GRID_TOL))
        if k_target > k:
            if _advance(f, p, t0 + k * h, h, k_target - k, y, work):
                return j, BLOWUP
            k = k_target
        dt = te - (t0 + k * h)
        if dt > GRID_TOL * h:
            part[:] = y
            if _advance(f, p, t0 + k * h, dt, 1, part, work):
                return j, BLOWUP
            out_y[j, :] = part
        else:
            out_y[j, :] = y
    return t_eval.shape[0], OK


# Defined last: a cfunc compiles where it is defined, so the functions it calls must exist above it.
@numba.cfunc(FIELD_SIGNATURE, cache=True)
def field_and_jacobian(t, y_ptr, p_ptr, out_ptr, n):
    """The field then its exact Jacobian, row-major (``n + n n`` values: ``reference_ode.integrate``), either
    kinematics, by :func:`rhs` and :func:`jacobian` on the packed :class:`System`."""
    sy = _packed_system(p_ptr)
    speed = packing.speed(p_ptr)
    y = numba.carray(y_ptr, n)
    out = numba.carray(out_ptr, n + n * n)
    rhs(sy, t, y, speed, out[:n])
    jacobian(sy, t, y, speed, out[n:].reshape((n, n)))
