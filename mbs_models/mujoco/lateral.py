"""``MujocoLateralModel``: the lateral kinds (docs/model.md §7, ``model = "wheelset" | "bogie"``) on MuJoCo.

The MJCF (:func:`build_lateral_scene`), in the frame of :mod:`mbs_models.mujoco.scene` (MuJoCo's ``x`` the
layout's ``s``, rearward; ``y`` to the left; ``z`` down):

* **Bodies**: each layout body a child of the world at ``(s_m, 0, 0)`` with exactly its coordinates as joints,
  declared in this order: ``y`` a slide along ``+y`` (left), then ``yaw`` a hinge about ``-z``, the upward axis,
  so that a positive yaw turns the leading end (at ``-x``) to the left (docs/model.md §7.1;
  tests/test_mujoco_lateral.py checks a site's position against §7.4's ``(x_c + e cos ψ - d sin ψ, y + e sin ψ +
  d cos ψ)``). MuJoCo composes a body's joints in declaration order, so the slide's axis is the world's ``y``
  whatever the yaw. The longitudinal position is held by having no ``x`` joint (minimal coordinates: nothing to
  constrain, unlike Exudyn's held coordinate). The centre of mass is at the joints' origin, so the mass matrix is
  ``diag(m, I)`` with no coupling and no bias force, as §7.1 states.
* **Inertias** are explicit (``inertiafromgeom="false"``): MuJoCo's compiler wants three positive principal
  inertias satisfying the triangle inequality, and a lateral body has none about its roll and pitch axes, which it
  cannot turn about; :func:`mbs_models.mujoco.scene._principal_inertias` gives them the yaw inertia (the body's
  largest), which no motion sees (its angular velocity is along ``z`` only).
* **Nothing else**: no gravity (the layout lies in the horizontal plane and carries no weight), no geometry,
  contacts, constraints or automatic reset, no joint springs, damping or armature.

The forces are the passive callback's (:mod:`mbs_models.mujoco.forces`), evaluated at every RK4 stage: the layout's
longitudinal and lateral element between the same two points as one Cartesian spring-damper with zero free length
(docs/model.md §7.4), its points MuJoCo's sites (a ground point a site of the world, fixed in the moving frame),
and each wheelset's creep law and flange (§7.3) at the stage's speed ``V(t) = V0 - a (t - t_ramp)``.

Integration: MuJoCo's RK4 at the fixed step ``solver.max_step_s`` on the grid ``t0 + k h``, as the reference's RK4
and Exudyn's RK44 on these kinds (straight, perfect track: no forcing period to divide). An off-grid sample or the
end of a flow off the grid is one partial step, after which the grid resumes from its last point. MuJoCo has no
event location: a step that straddles the flange's kink at ``|y| = δ`` integrates a kinked right-hand side and
loses its order there (the reference locates the kink, docs/analyses.md §11.4), as Exudyn's does.

Every call builds its own ``MjData`` from a compiled ``MjModel`` that no call changes (compiling the MJCF takes a
millisecond and is done once per model), so no MuJoCo state survives between calls (protocol rule 4).
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from mbs_models.mujoco.engine import DEFAULT_SOLVER, GRID_TOLERANCE, STEPS_PER_CALL, advance, check_method
from mbs_models.mujoco.forces import (
    CALLBACKS,
    CartesianRow,
    WheelsetRow,
    install,
    pack,
    set_speed_law,
    wheelset_forces,
)
from mbs_models.mujoco.scene import Points, Probe, Scene, mjcf
from wagon.layout import LATERAL_KINDS, Layout, Point, layout
from wagon.model import (
    LATERAL_JACOBIAN_STEP,
    MIN_SPEED_KMH,
    NO_WEIGHT_SCALE_N,
    FlowResult,
    LinearModes,
    SolverSettings,
    StaticEquilibrium,
    Trajectory,
    WagonShape,
    check_finite_state,
    check_lateral_speed,
    flow_inputs,
    kmh_to_m_s,
    ramp_inputs,
    richardson_jacobian,
    screened_flow,
    simulation_times,
    speedless_modes_error,
    state_rows,
)
from wagon.parameters import WagonParameters
from wagon.track import wagon_track

#: The lateral kinds' coordinates (their joints: :data:`mbs_models.mujoco.scene.JOINTS`).
LATERAL_COORDINATES: tuple[str, ...] = ("y", "yaw")

def check_lateral_layout(lay: Layout) -> None:
    """``ValueError`` naming what of ``lay`` this builder does not build (bodies in ``y`` and yaw, horizontal
    spring-dampers, constant-load creep contacts on flanged wheelsets in ``(y, yaw)``)."""
    lay.check_supported("the MuJoCo lateral model", coordinates=LATERAL_COORDINATES,
                        directions=("longitudinal", "lateral"), normal_laws=("constant-load",),
                        tangential_laws=("creep",), flanges=True)
    flanged = {f.wheelset for f in lay.flanges}
    for c in lay.contacts:
        if c.wheelset not in flanged:
            raise ValueError(f"model: the MuJoCo lateral model applies the creep law per flanged wheelset; the "
                             f"{lay.kind} layout's {c.name} is on {c.wheelset}, which has no flange")
    for b in lay.bodies:
        if b.name in flanged and b.coordinates != ("y", "yaw"):
            raise ValueError(f"model: the MuJoCo lateral model's wheelsets are in ('y', 'yaw'); the {lay.kind} "
                             f"layout's {b.name} has {b.coordinates}")


def build_lateral_scene(params: WagonParameters, lay: Layout) -> Scene:
    """The MJCF of a lateral layout (module docstring) and the callback's tables of its elements and wheelsets."""
    lat = params.lateral
    if lat is None:
        raise ValueError(f"lateral: the {lay.kind} model needs a [lateral] section")
    # the layout's longitudinal and lateral element between the same two points: one Cartesian spring-damper (the
    # same law, docs/model.md §7.4), in the layout's order of first appearance
    elements: dict[tuple[Point, Point], list[float]] = {}
    for sus in lay.suspensions:
        row = elements.setdefault((sus.upper, sus.lower), [0.0, 0.0, 0.0, 0.0])
        at = 0 if sus.direction == "longitudinal" else 2
        row[at] += sus.stiffness_n_per_m
        row[at + 1] += sus.damping_n_s_per_m
    points = Points()
    element_sites = [(points.site(upper), points.site(lower)) for upper, lower in elements]
    draft = mjcf(lay, points, 0.0)
    probe = Probe(draft)
    if probe.model.nq != probe.model.nv:
        raise ValueError(f"model: the MuJoCo lateral model's joints are slides and hinges (nq = nv), got nq = "
                         f"{probe.model.nq}, nv = {probe.model.nv}")
    site_id, body_id, dof = probe.site, probe.body, probe.dof
    cartesians = tuple(
        CartesianRow(site_id(a), body_id(upper.body), site_id(b), body_id(lower.body), *laws)
        for ((upper, lower), laws), (a, b) in zip(elements.items(), element_sites, strict=True)
    )
    wheelsets = tuple(
        WheelsetRow(body_id(f.wheelset), dof(f.wheelset, "y"), dof(f.wheelset, "yaw"), lat.rolling_radius_m,
                    lat.contact_half_gauge_m, lat.conicity, lat.longitudinal_creep_coefficient_n,
                    lat.lateral_creep_coefficient_n, lat.friction_coefficient * lat.wheel_load_n,
                    f.stiffness_n_per_m, f.clearance_m)
        for f in lay.flanges
    )
    userdata = pack(probe.model.nbody, probe.model.nsite, 1.0, 1.0, (), (), n_v=probe.model.nv,
                    cartesians=cartesians, wheelsets=wheelsets)
    return Scene(draft.replace("{nuserdata}", str(userdata.size)), probe.qpos_index(lay), userdata)


