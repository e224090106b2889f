"""Convergence study of the compiled RK4 against tight DOP853: ``python -m benchmarks.reference_convergence``.

For each case (preset, speed) it integrates from static equilibrium over a
fixed horizon with RK4 at several ``max_step_s`` and with DOP853 at
``rtol = 1e-12`` (``atol = 1e-14``), and prints the max-norm error of the
displacements over the samples, relative to the reference's displacement
range, and the wheel-rail force error relative to the static wheel load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wagon.model import SolverSettings, kmh_to_m_s
from wagon.parameters import load_preset
from wagon.track import forcing_period_s

#: Cases the default step was chosen on: (preset, speed [km/h], overrides).
#: The paper at 100 km/h (contact closed); the empty wagon at 250 km/h, which
#: with the printed 11.2 mm irregularity keeps contact (min wheel force about
#: 18-26 kN over 200 periods at 150-300 km/h, measured), so also with a 50 mm
#: irregularity, where the wheels leave the rail (about 8 % of the time).
CASES: tuple[tuple[str, float, tuple[tuple[str, float], ...]], ...] = (
    ("paper", 100.0, ()),
    ("empty-wagon", 250.0, ()),
    ("empty-wagon", 250.0, (("track.irregularity_depth_m", 0.05),)),
)
STEPS_S: tuple[float, ...] = (4e-4, 2e-4, 1e-4, 5e-5)
#: Horizon in forcing periods (long enough to include the entry transient of every wheel).
N_PERIODS = 20


@dataclass(frozen=True)
class ConvergenceRow:
    """Errors of RK4 at one step against DOP853 (all dimensionless)."""

    preset: str
    overrides: str
    speed_kmh: float
    max_step_s: float
    displacement_error: float
    force_error: float
    min_contact_force_n: float


def study(
    cases: tuple[tuple[str, float, tuple[tuple[str, float], ...]], ...] = CASES,
    steps: tuple[float, ...] = STEPS_S,
    n_periods: int = N_PERIODS,
    model: str = "quarter",
) -> list[ConvergenceRow]:
    """RK4 error at each step for each case (see the module docstring)."""
    from reference_ode import build_model

    rows = []
    for preset, speed_kmh, overrides in cases:
        params = load_preset(preset).replace(dict(overrides)) if overrides else load_preset(preset)
        speed = kmh_to_m_s(speed_kmh)
        period = forcing_period_s(params, speed)
        t_eval = np.linspace(0.0, n_periods * period, 20 * n_periods + 1)
        ref_model = build_model(params, model, solver=SolverSettings(method="dop853", rtol=1e-12, atol=1e-14))
        static = ref_model.static_equilibrium()
        y0 = static.state()
        ref = ref_model.simulate(y0, t_eval, speed)
        n = ref_model.n_dof
        q_ref = ref.y[:, :n]
        q_range = np.max(np.ptp(q_ref, axis=0))
        load = float(np.max(static.contact_forces))
        for h in steps:
            rk = build_model(params, model, solver=SolverSettings(max_step_s=h)).simulate(y0, t_eval, speed)
            rows.append(
                ConvergenceRow(
                    preset=preset,
                    overrides=",".join(f"{k}={v}" for k, v in overrides),
                    speed_kmh=speed_kmh,
                    max_step_s=h,
                    displacement_error=float(np.max(np.abs(rk.y[:, :n] - q_ref)) / q_range),
                    force_error=float(np.max(np.abs(rk.contact_forces - ref.contact_forces)) / load),
                    min_contact_force_n=float(np.min(ref.contact_forces)),
                )
            )
    return rows


def main() -> None:
    print(f"{'preset':>12} {'overrides':>31} {'km/h':>6} {'max_step':>9} "
          f"{'q err/range':>12} {'F err/load':>11} {'min F [N]':>10}")
    for r in study():
        print(
            f"{r.preset:>12} {r.overrides:>31} {r.speed_kmh:6.0f} {r.max_step_s:9.1e} {r.displacement_error:12.3e} "
            f"{r.force_error:11.3e} {r.min_contact_force_n:10.3g}"
        )


if __name__ == "__main__":
    main()
