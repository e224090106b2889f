"""Compiled (numba) adaptive Dormand-Prince 8(5,3) around the compiled right-hand sides.

The method is DOP853 of Hairer, Norsett & Wanner, *Solving Ordinary
Differential Equations I*, 2nd ed., Springer 1993, Sec. II.10 (their code
``dop853.f``): 12 stages of an explicit Runge-Kutta method of order 8, the
right-hand side at the new point reused as the first stage of the next step
(FSAL, so 12 evaluations per step), and the combined error estimate

    err = |h| ||e5||^2 / sqrt(n (||e5||^2 + 0.01 ||e3||^2)),

``e5 = sum ERj kj`` (the 5th-order embedded difference), ``e3 = sum (Bj - BHHj) kj``
(the 3rd-order one), both weighted component-wise by
``sk = atol + rtol max(|y_old|, |y_new|)`` (``||.||`` the 2-norm of ``e / sk``).
A step is accepted when ``err <= 1``; the next step is
``h min(FAC_MAX, max(FAC_MIN, SAFETY err^(-1/8)))``, and no larger than the
current one right after a rejection.

Outputs lie at exactly the requested times: a step that would pass the next
stop (an output time, or a wheel's entry into the irregularity, where the
rail's curvature ``eta''`` jumps) is shortened to land on it. There is no
dense output, so a stroboscopic sample ``n T`` is as accurate as any step end.
A step shortened only to land on a stop hands its unshortened proposal on,
so frequent outputs do not shrink the steps.

One loop serves every vertical family: the right-hand side is a compiled
function of :data:`reference_ode.integrate.FIELD_SIGNATURE` on its system packed
into one parameter array (:mod:`reference_ode.packing`; ``kernels.field_paper_afn``,
``kernels.field_exact_afn``, ``full_kernels.field_afn``), as the RK4 of
:mod:`reference_ode.integrate` takes it. Measured against the two copies per family it replaced (the field
written in place in each): the same states to the bit, and 10 s at 40 km/h,
rtol 5e-9, in 0.022 s instead of 0.026 (quarter, paper), 0.046 instead of 0.050
(half, exact), 0.171 instead of 0.291 (full, exact). The same loop with the
field inlined from a tuple of arrays cost 1.7-2x (a reference count per array
per evaluation), and the fields' views of ``p`` built by slicing cost 15-25 %
(``reference_ode.packing``).

Cost (quarter/paper, rtol 1e-8, one shared core): about the scipy path's number
of evaluations (4,000 per period at 300 km/h, 18,700 at 40 km/h), at well under
100 ns each. The stage sums are written out with the coefficients as literals
(a loop over a coefficient table: 255 ns against 80 ns per step for the 11 stage
states).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from reference_ode import packing
from reference_ode.kernels import BLOWUP, OK, is_blowup

#: Status code of a step-size underflow or step-count overrun (``Status.SOLVER_FAILURE``).
SOLVER_FAILURE = 2

#: Step-size controller of Hairer's ``dop853.f`` (its defaults of WORK(2), WORK(3), WORK(4)):
#: safety factor, smallest and largest ratio ``h_new / h``. Its Lund stabilisation
#: exponent ``beta`` (WORK(5)) is 0 for DOP853, so the controller is the plain one.
SAFETY = 0.9
FAC_MIN = 0.333
FAC_MAX = 6.0
#: ``1/8``: the error estimate behaves as ``h^8`` (``dop853.f``'s ``EXPO1`` with ``beta = 0``).
ERR_EXPONENT = 1.0 / 8.0
#: Weight of the 3rd-order estimate in the combined denominator (``dop853.f``).
ERR3_WEIGHT = 0.01
#: A step that would end within this fraction of ``h`` before a stop is stretched
#: to land on it (``dop853.f``'s ``x + 1.01 h`` test), so no sliver step follows.
STRETCH = 0.01
#: Unit round-off of the step-size underflow test ``0.1 |h| <= |t| UROUND`` (``dop853.f``).
UROUND = 2.3e-16
#: Smallest absolute step [s]; below it (near ``t = 0``) the step has underflowed.
H_MIN_ABS = 1.0e-300
#: Accepted plus rejected steps per integration before giving up (``SOLVER_FAILURE``):
#: far above the ~3e5 steps of 200 periods at 40 km/h at rtol 1e-8.
MAX_STEPS = 50_000_000

# -- coefficients (Hairer's dop853.f, 1-based stage numbers as there) --------------------------
# Stage i is evaluated at t + Ci h on y + h sum_j Ai_j k_j; the 8th-order solution is
# y + h sum Bj kj; the 3rd-order one uses BHH1, BHH9, BHH12; ERj weight the 5th-order estimate.

N_STAGES = 12

C2 = 0.526001519587677318785587544488e-01
C3 = 0.789002279381515978178381316732e-01
C4 = 0.118350341907227396726757197510e00
C5 = 0.281649658092772603273242802490e00
C6 = 0.333333333333333333333333333333e00
C7 = 0.25e00
C8 = 0.307692307692307692307692307692e00
C9 = 0.651282051282051282051282051282e00
C10 = 0.6e00
C11 = 0.857142857142857142857142857142e00
C12 = 1.0e00

A2_1 = 5.26001519587677318785587544488e-2
A3_1 = 1.97250569845378994544595329183e-2
A3_2 = 5.91751709536136983633785987549e-2
A4_1 = 2.95875854768068491816892993775e-2
A4_3 = 8.87627564304205475450678981324e-2
A5_1 = 2.41365134159266685502369798665e-1
A5_3 = -8.84549479328286085344864962717e-1
A5_4 = 9.24834003261792003115737966543e-1
A6_1 = 3.7037037037037037037037037037e-2
A6_4 = 1.70828608729473871279604482173e-1
A6_5 = 1.25467687566822425016691814123e-1
A7_1 = 3.7109375e-2
A7_4 = 1.70252211019544039314978060272e-1
A7_5 = 6.02165389804559606850219397283e-2
A7_6 = -1.7578125e-2
A8_1 = 3.70920001185047927108779319836e-2
A8_4 = 1.70383925712239993810214054705e-1
A8_5 = 1.07262030446373284651809199168e-1
A8_6 = -1.53194377486244017527936158236e-2
A8_7 = 8.27378916381402288758473766002e-3
A9_1 = 6.24110958716075717114429577812e-1
A9_4 = -3.36089262944694129406857109825e0
A9_5 = -8.68219346841726006818189891453e-1
A9_6 = 2.75920996994467083049415600797e1
A9_7 = 2.01540675504778934086186788979e1
A9_8 = -4.34898841810699588477366255144e1
A10_1 = 4.77662536438264365890433908527e-1
A10_4 = -2.48811461997166764192642586468e0
A10_5 = -5.90290826836842996371446475743e-1
A10_6 = 2.12300514481811942347288949897e1
A10_7 = 1.52792336328824235832596922938e1
A10_8 = -3.32882109689848629194453265587e1
A10_9 = -2.03312017085086261358222928593e-2
A11_1 = -9.3714243008598732571704021658e-1
A11_4 = 5.18637242884406370830023853209e0
A11_5 = 1.09143734899672957818500254654e0
A11_6 = -8.14978701074692612513997267357e0
A11_7 = -1.85200656599969598641566180701e1
A11_8 = 2.27394870993505042818970056734e1
A11_9 = 2.49360555267965238987089396762e0
A11_10 = -3.0467644718982195003823669022e0
A12_1 = 2.27331014751653820792359768449e0
A12_4 = -1.05344954667372501984066689879e1
A12_5 = -2.00087205822486249909675718444e0
A12_6 = -1.79589318631187989172765950534e1
A12_7 = 2.79488845294199600508499808837e1
A12_8 = -2.85899827713502369474065508674e0
A12_9 = -8.87285693353062954433549289258e0
A12_10 = 1.23605671757943030647266201528e1
A12_11 = 6.43392746015763530355970484046e-1

B1 = 5.42937341165687622380535766363e-2
B6 = 4.45031289275240888144113950566e0
B7 = 1.89151789931450038304281599044e0
B8 = -5.8012039600105847814672114227e0
B9 = 3.1116436695781989440891606237e-1
B10 = -1.52160949662516078556178806805e-1
B11 = 2.01365400804030348374776537501e-1
B12 = 4.47106157277725905176885569043e-2

BHH1 = 0.244094488188976377952755905512e00
BHH9 = 0.733846688281611857341361741547e00
BHH12 = 0.220588235294117647058823529412e-01

ER1 = 0.1312004499419488073250102996e-01
ER6 = -0.1225156446376204440720569753e01
ER7 = -0.4957589496572501915214079952e00
ER8 = 0.1664377182454986536961530415e01
ER9 = -0.3503288487499736816886487290e00
ER10 = 0.3341791187130174790297318841e00
ER11 = 0.8192320648511571246570742613e-01
ER12 = -0.2235530786388629525884427845e-01

#: The same coefficients as tables (for the order-condition tests; the kernels use the scalars).
C = np.array([0.0, C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12])
A = np.zeros((N_STAGES, N_STAGES))
A[2 - 1, 1 - 1] = A2_1
A[3 - 1, 1 - 1] = A3_1
A[3 - 1, 2 - 1] = A3_2
A[4 - 1, 1 - 1] = A4_1
A[4 - 1, 3 - 1] = A4_3
A[5 - 1, 1 - 1] = A5_1
A[5 - 1, 3 - 1] = A5_3
A[5 - 1, 4 - 1] = A5_4
A[6 - 1, 1 - 1] = A6_1
A[6 - 1, 4 - 1] = A6_4
A[6 - 1, 5 - 1] = A6_5
A[7 - 1, 1 - 1] = A7_1
A[7 - 1, 4 - 1] = A7_4
A[7 - 1, 5 - 1] = A7_5
A[7 - 1, 6 - 1] = A7_6
A[8 - 1, 1 - 1] = A8_1
A[8 - 1, 4 - 1] = A8_4
A[8 - 1, 5 - 1] = A8_5
A[8 - 1, 6 - 1] = A8_6
A[8 - 1, 7 - 1] = A8_7
A[9 - 1, 1 - 1] = A9_1
A[9 - 1, 4 - 1] = A9_4
A[9 - 1, 5 - 1] = A9_5
A[9 - 1, 6 - 1] = A9_6
A[9 - 1, 7 - 1] = A9_7
A[9 - 1, 8 - 1] = A9_8
A[10 - 1, 1 - 1] = A10_1
A[10 - 1, 4 - 1] = A10_4
A[10 - 1, 5 - 1] = A10_5
A[10 - 1, 6 - 1] = A10_6
A[10 - 1, 7 - 1] = A10_7
A[10 - 1, 8 - 1] = A10_8
A[10 - 1, 9 - 1] = A10_9
A[11 - 1, 1 - 1] = A11_1
A[11 - 1, 4 - 1] = A11_4
A[11 - 1, 5 - 1] = A11_5
A[11 - 1, 6 - 1] = A11_6
A[11 - 1, 7 - 1] = A11_7
A[11 - 1, 8 - 1] = A11_8
A[11 - 1, 9 - 1] = A11_9
A[11 - 1, 10 - 1] = A11_10
A[12 - 1, 1 - 1] = A12_1
A[12 - 1, 4 - 1] = A12_4
A[12 - 1, 5 - 1] = A12_5
A[12 - 1, 6 - 1] = A12_6
A[12 - 1, 7 - 1] = A12_7
A[12 - 1, 8 - 1] = A12_8
A[12 - 1, 9 - 1] = A12_9
A[12 - 1, 10 - 1] = A12_10
A[12 - 1, 11 - 1] = A12_11
B = np.array([B1, 0.0, 0.0, 0.0, 0.0, B6, B7, B8, B9, B10, B11, B12])
BHH = np.zeros(N_STAGES)
BHH[0], BHH[8], BHH[11] = BHH1, BHH9, BHH12
E5 = np.array([ER1, 0.0, 0.0, 0.0, 0.0, ER6, ER7, ER8, ER9, ER10, ER11, ER12])
E3 = B - BHH


@numba.njit(cache=True, inline="always")
def _stage_state(s, y, h, K, out):
    """``out = y + h sum_j As_j K[j - 1]``: the argument of stage ``s`` (2..12), shape (m,)."""
    m = y.shape[0]
    if s == 2:
        for i in range(m):
            out[i] = y[i] + h * (A2_1 * K[0, i])
        return
    if s == 3:
        for i in range(m):
            out[i] = y[i] + h * (A3_1 * K[0, i] + A3_2 * K[1, i])
        return
    if s == 4:
        for i in range(m):
            out[i] = y[i] + h * (A4_1 * K[0, i] + A4_3 * K[2, i])
        return
    if s == 5:
        for i in range(m):
            out[i] = y[i] + h * (A5_1 * K[0, i] + A5_3 * K[2, i] + A5_4 * K[3, i])
        return
    if s == 6:
        for i in range(m):
            out[i] = y[i] + h * (A6_1 * K[0, i] + A6_4 * K[3, i] + A6_5 * K[4, i])
        return
    if s == 7:
        for i in range(m):
            out[i] = y[i] + h * (A7_1 * K[0, i] + A7_4 * K[3, i] + A7_5 * K[4, i] + A7_6 * K[5, i])
        return
    if s == 8:
        for i in range(m):
            out[i] = y[i] + h * (A8_1 * K[0, i] + A8_4 * K[3, i] + A8_5 * K[4, i] + A8_6 * K[5, i] + A8_7 * K[6, i])
        return
    if s == 9:
        for i in range(m):
            out[i] = y[i] + h * (
                A9_1 * K[0, i] + A9_4 * K[3, i] + A9_5 * K[4, i] + A9_6 * K[5, i] + A9_7 * K[6, i] + A9_8 * K[7, i]
            )
        return
    if s == 10:
        for i in range(m):
            out[i] = y[i] + h * (
                A10_1 * K[0, i]
                + A10_4 * K[3, i]
                + A10_5 * K[4, i]
                + A10_6 * K[5, i]
                + A10_7 * K[6, i]
                + A10_8 * K[7, i]
                + A10_9 * K[8, i]
            )
        return
    if s == 11:
        for i in range(m):
            out[i] = y[i] + h * (
                A11_1 * K[0, i]
                + A11_4 * K[3, i]
                + A11_5 * K[4, i]
                + A11_6 * K[5, i]
                + A11_7 * K[6, i]
                + A11_8 * K[7, i]
                + A11_9 * K[8, i]
                + A11_10 * K[9, i]
            )
        return
    if s == 12:
        for i in range(m):
            out[i] = y[i] + h * (
                A12_1 * K[0, i]
                + A12_4 * K[3, i]
                + A12_5 * K[4, i]
                + A12_6 * K[5, i]
                + A12_7 * K[6, i]
                + A12_8 * K[7, i]
                + A12_9 * K[8, i]
                + A12_10 * K[9, i]
                + A12_11 * K[10, i]
            )
        return


@numba.njit(cache=True, inline="always")
def _stage_time(s, t, h):
    """``t + Cs h`` for stage ``s`` (2..12) [s]."""
    c = C12
    if s == 2:
        c = C2
    elif s == 3:
        c = C3
    elif s == 4:
        c = C4
    elif s == 5:
        c = C5
    elif s == 6:
        c = C6
    elif s == 7:
        c = C7
    elif s == 8:
        c = C8
    elif s == 9:
        c = C9
    elif s == 10:
        c = C10
    elif s == 11:
        c = C11
    return t + c * h


@numba.njit(cache=True, inline="always")
def _finish(y, h, K, rtol, atol, y_new):
    """The 8th-order ``y_new`` (shape (m,)) and the scaled error ``err`` of the step (returned)."""
    m = y.shape[0]
    err5 = 0.0
    err3 = 0.0
    for i in range(m):
        k1, k6, k7, k8, k9, k10, k11, k12 = K[0, i], K[5, i], K[6, i], K[7, i], K[8, i], K[9, i], K[10, i], K[11, i]
        inc = B1 * k1 + B6 * k6 + B7 * k7 + B8 * k8 + B9 * k9 + B10 * k10 + B11 * k11 + B12 * k12
        y_new[i] = y[i] + h * inc
        sk = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        e3 = inc - BHH1 * k1 - BHH9 * k9 - BHH12 * k12
        e5 = ER1 * k1 + ER6 * k6 + ER7 * k7 + ER8 * k8 + ER9 * k9 + ER10 * k10 + ER11 * k11 + ER12 * k12
        err5 += (e5 / sk) ** 2
        err3 += (e3 / sk) ** 2
    deno = err5 + ERR3_WEIGHT * err3
    if deno <= 0.0:
        deno = 1.0
    return abs(h) * err5 / math.sqrt(m * deno)


@numba.njit(cache=True, inline="always")
def _factor(err, rejected_last):
    """``h_new / h`` after a step with scaled error ``err`` (Hairer's controller, ``beta = 0``)."""
    if not (err <= 1.0):
        if err == err and err < math.inf:
            return max(FAC_MIN, SAFETY * err ** (-ERR_EXPONENT))
        return FAC_MIN  # non-finite estimate (overflow in a stage): largest decrease
    fac = FAC_MAX if err == 0.0 else min(FAC_MAX, max(FAC_MIN, SAFETY * err ** (-ERR_EXPONENT)))
    return min(fac, 1.0) if rejected_last else fac


@numba.njit(cache=True, inline="always")
def _initial_step(t, y, f0, f1, rtol, atol):
    """Hairer's HINIT for order 8: ``f0 = f(t, y)``, ``f1 = f(t + h, y + h f0)``, ``h`` from :func:`_euler_step`."""
    m = y.shape[0]
    h = _euler_step(y, f0, rtol, atol)
    dnf = 0.0
    der2 = 0.0
    for i in range(m):
        sk = atol + rtol * abs(y[i])
        dnf += (f0[i] / sk) ** 2
        der2 += ((f1[i] - f0[i]) / sk) ** 2
    der2 = math.sqrt(der2) / h
    der12 = max(abs(der2), math.sqrt(dnf))
    # step such that h^8 max(||f||, ||f'||) = 0.01
    h1 = max(1.0e-6, h * 1.0e-3) if der12 <= 1.0e-15 else (0.01 / der12) ** ERR_EXPONENT
    return min(100.0 * h, h1)


@numba.njit(cache=True, inline="always")
def _euler_step(y, f0, rtol, atol):
    """HINIT's first guess ``0.01 ||y|| / ||f||`` (1e-6 s when either is negligible) [s]."""
    dnf = 0.0
    dny = 0.0
    for i in range(y.shape[0]):
        sk = atol + rtol * abs(y[i])
        dnf += (f0[i] / sk) ** 2
        dny += (y[i] / sk) ** 2
    if dnf <= 1.0e-10 or dny <= 1.0e-10:
        return 1.0e-6
    return 0.01 * math.sqrt(dny / dnf)


@numba.njit(cache=True, inline="always")
def _record(t, y, t_eval, j, out_y):
    """Store ``y`` as every output ``t_eval[j:] <= t``; the index of the next output."""
    while j < t_eval.shape[0] and t_eval[j] <= t:
        out_y[j, :] = y
        j += 1
    return j


@numba.njit(cache=True, inline="always")
def _next_break(t, breaks, b):
    """Index of the first break after ``t``, searching from ``b``."""
    while b < breaks.shape[0] and breaks[b] <= t:
        b += 1
    return b


@numba.njit(cache=True, inline="always")
def _clip(t, h, next_output, breaks, b):
    """``(stop, h_wanted, h, clipped)``: the step ``h`` shortened (or stretched by up to
    :data:`STRETCH`) to land on the next stop, the earlier of ``next_output`` and ``breaks[b]``."""
    stop = next_output
    if b < breaks.shape[0] and breaks[b] < stop:
        stop = breaks[b]
    if t + h * (1.0 + STRETCH) >= stop:
        return stop, h, stop - t, True
    return stop, h, h, False


# ``fastmath={"afn"}`` on the loop (and on the fields it calls) only allows approximate library functions:
# LLVM then evaluates the Hertz law's ``r ** 1.5`` as ``r * sqrt(r)`` (equal to rounding; measured 2.5 ns
# instead of 12.5 ns, the two pow calls having been a third of a right-hand side). Arithmetic stays IEEE (no
# reassociation, no nnan).


@numba.njit(cache=True, fastmath={"afn"})
def solve(f, p, y0, t0, t_eval, breaks, rtol, atol, out_y):
    """DOP853 of the compiled field ``f`` on its parameter array ``p`` from ``(t0, y0)`` (shape (2n,)) to the
    sorted ``t_eval`` (k,), ``>= t0``.

    ``f`` has :data:`reference_ode.integrate.FIELD_SIGNATURE`; ``p`` is its packed system
    (:mod:`reference_ode.packing`: the speed and the field's scratch in it, so a copy of the integration's own).
    ``breaks`` (sorted) are further stops where a step must end (the wheels' entries into the irregularity).
    ``out_y`` (k, 2n) receives the states.

    Returns
    -------
    n_ok : int
        Valid leading rows of ``out_y``.
    code : int
        ``kernels.OK``, ``kernels.BLOWUP`` or :data:`SOLVER_FAILURE`.
    n_rhs, n_accepted, n_rejected : int
        Right-hand-side evaluations and steps taken.
    """
    m = y0.shape[0]
    n_out = t_eval.shape[0]
    K = np.empty((N_STAGES, m))
    y = y0.copy()
    y_new = np.empty(m)
    stage = np.empty(m)
    n_rhs, n_acc, n_rej = 0, 0, 0
    if is_blowup(y):
        return 0, BLOWUP, n_rhs, n_acc, n_rej
    t = t0
    j = _record(t, y, t_eval, 0, out_y)
    if j == n_out:
        return j, OK, n_rhs, n_acc, n_rej
    b = _next_break(t, breaks, 0)
    f(t, y.ctypes, p.ctypes, K[0].ctypes, m)
    h = _euler_step(y, K[0], rtol, atol)
    for i in range(m):
        stage[i] = y[i] + h * K[0, i]
    f(t + h, stage.ctypes, p.ctypes, K[1].ctypes, m)
    h = _initial_step(t, y, K[0], K[1], rtol, atol)
    n_rhs += 2
    rejected_last = False
    while True:
        stop, h_wanted, h, clipped = _clip(t, h, t_eval[j], breaks, b)
        if clipped and h <= 10.0 * UROUND * abs(stop):
            # the stop is within rounding of t (e.g. n T and a wheel entry that coincide): arrive without a step
            t, h = stop, h_wanted
            j = _record(t, y, t_eval, j, out_y)
            if j == n_out:
                return j, OK, n_rhs, n_acc, n_rej
            b = _next_break(t, breaks, b)
            continue
        if n_acc + n_rej >= MAX_STEPS or not (h > H_MIN_ABS) or 0.1 * h <= abs(t) * UROUND:
            return j, SOLVER_FAILURE, n_rhs, n_acc, n_rej
        for s in range(2, N_STAGES + 1):
            _stage_state(s, y, h, K, stage)
            f(_stage_time(s, t, h), stage.ctypes, p.ctypes, K[s - 1].ctypes, m)
        n_rhs += N_STAGES - 1
        err = _finish(y, h, K, rtol, atol, y_new)
        fac = _factor(err, rejected_last)
        if not (err <= 1.0):
            n_rej += 1
            h *= fac
            rejected_last = True
            continue
        n_acc += 1
        rejected_last = False
        h_next = h * fac
        t = stop if clipped else t + h
        for i in range(m):
            y[i] = y_new[i]
        if is_blowup(y):
            return j, BLOWUP, n_rhs, n_acc, n_rej
        # FSAL: f at the new point is the next step's first stage
        f(t, y.ctypes, p.ctypes, K[0].ctypes, m)
        n_rhs += 1
        if clipped:
            h_next = max(h_next, h_wanted)
            j = _record(t, y, t_eval, j, out_y)
            if j == n_out:
                return j, OK, n_rhs, n_acc, n_rej
            b = _next_break(t, breaks, b)
        h = h_next


@numba.njit(cache=True)
def flow_rows(f, p, y0s, t0, t_end, breaks, rtol, atol, out):
    """Each row of ``y0s`` (k, 2n) from ``t0`` to ``t_end`` independently into ``out`` (``solve``'s ``f``, ``p``).

    Returns the per-row codes (k,); a failed row of ``out`` is NaN.
    """
    nrow = y0s.shape[0]
    codes = np.zeros(nrow, dtype=np.int64)
    t_eval = np.array([t_end])
    one = np.empty((1, y0s.shape[1]))
    for r in range(nrow):
        n_ok, code, _, _, _ = solve(f, p, y0s[r], t0, t_eval, breaks, rtol, atol, one)
        codes[r] = code
        if code == OK and n_ok == 1:
            out[r, :] = one[0]
        else:
            out[r, :] = np.nan
    return codes


def wheel_entry_breaks(offsets_m: np.ndarray, speed_m_s: float, t0: float, t_end: float) -> np.ndarray:
    """Times [s] in ``(t0, t_end)`` at which a wheel at ``offsets_m`` (nw,) enters the irregularity, sorted."""
    entries = np.unique(np.asarray(offsets_m, dtype=float) / speed_m_s)
    return np.ascontiguousarray(entries[(entries > t0) & (entries < t_end)])


@dataclass(frozen=True)
class Dop853Run:
    """Raw outcome of one compiled DOP853 integration.

    Attributes
    ----------
    y : ndarray, shape (n_ok, 2 n_dof)
        States at the first ``n_ok`` requested times.
    code : int
        ``kernels.OK``, ``kernels.BLOWUP`` or :data:`SOLVER_FAILURE`.
    n_rhs, n_accepted, n_rejected : int
        Right-hand-side evaluations and steps taken.
    """

    y: np.ndarray
    code: int
    n_rhs: int
    n_accepted: int
    n_rejected: int


def run(
    f: object, p: np.ndarray, offsets_m: np.ndarray, y0: np.ndarray, t0: float, t_eval: np.ndarray,
    speed_m_s: float, rtol: float, atol: float,
) -> Dop853Run:
    """Integrate the compiled field ``f`` with the compiled DOP853, stopping at every wheel entry and every ``t_eval``.

    Parameters
    ----------
    f : numba cfunc of ``reference_ode.integrate.FIELD_SIGNATURE``
        The right-hand side (``kernels.field_paper_afn``, ``kernels.field_exact_afn``, ``full_kernels.field_afn``).
    p : ndarray
        Its packed system (:mod:`reference_ode.packing`); the speed is set here, on a copy.
    offsets_m : ndarray, shape (nw,)
        Where each wheel enters the irregularity [m] (the steps stop at ``offset / speed``).
    y0 : ndarray, shape (2 n_dof,)
        State at ``t0`` [SI].
    t0 : float
        Start time [s].
    t_eval : ndarray, shape (k,)
        Sorted output times [s], ``>= t0``, ``k >= 1``.
    speed_m_s : float
        Train speed [m/s].
    rtol, atol : float
        Tolerances of the error estimate (weights ``atol + rtol |y|``).
    """
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    y0 = np.ascontiguousarray(y0, dtype=float)
    out = np.empty((t_eval.size, y0.size))
    breaks = wheel_entry_breaks(offsets_m, speed_m_s, t0, float(t_eval[-1]))
    n_ok, code, n_rhs, n_acc, n_rej = solve(
        f, packing.with_speed(p, float(speed_m_s)), y0, float(t0), t_eval, breaks, float(rtol), float(atol), out
    )
    return Dop853Run(y=out[:n_ok], code=int(code), n_rhs=int(n_rhs), n_accepted=int(n_acc), n_rejected=int(n_rej))