class MujocoLateralModel(WagonShape):
    """A wheelset or a bogie of docs/model.md §7 as a MuJoCo model (exact kinematics).

    Implements :class:`wagon.model.Model` and :class:`wagon.model.AutonomousModel`, with the public interface of
    :class:`mbs_models.exudyn.lateral.ExudynLateralModel`. Pure: every call builds its own ``MjData``.

    Parameters
    ----------
    params : WagonParameters
        With a ``[lateral]`` section.
    model : {"wheelset", "bogie"}
    solver : SolverSettings
        ``method = "rk4"``; ``max_step_s`` is the fixed step (no forcing period to divide).
    callback : {"compiled", "python"}
        How MuJoCo evaluates the force elements at each stage (:func:`mbs_models.mujoco.forces.install`).
    """

    engine = "mujoco"
    kinematics = "exact"

    def __init__(self, params: WagonParameters, model: str = "bogie", solver: SolverSettings = DEFAULT_SOLVER,
                 callback: str = "compiled") -> None:
        if model not in LATERAL_KINDS:
            raise ValueError(f"model: the MuJoCo lateral model builds {' and '.join(LATERAL_KINDS)}, got {model!r}")
        self.solver = check_method(solver)
        if callback not in CALLBACKS:
            raise ValueError(f"callback: expected one of {', '.join(CALLBACKS)}, got {callback!r}")
        self.params = params
        self.model = model
        self.callback = callback
        self.layout: Layout = layout(params, model)
        check_lateral_layout(self.layout)
        self.track = wagon_track(params, self.layout)  # straight, perfect track (docs/model.md §7)
        self._scene: Scene = build_lateral_scene(params, self.layout)
        self._mj: mujoco.MjModel = self._scene.model(self.step_s)  # never changed: each call copies what it steps
        self._wheels = [(next(w for w, f in enumerate(self.layout.flanges) if f.wheelset == c.wheelset),
                         0 if c.point.y_m > 0.0 else 1) for c in self.layout.contacts]

    def __repr__(self) -> str:
        return (f"MujocoLateralModel(model={self.model!r}, params={self.params.name!r}, solver={self.solver!r}, "
                f"callback={self.callback!r})")

    @property
    def step_s(self) -> float:
        """The RK4 step [s]: ``solver.max_step_s``."""
        return float(self.solver.max_step_s)

    # -- MuJoCo data ------------------------------------------------------------------
    def _data(self, speed: float, deceleration: float = 0.0, t_ramp: float = 0.0) -> mujoco.MjData:
        d = self._scene.data(self._mj)
        install(self.callback)
        set_speed_law(d.userdata, speed, deceleration, t_ramp)
        return d

    def _set_state(self, d: mujoco.MjData, y: np.ndarray, t: float) -> None:
        n = self.n_dof
        d.qpos[self._scene.qpos_index] = y[:n]
        d.qvel[self._scene.qpos_index] = y[n:]
        d.time = t

    def _get_state(self, d: mujoco.MjData) -> np.ndarray:
        return np.concatenate([d.qpos[self._scene.qpos_index], d.qvel[self._scene.qpos_index]])

    def _state(self, y: np.ndarray, name: str = "y0") -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if y.shape != (2 * self.n_dof,):
            raise ValueError(f"{name}: expected shape ({2 * self.n_dof},), got {y.shape}")
        return y

    def _wheel_record(self, d: mujoco.MjData) -> np.ndarray:
        """Each wheel's ``(F_x, F_y)`` [N], shape (n_wheels, 2), of the callback's last evaluation of ``d``."""
        per_wheelset = wheelset_forces(d.userdata)
        return np.array([[per_wheelset[w, side], per_wheelset[w, 2 + side]] for w, side in self._wheels])

    # -- pointwise evaluations -------------------------------------------------------------
    def _rates(self, ys: np.ndarray, speed: float) -> np.ndarray:
        """``dy/dt`` of every row of ``ys`` (k, 2 n_dof): MuJoCo's ``qacc`` of ``mj_forward`` at each state."""
        d = self._data(speed)
        out = np.empty_like(ys)
        n = self.n_dof
        for r, y in enumerate(ys):
            self._set_state(d, y, 0.0)
            mujoco.mj_forward(self._mj, d)
            out[r, :n] = y[n:]
            out[r, n:] = d.qacc[self._scene.qpos_index]
        return out

    def vector_field(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``dy/dt``, shape (2 n_dof,), at constant speed: MuJoCo's accelerations at the state (rule A2)."""
        y = self._state(y, "y")
        return self._rates(y[None, :], check_lateral_speed(speed_m_s))[0]

    def vector_fields(self, ys: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``dy/dt`` of every row of ``ys``, shape (k, 2 n_dof), all rows in one ``MjData`` (rule A2)."""
        return self._rates(state_rows(ys, self.n_dof), check_lateral_speed(speed_m_s))

    def vector_field_jacobian_fd(self, y: np.ndarray, speed_m_s: float) -> np.ndarray:
        """``d vector_field / d y``, shape (2 n_dof, 2 n_dof), by central differences of MuJoCo's vector field
        (:func:`wagon.model.richardson_jacobian`, step :data:`wagon.model.LATERAL_JACOBIAN_STEP`)."""
        y = self._state(y, "y")
        speed = check_lateral_speed(speed_m_s)
        return richardson_jacobian(lambda ys: self._rates(ys, speed), y, LATERAL_JACOBIAN_STEP)

    def creep_forces(self, y: np.ndarray, speed_m_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Each wheel's creep force ``(F_x, F_y)`` [N], shape (n_wheels, 2), and each wheelset's flange force [N],
        shape (n_wheelsets,): the contact record of docs/model.md §7.3, from the callback at the state."""
        y = self._state(y, "y")
        d = self._data(check_lateral_speed(speed_m_s))
        self._set_state(d, y, 0.0)
        mujoco.mj_forward(self._mj, d)
        return self._wheel_record(d), wheelset_forces(d.userdata)[:, 4].copy()

    def equilibrium(self, speed_m_s: float) -> np.ndarray:
        """The centred steady motion, ``y = psi = 0`` for every body (straight, perfect track; rule A1)."""
        check_lateral_speed(speed_m_s)
        return np.zeros(2 * self.n_dof)

    # -- statics and linearisation ---------------------------------------------------------
    def static_equilibrium(self) -> StaticEquilibrium:
        """The centred state: every spring-damper unstressed (zero free length), every creepage zero; each wheel
        carries the constant load ``N0``. The residual is MuJoCo's generalized force ``qfrc_smooth`` there [N, N m]
        over :data:`wagon.model.NO_WEIGHT_SCALE_N` (no weight in the horizontal plane), exactly 0."""
        d = self._data(kmh_to_m_s(MIN_SPEED_KMH))
        y = np.zeros(2 * self.n_dof)
        self._set_state(d, y, 0.0)
        mujoco.mj_forward(self._mj, d)
        residual = float(np.max(np.abs(d.qfrc_smooth[self._scene.qpos_index]))) / NO_WEIGHT_SCALE_N
        loads = np.full(self.n_wheels, float(self.params.lateral.wheel_load_n))
        return StaticEquilibrium(q=y[: self.n_dof], contact_forces=loads, residual=residual)

    def linear_modes(self) -> LinearModes:
        """Not defined without a speed: the creep forces' damping is ``1 / V`` (use :meth:`linear_modes_at`)."""
        raise speedless_modes_error(self.model)

    def linear_modes_at(self, speed_m_s: float) -> LinearModes:
        """The modes of the centred motion at ``speed_m_s``: eigenpairs of :meth:`vector_field_jacobian_fd` there."""
        return LinearModes.of_state_matrix(self.vector_field_jacobian_fd(self.equilibrium(speed_m_s), speed_m_s),
                                           self.n_dof)

    # -- integration -----------------------------------------------------------------------
    def _trajectory(self, y0: np.ndarray, t_eval: np.ndarray, t0: float, d: mujoco.MjData) -> Trajectory:
        """States at ``t_eval`` from ``y0`` at ``t0`` on the grid ``t0 + k h``: a sample between grid points is one
        partial step from the last one, after which the grid resumes from that point (its state and time restored:
        MuJoCo's step depends on nothing else here). Each sample's creep forces and accelerations are the
        callback's and MuJoCo's at its state and time."""
        n = self.n_dof
        h = self.step_s
        ys = np.empty((t_eval.size, 2 * n))
        forces = np.empty((t_eval.size, self.n_wheels))
        accelerations = np.empty((t_eval.size, n))
        status, message = check_finite_state(y0)
        self._set_state(d, y0, t0)
        k = 0
        done = 0
        partial: mujoco.MjModel | None = None  # this call's own copy, its step set to each sample's remainder
        if status.ok:
            for j, t in enumerate(t_eval):
                k_to = max(k, math.floor((t - t0) / h + GRID_TOLERANCE))
                advance(self._mj, d, t0, h, k, k_to)
                k = k_to
                y_grid, t_grid = self._get_state(d), d.time
                status, message = check_finite_state(y_grid)
                if not status.ok:
                    break
                rest = float(t - (t0 + k * h))
                if rest > GRID_TOLERANCE * h:
                    partial = partial if partial is not None else copy.copy(self._mj)
                    partial.opt.timestep = rest
                    mujoco.mj_step(partial, d)
                y = self._get_state(d)
                status, message = check_finite_state(y)
                if not status.ok:
                    break
                d.time = float(t)  # the record at the sample's time (the speed of a ramp), not t_grid + rest
                mujoco.mj_forward(self._mj, d)
                ys[j] = y
                forces[j] = self._wheel_record(d)[:, 1]
                accelerations[j] = d.qacc[self._scene.qpos_index]
                self._set_state(d, y_grid, t_grid)
                done = j + 1
        return Trajectory(t=t_eval[:done].copy(), y=ys[:done], contact_forces=forces[:done],
                          accelerations=accelerations[:done], status=status, state_names=self.state_names,
                          message=message)

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory:
        """States at exactly ``t_eval`` (sorted, ``>= t0``) from ``y0`` at ``t0`` at constant speed (rule 4);
        ``contact_forces`` each wheel's lateral creep force ``F_y`` [N], left wheel of wheelset 1 first."""
        speed = check_lateral_speed(speed_m_s)
        y0 = self._state(y0)
        t_eval = simulation_times(t_eval, float(t0))
        return self._trajectory(y0, t_eval, float(t0), self._data(speed))

    def simulate_ramp(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                      deceleration_m_s2: float) -> Trajectory:
        """States at ``t_eval`` from ``y0`` at ``t_eval[0]`` with ``V(t) = speed - deceleration (t - t_eval[0])``
        in the creep law, evaluated at each stage's time (rule A4)."""
        t_eval, speed, rate = ramp_inputs(t_eval, speed_m_s, deceleration_m_s2)
        y0 = self._state(y0)
        t0 = float(t_eval[0])
        return self._trajectory(y0, t_eval, t0, self._data(speed, rate, t0))

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        """Each row of ``y0s`` (k, 2 n_dof) from ``t0`` over ``duration`` (rule 6): the rows one after another in
        one ``MjData``, each from its own state, the last step a partial one when ``duration`` is off the grid
        (rule A3); a row that blows up (non-finite or beyond :data:`wagon.model.BLOWUP_BOUND`) is NaN."""
        speed = check_lateral_speed(speed_m_s)
        y0s = flow_inputs(y0s, t0, duration, self.n_dof)
        status, message = check_finite_state(y0s)
        if not status.ok or duration == 0.0:
            return FlowResult(y=y0s.copy(), status=status, message=message)
        h = self.step_s
        d = self._data(speed)
        steps = math.floor(duration / h + GRID_TOLERANCE)
        rest = duration - steps * h
        partial = None
        if rest > GRID_TOLERANCE * h:
            partial = copy.copy(self._mj)
            partial.opt.timestep = rest
        out = np.empty_like(y0s)
        for i, y0 in enumerate(y0s):
            self._set_state(d, y0, float(t0))
            k = 0
            while k < steps:  # in chunks, so that a row that blows up stops early
                k_to = min(k + STEPS_PER_CALL, steps)
                advance(self._mj, d, float(t0), h, k, k_to)
                k = k_to
                if not check_finite_state(d.qvel)[0].ok:
                    break
            if partial is not None and k == steps:
                mujoco.mj_step(partial, d)
            out[i] = self._get_state(d)
        return screened_flow(out)


def build_lateral_model(params: WagonParameters, model: str, solver: SolverSettings | None = None,
                        callback: str | None = None) -> MujocoLateralModel:
    """:class:`MujocoLateralModel` with the defaults: ``solver`` :data:`mbs_models.mujoco.engine.DEFAULT_SOLVER`
    (RK4, 1e-4 s), ``callback`` ``"compiled"``."""
    return MujocoLateralModel(params, model, solver if solver is not None else DEFAULT_SOLVER,
                              callback if callback is not None else "compiled")


__all__ = ["LATERAL_COORDINATES", "MujocoLateralModel", "build_lateral_model", "build_lateral_scene",
           "check_lateral_layout"]
