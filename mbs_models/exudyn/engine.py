"""``ExudynModel``: the planar wagon on Exudyn behind the :class:`wagon.model.Model` protocol.

Every call builds its own Exudyn system (a few milliseconds), so no Exudyn
state survives between calls (protocol rule 4) and Exudyn's mutable objects
never leave this package.
"""

from __future__ import annotations

import dataclasses
import math

import exudyn as exu
import numpy as np

from mbs_models.exudyn.builder import LinearContact, WagonSystem
from mbs_models.exudyn.contact import CONTACT_FUNCTIONS, check_profile_step
from mbs_models.exudyn.lateral import ExudynLateralModel, build_lateral_model
from mbs_models.exudyn.planar import PlanarSystem, check_planar
from mbs_models.exudyn.solver import (
    DEFAULT_SOLVER,
    GRID_TOLERANCE,
    ChunkSolver,
    ODE2Accelerations,
    StepGrid,
    check_method,
    static_settings,
)
from mbs_models.exudyn.spatial import SpatialSystem, check_spatial
from wagon.contact import hertz_compression, hertz_stiffness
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
    dof_names,
    flow_inputs,
    simulation_times,
    steps_per_period,
)
from wagon.parameters import WagonParameters
from wagon.split_flow import SplitsFlows, check_flow_workers, refuse_split
from wagon.track import CosineTrack, RandomTrack, require_period, wagon_track

#: Residual of Exudyn's static solution accepted as an equilibrium, relative to the largest weight.
STATIC_RESIDUAL_LIMIT = 1.0e-9


