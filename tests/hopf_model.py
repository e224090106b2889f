"""Known-answer autonomous models (:class:`wagon.model.AutonomousModel`) for tests/test_autonomous.py.

* :class:`HopfNormalForm` -- the radial normal form of a Hopf bifurcation with a fold of limit cycles,

      r' = mu r + c3 r^3 + c5 r^5,   theta' = omega,   mu = (V - V_H) / S,

  written in Cartesian coordinates ``(x, y) = r (cos theta, sin theta)``:

      x' = g x - omega y,   y' = omega x + g y,   g = mu + c3 rho + c5 rho^2,   rho = x^2 + y^2.

  With the default ``c3 = 1, c5 = -1`` the Hopf point ``V_H = 50`` is subcritical: for ``mu`` in ``(-1/4, 0)``
  there are two cycles ``rho = (1 -+ sqrt(1 + 4 mu)) / 2``, the inner one unstable, the outer one stable, and they
  meet at the fold ``mu = -1/4`` (``V = 47.5``, ``rho = 1/2``); above ``V_H`` only the outer one is left. Every
  cycle is a circle with period ``2 pi / omega`` exactly, and its nontrivial Floquet multiplier is
  ``exp(T d/dr (mu r + c3 r^3 + c5 r^5))`` (the radial equation of the Bautin normal form, Kuznetsov, *Elements of
  Applied Bifurcation Theory*, 3rd ed., Ch. 8).
  ``c3 = -1, c5 = 0`` is the supercritical normal form (one stable cycle ``rho = mu`` above ``V_H``, no fold).
  The origin is the equilibrium at every speed, with eigenvalues ``mu +- i omega``.
* :class:`HopfNormalFormTangent` -- the same with :meth:`flow_tangent` (a :class:`wagon.model.TangentModel`).
* :class:`TwistedCycle` -- a cycle that exists at every speed (the unit circle in ``(x, y)``, period ``2 pi / omega``)
  whose transverse plane ``(u, w) = (r - 1, w)`` is linear with known multipliers: ``twist="half"`` turns it by half a
  turn per revolution with growth rates ``a(V) = (V - V_c) / S`` and ``b = -1`` along the turning axes, so the
  multipliers are ``-exp(a T)`` and ``-exp(b T)``: a period doubling at ``V_c``; ``twist="focus"`` spins it at ``nu``
  with growth ``a(V)``: the pair ``exp(a T) exp(+-i nu T)`` crosses the unit circle at ``V_c`` (Neimark-Sacker). A
  fourth component ``z' = -z`` makes the state count even (multiplier ``exp(-T)``).
* :class:`LinearFlutter` -- ``u'' + c(V) u' + w0^2 u = 0`` with ``c(V) = k (V_c - V)``: the damping changes sign at
  ``V_c``, eigenvalues ``-c/2 +- i sqrt(w0^2 - c^2/4)``. It is not a :class:`wagon.model.JacobianModel`, so the
  analyses difference its vector field.

The toy's "speed" is only its parameter (no wagon, no track): each model has a :class:`NoForcing` track (no period)
and no wheels. The state is ``(x, y)``, stored as one "coordinate" and its "velocity" (``n_dof = 1``) because the
``Model`` protocol counts ``2 n_dof`` states; for :class:`HopfNormalForm` the second is not the first's derivative.

Integration: compiled fixed-step RK4, the steps of each interval equal and at most ``max_step_s``. With the default
``1/2048 s`` (``omega h = 6.1e-3``) the scheme's error in a cycle's radius is about ``1e-12`` (RK4's rotation
amplification ``1 - (omega h)^6 / 144`` per step, and ``O(h^4)`` in the radial equation), far below the tests'
tolerances. A fixed step makes the flow a smooth map of the state, so finite differences of it are clean.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg

from wagon.model import (
    BLOWUP_BOUND,
    FlowResult,
    LinearModes,
    SolverSettings,
    StaticEquilibrium,
    Status,
    TangentFlow,
    Trajectory,
    check_finite_state,
)

#: Default RK4 step bound [s] (module docstring: radius error ~1e-12 at omega = 4 pi rad/s).
DEFAULT_MAX_STEP_S = 1.0 / 2048.0


@dataclass(frozen=True)
class NoForcing:
    """The track of an autonomous toy: no forcing, no period, no wheels (:class:`wagon.track.Track`)."""

    kind: str = "none"

    def period(self, speed_m_s: float) -> float | None:
        return None

    def periodic_from_s(self, speed_m_s: float) -> float | None:
        return None

    def wheel_eta(self, t_s: float, speed_m_s: float) -> np.ndarray:
        return np.zeros(0)


def _check_toy_speed(speed_m_s: float) -> float:
    """Rule 7 of the ``Model`` protocol: a positive finite speed, else ``ValueError``."""
    speed = float(speed_m_s)
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed: expected a positive finite speed, got {speed_m_s!r} m/s")
    return speed


def _n_steps(duration: float, max_step: float) -> int:
    # 1e-9 keeps a duration that is an exact multiple of the step from gaining a step by round-off
    return max(1, int(math.ceil(duration / max_step - 1e-9))) if duration > 0.0 else 0


@numba.njit(cache=False)
def _field(x, y, mu, omega, c3, c5):
    rho = x * x + y * y
    g = mu + c3 * rho + c5 * rho * rho
    return g * x - omega * y, omega * x + g * y


@numba.njit(cache=False)
def _advance(ys, t0, duration, n, v0, decel, t_ref, vh, scale, omega, c3, c5):
    """RK4 of every row of ``ys`` (k, 2) over ``duration`` in ``n`` equal steps, speed ``v0 - decel (t - t_ref)``."""
    out = ys.copy()
    if n == 0:
        return out
    h = duration / n
    for r in range(out.shape[0]):
        x = out[r, 0]
        y = out[r, 1]
        for i in range(n):
            t = t0 + i * h
            mu0 = (v0 - decel * (t - t_ref) - vh) / scale
            mu1 = (v0 - decel * (t + 0.5 * h - t_ref) - vh) / scale
            mu2 = (v0 - decel * (t + h - t_ref) - vh) / scale
            k1x, k1y = _field(x, y, mu0, omega, c3, c5)
            k2x, k2y = _field(x + 0.5 * h * k1x, y + 0.5 * h * k1y, mu1, omega, c3, c5)
            k3x, k3y = _field(x + 0.5 * h * k2x, y + 0.5 * h * k2y, mu1, omega, c3, c5)
            k4x, k4y = _field(x + h * k3x, y + h * k3y, mu2, omega, c3, c5)
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
        out[r, 0] = x
        out[r, 1] = y
    return out


@numba.njit(cache=False)
def _jacobian(x, y, mu, omega, c3, c5):
    rho = x * x + y * y
    g = mu + c3 * rho + c5 * rho * rho
    dg = c3 + 2.0 * c5 * rho  # dg/drho
    jac = np.empty((2, 2))
    jac[0, 0] = g + 2.0 * x * x * dg
    jac[0, 1] = -omega + 2.0 * x * y * dg
    jac[1, 0] = omega + 2.0 * x * y * dg
    jac[1, 1] = g + 2.0 * y * y * dg
    return jac


@numba.njit(cache=False)
def _advance_tangent(y0, q0, duration, n, mu, omega, c3, c5):
    """RK4 of the state (2,) and its variational equations ``Q' = J Q`` (2, p), the same stages."""
    x, y = y0[0], y0[1]
    q = q0.copy()
    if n == 0:
        return np.array([x, y]), q
    h = duration / n
    for _ in range(n):
        k1x, k1y = _field(x, y, mu, omega, c3, c5)
        ax, ay = x + 0.5 * h * k1x, y + 0.5 * h * k1y
        k2x, k2y = _field(ax, ay, mu, omega, c3, c5)
        bx, by = x + 0.5 * h * k2x, y + 0.5 * h * k2y
        k3x, k3y = _field(bx, by, mu, omega, c3, c5)
        cx, cy = x + h * k3x, y + h * k3y
        k4x, k4y = _field(cx, cy, mu, omega, c3, c5)
        j1 = _jacobian(x, y, mu, omega, c3, c5)
        j2 = _jacobian(ax, ay, mu, omega, c3, c5)
        j3 = _jacobian(bx, by, mu, omega, c3, c5)
        j4 = _jacobian(cx, cy, mu, omega, c3, c5)
        for col in range(q.shape[1]):
            p0, p1 = q[0, col], q[1, col]
            a0 = j1[0, 0] * p0 + j1[0, 1] * p1
            a1 = j1[1, 0] * p0 + j1[1, 1] * p1
            s0, s1 = p0 + 0.5 * h * a0, p1 + 0.5 * h * a1
            b0 = j2[0, 0] * s0 + j2[0, 1] * s1
            b1 = j2[1, 0] * s0 + j2[1, 1] * s1
            s0, s1 = p0 + 0.5 * h * b0, p1 + 0.5 * h * b1
            c0 = j3[0, 0] * s0 + j3[0, 1] * s1
            c1 = j3[1, 0] * s0 + j3[1, 1] * s1
            s0, s1 = p0 + h * c0, p1 + h * c1
            d0 = j4[0, 0] * s0 + j4[0, 1] * s1
            d1 = j4[1, 0] * s0 + j4[1, 1] * s1
            q[0, col] = p0 + h / 6.0 * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
            q[1, col] = p1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
    return np.array([x, y]), q


