"""An orbit's dense profile: one period of a converged periodic orbit sampled, its amplitudes, its wheel-rail
contact and the railway criteria of its harmonics (docs/analyses.md).

A free function over any :class:`wagon.model.Model`: the orbit runners and the settling and FD-step analyses
profile their orbits with it; a model that is not a wagon gets no criteria.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from comparison.dynamics.criteria import RideCriteria, orbit_criteria
from comparison.dynamics.regimes import peak_to_peak
from comparison.dynamics.results import AnalysisResult, OrbitResult
from wagon.model import Model, Status, WagonModel


@dataclass(frozen=True, eq=False)
class OrbitProfile(AnalysisResult):
    """One period of a converged orbit, densely sampled.

    Attributes
    ----------
    samples_per_period : int
        Samples per forcing period (the orbit's ``period_n`` periods are all sampled).
    q_static : ndarray, shape (n_dof,)
        Static equilibrium the relative fields refer to [m, rad].
    peak_to_peak : ndarray, shape (n_dof,)
        ``max q - min q`` over the orbit [m, rad].
    max_rel_static : ndarray, shape (n_dof,)
        ``max |q - q_static|`` over the orbit [m, rad].
    min_contact_force_n, max_contact_force_n : float
        Extremes of the wheel-rail forces over all wheels [N].
    contact_loss_fraction : ndarray, shape (n_wheels,)
        Fraction of the orbit's samples with zero wheel-rail force, per wheel.
    status : Status
    message : str
    criteria : RideCriteria or None
        Ride comfort and running safety from the orbit's own harmonics and force samples
        (:func:`comparison.dynamics.criteria.orbit_criteria`); ``None`` for a model that is not a wagon.
    extreme_q : ndarray, shape (n_dof,), or None
        The displacements at the orbit's extreme: the sample farthest from static equilibrium, each coordinate
        scaled by its peak-to-peak (the deflected shape a report draws) [m, rad].
    """

    result_type: ClassVar[str] = "orbit_profile"

    samples_per_period: int
    q_static: np.ndarray
    peak_to_peak: np.ndarray
    max_rel_static: np.ndarray
    min_contact_force_n: float
    max_contact_force_n: float
    contact_loss_fraction: np.ndarray
    status: Status
    message: str = ""
    criteria: RideCriteria | None = None
    extreme_q: np.ndarray | None = None



def orbit_profile(model: Model, orbit: OrbitResult, samples_per_period: int) -> OrbitProfile:
    """Simulate one period of ``orbit`` from its Poincare state and measure amplitudes and contact."""
    n_samples = int(samples_per_period) * orbit.period_n
    duration = orbit.period_n * orbit.period_s
    # the end point n T is the start point again: sample [t0, t0 + nT) once each
    t_eval = orbit.t0_s + duration * np.arange(n_samples) / n_samples
    eq = model.static_equilibrium()
    traj = model.simulate(orbit.poincare_state, t_eval, orbit.speed, t0=orbit.t0_s)
    n_dof, n_wheels = model.n_dof, model.n_wheels
    if not traj.status.ok or traj.t.size != n_samples:
        nan = np.full(n_dof, np.nan)
        return OrbitProfile(
            samples_per_period=int(samples_per_period),
            q_static=eq.q,
            peak_to_peak=nan,
            max_rel_static=nan,
            min_contact_force_n=math.nan,
            max_contact_force_n=math.nan,
            contact_loss_fraction=np.full(n_wheels, np.nan),
            status=traj.status if not traj.status.ok else Status.SOLVER_FAILURE,
            message=traj.message or "orbit profile: fewer samples than requested",
        )
    q = traj.q
    forces = traj.contact_forces
    criteria = None
    if isinstance(model, WagonModel):
        criteria = orbit_criteria(model.params, model.kinematics, model.state_names[:n_dof], q, forces,
                                  eq.contact_forces, duration, readings=model.layout.observables)
    ptp = peak_to_peak(q)
    scaled = (q - eq.q) / np.where(ptp > 0.0, ptp, 1.0)
    extreme_q = q[int(np.argmax(np.linalg.norm(scaled, axis=1)))]
    return OrbitProfile(
        samples_per_period=int(samples_per_period),
        q_static=eq.q,
        peak_to_peak=ptp,
        max_rel_static=np.max(np.abs(q - eq.q), axis=0),
        # a model without wheels (a toy period map) has no contact forces to take extremes of
        min_contact_force_n=float(forces.min()) if forces.size else math.nan,
        max_contact_force_n=float(forces.max()) if forces.size else math.nan,
        contact_loss_fraction=np.mean(forces <= 0.0, axis=0),
        status=Status.SUCCESS,
        criteria=criteria,
        extreme_q=extreme_q,
    )
