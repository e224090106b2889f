"""Compiled fixed-step RK4 for any right-hand side given as a compiled function, with kinks located exactly.

The right-hand side, its field-and-Jacobian and its kink functions are numba ``cfunc`` objects of the one
signature :data:`FIELD_SIGNATURE`, ``(t, y, p, out, n)``: time [s], the state (``n`` values), a parameter array the
caller packs and the output (``n`` values for the right-hand side and for the kinks' values; ``n + n * n`` for the
field-and-Jacobian, the field then its Jacobian row-major, one evaluation for both since the tangent needs both at
every stage). ``p[0]`` is the number of kinks ``m`` and ``p[1 : 1 + m]`` their region flags (below); the rest
is the system's. Passed as first-class functions, they keep the integrators here one compiled, cached code for every
system (numba caches a function taking a ``cfunc`` by its signature; one taking a jitted function as argument is
recompiled in every process).

Kinks (docs/analyses.md §11.4). A vector field that is continuous but whose Jacobian jumps across surfaces
``g_i(y) = 0`` (a dead-band flange, a contact that opens) costs a fixed-step RK4 its order when a step straddles a
surface, and its tangent the exactness: the trivial Floquet multiplier of a cycle then misses 1 by 1e-4..1e-3,
erratically in the step. Here ``p[1 + i]`` is kink ``i``'s *region flag*: 1 where ``g_i > 0``, else 0, set by
the integrator and held over a substep, and the right-hand side and Jacobian evaluate
the smooth law of the flagged region (its continuation a little beyond the surface). A step whose end lies in
another region than its flags say is split where the first ``g_i`` crosses zero (the crossing time by the Illinois
method on RK4 substeps, to :data:`EVENT_TOL` of the step), the flag flipped and the rest of the step taken in the
new region. Each piece is then smooth, so RK4 keeps order 4, and the tangent of the pieces is the derivative of
the map: the field is continuous at the surface, so the crossing time's own derivative contributes nothing (the
saltation matrix is the identity; Leine & Nijmeijer, *Dynamics and Bifurcations of Non-Smooth Mechanical
Systems*, Springer 2004, §7.2).

A state beyond :data:`wagon.model.BLOWUP_BOUND` or non-finite stops the integration with :data:`BLOWUP`.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from wagon.model import BLOWUP_BOUND

#: ``(t, y, p, out, n)``: the signature of every compiled right-hand side, Jacobian and kink function here.
FIELD_SIGNATURE = types.void(types.float64, types.CPointer(types.float64), types.CPointer(types.float64),
                             types.CPointer(types.float64), types.int64)

OK = 0
BLOWUP = 1

#: A grid remainder below this fraction of the step is round-off of ``duration / h``, not a partial step.
GRID_TOL = 1.0e-9

#: Crossing times are located to this fraction of the step [-]: far below RK4's local error (a crossing off by
#: ``tau h`` costs ``tau h`` times the Jacobian's jump in the tangent).
EVENT_TOL = 1.0e-13

#: Illinois iterations before the crossing is taken where the bracket stands (it converges superlinearly: a
#: smooth ``g`` along a step needs 6-10).
EVENT_MAX_ITER = 60

#: Kink crossings one step may hold before the rest of it is taken in the region it ends in: two flanges struck
#: and left within 1e-4 s is already beyond any motion of the models.
MAX_SPLITS = 8


@numba.cfunc(FIELD_SIGNATURE, cache=True)
def no_kinks(t, y_ptr, p_ptr, out_ptr, n):
    """The kink function of a system without kinks (``p[0] = 0``): never called, there being none to evaluate."""


@numba.njit(cache=True)
def rk4_step(f, t, y, p, h, out, k1, k2, k3, k4, tmp):
    n = y.size
    f(t, y.ctypes, p.ctypes, k1.ctypes, n)
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    f(t + 0.5 * h, tmp.ctypes, p.ctypes, k2.ctypes, n)
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    f(t + 0.5 * h, tmp.ctypes, p.ctypes, k3.ctypes, n)
    for i in range(n):
        tmp[i] = y[i] + h * k3[i]
    f(t + h, tmp.ctypes, p.ctypes, k4.ctypes, n)
    for i in range(n):
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@numba.njit(cache=True, inline="always")
def _jq(J, Q, out):
    """``out = J @ Q`` skipping ``J``'s zeros: a mechanical system's Jacobian ``[[0, I], [A, B]]`` is mostly zeros,
    and at these sizes (n = 4-12) a loop beats a BLAS call's overhead."""
    n, m = Q.shape
    for i in range(n):
        for j in range(m):
            out[i, j] = 0.0
        for k in range(n):
            a = J[i, k]
            if a != 0.0:
                for j in range(m):
                    out[i, j] += a * Q[k, j]


