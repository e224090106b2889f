"""Hertz wheel-rail contact with loss of contact (paper, Section 2.1): the one definition.

Compression of wheel ``i``: ``delta_i = z_wi - z_ri - eta_i(t)`` with the rail
rigid and fixed (``z_ri = 0``), all positive downward. Force on the wheel,
pushing it up (negative direction), of magnitude

    F_wi = (delta_i / G)^(3/2)   if delta_i > 0,   else 0,

with ``G = 3.86 R^-0.115 1e-8`` m/N^(2/3) (``WagonParameters.hertz_coefficient``).
Scalar functions use only ``math`` so engines can compile them.
"""

from __future__ import annotations

import math


def hertz_force(compression_m: float, hertz_coefficient: float) -> float:
    """Contact force magnitude [N] (>= 0) for a compression [m]."""
    if compression_m <= 0.0:
        return 0.0
    return (compression_m / hertz_coefficient) ** 1.5


def hertz_stiffness(compression_m: float, hertz_coefficient: float) -> float:
    """``dF/d delta`` [N/m]: ``1.5 sqrt(delta/G) / G`` in contact, 0 out of contact."""
    if compression_m <= 0.0:
        return 0.0
    return 1.5 * math.sqrt(compression_m / hertz_coefficient) / hertz_coefficient


def hertz_compression(force_n: float, hertz_coefficient: float) -> float:
    """Inverse law: the compression [m] that carries a force [N] >= 0, ``G F^(2/3)``."""
    if force_n <= 0.0:
        return 0.0
    return hertz_coefficient * force_n ** (2.0 / 3.0)
