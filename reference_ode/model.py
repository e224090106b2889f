"""``ReferenceModel``: the paper's equations as a :class:`wagon.model.Model` and ``TangentModel``.

Integrators
-----------
``solver.method = "rk4"`` (default): compiled classical RK4 with the fixed step
``h = T / N``, ``T = d / V`` the forcing period and
``N = steps_per_period(T, solver.max_step_s)``, on the grid ``t0 + k h``.
Outputs off the grid are reached by a partial step from the last grid point.

``solver.method = "dop853-numba"``: the compiled adaptive DOP853 of
``reference_ode.dop853`` (Hairer's error control) with ``solver.rtol`` and
``solver.atol``; every step that would pass an output time or a wheel's
entry into the irregularity is shortened to end on it.

``solver.method = "dop853"``: scipy's adaptive DOP853 with ``solver.rtol`` and
``solver.atol``, restarted at every wheel's entry into the irregularity
(where ``eta''`` jumps), for verification.

Accuracy of the default ``max_step_s = 1e-4`` s, measured against DOP853 at
``rtol = 1e-12``, ``atol = 1e-14`` over 20 forcing periods from static
equilibrium, quarter model (``python -m benchmarks.reference_convergence``)::

    case                                   max_step  q error / q range  F error / wheel load
    paper, 100 km/h (contact closed)       4e-4      3.8e-6             8.7e-5
                                           2e-4      2.2e-7             5.2e-6
                                           1e-4      1.4e-8             3.2e-7
                                           5e-5      9.0e-10            2.1e-8
    empty-wagon, 250 km/h (contact kept)   1e-4      1.2e-8             3.2e-6
    empty-wagon, 250 km/h, a = 50 mm       4e-4      2.0e-2             1.3e+1
      (wheels leave the rail ~8 % of       2e-4      1.1e-3             1.6e+0
       the time; impacts on re-contact)    1e-4      4.1e-5             6.2e-2
                                           5e-5      7.9e-6             1.4e-2

With contact closed RK4 converges at order 4 (error ratio 16 per halving) and
1e-4 s gives displacements to ~1e-8 of their range. With contact loss the
order drops (Hertz ``delta^(3/2)`` is not smooth at ``delta = 0`` and the step
is not aligned with lift-off) and 1e-4 s gives displacements to ~4e-5 of their
range and re-contact force peaks to ~6 % of the static wheel load: use a
smaller step (or ``method="dop853"``) where impact forces matter. The
empty-wagon preset with the printed 11.2 mm irregularity keeps contact at
150-300 km/h (minimum wheel force 18-26 kN of 55 kN over 200 periods).

Cost (compiled, one core shared with other jobs, CPU time; 2026-12):
quarter/paper 280 ns per step (100 periods at 100 km/h: 0.11 s; 200 periods:
0.55 s at 40 km/h, 0.22 s at 100 km/h, 0.07 s at 300 km/h), quarter/exact
500 ns, half/paper 520 ns, half/exact 760 ns; ``flow_tangent`` with a full
12-column ``Q`` about 5 us per step (quarter).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from reference_ode import dop853, full, full_kernels, integrate, kernels, packing
from reference_ode.matrices import GROUND, Matrices, Topology, assemble_topology, topology_of
from reference_ode.newton import newton
from wagon.layout import layout
from wagon.model import (
    BLOWUP_BOUND,
    NO_WEIGHT_SCALE_N,
    FlowResult,
    Kinematics,
    LinearModes,
    ModelKind,
    SolverSettings,
    StaticEquilibrium,
    Status,
    TangentFlow,
    Trajectory,
    WagonShape,
    check_speed,
    check_static_equilibrium,
    dof_names,
    flow_inputs,
    simulation_times,
    steps_per_period,
)
from wagon.parameters import WagonParameters
from wagon.track import CosineTrack, RandomTrack, Track, wagon_track

#: Static equilibrium is accepted below this residual (max-norm / largest weight);
#: the Newton iteration itself aims at rounding level.
STATIC_TOL = 1.0e-9
_NEWTON_TARGET = 1.0e-13

_METHODS = ("rk4", "dop853", "dop853-numba")


def make_system(params: WagonParameters, model: str, kinematics: str, *, flat: bool = False) -> kernels.System:
    """The compiled description of ``model`` (``flat=True``: zero irregularity depth)."""
    lay = layout(params, model)
    return system_of(topology_of(lay), wagon_track(params, lay), params, kinematics, flat=flat)


def cosine_rail_of(track: Track) -> tuple[float, float, float]:
    """``(depth, wavelength, start)`` [m] of the one cosine rail the planar wheels read; ``ValueError`` otherwise.

    The compiled kernels evaluate :func:`wagon.track.irregularity` with one depth and wavelength for all
    wheels (docs/model.md §3.3), which is the centre line of a cosine track with equal rails.
    """
    if not isinstance(track, CosineTrack):
        raise ValueError(f"track.kind: expected the cosine track, got {track.kind!r}")
    rail = track.centre_line()
    return rail.depth_m, rail.wavelength_m, rail.start_m


def _track_fields(track: Track, *, flat: bool) -> dict:
    """The :class:`kernels.System` fields of the forcing: the cosine rail, or the random track's stored profile.

    A random track's wheels read :func:`wagon.track.profile_irregularity` on the profile's grid (one row per
    rail the wheels use, the same values :meth:`wagon.random_track.TrackProfile.rail_m` gives every engine);
    ``flat=True`` zeroes the table as it zeroes the cosine depth.
    """
    n_wheels = len(track.wheel_offsets_m)
    if isinstance(track, RandomTrack):
        rails = sorted(set(track.wheel_rails)) or ["vertical"]
        table = np.array([track.profile.rail_m(r) for r in rails], dtype=float)
        return {
            "offsets": np.asarray(track.wheel_offsets_m, dtype=float),
            "depth": 0.0,
            "wavelength": 1.0,
            "track_kind": kernels.PROFILE,
            "table_dx": track.profile.dx_m,
            "table": np.zeros_like(table) if flat else table,
            "wheel_rail": np.array([rails.index(r) for r in track.wheel_rails], dtype=np.int64),
        }
    depth, wavelength, start = cosine_rail_of(track)
    return {
        # a wheel at s_i on a rail starting at x_r enters it at V t = s_i + x_r (s + 0.0 == s exactly)
        "offsets": np.asarray([s + start for s in track.wheel_offsets_m], dtype=float),
        "depth": 0.0 if flat else float(depth),
        "wavelength": float(wavelength),
        "track_kind": kernels.COSINE,
        "table_dx": 1.0,
        "table": np.zeros((1, 2)),
        "wheel_rail": np.zeros(n_wheels, dtype=np.int64),
    }


def system_of(
    topo: Topology, track: Track, params: WagonParameters, kinematics: str, *, flat: bool = False
) -> kernels.System:
    """The compiled description of a topology under ``track`` (``flat=True``: zero irregularity depth)."""
    mats = assemble_topology(topo, params.environment.gravity_m_per_s2)
    minv = 1.0 / np.diag(mats.M)
    el_dof = np.full((len(topo.elements), 4), -1, dtype=np.int64)
    el_par = np.zeros((len(topo.elements), 4))
    for e, el in enumerate(topo.elements):
        a = topo.bodies[el.body_a]
        el_dof[e, 0], el_dof[e, 1] = a.z_dof, a.pitch_dof
        if el.body_b != GROUND:
            b = topo.bodies[el.body_b]
            el_dof[e, 2], el_dof[e, 3] = b.z_dof, b.pitch_dof
        el_par[e] = (el.lever_a_m, el.lever_b_m, el.stiffness_n_per_m, el.damping_n_s_per_m)
    mc = minv[:, None] * mats.C
    mk = minv[:, None] * mats.K
    rows, cols = np.nonzero((mc != 0.0) | (mk != 0.0))
    return kernels.System(
        kinematics=kernels.PAPER if kinematics == "paper" else kernels.EXACT,
        minv=minv,
        gacc=minv * mats.Fg,
        mc=mc,
        mk=mk,
        wheel_dof=np.array(topo.wheel_dofs, dtype=np.int64),
        hertz_g=float(params.hertz_coefficient),
        **_track_fields(track, flat=flat),
        el_dof=el_dof,
        el_par=el_par,
        lin_row=rows.astype(np.int64),
        lin_col=cols.astype(np.int64),
        lin_k=np.ascontiguousarray(mk[rows, cols]),
        lin_c=np.ascontiguousarray(mc[rows, cols]),
    )


@dataclass(frozen=True)
class ReferenceModel(WagonShape):
    """The wagon of docs/model.md integrated directly (implements ``Model`` and ``TangentModel``).

    Build with :func:`reference_ode.build_model`. Pure: every call depends
    only on the construction arguments and its own arguments.

    Which ``solver.method``:

    - ``"rk4"`` (default): fixed step ``T / N``, the same steps at every speed
      and call, so finite-difference monodromies and the tangent flow
      (``flow_tangent``, always RK4) are derivatives of exactly the map being
      iterated. Error ~1e-8 of the motion at 1e-4 s with contact closed (table
      above); order 4 only.
    - ``"dop853-numba"``: compiled adaptive DOP853 for long brute-force runs
      where the accuracy must be stated by a tolerance: at ``rtol = 1e-8``
      (``atol = 1e-10``) it matches scipy's DOP853 at the same tolerance
      (error ~1e-9 of the motion at 300 km/h over 10 periods) at about 90 ns
      per right-hand side (~155x the plain scipy baseline, benchmarks workload 1). Its steps
      depend on the state, so do not finite-difference through it below ~rtol.
    - ``"dop853"``: scipy's DOP853 on the compiled right-hand side, ~100x
      slower; the independent check of the other two.
    """

    params: WagonParameters
    model: ModelKind = "quarter"
    kinematics: Kinematics = "paper"
    solver: SolverSettings = field(default_factory=SolverSettings)
    engine: str = "reference"

    def __post_init__(self) -> None:
        dof_names(self.model)  # raises ValueError for an unknown model
        if self.kinematics not in ("paper", "exact"):
            raise ValueError(f"kinematics: expected 'paper' or 'exact', got {self.kinematics!r}")
        if self.solver.method not in _METHODS:
            raise ValueError(f"solver.method: reference supports {' or '.join(_METHODS)}, got {self.solver.method!r}")
        lay = layout(self.params, self.model)
        track = wagon_track(self.params, lay)
        # a spatial layout (the full 3D wagon) has its own kernels with the planar ones' entry points
        spatial = not lay.is_planar
        topo = full.topology_of(lay) if spatial else topology_of(lay)
        build = full.system_of if spatial else system_of
        object.__setattr__(self, "_kernels", full_kernels if spatial else kernels)
        object.__setattr__(self, "layout", lay)
        object.__setattr__(self, "track", track)
        object.__setattr__(self, "_topology", topo)
        object.__setattr__(self, "_system", build(topo, track, self.params, self.kinematics))
        # the integrators' fields of this family (RK4: IEEE; DOP853: approximate library functions, as it was
        # measured and validated), on the system packed once (reference_ode.packing)
        exact = self.kinematics == "exact"
        if spatial:
            rk4, afn, fjac = full_kernels.field, full_kernels.field_afn, full_kernels.field_and_jacobian
        else:
            rk4 = kernels.field_exact if exact else kernels.field_paper
            afn = kernels.field_exact_afn if exact else kernels.field_paper_afn
            fjac = kernels.field_and_jacobian
        object.__setattr__(self, "_field", rk4)
        object.__setattr__(self, "_field_afn", afn)
        object.__setattr__(self, "_field_and_jacobian", fjac)
        object.__setattr__(self, "_packed", (full_kernels.pack if spatial else kernels.pack)(self._system))
        object.__setattr__(self, "_flat", build(topo, track, self.params, self.kinematics, flat=True))

    # -- description -----------------------------------------------------------------

    @property
    def matrices(self) -> Matrices:
        """The paper's ``M, C, K, H, F_g`` of this model (small-angle), assembled from its layout."""
        assemble = full.assemble_full if isinstance(self._topology, full.FullTopology) else assemble_topology
        return assemble(self._topology, self.params.environment.gravity_m_per_s2)

    @property
    def topology(self) -> Topology | full.FullTopology:
        """This engine's index form of :attr:`layout` (bodies, spring-dampers, wheel coordinates)."""
        return self._topology

    def step_size(self, speed_m_s: float) -> float:
        """The RK4 step ``h = T / N`` [s] used at ``speed_m_s`` (``T`` the track's period).

        A track without a period (random) has no grid to divide: the step is ``solver.max_step_s``, the
        same grid ``t0 + k h`` Exudyn's RK44 uses (mbs_models.exudyn.engine), so the engines step alike.
        """
        period = self.track.period(check_speed(speed_m_s))
        if period is None:
            return float(self.solver.max_step_s)
        return period / steps_per_period(period, self.solver.max_step_s)

    def _check_reach(self, t_end_s: float, speed_m_s: float) -> None:
        """``ValueError`` before integrating when a random track's profile ends before the run does."""
        if isinstance(self.track, RandomTrack):
            self.track.check_reach(t_end_s, speed_m_s)

    # -- pointwise evaluations (for tests and analyses) --------------------------------
    def rhs(self, t: float, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``dy/dt``, shape (2 n_dof,)."""
        out = np.empty(2 * self.n_dof)
        self._kernels.rhs(self._system, float(t), self._state(y), float(speed_m_s), out)
        return out

    def jacobian(self, t: float, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """Exact ``d(dy/dt)/dy``, shape (2 n_dof, 2 n_dof)."""
        out = np.empty((2 * self.n_dof, 2 * self.n_dof))
        self._kernels.jacobian(self._system, float(t), self._state(y), float(speed_m_s), out)
        return out

    def contact_forces(self, t: float, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """Wheel-rail forces [N], shape (n_wheels,), leading wheel first."""
        out = np.empty(self.n_wheels)
        self._kernels.contact_forces(self._system, float(t), self._state(y), float(speed_m_s), out)
        return out

    def _trajectory(self, t: np.ndarray, ys: np.ndarray, speed: float, status: Status, message: str) -> Trajectory:
        """The samples ``ys`` (k, 2 n_dof) at ``t`` (k,) of a run, with their wheel forces and accelerations (the
        compiled right-hand side's, evaluated after the run)."""
        t = np.ascontiguousarray(t, dtype=float)
        ys = np.ascontiguousarray(ys)
        forces = np.empty((ys.shape[0], self.n_wheels))
        self._kernels.contact_forces_at(self._system, t, ys, speed, forces)
        return Trajectory(t=t.copy(), y=ys, contact_forces=forces, accelerations=self._accelerations(t, ys, speed),
                          status=status, state_names=self.state_names, message=message)

    def _accelerations(self, t: np.ndarray, ys: np.ndarray, speed: float) -> np.ndarray:
        """``q''`` at each sample (k, n_dof) [m/s^2, rad/s^2]: the compiled right-hand side at the sampled states."""
        out = np.empty((ys.shape[0], self.n_dof))
        self._kernels.accelerations(self._system, np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(ys),
                                    speed, out)
        return out

    # -- statics and linearisation ---------------------------------------------------
    def _static_force(self, q: np.ndarray) -> np.ndarray:
        """Generalized force ``Q(q, v=0)`` on flat track [N, N m], shape (n,)."""
        n = self.n_dof
        y = np.concatenate([q, np.zeros(n)])
        out = np.empty(2 * n)
        self._kernels.rhs(self._flat, 0.0, y, 1.0, out)
        return out[n:] / self._flat.minv

    def _static_stiffness(self, q: np.ndarray) -> np.ndarray:
        """``dQ/dq`` at ``v = 0`` on flat track, shape (n, n)."""
        n = self.n_dof
        y = np.concatenate([q, np.zeros(n)])
        out = np.empty((2 * n, 2 * n))
        self._kernels.jacobian(self._flat, 0.0, y, 1.0, out)
        return out[n:, :n] / self._flat.minv[:, None]

    def static_equilibrium(self) -> StaticEquilibrium:
        """Newton's method on flat track with the exact Jacobian (docs/model.md §3.4: solved, never guessed).

        The start is the linear solution with every contact replaced by its
        Hertz stiffness at the mean wheel load; Newton then solves the
        nonlinear equations to rounding level. The residual is
        ``max |Q| / max(F_g)``; below ``STATIC_TOL`` it is accepted, and the
        answer must then pass :func:`wagon.model.check_static_equilibrium`.

        Returns
        -------
        StaticEquilibrium
            Status SOLVER_FAILURE (with the reason in ``message``) when there
            is no weight, Newton does not reach ``STATIC_TOL`` or its answer is
            not a plausible equilibrium; the caller decides (``.checked()``,
            ``.state()`` raise :class:`wagon.model.ComputationError`).
        """
        mats = self.matrices
        weight = float(np.max(mats.Fg))
        zeros = np.zeros(self.n_dof)
        if self.n_wheels and not weight > 0.0:
            # no load on the Hertz contacts: their stiffness vanishes and Newton has no scale
            return StaticEquilibrium(
                q=zeros, contact_forces=np.zeros(self.n_wheels), residual=math.nan, status=Status.SOLVER_FAILURE,
                message=f"the wagon has no weight (largest weight {weight:g} N): gravity must be positive",
            )
        if self.n_wheels:
            mean_load = float(np.sum(mats.Fg)) / self.n_wheels
            k_hertz = 1.5 * mean_load ** (1.0 / 3.0) / self.params.hertz_coefficient
            start_stiffness = mats.K + k_hertz * mats.H @ mats.H.T
        else:
            # no wheel: the spring-dampers alone hold the bodies, and a model without weight rests at the reference
            start_stiffness, weight = mats.K, max(weight, NO_WEIGHT_SCALE_N)
        condition = float(np.linalg.cond(start_stiffness))
        if not condition < 1.0 / np.finfo(float).eps:
            # decided here rather than by LAPACK: whether an exact zero pivot appears in a matrix singular to
            # round-off depends on the BLAS kernel, so the outcome (and its message) would depend on the machine
            return StaticEquilibrium(
                q=zeros, contact_forces=np.zeros(self.n_wheels), residual=math.nan, status=Status.SOLVER_FAILURE,
                message=f"the stiffness that holds the wagon is singular to round-off (condition number "
                        f"{condition:.3g}): nothing holds some coordinate against its weight (a contact stiffness far "
                        "below the suspension's, e.g. a vanishing wheel radius)",
            )
        try:
            q0 = np.linalg.solve(start_stiffness, mats.Fg)
            res = newton(self._static_force, self._static_stiffness, q0, scale=weight, tol=_NEWTON_TARGET)
        except np.linalg.LinAlgError as exc:
            return StaticEquilibrium(
                q=zeros, contact_forces=np.zeros(self.n_wheels), residual=math.nan, status=Status.SOLVER_FAILURE,
                message=f"Newton's stiffness matrix is singular ({exc})",
            )
        forces = self.contact_forces(0.0, np.concatenate([res.x, zeros]), 1.0)
        eq = StaticEquilibrium(q=res.x, contact_forces=forces, residual=res.residual)
        if not res.residual <= STATIC_TOL:
            return dataclasses.replace(
                eq, status=Status.SOLVER_FAILURE,
                message=f"Newton stopped at residual {res.residual:.3g} > {STATIC_TOL:g} after {res.iterations} "
                "iterations",
            )
        return check_static_equilibrium(eq, self.params, self.model)

    def system_matrix(self, y: np.ndarray | None = None) -> np.ndarray:
        """First-order system matrix on flat track at ``y`` (default: static equilibrium), (2n, 2n)."""
        if y is None:
            y = self.static_equilibrium().state()
        out = np.empty((2 * self.n_dof, 2 * self.n_dof))
        self._kernels.jacobian(self._flat, 0.0, self._state(y), 1.0, out)
        return out

    def linear_modes(self) -> LinearModes:
        """Modes of the first-order system matrix about static equilibrium (contacts closed)."""
        return LinearModes.of_state_matrix(self.system_matrix(), self.n_dof)

    # -- integration -------------------------------------------------------------------
    def _state(self, y: np.ndarray) -> np.ndarray:
        y = np.ascontiguousarray(y, dtype=float)
        if y.shape != (2 * self.n_dof,):
            raise ValueError(f"y0: expected shape ({2 * self.n_dof},), got {y.shape}")
        return y

    def _grid(self, duration: float, h: float) -> tuple[int, float]:
        n_steps = int(math.floor(duration / h + kernels.GRID_TOL))
        last = duration - n_steps * h
        return n_steps, (last if last > kernels.GRID_TOL * h else 0.0)

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        """States at exactly ``t_eval`` (sorted, ``>= t0``) from ``y0`` at ``t0``; see the module docstring."""
        speed = check_speed(speed_m_s)
        y0 = self._state(y0)
        t_eval = simulation_times(t_eval, t0)
        self._check_reach(float(t_eval[-1]), speed)
        if self.solver.method == "dop853":
            return self._simulate_dop853(y0, t_eval, speed, float(t0))
        if self.solver.method == "dop853-numba":
            return self._simulate_dop853_numba(y0, t_eval, speed, float(t0))
        out_y = np.empty((t_eval.size, 2 * self.n_dof))
        h = self.step_size(speed)
        n_ok, code = kernels.simulate(self._field, packing.with_speed(self._packed, speed), y0, float(t0), h, t_eval,
                                      out_y)
        status, message = Status.SUCCESS, ""
        if code != kernels.OK:
            status = Status.BLOWUP
            message = f"state left |y| <= {BLOWUP_BOUND:g} or became non-finite before t = {t_eval[n_ok]:.6g} s"
        return self._trajectory(t_eval[:n_ok], out_y[:n_ok], speed, status, message)

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        """Each row of ``y0s`` (k, 2n) from ``t0`` to ``t0 + duration`` independently; failed rows are NaN."""
        speed = check_speed(speed_m_s)
        y0s = flow_inputs(y0s, t0, duration, self.n_dof)
        self._check_reach(float(t0) + float(duration), speed)
        out = np.empty_like(y0s)
        if self.solver.method == "dop853":
            codes = np.zeros(y0s.shape[0], dtype=np.int64)
            for r in range(y0s.shape[0]):
                traj = self._simulate_dop853(y0s[r], np.array([t0 + duration]), speed, float(t0))
                if traj.status.ok:
                    out[r] = traj.y[-1]
                else:
                    out[r] = np.nan
                    codes[r] = kernels.BLOWUP
        elif self.solver.method == "dop853-numba":
            t_end = float(t0) + float(duration)
            codes = dop853.flow_rows(
                self._field_afn, packing.with_speed(self._packed, speed), y0s, float(t0), t_end,
                dop853.wheel_entry_breaks(self._system.offsets, speed, float(t0), t_end),
                self.solver.rtol, self.solver.atol, out)
        else:
            n_steps, last = self._grid(float(duration), self.step_size(speed))
            codes = kernels.flow_rows(self._field, packing.with_speed(self._packed, speed), y0s, float(t0),
                                      self.step_size(speed), n_steps, last, out)
        failed = np.flatnonzero(codes != kernels.OK)
        if failed.size:
            if np.any(codes == dop853.SOLVER_FAILURE):
                stuck = np.flatnonzero(codes == dop853.SOLVER_FAILURE).tolist()
                return FlowResult(y=out, status=Status.SOLVER_FAILURE,
                                  message=f"rows {failed.tolist()} failed (set to NaN); step size underflow in {stuck}")
            return FlowResult(y=out, status=Status.BLOWUP, message=f"rows {failed.tolist()} blew up (set to NaN)")
        return FlowResult(y=out, status=Status.SUCCESS)

    def flow_tangent(
        self, y0: np.ndarray, t0: float, duration: float, speed_m_s: float, Q0: np.ndarray
    ) -> TangentFlow:
        """The state and ``Q = dPhi/dy0 @ Q0`` (``Q0`` shape (2n, p)) after ``duration``, by the same RK4.

        For a QR (Benettin-Wolf) Lyapunov spectrum, call it once per
        renormalisation interval with orthonormal ``Q0`` and re-orthonormalise ``Q``.
        """
        speed = check_speed(speed_m_s)
        y0 = self._state(y0)
        Q0 = np.ascontiguousarray(Q0, dtype=float)
        if Q0.ndim != 2 or Q0.shape[0] != 2 * self.n_dof:
            raise ValueError(f"Q0: expected shape ({2 * self.n_dof}, p), got {Q0.shape}")
        self._check_reach(float(t0) + float(duration), speed)
        h = self.step_size(speed)
        n_steps, last = self._grid(float(duration), h)
        y1, Q1, code = integrate.flow_tangent(self._field, self._field_and_jacobian, integrate.no_kinks,
                                              packing.with_speed(self._packed, speed), y0, Q0, float(t0), h, n_steps,
                                              last)
        if code != kernels.OK:
            return TangentFlow(y1, Q1, Status.BLOWUP, f"state left |y| <= {BLOWUP_BOUND:g} or became non-finite "
                               f"in the tangent flow from t = {float(t0):.6g} s over {float(duration):.6g} s")
        return TangentFlow(y1, Q1, Status.SUCCESS)

    def _simulate_dop853_numba(self, y0: np.ndarray, t_eval: np.ndarray, speed: float, t0: float) -> Trajectory:
        """Compiled adaptive DOP853 (``reference_ode.dop853``), stopping at wheel entries and at ``t_eval``."""
        res = dop853.run(self._field_afn, self._packed, self._system.offsets, y0, t0, t_eval, speed, self.solver.rtol,
                         self.solver.atol)
        n_ok = res.y.shape[0]
        status, message = Status.SUCCESS, ""
        if res.code == kernels.BLOWUP:
            status = Status.BLOWUP
            message = f"state left |y| <= {BLOWUP_BOUND:g} or became non-finite before t = {t_eval[n_ok]:.6g} s"
        elif res.code == dop853.SOLVER_FAILURE:
            status = Status.SOLVER_FAILURE
            message = (f"compiled DOP853: step size underflow (or {dop853.MAX_STEPS} steps) "
                       f"before t = {t_eval[n_ok]:.6g} s")
        return self._trajectory(t_eval[:n_ok], res.y, speed, status, message)

    def _simulate_dop853(self, y0: np.ndarray, t_eval: np.ndarray, speed: float, t0: float) -> Trajectory:
        """Adaptive DOP853, restarted at each wheel's entry into the irregularity."""
        sy = self._system
        m = 2 * self.n_dof

        def fun(t: float, y: np.ndarray) -> np.ndarray:
            out = np.empty(m)
            self._kernels.rhs(sy, t, y, speed, out)
            return out

        def blowup(t: float, y: np.ndarray) -> float:
            return BLOWUP_BOUND - float(np.max(np.abs(y)))

        blowup.terminal = True  # type: ignore[attr-defined]
        t_end = float(t_eval[-1])
        breaks = [t0] + [float(b) for b in dop853.wheel_entry_breaks(sy.offsets, speed, t0, t_end)] + [t_end]
        ys = np.empty((t_eval.size, m))
        n_done = 0
        while n_done < t_eval.size and t_eval[n_done] <= t0:
            ys[n_done] = y0
            n_done += 1
        y = y0.copy()
        status, message = Status.SUCCESS, ""
        if kernels.is_blowup(y0):
            n_done = 0
            status, message = Status.BLOWUP, f"initial state is non-finite or beyond {BLOWUP_BOUND:g}"
            breaks = [t0]
        for a, b in zip(breaks[:-1], breaks[1:], strict=True):
            if b <= a:
                continue
            last_seg = b == t_end
            inside = t_eval[(t_eval > a) & ((t_eval <= b) if last_seg else (t_eval < b))]
            sol = solve_ivp(
                fun, (a, b), y, method="DOP853", rtol=self.solver.rtol, atol=self.solver.atol,
                dense_output=True, events=blowup,
            )
            if sol.status == 0:
                # DOP853's dense output is of the method's own order (7), far below rtol here
                if inside.size:
                    ys[n_done : n_done + inside.size] = sol.sol(inside).T
                    n_done += inside.size
                y = sol.y[:, -1].copy()
                continue
            if sol.status == 1:
                reached = inside[inside < sol.t[-1]]
                if reached.size:
                    ys[n_done : n_done + reached.size] = sol.sol(reached).T
                    n_done += reached.size
                status, message = Status.BLOWUP, f"state left |y| <= {BLOWUP_BOUND:g} at t = {sol.t[-1]:.6g} s"
            else:
                status, message = Status.SOLVER_FAILURE, f"DOP853: {sol.message}"
            break
        return self._trajectory(t_eval[:n_done], ys[:n_done], speed, status, message)