@numba.njit(cache=True, inline="always")
def _tangent_stage(fjac, t, y, Q, p, c, k_in, K_in, k_out, K_out, tmp, Qt, fj):
    """One RK stage of the state and its tangent: the field ``k_out`` and ``K_out = J Qt`` at ``tmp = y + c k_in``,
    ``Qt = Q + c K_in`` (``c = 0``: at ``y, Q`` themselves), from one call of ``fjac`` into ``fj`` (n + n n)."""
    n = y.size
    m = Q.shape[1]
    if c == 0.0:
        fjac(t, y.ctypes, p.ctypes, fj.ctypes, n)
        k_out[:] = fj[:n]
        _jq(fj[n:].reshape((n, n)), Q, K_out)
        return
    for i in range(n):
        tmp[i] = y[i] + c * k_in[i]
    for i in range(n):
        for j in range(m):
            Qt[i, j] = Q[i, j] + c * K_in[i, j]
    fjac(t, tmp.ctypes, p.ctypes, fj.ctypes, n)
    k_out[:] = fj[:n]
    _jq(fj[n:].reshape((n, n)), Qt, K_out)


@numba.njit(cache=True)
def _rk4_tangent(fjac, t, y, Q, p, h, out, Qout, w, tw, fj):
    """One RK4 step of the state and of its tangent vectors ``Q`` (n, m): the augmented system's RK4, which is
    the derivative of the state's RK4 map; every stage one evaluation of the field with its Jacobian (``fjac``
    writes both into ``fj``, shape (n + n n,)). ``tw``: scratch, shape (6, n, max(n, m)) (four stages and a
    stage's tangent). The state's stages are the field's, so ``out`` is :func:`rk4_step`'s step to the bit."""
    n = y.size
    m = Q.shape[1]
    k1, k2, k3, k4, tmp = w[0], w[1], w[2], w[3], w[4]
    K1, K2, K3, K4, Qt = tw[1, :, :m], tw[2, :, :m], tw[3, :, :m], tw[4, :, :m], tw[5, :, :m]
    _tangent_stage(fjac, t, y, Q, p, 0.0, k1, K1, k1, K1, tmp, Qt, fj)
    _tangent_stage(fjac, t + 0.5 * h, y, Q, p, 0.5 * h, k1, K1, k2, K2, tmp, Qt, fj)
    _tangent_stage(fjac, t + 0.5 * h, y, Q, p, 0.5 * h, k2, K2, k3, K3, tmp, Qt, fj)
    _tangent_stage(fjac, t + h, y, Q, p, h, k3, K3, k4, K4, tmp, Qt, fj)
    for i in range(n):
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for i in range(n):
        for j in range(m):
            Qout[i, j] = Q[i, j] + h / 6.0 * (K1[i, j] + 2.0 * K2[i, j] + 2.0 * K3[i, j] + K4[i, j])


@numba.njit(cache=True)
def set_flags(kink, n_kinks, t, y, p, g):
    """Set the region flags ``p[1 : 1 + n_kinks]`` from the state (``g_i(y) > 0``); ``g``: scratch, (2, >= n_kinks)."""
    if n_kinks == 0:
        return
    gy = g[0]
    kink(t, y.ctypes, p.ctypes, gy.ctypes, y.size)
    for i in range(n_kinks):
        p[1 + i] = 1.0 if gy[i] > 0.0 else 0.0


