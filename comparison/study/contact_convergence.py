"""Step convergence where the wheel leaves the rail: ``python -m comparison.study.contact_convergence``.

Both engines integrate the stroboscopic (Poincaré) samples of the short-transient brute-force window
(``transient_periods`` periods from static equilibrium, then ``n_samples`` sections ``t = n T``) with
their fixed-step RK4 at ``h, h/2, h/4, h/8`` (``h`` = the study's ``max_step_s``), against a tight
reference that locates every contact opening and closing as an event: scipy's DOP853 at ``rtol``
(``atol`` :data:`TIGHT_ATOL`), restarted at each root of ``delta_i(t) = z_wi - eta_i(t)`` (where the
Hertz force's second derivative is unbounded), at each wheel's entry into the irregularity and at
each sample. Errors are ``max_n ||q_n - q_n^tight|| / size``, ``size`` the norm of the per-coordinate
ranges of the tight reference's motion over the window (the engine Poincaré metric's scale,
:func:`comparison.study.metrics.motion_scale`).

What it found (``empty-wagon-large-irregularity``, quarter model, exact kinematics, 60 km/h,
100 + 30 periods): the two engines agree with each other to round-off (~1e-13 of the size) at every
step, both converge to the tight reference (the order drops below 4 with contact loss), and a
perturbation of the initial state by 1e-12 stays ~1e-12 (no transient sensitivity). The engine
Poincaré difference of 1.7e-4 came from neither: Exudyn's ``simulate`` stretched each chunk to end
on a dense sample off the step grid (``T/32`` is 202.5 steps at 60 km/h), so its steps in the
sampled window were not the reference's; with contact loss that step placement alone moved the
samples by 1.7e-4. Fixed in :meth:`mbs_models.exudyn.engine.ExudynModel.simulate` (partial step from the
last grid point, as the reference does): now 5e-13.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from comparison.dynamics.orbits import first_periodic_section
from comparison.dynamics.regimes import motion_size
from comparison.pipeline.registry import build_model, engine_spec
from comparison.study.config import REF_EXACT, Variant, study_solver, tested_variants
from wagon.model import Model, SolverSettings, kmh_to_m_s
from wagon.parameters import WagonParameters, load_preset
from wagon.track import irregularity, wheel_offsets_m

#: Tight reference tolerances: DOP853 (order 8) at rtol 1e-11 is ~5 decades below RK4's error at
#: 1e-4 s with contact loss (reference_ode.model's table) and above round-off of states ~1 m.
TIGHT_RTOL = 1.0e-11
TIGHT_ATOL = 1.0e-13

#: Step refinements of the study: h, h/2, h/4, h/8.
REFINEMENTS = (1, 2, 4, 8)


def tight_reference(model: Model, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                    rtol: float = TIGHT_RTOL) -> tuple[np.ndarray, int]:
    """States at ``t_eval`` by DOP853 restarted at every contact opening/closing (event) and wheel entry.

    Parameters
    ----------
    model : reference model (its ``rhs``), exact or paper kinematics
    y0 : ndarray, shape (2 n_dof,)
        State at ``t = 0``.
    t_eval : ndarray
        Sorted sample times > 0 [s].
    speed_m_s : float

    Returns
    -------
    states : ndarray, shape (len(t_eval), 2 n_dof)
    n_events : int
        Contact openings and closings located.
    """
    p = model.params
    offsets = wheel_offsets_m(p, model.model)
    wheel_dofs = model.topology.wheel_dofs
    depth, wavelength = p.track.irregularity_depth_m, p.track.irregularity_wavelength_m

    def compression(i: int):
        def event(t: float, y: np.ndarray) -> float:
            return float(y[wheel_dofs[i]] - irregularity(t, speed_m_s, offsets[i], depth, wavelength))
        event.terminal = True  # type: ignore[attr-defined]
        return event

    events = [compression(i) for i in range(len(offsets))]
    # each event is armed only for its next crossing, so a restart on its root does not find it again
    sign = [math.copysign(1.0, e(0.0, y0)) for e in events]
    stops = sorted({float(o) / speed_m_s for o in offsets if o > 0.0} | {float(t) for t in t_eval})
    samples = set(float(t) for t in t_eval)
    t, y, out, n_events = 0.0, np.asarray(y0, dtype=float).copy(), [], 0
    for stop in stops:
        while t < stop:
            for e, s in zip(events, sign, strict=True):
                e.direction = -s  # type: ignore[attr-defined]
            sol = solve_ivp(lambda tt, yy: model.rhs(tt, yy, speed_m_s), (t, stop), y, method="DOP853",
                            rtol=rtol, atol=TIGHT_ATOL, events=events)
            if sol.status < 0:
                raise RuntimeError(f"tight reference failed at t = {sol.t[-1]:.6g} s: {sol.message}")
            t, y = float(sol.t[-1]), sol.y[:, -1].copy()
            for i, te in enumerate(sol.t_events):
                if te.size:
                    sign[i], n_events = -sign[i], n_events + 1
        if stop in samples:
            out.append(y.copy())
    return np.array(out), n_events


@dataclass(frozen=True)
class ConvergenceRow:
    """Errors at one refinement ``h / k`` against the tight reference (all relative to the motion size)."""

    refinement: int
    step_s: float
    reference_error: float
    tested_error: float
    engine_difference: float


@dataclass(frozen=True)
class ConvergenceStudy:
    """The table of :func:`convergence_study` and the sensitivity check."""

    preset: str
    model: str
    engine: str
    speed_kmh: float
    size_m: float
    n_events: int
    rows: tuple[ConvergenceRow, ...]
    perturbed_difference: float  # reference at h from y0 (1 + 1e-12) against y0, relative to the size


def convergence_study(preset: str, speed_kmh: float, *, model: str = "quarter", transient_periods: int = 100,
                      n_samples: int = 30, max_step_s: float = 1.0e-4, params: WagonParameters | None = None,
                      refinements: tuple[int, ...] = REFINEMENTS, engine: str | None = None) -> ConvergenceStudy:
    """Both engines' Poincaré samples at ``h / k`` against :func:`tight_reference` (module docstring).

    ``engine`` is the engine under test (default: the first registered one, :func:`tested_variants`).
    """
    tested = tested_variants()[0] if engine is None else Variant(engine, "exact")
    params = params if params is not None else load_preset(preset)
    speed = kmh_to_m_s(speed_kmh)
    ref = build_model(REF_EXACT.engine, params, model, kinematics=REF_EXACT.kinematics,
                      solver=SolverSettings(max_step_s=max_step_s))
    T, n0 = first_periodic_section(ref, speed)
    k_first = max(n0, transient_periods)
    t_eval = T * np.arange(k_first, k_first + n_samples)
    y0 = ref.static_equilibrium().state()
    n = ref.n_dof
    tight, n_events = tight_reference(ref, y0, t_eval, speed)
    dense = ref.simulate(y0, np.linspace(t_eval[0], t_eval[-1], 32 * (n_samples - 1) + 1), speed).y[:, :n]
    size = motion_size(dense)

    def rel(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.max(np.linalg.norm(a[:, :n] - b[:, :n], axis=1)) / size)

    rows, at_h = [], None
    for k in refinements:
        h = max_step_s / k
        yr = build_model(REF_EXACT.engine, params, model, kinematics=REF_EXACT.kinematics,
                         solver=dataclasses.replace(study_solver(REF_EXACT.engine), max_step_s=h)
                         ).simulate(y0, t_eval, speed).y
        ye = build_model(tested.engine, params, model, kinematics=tested.kinematics,
                         solver=dataclasses.replace(study_solver(tested.engine), max_step_s=h)
                         ).simulate(y0, t_eval, speed).y
        at_h = yr if at_h is None else at_h
        rows.append(ConvergenceRow(k, h, rel(yr, tight), rel(ye, tight), rel(yr, ye)))
    perturbed = ref.simulate(y0 * (1.0 + 1.0e-12), t_eval, speed).y
    return ConvergenceStudy(preset, model, tested.engine, float(speed_kmh), size, n_events, tuple(rows),
                            rel(perturbed, at_h))


def format_table(study: ConvergenceStudy) -> str:
    """The study as a plain-text table (errors relative to the motion size)."""
    name = engine_spec(study.engine).label
    lines = [f"{study.preset}, {study.model}, {study.speed_kmh:g} km/h: motion size {study.size_m:.4g} m, "
             f"{study.n_events} contact openings/closings located",
             f"{'step [s]':>10} {'ref err':>10} {'order':>6} {name[:7] + ' err':>11} {'order':>6} "
             f"{name[:3] + ' - ref':>10}"]
    prev = None
    for r in study.rows:
        o_r = o_e = ""
        if prev is not None:
            o_r = f"{math.log2(prev.reference_error / r.reference_error):6.2f}"
            o_e = f"{math.log2(prev.tested_error / r.tested_error):6.2f}"
        lines.append(f"{r.step_s:10.3g} {r.reference_error:10.3e} {o_r:>6} {r.tested_error:11.3e} {o_e:>6} "
                     f"{r.engine_difference:10.3e}")
        prev = r
    lines.append(f"reference at h from y0 (1 + 1e-12): {study.perturbed_difference:.3e} of the size")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m comparison.study.contact_convergence",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="empty-wagon-large-irregularity")
    ap.add_argument("--speeds", default="60", help="comma-separated km/h")
    ap.add_argument("--model", default="quarter", choices=("quarter", "half"))
    ap.add_argument("--transient-periods", type=int, default=100)
    ap.add_argument("--samples", type=int, default=30)
    a = ap.parse_args(argv)
    for v in (float(x) for x in a.speeds.split(",")):
        print(format_table(convergence_study(a.preset, v, model=a.model, transient_periods=a.transient_periods,
                                             n_samples=a.samples)), flush=True)


if __name__ == "__main__":
    main()