def _blowup_prefix(ys: np.ndarray) -> int:
    """Number of leading samples that are finite and within :data:`BLOWUP_BOUND`."""
    bad = ~np.all(np.isfinite(ys) & (np.abs(ys) <= BLOWUP_BOUND), axis=1)
    return int(np.argmax(bad)) if np.any(bad) else ys.shape[0]


@dataclass(frozen=True)
class HopfNormalForm:
    """``r' = mu r + c3 r^3 + c5 r^5``, ``theta' = omega``, ``mu = (V - V_H) / S`` (module docstring).

    Parameters
    ----------
    hopf_speed
        ``V_H`` [m/s]: ``mu = 0``.
    speed_scale
        ``S`` [m/s per unit mu].
    omega
        Angular frequency [rad/s] of every motion (``4 pi``: 2 Hz, period 0.5 s).
    cubic, quintic
        ``c3, c5``.
    max_step_s
        RK4 step bound [s].
    """

    hopf_speed: float = 50.0
    speed_scale: float = 10.0
    omega: float = 4.0 * math.pi
    cubic: float = 1.0
    quintic: float = -1.0
    max_step_s: float = DEFAULT_MAX_STEP_S

    engine: str = "toy-hopf"
    kinematics: str = "paper"

    # -- the Model protocol's attributes ---------------------------------------------------------

    @property
    def track(self) -> NoForcing:
        return NoForcing()

    @property
    def solver(self) -> SolverSettings:
        return SolverSettings(method="rk4", max_step_s=self.max_step_s)

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("toy_u", "toy_u_dot")

    @property
    def n_dof(self) -> int:
        return 1

    @property
    def n_wheels(self) -> int:
        return 0

    # -- known answers ---------------------------------------------------------------------------

    def mu(self, speed_m_s: float) -> float:
        return (float(speed_m_s) - self.hopf_speed) / self.speed_scale

    def speed_of_mu(self, mu: float) -> float:
        return self.hopf_speed + self.speed_scale * float(mu)

    @property
    def period_s(self) -> float:
        """``2 pi / omega`` [s]: the period of every cycle."""
        return 2.0 * math.pi / self.omega

    @property
    def fold_speed(self) -> float:
        """Speed of the fold of cycles (``c3^2 + 4 mu c5 = 0``, i.e. ``mu = -1/4`` by default) [m/s]."""
        return self.speed_of_mu(self.cubic**2 / (4.0 * self.quintic))

    def cycle_radii(self, speed_m_s: float) -> tuple[float, ...]:
        """Radii of the cycles at ``speed_m_s``, increasing: roots ``rho > 0`` of ``mu + c3 rho + c5 rho^2``."""
        mu = self.mu(speed_m_s)
        if self.quintic == 0.0:
            rho = -mu / self.cubic
            return (math.sqrt(rho),) if rho > 0.0 else ()
        disc = self.cubic**2 - 4.0 * self.quintic * mu
        if disc < 0.0:
            return ()
        roots = [(-self.cubic + s * math.sqrt(disc)) / (2.0 * self.quintic) for s in (1.0, -1.0)]
        return tuple(sorted(math.sqrt(r) for r in roots if r > 0.0))

    def multiplier(self, radius: float, speed_m_s: float) -> float:
        """Nontrivial Floquet multiplier ``exp(T (mu + 3 c3 r^2 + 5 c5 r^4))`` of the cycle of ``radius``."""
        r2 = radius * radius
        return math.exp(self.period_s * (self.mu(speed_m_s) + 3.0 * self.cubic * r2 + 5.0 * self.quintic * r2 * r2))

    # -- AutonomousModel / JacobianModel -----------------------------------------------------------

    def _params(self) -> tuple[float, float, float, float, float]:
        return (self.hopf_speed, self.speed_scale, self.omega, self.cubic, self.quintic)

    def equilibrium(self, speed_m_s: float) -> np.ndarray:
        _check_toy_speed(speed_m_s)
        return np.zeros(2)

    def vector_fields(self, ys: np.ndarray, speed_m_s: float) -> np.ndarray:
        return np.vstack([self.vector_field(y, speed_m_s) for y in np.atleast_2d(ys)])

    def vector_field(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        mu = self.mu(_check_toy_speed(speed_m_s))
        y = np.asarray(y, dtype=float).reshape(2)
        return np.array(_field(y[0], y[1], mu, self.omega, self.cubic, self.quintic))

    def vector_field_jacobian(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        mu = self.mu(_check_toy_speed(speed_m_s))
        y = np.asarray(y, dtype=float).reshape(2)
        return _jacobian(y[0], y[1], mu, self.omega, self.cubic, self.quintic)

    def static_equilibrium(self) -> StaticEquilibrium:
        # the origin is the equilibrium at every speed
        return StaticEquilibrium(q=np.zeros(1), contact_forces=np.zeros(0), residual=0.0)

    def linear_modes(self) -> LinearModes:
        raise NotImplementedError("the toy's modes depend on the speed: use the analyses' root locus")

    def _run(self, y0: np.ndarray, t_eval: np.ndarray, t0: float, v0: float, decel: float, t_ref: float
             ) -> Trajectory:
        vh, s, omega, c3, c5 = self._params()
        t_eval = np.asarray(t_eval, dtype=float).reshape(-1)
        y = np.asarray(y0, dtype=float).reshape(1, 2)
        ys = np.empty((t_eval.size, 2))
        t = float(t0)
        for i, te in enumerate(t_eval):
            y = _advance(y, t, te - t, _n_steps(te - t, self.max_step_s), v0, decel, t_ref, vh, s, omega, c3, c5)
            t = float(te)
            ys[i] = y[0]
            if not (np.all(np.isfinite(y)) and np.max(np.abs(y)) <= BLOWUP_BOUND):
                break
        n_ok = _blowup_prefix(ys[: i + 1]) if t_eval.size else 0
        status, message = (Status.SUCCESS, "") if n_ok == t_eval.size else check_finite_state(ys[n_ok])
        ys = ys[:n_ok]
        speeds = v0 - decel * (t_eval[:n_ok] - t_ref)
        acc = np.array([_field(a, b, (v - vh) / s, omega, c3, c5)[1] for (a, b), v in zip(ys, speeds, strict=True)])
        return Trajectory(
            t=t_eval[:n_ok].copy(), y=ys, contact_forces=np.zeros((n_ok, 0)), accelerations=acc.reshape(n_ok, 1),
            status=status, state_names=self.state_names, message=message,
        )

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        speed = _check_toy_speed(speed_m_s)
        return self._run(y0, t_eval, t0, speed, 0.0, 0.0)

    def simulate_ramp(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                      deceleration_m_s2: float) -> Trajectory:
        speed = _check_toy_speed(speed_m_s)
        t_eval = np.asarray(t_eval, dtype=float).reshape(-1)
        decel = float(deceleration_m_s2)
        if not math.isfinite(decel):
            raise ValueError(f"deceleration: expected a finite rate, got {deceleration_m_s2!r} m/s^2")
        if t_eval.size:
            _check_toy_speed(speed - decel * (t_eval[-1] - t_eval[0]))
        t_start = float(t_eval[0]) if t_eval.size else 0.0
        return self._run(y0, t_eval, t_start, speed, decel, t_start)

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        speed = _check_toy_speed(speed_m_s)
        vh, s, omega, c3, c5 = self._params()
        y = np.array(y0s, dtype=float).reshape(-1, 2)
        y = _advance(y, float(t0), float(duration), _n_steps(float(duration), self.max_step_s), speed, 0.0, 0.0,
                     vh, s, omega, c3, c5)
        status, message = check_finite_state(y)
        return FlowResult(y=y, status=status, message=message)


@dataclass(frozen=True)
class HopfNormalFormTangent(HopfNormalForm):
    """:class:`HopfNormalForm` with the exact tangent-linear flow (a :class:`wagon.model.TangentModel`)."""

    engine: str = "toy-hopf-tangent"

    def flow_tangent(self, y0: np.ndarray, t0: float, duration: float, speed_m_s: float, Q0: np.ndarray
                     ) -> TangentFlow:
        mu = self.mu(_check_toy_speed(speed_m_s))
        q0 = np.asarray(Q0, dtype=float).reshape(2, -1)
        y, q = _advance_tangent(np.asarray(y0, dtype=float).reshape(2), q0.copy(), float(duration),
                                _n_steps(float(duration), self.max_step_s), mu, self.omega, self.cubic, self.quintic)
        status, message = check_finite_state(y)
        return TangentFlow(y=y, Q=q, status=status, message=message)


@numba.njit(cache=False)
def _twisted_field(x, y, w, z, a, b, omega, nu, half):
    r = math.sqrt(x * x + y * y)
    c, sn = x / r, y / r
    u = r - 1.0
    if half:
        # R(theta/2) diag(a, b) R(theta/2)^T + (omega/2) J, written with cos theta, sin theta (single-valued)
        m00 = 0.5 * (a + b) + 0.5 * (a - b) * c
        m11 = 0.5 * (a + b) - 0.5 * (a - b) * c
        m01 = 0.5 * (a - b) * sn - 0.5 * omega
        m10 = 0.5 * (a - b) * sn + 0.5 * omega
    else:
        m00, m11, m01, m10 = a, a, -nu, nu
    du = m00 * u + m01 * w
    return du * c - omega * y, du * sn + omega * x, m10 * u + m11 * w, -z


@numba.njit(cache=False)
def _twisted_advance(ys, t0, duration, n, v0, decel, t_ref, vc, scale, b, omega, nu, half):
    out = ys.copy()
    if n == 0:
        return out
    h = duration / n
    for r in range(out.shape[0]):
        x, y, w, z = out[r, 0], out[r, 1], out[r, 2], out[r, 3]
        for i in range(n):
            t = t0 + i * h
            a0 = (v0 - decel * (t - t_ref) - vc) / scale
            a1 = (v0 - decel * (t + 0.5 * h - t_ref) - vc) / scale
            a2 = (v0 - decel * (t + h - t_ref) - vc) / scale
            k1 = _twisted_field(x, y, w, z, a0, b, omega, nu, half)
            k2 = _twisted_field(x + 0.5 * h * k1[0], y + 0.5 * h * k1[1], w + 0.5 * h * k1[2], z + 0.5 * h * k1[3],
                                a1, b, omega, nu, half)
            k3 = _twisted_field(x + 0.5 * h * k2[0], y + 0.5 * h * k2[1], w + 0.5 * h * k2[2], z + 0.5 * h * k2[3],
                                a1, b, omega, nu, half)
            k4 = _twisted_field(x + h * k3[0], y + h * k3[1], w + h * k3[2], z + h * k3[3], a2, b, omega, nu, half)
            x += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            y += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            w += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
            z += h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        out[r, 0], out[r, 1], out[r, 2], out[r, 3] = x, y, w, z
    return out


@dataclass(frozen=True)
class TwistedCycle:
    """The unit cycle with a twisted (``"half"``: period doubling) or spinning (``"focus"``: Neimark-Sacker) transverse
    plane, critical at ``critical_speed`` (module docstring). No equilibrium is offered (the vector field is singular
    on the axis ``x = y = 0``): the analyses that ask for one are not for this toy.
    """

    twist: str = "half"
    critical_speed: float = 50.0
    speed_scale: float = 10.0
    omega: float = 2.0 * math.pi
    stable_rate: float = -1.0
    nu: float = 0.6 * math.pi
    max_step_s: float = 1.0 / 1024.0

    engine: str = "toy-twist"
    kinematics: str = "paper"

    @property
    def track(self) -> NoForcing:
        return NoForcing()

    @property
    def solver(self) -> SolverSettings:
        return SolverSettings(method="rk4", max_step_s=self.max_step_s)

    @property
    def state_names(self) -> tuple[str, ...]:
        # the state is (x, y, w, z), named as the protocol's two "coordinates" and their "velocities"
        return ("toy_a", "toy_b", "toy_a_dot", "toy_b_dot")

    @property
    def n_dof(self) -> int:
        return 2

    @property
    def n_wheels(self) -> int:
        return 0

    @property
    def period_s(self) -> float:
        return 2.0 * math.pi / self.omega

    def growth(self, speed_m_s: float) -> float:
        return (float(speed_m_s) - self.critical_speed) / self.speed_scale

    def multipliers(self, speed_m_s: float) -> np.ndarray:
        """The three nontrivial multipliers, exactly."""
        T, a = self.period_s, self.growth(speed_m_s)
        if self.twist == "half":
            transverse = [-math.exp(a * T), -math.exp(self.stable_rate * T)]
        else:
            transverse = [np.exp(complex(a * T, self.nu * T)), np.exp(complex(a * T, -self.nu * T))]
        return np.array(transverse + [math.exp(-T)], dtype=complex)

    def _args(self) -> tuple:
        return (self.critical_speed, self.speed_scale, self.stable_rate, self.omega, self.nu, self.twist == "half")

    def equilibrium(self, speed_m_s: float) -> np.ndarray:
        raise NotImplementedError("the twisted cycle's toy has no equilibrium (its field is singular on the axis)")

    def vector_fields(self, ys: np.ndarray, speed_m_s: float) -> np.ndarray:
        return np.vstack([self.vector_field(y, speed_m_s) for y in np.atleast_2d(ys)])

    def vector_field(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        a = self.growth(_check_toy_speed(speed_m_s))
        s = np.asarray(y, dtype=float).reshape(4)
        return np.array(_twisted_field(s[0], s[1], s[2], s[3], a, self.stable_rate, self.omega, self.nu,
                                       self.twist == "half"))

    def static_equilibrium(self) -> StaticEquilibrium:
        raise NotImplementedError("the twisted cycle's toy has no equilibrium")

    def linear_modes(self) -> LinearModes:
        raise NotImplementedError("the twisted cycle's toy has no equilibrium")

    def _run(self, y0: np.ndarray, t_eval: np.ndarray, t0: float, v0: float, decel: float, t_ref: float
             ) -> Trajectory:
        t_eval = np.asarray(t_eval, dtype=float).reshape(-1)
        y = np.asarray(y0, dtype=float).reshape(1, 4)
        ys = np.empty((t_eval.size, 4))
        t = float(t0)
        for i, te in enumerate(t_eval):
            y = _twisted_advance(y, t, te - t, _n_steps(te - t, self.max_step_s), v0, decel, t_ref, *self._args())
            t = float(te)
            ys[i] = y[0]
        n_ok = _blowup_prefix(ys)
        status, message = (Status.SUCCESS, "") if n_ok == t_eval.size else check_finite_state(ys[n_ok])
        ys = ys[:n_ok]
        acc = np.array([self.vector_field(s, v0 - decel * (te - t_ref))[2:] for s, te in zip(ys, t_eval, strict=False)])
        return Trajectory(t=t_eval[:n_ok].copy(), y=ys, contact_forces=np.zeros((n_ok, 0)),
                          accelerations=acc.reshape(n_ok, 2), status=status, state_names=self.state_names,
                          message=message)

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        return self._run(y0, t_eval, t0, _check_toy_speed(speed_m_s), 0.0, 0.0)

    def simulate_ramp(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                      deceleration_m_s2: float) -> Trajectory:
        speed = _check_toy_speed(speed_m_s)
        t_eval = np.asarray(t_eval, dtype=float).reshape(-1)
        if t_eval.size:
            _check_toy_speed(speed - deceleration_m_s2 * (t_eval[-1] - t_eval[0]))
        t_start = float(t_eval[0]) if t_eval.size else 0.0
        return self._run(y0, t_eval, t_start, speed, float(deceleration_m_s2), t_start)

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        speed = _check_toy_speed(speed_m_s)
        y = np.array(y0s, dtype=float).reshape(-1, 4)
        y = _twisted_advance(y, float(t0), float(duration), _n_steps(float(duration), self.max_step_s), speed, 0.0,
                             0.0, *self._args())
        status, message = check_finite_state(y)
        return FlowResult(y=y, status=status, message=message)


@dataclass(frozen=True)
class LinearFlutter:
    """``u'' + k (V_c - V) u' + w0^2 u = 0``: a linear oscillator whose damping changes sign at ``V_c``.

    Eigenvalues ``-c/2 +- i sqrt(w0^2 - c^2/4)``, ``c = k (V_c - V)``; the flow is ``expm(A t)`` (exact). Not a
    :class:`wagon.model.JacobianModel`: the analyses difference :meth:`vector_field`.
    """

    critical_speed: float = 50.0
    damping_slope: float = 0.02
    omega0: float = 2.0 * math.pi * 1.5

    engine: str = "toy-flutter"
    kinematics: str = "paper"

    @property
    def track(self) -> NoForcing:
        return NoForcing()

    @property
    def solver(self) -> SolverSettings:
        return SolverSettings(method="expm")

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("toy_u", "toy_u_dot")

    @property
    def n_dof(self) -> int:
        return 1

    @property
    def n_wheels(self) -> int:
        return 0

    def damping(self, speed_m_s: float) -> float:
        return self.damping_slope * (self.critical_speed - float(speed_m_s))

    def system_matrix(self, speed_m_s: float) -> np.ndarray:
        return np.array([[0.0, 1.0], [-self.omega0**2, -self.damping(speed_m_s)]])

    def equilibrium(self, speed_m_s: float) -> np.ndarray:
        _check_toy_speed(speed_m_s)
        return np.zeros(2)

    def vector_fields(self, ys: np.ndarray, speed_m_s: float) -> np.ndarray:
        return np.vstack([self.vector_field(y, speed_m_s) for y in np.atleast_2d(ys)])

    def vector_field(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        return self.system_matrix(_check_toy_speed(speed_m_s)) @ np.asarray(y, dtype=float).reshape(2)

    def static_equilibrium(self) -> StaticEquilibrium:
        return StaticEquilibrium(q=np.zeros(1), contact_forces=np.zeros(0), residual=0.0)

    def linear_modes(self) -> LinearModes:
        raise NotImplementedError("the toy's modes depend on the speed: use the analyses' root locus")

    def _trajectory(self, t: np.ndarray, ys: np.ndarray, acc: np.ndarray) -> Trajectory:
        n_ok = _blowup_prefix(ys)
        status, message = (Status.SUCCESS, "") if n_ok == t.size else check_finite_state(ys[n_ok])
        return Trajectory(t=t[:n_ok].copy(), y=ys[:n_ok], contact_forces=np.zeros((n_ok, 0)),
                          accelerations=acc[:n_ok].reshape(n_ok, 1), status=status, state_names=self.state_names,
                          message=message)

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        A = self.system_matrix(_check_toy_speed(speed_m_s))
        t = np.asarray(t_eval, dtype=float).reshape(-1)
        y0 = np.asarray(y0, dtype=float).reshape(2)
        ys = np.array([scipy.linalg.expm(A * (te - t0)) @ y0 for te in t]).reshape(t.size, 2)
        return self._trajectory(t, ys, (ys @ A.T)[:, 1])

    def simulate_ramp(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                      deceleration_m_s2: float) -> Trajectory:
        # The damping is linear in t along the ramp; RK4 in small steps (not used by the tests' known answers).
        speed = _check_toy_speed(speed_m_s)
        t = np.asarray(t_eval, dtype=float).reshape(-1)
        if t.size:
            _check_toy_speed(speed - deceleration_m_s2 * (t[-1] - t[0]))
        y = np.asarray(y0, dtype=float).reshape(2).copy()
        ys = np.empty((t.size, 2))
        acc = np.empty(t.size)

        def rhs(tt: float, yy: np.ndarray) -> np.ndarray:
            return self.system_matrix(speed - deceleration_m_s2 * (tt - t[0])) @ yy

        for i, te in enumerate(t):
            prev = t[0] if i == 0 else t[i - 1]
            n = _n_steps(te - prev, DEFAULT_MAX_STEP_S)
            h = (te - prev) / n if n else 0.0
            for j in range(n):
                tt = prev + j * h
                k1 = rhs(tt, y)
                k2 = rhs(tt + 0.5 * h, y + 0.5 * h * k1)
                k3 = rhs(tt + 0.5 * h, y + 0.5 * h * k2)
                k4 = rhs(tt + h, y + h * k3)
                y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            ys[i] = y
            acc[i] = rhs(te, y)[1]
        return self._trajectory(t, ys, acc)

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        A = self.system_matrix(_check_toy_speed(speed_m_s))
        y = np.array(y0s, dtype=float).reshape(-1, 2) @ scipy.linalg.expm(A * float(duration)).T
        status, message = check_finite_state(y)
        return FlowResult(y=y, status=status, message=message)
