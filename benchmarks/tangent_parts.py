"""Compiled loops that time the parts of one stage of the full model's tangent flow (workload 8, row 8g).

Each loop calls one function of :mod:`reference_ode.full_kernels` ``n_calls`` times at a fixed state (times
stepping by ``h``), so the cost per call carries no Python overhead: the right-hand side, the exact
Jacobian's assembly, and the whole stage of the tangent RK4 (the field and its Jacobian in one compiled
call, and the product ``J Y``). Kept apart from
:mod:`benchmarks.workload_full` so that importing the workload table does not import numba. The sums they
return keep the calls' results live.
"""

from __future__ import annotations

import numba
import numpy as np

from reference_ode import full_kernels, integrate


@numba.njit(cache=True)
def loop_rhs(sy, y, t0, h, speed, n_calls):
    """``n_calls`` evaluations of ``full_kernels.rhs`` at ``y``, times ``t0 + i h``."""
    out = np.empty(y.shape[0])
    acc = 0.0
    for i in range(n_calls):
        full_kernels.rhs(sy, t0 + i * h, y, speed, out)
        acc += out[-1]
    return acc


@numba.njit(cache=True)
def loop_jacobian(sy, y, t0, h, speed, n_calls):
    """``n_calls`` assemblies of the exact Jacobian (``full_kernels._jacobian``) at ``y``."""
    m = y.shape[0]
    n = m // 2
    J = np.empty((m, m))
    P, dPq, dPv, mq = full_kernels.jacobian_scratch(n)
    acc = 0.0
    for i in range(n_calls):
        full_kernels._jacobian(sy, t0 + i * h, y, speed, J, P, dPq, dPv, mq)
        acc += J[n, 0]
    return acc


@numba.njit(cache=True)
def loop_stage(fjac, p, y, Y, t0, h, n_calls):
    """``n_calls`` tangent stages at ``y``, ``Y``: the RK4's (``reference_ode.integrate``), the field and its
    Jacobian in one call of ``fjac`` on the packed system ``p``, then ``J Y``."""
    m = y.shape[0]
    n = m // 2
    ky = np.empty(m)
    KY = np.empty(Y.shape)
    tmp = np.empty(m)
    Qt = np.empty(Y.shape)
    fj = np.empty(m + m * m)
    acc = 0.0
    for i in range(n_calls):
        integrate._tangent_stage(fjac, t0 + i * h, y, Y, p, 0.0, ky, KY, ky, KY, tmp, Qt, fj)
        acc += KY[n, 0]
    return acc
