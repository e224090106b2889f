"""``LateralReferenceModel``: the lateral kinds (docs/model.md §7) integrated directly.

It implements :class:`wagon.model.Model`, ``TangentModel``, ``AutonomousModel`` and ``JacobianModel``. The equations
are ``reference_ode.lateral_kernels``' (assembled from the layout, both kinematics), integrated by the compiled RK4
of ``reference_ode.integrate`` with the fixed step ``solver.max_step_s`` on the grid ``t0 + k h`` (there is no
forcing period to divide), the flange's kinks located exactly (docs/analyses.md §11.4), so that the tangent flow
is the derivative of the map the state follows and a cycle's trivial Floquet multiplier is 1 to round-off.
``solver.method = "rk4-stepped"`` is the same RK4 stepping across the kinks as an integrator without event location
does (Exudyn's and MuJoCo's): :meth:`LateralReferenceModel.stepping_across_kinks` gives it.

There is no weight to carry (the bodies move in the horizontal plane): the static equilibrium is the centred
state, at any speed the steady motion too (straight, perfect track: :class:`wagon.track.PerfectTrack`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from reference_ode import integrate, lateral_kernels
from wagon.layout import LATERAL_KINDS, layout
from wagon.model import (
    BLOWUP_BOUND,
    MIN_SPEED_KMH,
    FlowResult,
    Kinematics,
    LinearModes,
    SolverSettings,
    StaticEquilibrium,
    Status,
    TangentFlow,
    Trajectory,
    WagonShape,
    check_lateral_speed,
    flow_inputs,
    kmh_to_m_s,
    ramp_inputs,
    simulation_times,
    speedless_modes_error,
)
from wagon.parameters import WagonParameters
from wagon.track import wagon_track

#: The fixed-step RK4 with the kinks located, whose tangent is the derivative of its own map; and the same RK4
#: stepping across them (each stage on its own state's side), the integrator of an engine without event location.
METHODS = ("rk4", "rk4-stepped")

#: method -> (right-hand side, Jacobian, kink function) given to ``reference_ode.integrate``.
_FIELDS = {
    "rk4": (lateral_kernels.rhs, lateral_kernels.jacobian, lateral_kernels.kinks),
    "rk4-stepped": (lateral_kernels.rhs_stepped, lateral_kernels.jacobian_stepped, lateral_kernels.kinks_unlocated),
}


@dataclass(frozen=True)
class LateralReferenceModel(WagonShape):
    """A wheelset or a bogie of docs/model.md §7, integrated directly; build with :func:`reference_ode.build_model`.

    Pure: every call depends only on the construction arguments and its own arguments.
    """

    params: WagonParameters
    model: str = "bogie"
    kinematics: Kinematics = "paper"
    solver: SolverSettings = field(default_factory=SolverSettings)
    engine: str = "reference"

    def __post_init__(self) -> None:
        if self.model not in LATERAL_KINDS:
            raise ValueError(f"model: the lateral reference builds {' and '.join(LATERAL_KINDS)}, got {self.model!r}")
        if self.kinematics not in ("paper", "exact"):
            raise ValueError(f"kinematics: expected 'paper' or 'exact', got {self.kinematics!r}")
        if self.solver.method not in METHODS:
            raise ValueError(f"solver.method: the reference's lateral kinds support {' or '.join(METHODS)}, got "
                             f"{self.solver.method!r}")
        lay = layout(self.params, self.model)
        lay.check_supported(self.engine, coordinates=("y", "yaw"), directions=("longitudinal", "lateral"),
                            normal_laws=("constant-load",), tangential_laws=("creep",), flanges=True)
        object.__setattr__(self, "layout", lay)
        object.__setattr__(self, "track", wagon_track(self.params, lay))  # straight, perfect track
        object.__setattr__(self, "_p", lateral_kernels.pack(lay, self.params, self.kinematics == "exact"))
        for name, function in zip(("_rhs", "_jacobian", "_kinks"), _FIELDS[self.solver.method], strict=True):
            object.__setattr__(self, name, function)

    @property
    def locates_kinks(self) -> bool:
        """Whether the integrator splits its steps at the flange's kinks (``solver.method = "rk4"``)."""
        return self.solver.method == "rk4"

    def stepping_across_kinks(self) -> LateralReferenceModel:
        """The same model integrated by the same RK4 without locating the kinks: every stage evaluates the law of
        its own state's side of each flange surface, as Exudyn's and MuJoCo's fixed-step RK4 do (docs/analyses.md
        §11.4), so that a difference from those engines is engine error alone."""
        return dataclasses.replace(self, solver=dataclasses.replace(self.solver, method="rk4-stepped"))

    # -- pointwise evaluations -----------------------------------------------------------
    def _params_at(self, y: np.ndarray, speed: float, deceleration: float = 0.0, t_ramp: float = 0.0) -> np.ndarray:
        """The packed parameters at ``speed`` with the region flags of ``y``'s side of every kink."""
        p = lateral_kernels.set_speed(self._p, speed, deceleration, t_ramp)
        integrate.set_flags(lateral_kernels.kinks, int(p[0]), 0.0, y, p, np.empty((2, max(int(p[0]), 1))))
        return p

    def _state(self, y: np.ndarray, name: str = "y0") -> np.ndarray:
        y = np.ascontiguousarray(y, dtype=float)
        if y.shape != (2 * self.n_dof,):
            raise ValueError(f"{name}: expected shape ({2 * self.n_dof},), got {y.shape}")
        return y

    def vector_field(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``dy/dt``, shape (2 n_dof,), at constant speed."""
        y = self._state(y, "y")
        out = np.empty(2 * self.n_dof)
        lateral_kernels.evaluate(0.0, y, self._params_at(y, check_lateral_speed(speed_m_s)), out, np.empty((1, 1)),
                                 False)
        return out

    def vector_fields(self, ys: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``dy/dt`` of every row of ``ys``, shape (k, 2 n_dof) (rule A2)."""
        ys = np.atleast_2d(np.asarray(ys, dtype=float))
        return np.vstack([self.vector_field(y, speed_m_s) for y in ys]) if ys.shape[0] else ys.copy()

    def vector_field_jacobian(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """Exact ``d(dy/dt)/dy``, shape (2 n_dof, 2 n_dof); on a flange's surface, the band's side (docs/analyses.md
        §11.4)."""
        y = self._state(y, "y")
        n = 2 * self.n_dof
        jac = np.empty((n, n))
        lateral_kernels.evaluate(0.0, y, self._params_at(y, check_lateral_speed(speed_m_s)), np.empty(n), jac, True)
        return jac

    def creep_forces(self, y: np.ndarray, speed_m_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Each wheel's creep force ``(F_x, F_y)`` [N], shape (n_wheels, 2), and each wheelset's flange force [N],
        shape (n_wheelsets,): the contact record of docs/model.md §7.3."""
        y = self._state(y, "y")
        out = np.empty((self.n_wheels, 2))
        flanges = lateral_kernels.creep_forces(0.0, y, self._params_at(y, check_lateral_speed(speed_m_s)), out)
        return out, flanges

    def equilibrium(self, speed_m_s: float) -> np.ndarray:
        """The centred steady motion, ``y = psi = 0`` for every body (straight, perfect track)."""
        check_lateral_speed(speed_m_s)
        return np.zeros(2 * self.n_dof)

    # -- statics and linearisation ---------------------------------------------------------
    def static_equilibrium(self) -> StaticEquilibrium:
        """The centred state: every spring-damper unstressed (no preload), every creepage zero; each wheel carries
        the constant load ``N0`` (the residual is the generalized force there [N], exactly 0)."""
        y = np.zeros(2 * self.n_dof)
        force = self.vector_field(y, kmh_to_m_s(MIN_SPEED_KMH))[self.n_dof:]
        loads = np.full(self.n_wheels, float(self.params.lateral.wheel_load_n))
        return StaticEquilibrium(q=y[: self.n_dof], contact_forces=loads, residual=float(np.max(np.abs(force))))

    def linear_modes(self) -> LinearModes:
        """Not defined without a speed: the creep forces' damping is ``1 / V`` (use :meth:`linear_modes_at`)."""
        raise speedless_modes_error(self.model)

    def linear_modes_at(self, speed_m_s: float) -> LinearModes:
        """The modes of the centred motion at ``speed_m_s`` (eigenpairs of the exact Jacobian there)."""
        return LinearModes.of_state_matrix(self.vector_field_jacobian(self.equilibrium(speed_m_s), speed_m_s),
                                           self.n_dof)

    # -- integration -----------------------------------------------------------------------
    @property
    def step_s(self) -> float:
        """The RK4 step [s]: ``solver.max_step_s`` (no forcing period to divide)."""
        return float(self.solver.max_step_s)

    def _grid(self, duration: float) -> tuple[int, float]:
        h = self.step_s
        n_steps = int(math.floor(duration / h + integrate.GRID_TOL))
        last = duration - n_steps * h
        return n_steps, (last if last > integrate.GRID_TOL * h else 0.0)

    def _trajectory(self, y0: np.ndarray, t_eval: np.ndarray, t0: float, p: np.ndarray) -> Trajectory:
        out_y = np.empty((t_eval.size, 2 * self.n_dof))
        n_ok, code = integrate.simulate(self._rhs, self._kinks, p, y0, float(t0), self.step_s,
                                        t_eval, out_y)
        status, message = Status.SUCCESS, ""
        if code != integrate.OK:
            status = Status.BLOWUP
            message = f"state left |y| <= {BLOWUP_BOUND:g} or became non-finite before t = {t_eval[n_ok]:.6g} s"
        ys = out_y[:n_ok]
        forces = np.empty((n_ok, self.n_wheels))
        accelerations = np.empty((n_ok, self.n_dof))
        lateral_kernels.record(lateral_kernels.kinks, t_eval[:n_ok], ys, p, forces, accelerations)
        return Trajectory(t=t_eval[:n_ok].copy(), y=ys, contact_forces=forces, accelerations=accelerations,
                          status=status, state_names=self.state_names, message=message)

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        """States at exactly ``t_eval`` (sorted, ``>= t0``) from ``y0`` at ``t0`` at constant speed."""
        speed = check_lateral_speed(speed_m_s)
        y0 = self._state(y0)
        t_eval = simulation_times(t_eval, t0)
        return self._trajectory(y0, t_eval, float(t0), lateral_kernels.set_speed(self._p, speed))

    def simulate_ramp(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                      deceleration_m_s2: float) -> Trajectory:
        """States at ``t_eval`` from ``y0`` at ``t_eval[0]`` with ``V(t) = speed - deceleration (t - t_eval[0])``."""
        t_eval, speed, rate = ramp_inputs(t_eval, speed_m_s, deceleration_m_s2)
        y0 = self._state(y0)
        t0 = float(t_eval[0])
        return self._trajectory(y0, t_eval, t0, lateral_kernels.set_speed(self._p, speed, rate, t0))

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        """Each row of ``y0s`` (k, 2n) over ``duration`` independently; failed rows are NaN."""
        speed = check_lateral_speed(speed_m_s)
        y0s = flow_inputs(y0s, t0, duration, self.n_dof)
        n_steps, last = self._grid(float(duration))
        out = np.empty_like(y0s)
        codes = integrate.flow_rows(self._rhs, self._kinks,
                                    lateral_kernels.set_speed(self._p, speed), y0s, float(t0), self.step_s, n_steps,
                                    last, out)
        failed = np.flatnonzero(codes != integrate.OK)
        if failed.size:
            return FlowResult(y=out, status=Status.BLOWUP, message=f"rows {failed.tolist()} blew up (set to NaN)")
        return FlowResult(y=out, status=Status.SUCCESS)

    def flow_tangent(self, y0: np.ndarray, t0: float, duration: float, speed_m_s: float,
                     Q0: np.ndarray) -> TangentFlow:
        """The state and ``Q = dPhi/dy0 @ Q0`` (``Q0`` shape (2n, p)) after ``duration``, by the same RK4."""
        speed = check_lateral_speed(speed_m_s)
        y0 = self._state(y0)
        Q0 = np.ascontiguousarray(Q0, dtype=float)
        if Q0.ndim != 2 or Q0.shape[0] != 2 * self.n_dof:
            raise ValueError(f"Q0: expected shape ({2 * self.n_dof}, p), got {Q0.shape}")
        n_steps, last = self._grid(float(duration))
        y1, Q1, code = integrate.flow_tangent(self._rhs, self._jacobian, self._kinks,
                                              lateral_kernels.set_speed(self._p, speed), y0, Q0, float(t0),
                                              self.step_s, n_steps, last)
        if code != integrate.OK:
            return TangentFlow(y1, Q1, Status.BLOWUP, f"state left |y| <= {BLOWUP_BOUND:g} or became non-finite in "
                               f"the tangent flow from t = {float(t0):.6g} s over {float(duration):.6g} s")
        return TangentFlow(y1, Q1, Status.SUCCESS)
