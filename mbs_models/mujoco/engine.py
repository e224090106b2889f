"""``MujocoModel``: the quarter, half and full wagon on MuJoCo behind the :class:`wagon.model.Model` protocol; the
lateral kinds are :mod:`mbs_models.mujoco.lateral`'s, which :func:`build_model` dispatches to.

MuJoCo's formulation is independent of the other engines': minimal (joint) coordinates, the composite-rigid-body
mass matrix, recursive Newton-Euler bias forces, its own forward kinematics and Jacobians
(:mod:`mbs_models.mujoco.scene`); the force laws are this package's (:mod:`mbs_models.mujoco.forces`). It
integrates with its explicit RK4 (the classical tableau, as the reference's RK4 and Exudyn's RK44) at the fixed
step ``h = T / N`` of the forcing period.

Every call builds its own ``MjModel`` and ``MjData`` (about 1.3 ms and 0.5 ms, against the 1e4 steps or more of a
call), so no MuJoCo state survives between calls (protocol rule 4) and MuJoCo's objects never leave this package.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mbs_models.mujoco.forces import CALLBACKS, contact_forces, install, set_speed
from mbs_models.mujoco.scene import COORDINATES, Scene, build_scene
from wagon.layout import LATERAL_KINDS, Layout, layout
from wagon.model import (
    NO_WEIGHT_SCALE_N,
    FlowResult,
    LinearModes,
    SolverSettings,
    StaticEquilibrium,
    Status,
    Trajectory,
    WagonShape,
    check_exact_kinematics,
    check_finite_state,
    check_speed,
    check_static_equilibrium,
    flow_inputs,
    simulation_times,
    steps_per_period,
)
from wagon.parameters import WagonParameters
from wagon.split_flow import SplitsFlows, check_flow_workers, refuse_split
from wagon.track import CosineTrack, RandomTrack, require_period, wagon_track

if TYPE_CHECKING:
    from mbs_models.mujoco.lateral import MujocoLateralModel

#: MuJoCo's integrators the engine offers: the explicit RK4 (``mjINT_RK4``) only, the tableau of the others.
METHODS: tuple[str, ...] = ("rk4",)
DEFAULT_SOLVER = SolverSettings(method="rk4", max_step_s=1.0e-4)

#: Residual of the static solution accepted as an equilibrium, relative to the largest weight (docs/model.md §3.4).
STATIC_RESIDUAL_LIMIT = 1.0e-9
#: Newton's iterations for the static equilibrium stop below this residual (of the largest weight) or after
#: :data:`STATIC_MAX_ITERATIONS`; with a finite-difference Jacobian convergence is linear but fast (the Jacobian's
#: relative error, ~1e-8, is the rate).
STATIC_TARGET = 1.0e-13
STATIC_MAX_ITERATIONS = 50
#: Central-difference steps of the Jacobians (statics and modes) [m or rad; m/s or rad/s]. The Hertz law's third
#: derivative scales with 1/δ² (δ ~ 1e-4 m at the static load), so a 1e-8 m step leaves a relative truncation error
#: ~(1e-8/1e-4)² / 6 ~ 2e-9, far above round-off (the forces are ~1e5 N, the contact stiffness ~1e9 N/m).
FD_STEP_Q = 1.0e-8
FD_STEP_QDOT = 1.0e-6
#: A sample this close to the step grid (in steps) is on it (the study's samples at ``n T`` are, up to round-off).
GRID_TOLERANCE = 1.0e-7
#: MuJoCo adds ``h`` to ``d.time`` at every step; the engine puts it back on ``t0 + k h`` every this many steps
#: (one ``mj_step`` call), so that the forcing's time does not drift by summation (~N eps t over N steps).
STEPS_PER_CALL = 1000


def check_method(solver: SolverSettings) -> SolverSettings:
    if solver.method not in METHODS:
        raise ValueError(f"solver.method: the MuJoCo engine supports {', '.join(METHODS)}, got {solver.method!r}")
    return solver


def advance(m: mujoco.MjModel, d: mujoco.MjData, t0: float, h: float, k_from: int, k_to: int) -> None:
    """RK4 steps ``k_from -> k_to`` of the grid ``t0 + k h``.

    ``d.time`` is put back on the grid at every multiple of :data:`STEPS_PER_CALL` steps from ``t0``, and only
    there, so that where the samples split the run does not change the time any step sees.
    """
    k = k_from
    while k < k_to:
        n = min((k // STEPS_PER_CALL + 1) * STEPS_PER_CALL, k_to) - k
        mujoco.mj_step(m, d, nstep=n)
        k += n
        if k % STEPS_PER_CALL == 0:
            d.time = t0 + k * h


class MujocoModel(SplitsFlows, WagonShape):
    """The quarter, half or full wagon as a MuJoCo model (exact kinematics).

    Parameters
    ----------
    params : WagonParameters
    model : {"quarter", "half", "full"}
    solver : SolverSettings
        ``method="rk4"``, the fixed step ``T / ceil(T / max_step_s)`` (``max_step_s`` on a random track).
    callback : {"compiled", "python"}
        How MuJoCo evaluates the force elements at each stage (:func:`mbs_models.mujoco.forces.install`):
        the compiled C callback, or the same law in Python (to measure what compiling saves).
    flow_workers : int
        Processes a flow's rows are split over (:mod:`wagon.split_flow`: the same bits); 1 flows them here.
    """

    engine = "mujoco"
    kinematics = "exact"

    def __init__(self, params: WagonParameters, model: str, solver: SolverSettings, callback: str = "compiled",
                 flow_workers: int = 1) -> None:
        self.layout: Layout = layout(params, model)
        self.layout.check_supported("mujoco", coordinates=COORDINATES)
        track = wagon_track(params, self.layout)
        if not isinstance(track, CosineTrack | RandomTrack):
            raise ValueError(f"model: the MuJoCo engine builds the vertical kinds only; {model!r} has no rail profile")
        self.params = params
        self.model = model
        self.solver = check_method(solver)
        self.callback = callback
        self.flow_workers = check_flow_workers(flow_workers)
        if callback not in CALLBACKS:
            raise ValueError(f"callback: expected one of {', '.join(CALLBACKS)}, got {callback!r}")
        self.track: CosineTrack | RandomTrack = track
        self._scene: Scene = build_scene(params, self.layout, track)
        self._static: StaticEquilibrium | None = None

    def __repr__(self) -> str:
        return (f"MujocoModel(model={self.model!r}, params={self.params.name!r}, solver={self.solver!r}, "
                f"callback={self.callback!r})")

    # -- MuJoCo data ------------------------------------------------------------------
    def _data(self, step_s: float, speed_m_s: float, flat_track: bool) -> tuple[mujoco.MjModel, mujoco.MjData]:
        m = self._scene.model(step_s)
        d = self._scene.data(m)
        install(self.callback)  # after compiling (forces.compile_xml), which installs the compiled one
        set_speed(d.userdata, speed_m_s, flat_track)
        return m, d

    def _set_state(self, d: mujoco.MjData, y: np.ndarray, t: float) -> None:
        n = self.n_dof
        d.qpos[self._scene.qpos_index] = y[:n]
        d.qvel[self._scene.qpos_index] = y[n:]
        d.time = t

    def _state(self, d: mujoco.MjData) -> np.ndarray:
        return np.concatenate([d.qpos[self._scene.qpos_index], d.qvel[self._scene.qpos_index]])

    def _grid(self, speed_m_s: float) -> float:
        """``h = T / N``; a track without a period (random): ``h = max_step_s``, as the other engines."""
        if isinstance(self.track, RandomTrack):
            return float(self.solver.max_step_s)
        period = require_period(self.track, speed_m_s)
        return period / steps_per_period(period, self.solver.max_step_s)

    def _check_reach(self, t_end_s: float, speed_m_s: float) -> None:
        if isinstance(self.track, RandomTrack):
            self.track.check_reach(t_end_s, speed_m_s)

    # -- statics and linearisation ------------------------------------------------------
    def _forces(self, m: mujoco.MjModel, d: mujoco.MjData, q: np.ndarray) -> np.ndarray:
        """MuJoCo's generalized force ``qfrc_smooth`` at rest at ``q`` on flat track, in state order [N or N m]."""
        self._set_state(d, np.concatenate([q, np.zeros(self.n_dof)]), 0.0)
        mujoco.mj_forward(m, d)
        return d.qfrc_smooth[self._scene.qpos_index].copy()

    def static_equilibrium(self) -> StaticEquilibrium:
        """Static equilibrium on flat track: Newton's method on MuJoCo's generalized forces at rest.

        The Jacobian is by central differences of those forces (:data:`FD_STEP_Q`). Newton starts from the
        unloaded reference with every wheel pre-compressed by the Hertz compression of an equal share of the
        weight (at zero compression the Hertz stiffness vanishes); the answer is MuJoCo's forces' zero.

        Returns
        -------
        StaticEquilibrium
            Status SOLVER_FAILURE with the reason when Newton does not reach :data:`STATIC_RESIDUAL_LIMIT` or
            the answer is not a plausible equilibrium (:func:`wagon.model.check_static_equilibrium`).
        """
        if self._static is None:
            self._static = self._solve_static()
        return self._static

    def _solve_static(self) -> StaticEquilibrium:
        m, d = self._data(self.solver.max_step_s, 1.0, flat_track=True)
        weights = np.array([b.mass_kg for b in self.layout.bodies]) * (
            self.params.environment.gravity_m_per_s2 if self.layout.weighted else 0.0)
        weight = float(weights.max())
        n = self.n_dof
        q = np.zeros(n)
        share = weights.sum() / max(self.n_wheels, 1)
        for c in self.layout.contacts:
            # Hertz's law inverted, delta = G (F / c)^(2/3) (docs/model.md §3.2): only Newton's start
            q[self.layout.dof_index(c.wheelset, "z")] = (self.params.hertz_coefficient
                                                         * (share / c.hertz_scale) ** (2.0 / 3.0))
        if self.n_wheels and not weight > 0.0:
            return self._failed_static(q, f"the wagon has no weight (largest weight {weight:g} N): gravity must be "
                                       "positive")
        scale = weight if self.n_wheels else max(weight, NO_WEIGHT_SCALE_N)
        residual = math.inf
        for _ in range(STATIC_MAX_ITERATIONS):
            f = self._forces(m, d, q)
            residual = float(np.max(np.abs(f))) / scale
            if not np.isfinite(residual):
                return self._failed_static(q, f"MuJoCo's forces became non-finite at the {self.model} wagon's "
                                           "Newton iterate")
            if residual <= STATIC_TARGET:
                break
            jac = np.empty((n, n))
            for j in range(n):
                dq = np.zeros(n)
                dq[j] = FD_STEP_Q
                jac[:, j] = (self._forces(m, d, q + dq) - self._forces(m, d, q - dq)) / (2.0 * FD_STEP_Q)
            q = q - np.linalg.solve(jac, f)
        f = self._forces(m, d, q)
        residual = float(np.max(np.abs(f))) / scale
        eq = StaticEquilibrium(q=q.copy(), contact_forces=contact_forces(d.userdata), residual=residual)
        if not residual <= STATIC_RESIDUAL_LIMIT:
            return dataclasses.replace(
                eq, status=Status.SOLVER_FAILURE,
                message=f"MuJoCo's static solution has relative residual {residual:.3g} > {STATIC_RESIDUAL_LIMIT:g}",
            )
        return check_static_equilibrium(eq, self.params, self.model)

    def _failed_static(self, q: np.ndarray, message: str) -> StaticEquilibrium:
        return StaticEquilibrium(q=q.copy(), contact_forces=np.full(self.n_wheels, np.nan), residual=np.nan,
                                 status=Status.SOLVER_FAILURE, message=message)

    def state_jacobian(self) -> np.ndarray:
        """``d(q', q'')/d(q, q')`` at the static equilibrium on flat track, by central differences of MuJoCo's
        accelerations (``qacc`` of ``mj_forward``), shape ``(2 n_dof, 2 n_dof)``."""
        y0 = self.static_equilibrium().state()
        m, d = self._data(self.solver.max_step_s, 1.0, flat_track=True)
        n = self.n_dof

        def accelerations(y: np.ndarray) -> np.ndarray:
            self._set_state(d, y, 0.0)
            mujoco.mj_forward(m, d)
            return d.qacc[self._scene.qpos_index].copy()

        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        for j in range(2 * n):
            step = FD_STEP_Q if j < n else FD_STEP_QDOT
            dy = np.zeros(2 * n)
            dy[j] = step
            a[n:, j] = (accelerations(y0 + dy) - accelerations(y0 - dy)) / (2.0 * step)
        return a

    def linear_modes(self) -> LinearModes:
        """Damped modes about static equilibrium: eigenvalues of :meth:`state_jacobian`."""
        return LinearModes.of_state_matrix(self.state_jacobian(), self.n_dof)

    # -- time integration ----------------------------------------------------------------
    def _record(self, m: mujoco.MjModel, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Contact forces and accelerations of ``d``'s state at ``d.time`` (MuJoCo's ``mj_forward``)."""
        mujoco.mj_forward(m, d)
        return contact_forces(d.userdata), d.qacc[self._scene.qpos_index].copy()

    def _partial(self, m: mujoco.MjModel, d: mujoco.MjData, dt: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """One RK4 step of ``dt`` < h from ``d``'s state, on copies (the grid resumes from ``d``)."""
        m_partial = copy.copy(m)
        m_partial.opt.timestep = dt
        d_partial = copy.copy(d)
        mujoco.mj_step(m_partial, d_partial)
        return m_partial, d_partial

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        """States at exactly ``t_eval`` from ``y0`` at ``t0`` (protocol rule 4); never raises on failure.

        RK4 stays on the grid ``t0 + k h``, as the other engines' fixed-step methods: a sample off the grid is
        one partial step from the last grid point, and the grid resumes from that point. Each sample's contact
        forces and accelerations are MuJoCo's at its state and time.
        """
        speed = check_speed(speed_m_s)
        n = self.n_dof
        y0 = np.asarray(y0, dtype=float)
        if y0.shape != (2 * n,):
            raise ValueError(f"y0: expected shape ({2 * n},), got {y0.shape}")
        t_eval = simulation_times(t_eval, t0)
        self._check_reach(float(t_eval[-1]), speed)
        h = self._grid(speed)
        m, d = self._data(h, speed, flat_track=False)
        ys = np.empty((t_eval.size, 2 * n))
        forces = np.empty((t_eval.size, self.n_wheels))
        accelerations = np.empty((t_eval.size, n))
        status, message = check_finite_state(y0)
        self._set_state(d, y0, float(t0))
        k = 0
        done = 0
        if status.ok:
            for j, t in enumerate(t_eval):
                k_to = max(k, math.floor((t - t0) / h + GRID_TOLERANCE))
                advance(m, d, float(t0), h, k, k_to)
                k = k_to
                y = self._state(d)
                status, message = check_finite_state(y)
                if not status.ok:
                    break
                m_out, d_out = m, d
                if t - (t0 + k * h) > GRID_TOLERANCE * h:
                    m_out, d_out = self._partial(m, d, float(t - (t0 + k * h)))
                    status, message = check_finite_state(self._state(d_out))
                    if not status.ok:
                        break
                ys[j] = self._state(d_out)
                forces[j], accelerations[j] = self._record(m_out, d_out)  # at d_out.time, t up to round-off
                done = j + 1
        return Trajectory(t=t_eval[:done].copy(), y=ys[:done], contact_forces=forces[:done],
                          accelerations=accelerations[:done], status=status, state_names=self.state_names,
                          message=message)

    def _flow_here(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        """:meth:`flow` in this process (:class:`wagon.split_flow.SplitsFlows` splits it over processes).

        The rows are integrated one after another in one ``MjData``, each from its own state at ``t0``; the
        last step is a partial one when ``duration`` is not a whole number of steps.
        """
        speed = check_speed(speed_m_s)
        y0s = flow_inputs(y0s, t0, duration, self.n_dof)
        self._check_reach(float(t0 + duration), speed)
        status, message = check_finite_state(y0s)
        if not status.ok or duration == 0.0:
            return FlowResult(y=y0s.copy(), status=status, message=message)
        h = self._grid(speed)
        m, d = self._data(h, speed, flat_track=False)
        steps = math.floor(duration / h + GRID_TOLERANCE)
        rest = duration - steps * h
        out = np.empty_like(y0s)
        for i, y0 in enumerate(y0s):
            self._set_state(d, y0, float(t0))
            advance(m, d, float(t0), h, 0, steps)
            if rest > GRID_TOLERANCE * h:
                _, d_end = self._partial(m, d, rest)
                out[i] = self._state(d_end)
            else:
                out[i] = self._state(d)
        status, message = check_finite_state(out)
        return FlowResult(y=out, status=status, message=message)


def build_model(
    params: WagonParameters,
    model: str = "quarter",
    *,
    kinematics: str | None = "exact",
    solver: SolverSettings | None = None,
    callback: str | None = None,
    flow_workers: int | None = None,
) -> MujocoModel | MujocoLateralModel:
    """Build the MuJoCo quarter, half or full wagon, or a lateral kind (the registry's ``mujoco`` factory).

    Parameters
    ----------
    model : {"quarter", "half", "full", "wheelset", "bogie"}
        The lateral kinds (:data:`wagon.layout.LATERAL_KINDS`) are
        :class:`mbs_models.mujoco.lateral.MujocoLateralModel`.
    kinematics : {"exact"} or None
        A multibody engine has exact rigid-body kinematics; ``"paper"`` (small-angle) is refused.
    solver : SolverSettings or None
        ``None``: :data:`DEFAULT_SOLVER` (RK4, ``h <= 1e-4 s``).
    callback : {"compiled", "python"} or None
        ``None``: ``"compiled"``.
    flow_workers : int or None
        The vertical kinds' :attr:`MujocoModel.flow_workers` (``None``: 1); a lateral kind flows in one process.
    """
    check_exact_kinematics("MuJoCo", kinematics)
    if model in LATERAL_KINDS:
        refuse_split(flow_workers, "the lateral kinds")
        # imported here: the lateral module builds on this one's stepping (advance, the grid tolerance)
        from mbs_models.mujoco.lateral import build_lateral_model

        return build_lateral_model(params, model, solver, callback)
    return MujocoModel(params, model, solver if solver is not None else DEFAULT_SOLVER,
                       callback if callback is not None else "compiled", 1 if flow_workers is None else flow_workers)