class ExudynModel(SplitsFlows, WagonShape):
    """The quarter, half or full wagon as an Exudyn multibody system (exact kinematics).

    Parameters
    ----------
    params : WagonParameters
    model : {"quarter", "half"}
    solver : SolverSettings
        ``method`` one of ``rk44`` (default), ``dopri5``, ``genalpha`` (see :mod:`mbs_models.exudyn.solver`).
    contact_function : {"symbolic", "python", "linear"}
        How the Hertz force is evaluated (see :mod:`mbs_models.exudyn.contact`).
    flow_workers : int
        Processes a flow's rows are split over (:mod:`wagon.split_flow`: the same bits); 1 flows them here.
    """

    engine = "exudyn"
    kinematics = "exact"

    def __init__(
        self, params: WagonParameters, model: str, solver: SolverSettings, contact_function: str = "symbolic",
        flow_workers: int = 1,
    ) -> None:
        dof_names(model)  # validates model
        if contact_function not in CONTACT_FUNCTIONS:
            raise ValueError(
                f"contact_function: expected one of {', '.join(CONTACT_FUNCTIONS)}, got {contact_function!r}"
            )
        self.params = params
        self.model = model
        self.solver = check_method(solver)
        self.contact_function = contact_function
        self.flow_workers = check_flow_workers(flow_workers)
        self.layout: Layout = layout(params, model)
        track = wagon_track(params, self.layout)
        # A layout with roll or lateral points (the full wagon) is built in 3D (mbs_models.exudyn.spatial).
        self._system_type: type[WagonSystem] = (
            PlanarSystem if self.layout.is_planar else SpatialSystem
        )
        (check_spatial if self._system_type is SpatialSystem else check_planar)(self.layout, track)
        self.track: CosineTrack | RandomTrack = track
        self._static: StaticEquilibrium | None = None

    # -- protocol properties ------------------------------------------------------------

    def __repr__(self) -> str:
        return (
            f"ExudynModel(model={self.model!r}, params={self.params.name!r}, solver={self.solver!r}, "
            f"contact_function={self.contact_function!r})"
        )

    # -- systems ----------------------------------------------------------------------
    def _system(self, n_copies: int, speed_m_s: float, flat_track: bool) -> WagonSystem:
        linear = None
        contact = self.contact_function
        if contact == "linear":
            linear = self._linear_contact()
        return self._system_type(
            self.params,
            self.layout,
            self.track,
            n_copies=n_copies,
            contact_function=contact,
            speed_m_s=speed_m_s,
            flat_track=flat_track,
            linear_contact=linear,
        )

    def _linear_contact(self) -> LinearContact:
        """Hertz tangent at the (Hertz) static equilibrium, for ``contact_function="linear"``."""
        eq = self.static_equilibrium().checked()
        g = self.params.hertz_coefficient
        forces = tuple(float(f) for f in eq.contact_forces)
        # F = c (delta / G)^(3/2) with the wheel's hertz_scale c (1 planar: F / 1.0 and 1.0 * k are exact)
        scales = tuple(c.hertz_scale for c in self.layout.contacts)
        compressions = tuple(hertz_compression(f / c, g) for f, c in zip(forces, scales, strict=True))
        return LinearContact(
            static_force_n=forces,
            static_compression_m=compressions,
            tangent_stiffness_n_per_m=tuple(
                c * hertz_stiffness(d, g) for d, c in zip(compressions, scales, strict=True)
            ),
        )

    # -- statics and linearisation ------------------------------------------------------
    def static_equilibrium(self) -> StaticEquilibrium:
        """Static equilibrium on flat track from Exudyn's static solver (Newton, tight tolerances).

        Newton starts from the unloaded reference with every wheel pre-compressed
        by the Hertz compression of an equal share of the total weight: at zero
        compression the Hertz stiffness vanishes and the stiffness matrix is
        singular. The start only has to be in the basin; the answer is Exudyn's.
        The Hertz law (never the linearised one) defines the equilibrium, so all
        three contact functions share it.

        Returns
        -------
        StaticEquilibrium
            Status SOLVER_FAILURE (with the reason in ``message``) when Exudyn's
            static solver fails, leaves a residual above
            :data:`STATIC_RESIDUAL_LIMIT` or its answer is not a plausible
            equilibrium (:func:`wagon.model.check_static_equilibrium`); the
            caller decides (``.checked()``, ``.state()`` raise
            :class:`wagon.model.ComputationError`).
        """
        if self._static is None:
            self._static = self._solve_static()
        return self._static

    def _solve_static(self) -> StaticEquilibrium:
        contact = "python" if self.contact_function == "python" else "symbolic"
        ps = self._system_type(
            self.params, self.layout, self.track, n_copies=1, contact_function=contact, speed_m_s=1.0,
            flat_track=True,
        )
        weights = np.array([b.mass_kg for b in self.layout.bodies]) * (
            self.params.environment.gravity_m_per_s2 if self.layout.weighted else 0.0)
        weight = float(weights.max())
        if self.n_wheels and not weight > 0.0:
            # no load on the Hertz contacts: their stiffness vanishes and the residual has no scale
            return self._failed_static(ps, f"the wagon has no weight (largest weight {weight:g} N): gravity must be "
                                       "positive")
        if not self.n_wheels:
            # no wheel: the spring-dampers alone hold the bodies, and a model without weight rests at the reference
            weight = max(weight, NO_WEIGHT_SCALE_N)
        y_start = np.zeros(2 * self.n_dof)
        share = weights.sum() / max(self.n_wheels, 1)
        for c in self.layout.contacts:
            # a wheel of law F = c (delta / G)^(3/2) carries its share at delta = G (share / c)^(2/3)
            y_start[self.layout.dof_index(c.wheelset, "z")] = hertz_compression(
                share / c.hertz_scale, self.params.hertz_coefficient
            )
        ps.set_state(y_start[None, :])
        ss = static_settings()
        static_solver = exu.MainSolverStatic()
        try:
            ok = bool(static_solver.SolveSystem(ps.mbs, ss))
        except (exu.ExudynError, RuntimeError, ValueError) as exc:
            return self._failed_static(ps, f"Exudyn's static solver failed for the {self.model} wagon: {exc}")
        if not ok:
            return self._failed_static(ps, f"Exudyn's static solver did not converge for the {self.model} wagon")
        y = ps.get_state()[0]
        residual = self._static_residual(ps, ss) / weight
        eq = StaticEquilibrium(
            q=y[: self.n_dof].copy(), contact_forces=ps.contact_forces()[0], residual=float(residual)
        )
        if not residual <= STATIC_RESIDUAL_LIMIT:
            return dataclasses.replace(
                eq, status=Status.SOLVER_FAILURE,
                message=f"Exudyn's static solution has relative residual {residual:.3g} > {STATIC_RESIDUAL_LIMIT:g}",
            )
        return check_static_equilibrium(eq, self.params, self.model)

    def _failed_static(self, ps: WagonSystem, message: str) -> StaticEquilibrium:
        """A failed equilibrium at the state Exudyn left (NaN forces and residual: no solution to measure)."""
        y = ps.get_state()[0]
        return StaticEquilibrium(
            q=y[: self.n_dof].copy(), contact_forces=np.full(self.n_wheels, np.nan), residual=np.nan,
            status=Status.SOLVER_FAILURE, message=message,
        )

    @staticmethod
    def _static_residual(ps: WagonSystem, ss: exu.SimulationSettings) -> float:
        """Max-norm of Exudyn's own ODE2 right-hand side (forces) at the current state [N or N m]."""
        probe = exu.MainSolverStatic()
        ps.set_state(ps.get_state())  # initial := current, the state the probe initialises from
        probe.InitializeSolver(ps.mbs, ss)
        probe.ComputeODE2RHS(ps.mbs)
        rhs = np.asarray(probe.GetSystemResidual())[: ps.n_ode2]
        probe.FinalizeSolver(ps.mbs, ss)
        return float(np.max(np.abs(rhs[ps.dof_index[0]])))

    def linear_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``M, K, D`` of our coordinates from ``mbs.ComputeLinearizedSystem`` about static equilibrium.

        Exudyn linearises the unconstrained ODE2 system; the planar wagon's
        horizontal coordinates are fixed by ground constraints and carry no
        stiffness, so selecting the remaining rows/columns is the projection
        onto the constraint null space (the 3D wagon has only its own
        coordinates). With ``q = S q_exudyn``, ``S`` the diagonal of the
        system's ``coordinate_signs``, each matrix becomes ``S A S``: unchanged
        by the planar wagon's uniform flip, roll rows and columns flipped
        against bounce and pitch in 3D.
        """
        eq = self.static_equilibrium()
        # speed 1 m/s and t = 0: the leading wheel is at the entry, the others on flat track,
        # and the track is flat anyway.
        ps = self._system(1, 1.0, flat_track=True)
        if isinstance(ps, SpatialSystem):
            return ps.linear_matrices(eq.state())
        ps.set_state(eq.state()[None, :])
        M, K, D = ps.mbs.ComputeLinearizedSystem(static_settings())
        idx = ps.dof_index[0]
        sel = np.ix_(idx, idx)
        signs = np.outer(ps.coordinate_signs, ps.coordinate_signs)  # (+-1) * (+-1) * a is exact
        return np.asarray(M)[sel] * signs, np.asarray(K)[sel] * signs, np.asarray(D)[sel] * signs

    def linear_modes(self) -> LinearModes:
        """Damped modes about static equilibrium: eigenvalues of ``[[0, I], [-M^-1 K, -M^-1 D]]``."""
        M, K, D = self.linear_matrices()
        n = self.n_dof
        Minv = np.linalg.inv(M)
        return LinearModes.of_state_matrix(np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ D]]), n)

    # -- time integration ----------------------------------------------------------------
    def _grid(self, speed_m_s: float) -> StepGrid:
        """``h = T / N``; a track without a period (random): ``h = max_step_s``, the reference's RK4 grid too."""
        if isinstance(self.track, RandomTrack):
            check_profile_step(speed_m_s, self.track.profile.dx_m, self.solver.max_step_s)
            return StepGrid(float(self.solver.max_step_s))
        period = require_period(self.track, speed_m_s)
        return StepGrid(period / steps_per_period(period, self.solver.max_step_s))

    def _check_reach(self, t_end_s: float, speed_m_s: float) -> None:
        """``ValueError`` before integrating when a random track's profile ends before the run does."""
        if isinstance(self.track, RandomTrack):
            self.track.check_reach(t_end_s, speed_m_s)

    def _prime_track(self, ps: WagonSystem, t: float) -> None:
        """The random track's profile segments for a solve from ``t`` (mbs_models.exudyn.contact.ProfileSegments)."""
        ps.prime_track(t)

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        """States at exactly ``t_eval`` from ``y0`` at ``t0`` (protocol rule 4); never raises on failure.

        Each interval between consecutive sample times is one Exudyn solve
        ending exactly at the sample; fixed-step methods use the grid
        ``h = T / N`` (a whole number of steps whenever the interval is a
        multiple of ``h``, e.g. stroboscopic samples ``t = n T``).
        The accelerations of each sample are Exudyn's own ``M^-1 f`` at its state and time
        (:class:`mbs_models.exudyn.solver.ODE2Accelerations`), evaluated beside the integration.
        """
        speed = check_speed(speed_m_s)
        n = self.n_dof
        y0 = np.asarray(y0, dtype=float)
        if y0.shape != (2 * n,):
            raise ValueError(f"y0: expected shape ({2 * n},), got {y0.shape}")
        t_eval = simulation_times(t_eval, t0)
        self._check_reach(float(t_eval[-1]), speed)
        ps = self._system(1, speed, flat_track=False)
        chunk = ChunkSolver(self.solver, self._grid(speed), mass_inverse_per_body=ps.mass_inverse_per_body)
        ys = np.empty((t_eval.size, 2 * n))
        forces = np.empty((t_eval.size, self.n_wheels))
        accelerations = np.empty((t_eval.size, n))
        status, message = check_finite_state(y0)
        ps.set_state(y0[None, :])
        y = ps.get_state()
        t_prev = float(t0)
        done = 0
        # RK44 stays on the grid t0 + k h, as the reference's RK4 does: a sample off the grid is a partial
        # step from the last grid point, and the grid resumes from that point. A chunk stretched to end on the
        # sample (ceil(m) steps of t/ceil(m)) moves every later step; with contact loss that alone moved the
        # Poincare samples by 1.7e-4 of the motion (comparison.study.contact_convergence).
        h = chunk.grid.step_s
        on_grid = self.solver.method == "rk44"
        if status.ok:
            # evaluates each sample's state; never steps
            ode2_accelerations = ODE2Accelerations(ps.mbs, mass_inverse_per_body=ps.mass_inverse_per_body)
            for j, t in enumerate(t_eval):
                t_end = float(t)
                if on_grid:
                    t_end = float(t0) + math.floor((t - t0) / h + GRID_TOLERANCE) * h
                    t_end = max(t_end, t_prev)
                if t_end > t_prev:
                    self._prime_track(ps, t_prev)
                    ok, message = chunk.run(ps.mbs, t_prev, t_end)
                    if not ok:
                        status = Status.SOLVER_FAILURE
                        break
                    y = ps.carry_over()  # the end of this chunk is the start of the next
                    status, message = check_finite_state(y)
                    if not status.ok:
                        break
                    t_prev = t_end
                y_out = y
                if on_grid and t - t_prev > GRID_TOLERANCE * h:
                    self._prime_track(ps, t_prev)
                    ok, message = chunk.run(ps.mbs, t_prev, float(t))  # one partial step
                    if not ok:
                        status = Status.SOLVER_FAILURE
                        break
                    y_out = ps.get_state()
                    status, message = check_finite_state(y_out)
                    if not status.ok:
                        break
                ps.set_time(float(t))  # the solver's end time t_a + n h can differ from t by round-off
                ys[j] = y_out[0]
                forces[j] = ps.contact_forces()[0]
                accelerations[j] = ps.accelerations_ours(ode2_accelerations(ps.mbs))[0]
                done = j + 1
        return Trajectory(
            t=t_eval[:done].copy(),
            y=ys[:done],
            contact_forces=forces[:done],
            accelerations=accelerations[:done],
            status=status,
            state_names=self.state_names,
            message=message,
        )

    def _flow_here(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        """:meth:`flow` in this process (:class:`wagon.split_flow.SplitsFlows` splits it over processes).

        All ``k`` rows are independent copies of the wagon in one Exudyn
        system, integrated together in one solve (no item couples them; with
        ``dopri5`` they share the adaptive step).
        """
        speed = check_speed(speed_m_s)
        y0s = flow_inputs(y0s, t0, duration, self.n_dof)
        self._check_reach(float(t0 + duration), speed)
        status, message = check_finite_state(y0s)
        if not status.ok or duration == 0.0:
            return FlowResult(y=y0s.copy(), status=status, message=message)
        ps = self._system(y0s.shape[0], speed, flat_track=False)
        ps.set_state(y0s)
        self._prime_track(ps, float(t0))
        chunk = ChunkSolver(self.solver, self._grid(speed), mass_inverse_per_body=ps.mass_inverse_per_body)
        ok, message = chunk.run(ps.mbs, float(t0), float(t0 + duration))
        y = ps.get_state()
        if not ok:
            return FlowResult(y=y, status=Status.SOLVER_FAILURE, message=message)
        status, message = check_finite_state(y)
        return FlowResult(y=y, status=status, message=message)


def build_model(
    params: WagonParameters,
    model: str = "quarter",
    *,
    kinematics: str | None = "exact",
    solver: SolverSettings | None = None,
    contact_function: str | None = None,
    flow_workers: int | None = None,
) -> ExudynModel | ExudynLateralModel:
    """Build the Exudyn quarter, half or full wagon, or a lateral kind (the registry's ``exudyn`` factory).

    Parameters
    ----------
    model : {"quarter", "half", "full", "wheelset", "bogie"}
        The lateral kinds (:data:`wagon.layout.LATERAL_KINDS`) are
        :class:`mbs_models.exudyn.lateral.ExudynLateralModel`.
    kinematics : {"exact"} or None
        A multibody engine has exact rigid-body kinematics; ``"paper"``
        (small-angle) is rejected. ``None`` means the default, ``"exact"``.
    solver : SolverSettings or None
        ``None``: :data:`mbs_models.exudyn.solver.DEFAULT_SOLVER` (RK44, ``h <= 1e-4 s``).
    contact_function : {"symbolic", "python", "linear"} or, for a lateral kind, {"compiled", "python"}; or None
        ``None``: the kind's default, ``"symbolic"`` (Hertz) or ``"compiled"`` (creep,
        :mod:`mbs_models.exudyn.lateral`).
    flow_workers : int or None
        The vertical kinds' :attr:`ExudynModel.flow_workers` (``None``: 1); a lateral kind flows in one process.
    """
    check_exact_kinematics("Exudyn", kinematics)
    if model in LATERAL_KINDS:
        refuse_split(flow_workers, "the lateral kinds")
        return build_lateral_model(params, model, solver, contact_function)
    return ExudynModel(params, model, solver if solver is not None else DEFAULT_SOLVER,
                       contact_function if contact_function is not None else "symbolic",
                       1 if flow_workers is None else flow_workers)
