"""The lateral kinds' wheel-rail contact law (docs/model.md §7.2-7.3): the one definition.

Per wheelset, as a function of its lateral displacement ``y`` [m], yaw ``psi`` [rad] (about the upward axis,
positive when the leading end turns left), their rates and the speed ``V`` [m/s]: conical wheels on knife-edge
rails to first order, Kalker's linear creep forces with Vermeulen-Johnson saturation, and a dead-band flange
spring. For wheel ``k`` (``sigma = +1`` left, ``-1`` right) the creepages are

    xi_x = -sigma (lambda y / r0 + l psi_dot / V),    xi_y = y_dot / V - psi,

Kalker's forces ``F_lin = (-f11 xi_x, -f22 xi_y)`` (track axes: forward, left) and, with
``beta = |F_lin| / (mu N0)``, the saturated forces ``F = s(beta) F_lin`` where

    s(beta) = u(beta) / beta = 1 - beta / 3 + beta^2 / 27   (beta < 3),    1 / beta   (beta >= 3)

(Vermeulen & Johnson, J. Appl. Mech. 31, 1964, in Shen, Hedrick & Elkins' form, VSD 12, 1983). ``s`` is C1 at
``beta = 3`` (value 1/3, slope -1/9 on both sides) and ``s(0) = 1``, so there is no division by zero. The
resultants on the wheelset are the lateral force ``Y = F_y,L + F_y,R`` and the yaw moment
``M = l (F_x,R - F_x,L)``. The flange adds ``-k0 (y - delta)`` for ``y > delta``, ``-k0 (y + delta)`` for
``y < -delta`` and 0 between, laterally at the wheelset's centre.

Scalar functions of ``math`` only that call no other function, so that an engine can compile each as it stands
(the reference with ``numba.njit``) or call it from a user function; each returns its partial derivatives beside
its value, for the exact Jacobian.
"""

from __future__ import annotations

import math

#: Where Vermeulen-Johnson's cubic reaches full sliding: ``u(3) = 1`` (the creep force equals ``mu N0``).
FULL_SLIDING_BETA = 3.0


def flange_force(y: float, stiffness: float, clearance: float) -> tuple[float, float]:
    """The flange's lateral force on the wheelset [N] and its derivative in ``y`` [N/m] (module docstring).

    The derivative is one-sided at ``|y| = clearance``: the band's (0) there, as the force is continuous.
    """
    if y > clearance:
        return -stiffness * (y - clearance), -stiffness
    if y < -clearance:
        return -stiffness * (y + clearance), -stiffness
    return 0.0, 0.0


def wheelset_creep(y: float, psi: float, y_dot: float, psi_dot: float, speed: float, r0: float, l: float,
                   conicity: float, f11: float, f22: float, mu_n0: float
                   ) -> tuple[float, ...]:
    """The creep resultants on one wheelset and the wheels' forces, with the resultants' partial derivatives.

    Parameters
    ----------
    y, psi, y_dot, psi_dot : float
        The wheelset's lateral displacement [m], yaw [rad] and their rates.
    speed : float
        ``V`` [m/s], > 0.
    r0, l, conicity : float
        Centred rolling radius [m], half gauge of the contact points [m], conicity ``lambda`` [-].
    f11, f22 : float
        Kalker's longitudinal and lateral creep coefficients [N].
    mu_n0 : float
        Saturation bound ``mu N0`` [N].

    Returns
    -------
    tuple of 14 floats
        ``Y, M`` [N, N m]; ``dY/dy, dY/dpsi, dY/dy_dot, dY/dpsi_dot``; ``dM/dy, dM/dpsi, dM/dy_dot, dM/dpsi_dot``;
        and the wheels' forces ``Fx_L, Fx_R, Fy_L, Fy_R`` [N] (track axes).
    """
    fy_lin = -f22 * (y_dot / speed - psi)
    # d fy_lin / d(y, psi, y_dot, psi_dot) = (0, f22, -f22 / V, 0); wheel sigma's fx_lin = sigma fx_lin and
    # d fx_lin / d(...) = (cx, 0, 0, cr)
    cx = f11 * conicity / r0
    cr = f11 * l / speed
    fx_lin = cx * y + cr * psi_dot
    big_y = 0.0
    big_m = 0.0
    # d(Y, M) / d(fx_lin, fy_lin), summed over the wheels
    y_fx = 0.0
    y_fy = 0.0
    m_fx = 0.0
    m_fy = 0.0
    fx_left = 0.0
    fx_right = 0.0
    fy_left = 0.0
    fy_right = 0.0
    for wheel in range(2):
        sigma = 1.0 if wheel == 0 else -1.0
        ax = sigma * fx_lin
        norm = math.sqrt(ax * ax + fy_lin * fy_lin)
        beta = norm / mu_n0
        if beta < FULL_SLIDING_BETA:
            s = 1.0 - beta / 3.0 + beta * beta / 27.0
            ds = -1.0 / 3.0 + 2.0 * beta / 27.0
        else:
            s = 1.0 / beta
            ds = -1.0 / (beta * beta)
        # dF/dF_lin = s I + s'(beta) F_lin F_lin^T / (mu N0 |F_lin|); the second term vanishes like beta at 0
        g = ds / (mu_n0 * norm) if norm > 0.0 else 0.0
        fx = s * ax
        fy = s * fy_lin
        dxx = s + g * ax * ax
        dxy = g * ax * fy_lin
        dyy = s + g * fy_lin * fy_lin
        lever = -sigma * l  # M = l (Fx_R - Fx_L)
        big_y += fy
        big_m += lever * fx
        # d ax / d fx_lin = sigma
        y_fx += dxy * sigma
        y_fy += dyy
        m_fx += lever * dxx * sigma
        m_fy += lever * dxy
        if wheel == 0:
            fx_left, fy_left = fx, fy
        else:
            fx_right, fy_right = fx, fy
    return (big_y, big_m,
            y_fx * cx, y_fy * f22, -y_fy * f22 / speed, y_fx * cr,
            m_fx * cx, m_fy * f22, -m_fy * f22 / speed, m_fx * cr,
            fx_left, fx_right, fy_left, fy_right)