@numba.njit(cache=True)
def _first_crossing(f, kink, n_kinks, t, y, p, h, y_end, g, w):
    """The kink whose flag the end state ``y_end`` contradicts first, and the time into the step it crosses at.

    Returns ``(-1, h)`` when none does. The crossing of kink ``i`` is the root of ``g_i(RK4(y, theta))`` on
    ``(0, h)``, by the Illinois variant of regula falsi (Dahlquist & Björck, *Numerical Methods*, 1974, §6.2.2).
    """
    if n_kinks == 0:
        return -1, h
    gend, gt = g[0], g[1]
    kink(t + h, y_end.ctypes, p.ctypes, gend.ctypes, y.size)
    best = -1
    best_theta = h
    k1, k2, k3, k4, tmp, trial = w[0], w[1], w[2], w[3], w[4], w[5]
    for i in range(n_kinks):
        if (gend[i] > 0.0) == (p[1 + i] > 0.5):
            continue
        kink(t, y.ctypes, p.ctypes, gt.ctypes, y.size)
        a, ga = 0.0, gt[i]
        b, gb = h, gend[i]
        if ga == 0.0 or (ga > 0.0) == (gb > 0.0):
            # the start is on the surface or already past it (round-off after a crossing): cross at once
            theta = 0.0
        else:
            theta = b
            side = 0
            for _ in range(EVENT_MAX_ITER):
                theta = (a * gb - b * ga) / (gb - ga)
                rk4_step(f, t, y, p, theta, trial, k1, k2, k3, k4, tmp)
                kink(t + theta, trial.ctypes, p.ctypes, gt.ctypes, y.size)
                gm = gt[i]
                if (gm > 0.0) == (gb > 0.0):
                    b, gb = theta, gm
                    if side == -1:
                        ga *= 0.5
                    side = -1
                else:
                    a, ga = theta, gm
                    if side == 1:
                        gb *= 0.5
                    side = 1
                if b - a <= EVENT_TOL * h or gm == 0.0:
                    break
        if theta < best_theta or best == -1:
            best, best_theta = i, theta
    return best, best_theta


@numba.njit(cache=True)
def step(f, kink, n_kinks, t, y, p, h, out, w, g):
    """One step of length ``h`` from ``(t, y)`` into ``out``, split at every kink crossed (module docstring);
    ``p``'s flags are those of the region ``out`` lies in afterwards."""
    k1, k2, k3, k4, tmp, cur = w[0], w[1], w[2], w[3], w[4], w[7]
    # w: rows 0-4 RK4 stages, 5 the crossing search's trial state, 7 the current piece's start, 8 a trial end
    cur[:] = y
    tc = t
    left = h
    for _ in range(MAX_SPLITS):
        rk4_step(f, tc, cur, p, left, out, k1, k2, k3, k4, tmp)
        i, theta = _first_crossing(f, kink, n_kinks, tc, cur, p, left, out, g, w)
        if i < 0:
            return
        if theta > 0.0:
            rk4_step(f, tc, cur, p, theta, out, k1, k2, k3, k4, tmp)
            cur[:] = out
        p[1 + i] = 1.0 - p[1 + i]
        tc += theta
        left -= theta
        if left <= EVENT_TOL * h:
            out[:] = cur
            return
    rk4_step(f, tc, cur, p, left, out, k1, k2, k3, k4, tmp)
    set_flags(kink, n_kinks, tc + left, out, p, g)


@numba.njit(cache=True)
def step_tangent(f, fjac, kink, n_kinks, t, y, Q, p, h, out, Qout, w, g, tw, fj, Qc):
    """:func:`step` with the tangent vectors ``Q`` carried through the same pieces (``tw``, ``fj``:
    :func:`_rk4_tangent`'s scratch; ``Qc``: the current piece's start tangent, shape of ``Q``). The whole step is
    taken with its tangent first and kept where it crosses no kink, the common case: one pass of the field and
    Jacobian per stage, none of the field alone."""
    cur = w[7]
    cur[:] = y
    Qc[:, :] = Q
    tc = t
    left = h
    for _ in range(MAX_SPLITS):
        _rk4_tangent(fjac, tc, cur, Qc, p, left, out, Qout, w, tw, fj)
        i, theta = _first_crossing(f, kink, n_kinks, tc, cur, p, left, out, g, w)
        if i < 0:
            return
        if theta > 0.0:
            _rk4_tangent(fjac, tc, cur, Qc, p, theta, out, Qout, w, tw, fj)
            cur[:] = out
            Qc[:, :] = Qout
        p[1 + i] = 1.0 - p[1 + i]
        tc += theta
        left -= theta
        if left <= EVENT_TOL * h:
            out[:] = cur
            Qout[:, :] = Qc
            return
    _rk4_tangent(fjac, tc, cur, Qc, p, left, out, Qout, w, tw, fj)
    set_flags(kink, n_kinks, tc + left, out, p, g)


