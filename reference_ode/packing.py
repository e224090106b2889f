"""A system's scalars and arrays in the one parameter array a compiled field reads (``reference_ode.integrate``).

A compiled right-hand side of :data:`reference_ode.integrate.FIELD_SIGNATURE` is passed a single pointer ``p``:
everything the equations need lives in it. The planar and spatial vertical wagons pack their
:class:`reference_ode.kernels.System` / :class:`reference_ode.full_kernels.FullSystem` here, so that one
integrator serves every family; each field takes views of its arrays out of ``p`` at every call (no copy and no
reference count: views of a raw pointer are not owned).

Layout, after ``integrate``'s own head (``p[0] = m`` kinks and their ``m`` region flags), at ``h = 1 + m``:

=====================  ==========================================================================
``p[h]``               the train speed [m/s] (:func:`with_speed`)
``p[h + 1]``           ``S``, the number of scalars, then the ``S`` scalars
next                   ``A``, the number of arrays, then per array ``(offset, rows, columns)``
the rest               the arrays' values, row-major; an integer array's slots hold its ``int64`` bits
=====================  ==========================================================================

A field's scratch (the rail heights of every wheel, a spatial wagon's generalised forces) is an array of ``p``
too, which the field overwrites: so an integration works on its own copy (:func:`with_speed` makes one).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic

#: Offsets from ``h`` (module docstring) of the speed, the number of scalars and the first scalar.
SPEED = 0
N_SCALARS = 1
SCALARS = 2


def pack(scalars: Sequence[float], arrays: Sequence[np.ndarray]) -> np.ndarray:
    """``p`` holding ``scalars`` and ``arrays`` (module docstring), no kinks, speed 0.

    Parameters
    ----------
    scalars : sequence of float
        Read back by position with :func:`scalar`.
    arrays : sequence of ndarray, each 1-D or 2-D, float64 or int64
        Read back by position with :func:`vector`, :func:`matrix`, :func:`int_vector` or :func:`int_matrix`.
    """
    arrays = [np.ascontiguousarray(a) for a in arrays]
    for k, a in enumerate(arrays):
        if a.ndim not in (1, 2) or a.dtype not in (np.float64, np.int64):
            raise ValueError(f"arrays[{k}]: expected a 1-D or 2-D float64 or int64 array, got {a.ndim}-D {a.dtype}")
    h = 1
    at = h + SCALARS + len(scalars)  # the number of arrays, then their slots
    offsets = np.cumsum([at + 1 + 3 * len(arrays)] + [a.size for a in arrays])
    p = np.zeros(int(offsets[-1]))
    p[h + N_SCALARS] = len(scalars)
    p[h + SCALARS: at] = scalars
    p[at] = len(arrays)
    bits = p.view(np.int64)
    for k, a in enumerate(arrays):
        o = int(offsets[k])
        rows, cols = (a.shape[0], 1) if a.ndim == 1 else a.shape
        p[at + 1 + 3 * k: at + 4 + 3 * k] = (o, rows, cols)
        (bits if a.dtype == np.int64 else p)[o: o + a.size] = a.reshape(-1)
    return p


def with_speed(p: np.ndarray, speed_m_s: float) -> np.ndarray:
    """A copy of ``p`` (its scratch the integration's own) with the train speed ``speed_m_s``."""
    out = p.copy()
    out[1 + int(p[0]) + SPEED] = speed_m_s
    return out


@intrinsic
def _at(typingctx, ptr, k):
    """``ptr + k``: the address of element ``k`` (an array view built on it has no bounds to clamp)."""
    def codegen(context, builder, signature, args):
        return builder.gep(args[0], [args[1]])
    return ptr(ptr, types.intp), codegen


@intrinsic
def _as_int64(typingctx, ptr):
    """The same address, as a pointer to the ``int64`` an integer array's slots hold."""
    target = types.CPointer(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(target))
    return target(ptr), codegen


# A field reads its arrays from its pointer at every call: views built on an address cost a few instructions,
# where slicing an array view of ``p`` (bounds clamped, then reshaped) cost the planar fields 15-25 % of a
# right-hand side.


@numba.njit(cache=True, inline="always")
def speed(p_ptr):
    return p_ptr[1 + int(p_ptr[0]) + SPEED]


@numba.njit(cache=True, inline="always")
def scalar(p_ptr, k):
    return p_ptr[1 + int(p_ptr[0]) + SCALARS + k]


@numba.njit(cache=True, inline="always")
def _slot(p_ptr, k):
    h = 1 + int(p_ptr[0])
    at = h + SCALARS + int(p_ptr[h + N_SCALARS]) + 1 + 3 * k
    return int(p_ptr[at]), int(p_ptr[at + 1]), int(p_ptr[at + 2])


@numba.njit(cache=True, inline="always")
def vector(p_ptr, k):
    o, r, c = _slot(p_ptr, k)
    return numba.carray(_at(p_ptr, o), r * c)


@numba.njit(cache=True, inline="always")
def matrix(p_ptr, k):
    o, r, c = _slot(p_ptr, k)
    return numba.carray(_at(p_ptr, o), (r, c))


@numba.njit(cache=True, inline="always")
def int_vector(p_ptr, k):
    o, r, c = _slot(p_ptr, k)
    return numba.carray(_as_int64(_at(p_ptr, o)), r * c)


@numba.njit(cache=True, inline="always")
def int_matrix(p_ptr, k):
    o, r, c = _slot(p_ptr, k)
    return numba.carray(_as_int64(_at(p_ptr, o)), (r, c))
