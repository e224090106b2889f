"""The packed parameter array a compiled field reads: what is packed is what a field reads back."""

from __future__ import annotations

import ctypes

import numba
import numpy as np
import pytest

from reference_ode import packing
from reference_ode.integrate import FIELD_SIGNATURE

SCALARS = (2.5, -1.0e-300)
FLOATS = np.arange(6.0).reshape(2, 3) / 7.0
INTS = np.array([[3, -1], [2**40, 0]], dtype=np.int64)
VECTOR = np.array([np.pi, -0.0, 1e300])


@numba.cfunc(FIELD_SIGNATURE)
def _read_back(t, y_ptr, p_ptr, out_ptr, n):
    """Everything :data:`SCALARS` .. :data:`VECTOR` packed, as a field reads it, into ``out`` (16 values)."""
    out = numba.carray(out_ptr, n)
    out[0] = packing.speed(p_ptr)
    out[1] = packing.scalar(p_ptr, 0)
    out[2] = packing.scalar(p_ptr, 1)
    floats = packing.matrix(p_ptr, 0)
    ints = packing.int_matrix(p_ptr, 1)
    vector = packing.vector(p_ptr, 2)
    k = 3
    for i in range(floats.shape[0]):
        for j in range(floats.shape[1]):
            out[k] = floats[i, j]
            k += 1
    for i in range(ints.shape[0]):
        for j in range(ints.shape[1]):
            out[k] = ints[i, j]
            k += 1
    for i in range(vector.shape[0]):
        out[k] = vector[i]
        k += 1
    flat = packing.int_vector(p_ptr, 1)
    out[k] = flat.shape[0]


def _call(p: np.ndarray) -> np.ndarray:
    out = np.zeros(17)
    y = np.zeros(1)
    ptr = ctypes.POINTER(ctypes.c_double)
    _read_back.ctypes(0.0, y.ctypes.data_as(ptr), p.ctypes.data_as(ptr), out.ctypes.data_as(ptr), out.size)
    return out


def test_a_field_reads_back_every_scalar_and_array_exactly():
    p = packing.with_speed(packing.pack(SCALARS, (FLOATS, INTS, VECTOR)), 27.5)
    out = _call(p)
    expected = np.concatenate([[27.5], SCALARS, FLOATS.ravel(), INTS.ravel().astype(float), VECTOR, [INTS.size]])
    np.testing.assert_array_equal(out, expected)
    assert np.signbit(out[3 + FLOATS.size + INTS.size + 1])  # -0.0 kept to the bit


def test_with_speed_copies_so_an_integration_owns_its_scratch():
    p = packing.pack(SCALARS, (FLOATS, INTS, VECTOR))
    q = packing.with_speed(p, 10.0)
    assert q is not p and _call(p)[0] == 0.0 and _call(q)[0] == 10.0


@pytest.mark.parametrize(("array", "why"), [
    (np.zeros((2, 2, 2)), "3-D"),
    (np.zeros(3, dtype=np.float32), "float32"),
    (np.zeros(3, dtype=np.int32), "int32"),
])
def test_an_array_the_fields_cannot_read_is_refused_by_position(array, why):
    with pytest.raises(ValueError, match=rf"arrays\[1\]: expected a 1-D or 2-D float64 or int64 array, got .*{why}"):
        packing.pack(SCALARS, (FLOATS, array))