@numba.njit(cache=True, inline="always")
def is_blowup(y):
    """True when ``y`` holds a non-finite entry or one beyond ``BLOWUP_BOUND``."""
    for i in range(y.shape[0]):
        if not (abs(y[i]) <= BLOWUP_BOUND):  # also catches NaN
            return True
    return False


@numba.njit(cache=True)
def simulate(f, kink, p0, y0, t0, h, t_eval, out_y):
    """States at exactly ``t_eval`` (sorted, ``>= t0``) from ``y0`` at ``t0`` on the grid ``t0 + k h``; an output
    between grid points is a partial step from the last one. Returns ``(samples written, OK | BLOWUP)``."""
    n = y0.size
    n_kinks = int(p0[0])
    p = p0.copy()
    w = np.empty((9, n))
    g = np.empty((2, max(n_kinks, 1)))
    y = y0.copy()
    nxt = np.empty(n)
    set_flags(kink, n_kinks, t0, y, p, g)
    k = 0
    t = t0
    pp = p.copy()
    for j in range(t_eval.size):
        te = t_eval[j]
        while t + h <= te + GRID_TOL * h:
            step(f, kink, n_kinks, t, y, p, h, nxt, w, g)
            y[:] = nxt
            k += 1
            t = t0 + k * h
            if is_blowup(y):
                return j, BLOWUP
        rest = te - t
        if rest > GRID_TOL * h:
            pp[:] = p
            step(f, kink, n_kinks, t, y, pp, rest, nxt, w, g)
            out_y[j, :] = nxt
        else:
            out_y[j, :] = y
        if is_blowup(out_y[j]):
            return j, BLOWUP
    return t_eval.size, OK


@numba.njit(cache=True)
def flow_rows(f, kink, p0, y0s, t0, h, n_steps, last, out):
    """Each row of ``y0s`` over ``n_steps`` steps of ``h`` and a last partial step ``last`` (0: none), independently
    (each with its own region flags); a row that blows up is NaN. Returns the per-row codes."""
    rows, n = y0s.shape
    n_kinks = int(p0[0])
    codes = np.zeros(rows, dtype=np.int64)
    w = np.empty((9, n))
    g = np.empty((2, max(n_kinks, 1)))
    y = np.empty(n)
    nxt = np.empty(n)
    for r in range(rows):
        p = p0.copy()
        y[:] = y0s[r]
        set_flags(kink, n_kinks, t0, y, p, g)
        ok = True
        for k in range(n_steps):
            step(f, kink, n_kinks, t0 + k * h, y, p, h, nxt, w, g)
            y[:] = nxt
            if is_blowup(y):
                ok = False
                break
        if ok and last > 0.0:
            step(f, kink, n_kinks, t0 + n_steps * h, y, p, last, nxt, w, g)
            y[:] = nxt
            ok = not is_blowup(y)
        if ok:
            out[r, :] = y
        else:
            out[r, :] = np.nan
            codes[r] = BLOWUP
    return codes


@numba.njit(cache=True)
def flow_tangent(f, fjac, kink, p0, y0, Q0, t0, h, n_steps, last):
    """The state and ``Q = dPhi/dy0 @ Q0`` after ``n_steps`` steps of ``h`` and a partial ``last`` one.
    Returns ``(y, Q, OK | BLOWUP)``."""
    n = y0.size
    n_kinks = int(p0[0])
    p = p0.copy()
    w = np.empty((9, n))
    g = np.empty((2, max(n_kinks, 1)))
    y = y0.copy()
    Q = Q0.copy()
    nxt = np.empty(n)
    Qn = np.empty_like(Q0)
    tw = np.empty((6, n, max(n, Q0.shape[1])))
    fj = np.empty(n + n * n)
    Qc = np.empty_like(Q0)
    set_flags(kink, n_kinks, t0, y, p, g)
    for k in range(n_steps + 1):
        hk = h if k < n_steps else last
        if hk <= 0.0:
            break
        step_tangent(f, fjac, kink, n_kinks, t0 + k * h, y, Q, p, hk, nxt, Qn, w, g, tw, fj, Qc)
        y[:] = nxt
        Q[:, :] = Qn
        if is_blowup(y) or not np.all(np.isfinite(Q)):
            return y, Q, BLOWUP
    return y, Q, OK
