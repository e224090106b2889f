"""Compiled loops that time the parts of one stage of the full model's tangent flow (workload 8, row 8g).

Each loop calls one function of :mod:`reference_ode.full_kernels` ``n_calls`` times at a fixed state (times
stepping by ``h``), so the cost per call carries no Python overhead: the right-hand side, the exact
Jacobian's assembly, and the whole stage (both and the product ``J Y``). Kept apart from
:mod:`benchmarks.workload_full` so that importing the workload table does not import numba. The sums they
return keep the calls' results live.
"""

from __future__ import annotations

import numba
import numpy as np

from reference_ode import full_kernels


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
def loop_stage(sy, y, Y, t0, h, speed, n_calls):
    """``n_calls`` tangent stages (``full_kernels._tangent_stage``: rhs, Jacobian and ``J Y``) at ``y``, ``Y``."""
    m = y.shape[0]
    n = m // 2
    J = np.empty((m, m))
    P, dPq, dPv, mq = full_kernels.jacobian_scratch(n)
    ky = np.empty(m)
    KY = np.empty(Y.shape)
    acc = 0.0
    for i in range(n_calls):
        full_kernels._tangent_stage(sy, t0 + i * h, y, Y, speed, J, ky, KY, P, dPq, dPv, mq)
        acc += KY[n, 0]
    return acc
