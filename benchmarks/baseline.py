"""The "obvious baseline" of workload 1: scipy ``solve_ivp`` (DOP853) on a plain-Python right-hand side.

This is what one writes first from the paper's Eq. (1),
``M q'' + C q' + K q = F_g - H F_w(t, q)``: numpy matrix products for the
linear part, ``wagon.contact.hertz_force`` and ``wagon.track.irregularity``
per wheel for the contact, the matrices from ``reference_ode.matrices.assemble``
(paper kinematics), and ``solve_ivp`` with stroboscopic ``t_eval``. No
compilation, no restarts at the wheels' entry into the irregularity.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from reference_ode.matrices import assemble
from wagon.contact import hertz_force
from wagon.parameters import WagonParameters
from wagon.track import irregularity, wheel_offsets_m


class PlainRhs:
    """``y' = f(t, y)`` of the paper's quarter/half model in plain Python (numpy per call).

    Parameters
    ----------
    params : WagonParameters
    model : {"quarter", "half"}
    speed_m_s : float
        Train speed [m/s].
    """

    def __init__(self, params: WagonParameters, model: str, speed_m_s: float) -> None:
        mats = assemble(params, model)
        self.n = mats.M.shape[0]
        self.minv = np.linalg.inv(mats.M)
        self.C = mats.C
        self.K = mats.K
        self.H = mats.H
        self.Fg = mats.Fg
        # H[j, i] = 1 where contact i acts on coordinate j: the wheelset of each contact
        self.wheel_dofs = [int(np.flatnonzero(mats.H[:, i])[0]) for i in range(mats.H.shape[1])]
        self.offsets = [float(s) for s in wheel_offsets_m(params, model)]
        self.g = float(params.hertz_coefficient)
        self.depth = float(params.track.irregularity_depth_m)
        self.wavelength = float(params.track.irregularity_wavelength_m)
        self.speed = float(speed_m_s)
        self.n_calls = 0

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        """``dy/dt``, shape (2 n,), for the state ``y = [q, q_dot]`` (SI, positive downward)."""
        self.n_calls += 1
        n = self.n
        q, v = y[:n], y[n:]
        fw = np.array(
            [
                hertz_force(q[d] - irregularity(t, self.speed, s, self.depth, self.wavelength), self.g)
                for d, s in zip(self.wheel_dofs, self.offsets, strict=True)
            ]
        )
        acc = self.minv @ (self.Fg - self.C @ v - self.K @ q - self.H @ fw)
        return np.concatenate([v, acc])


def baseline_samples(
    params: WagonParameters,
    model: str,
    speed_m_s: float,
    y0: np.ndarray,
    sample_times_s: np.ndarray,
    rtol: float = 1.0e-8,
    atol: float = 1.0e-10,
) -> tuple[np.ndarray, int, bool]:
    """States at ``sample_times_s`` from ``y0`` at ``t = 0`` by DOP853 on :class:`PlainRhs`.

    Parameters
    ----------
    sample_times_s : ndarray, shape (n,)
        Sorted sample times [s], the last one the end of the run.
    rtol, atol
        DOP853 tolerances (the baseline the speed-ups are stated against: ``rtol = 1e-8``; ``atol`` 1e-10
        is 1e-7 of the ~1 mm motions, so ``rtol`` governs).

    Returns
    -------
    samples : ndarray, shape (n, 2 n_dof)
        (rows after a failure are NaN).
    n_rhs_calls : int
    ok : bool
        Whether ``solve_ivp`` reached the end.
    """
    rhs = PlainRhs(params, model, speed_m_s)
    t_eval = np.asarray(sample_times_s, dtype=float)
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), np.asarray(y0, dtype=float), method="DOP853",
                    rtol=rtol, atol=atol, t_eval=t_eval)
    out = np.full((t_eval.size, y0.size), np.nan)
    out[: sol.y.shape[1]] = sol.y.T
    return out, rhs.n_calls, bool(sol.status == 0)
