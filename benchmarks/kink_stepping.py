"""What stepping across the flange's kinks costs a hunting cycle: ``python -m benchmarks.kink_stepping``.

The step-convergence study behind docs/analyses.md §11.4. On the ``cooperrider`` bogie's stable hunting cycle at
:data:`SPEED_KMH` (it strikes the flanges) it shoots, at each step of :data:`STEPS_S`:

* the reference locating the kinks (exact tangent): how far its multipliers move with the step;
* the reference stepping across them (``stepping_across_kinks``, central differences, the engines' integrator
  and method) against the located cycle at the same step: what an integrator without event location costs;
* every engine under test (central differences) against the stepped reference at the same step: its engine error.

Columns: the largest difference of the matched nontrivial multipliers and the relative difference of the periods.
It prints accuracies, not times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from comparison.dynamics.autonomous import CycleResult, shoot_cycle
from comparison.dynamics.orbits import match_multipliers
from comparison.pipeline.registry import BASELINE_ENGINE, build_model, engine_names, engine_spec
from wagon.model import SolverSettings, kmh_to_m_s
from wagon.parameters import load_preset

#: The default study's bogie check speed (comparison.study.config.BOGIE_CHECK_KMH).
SPEED_KMH = 170.0
#: The study's step and its halvings; the engines (central differences over 25 rows) down to a quarter of it.
STEPS_S = (1.0e-4, 5.0e-5, 2.5e-5, 1.25e-5, 6.25e-6)
ENGINE_MIN_STEP_S = 2.5e-5
#: The start: a hunting disturbance of the leading wheelset [m], run this long onto the cycle [s].
START_Y_M = 8.0e-3
TRANSIENT_S = 30.0


def _model(engine: str, h: float):
    return build_model(engine, load_preset("cooperrider"), "bogie", kinematics="exact",
                       solver=SolverSettings(method=engine_spec(engine).methods[0], max_step_s=h))


def _guess(speed: float) -> tuple[np.ndarray, float]:
    """A state on the cycle and its period, from a run of the located reference."""
    model = _model(BASELINE_ENGINE, STEPS_S[0])
    y0 = np.zeros(2 * model.n_dof)
    y0[0] = START_Y_M
    t = np.arange(0.0, TRANSIENT_S, 1.0e-3)
    run = model.simulate(y0, t, speed)
    x, tail = run.y[-8000:, 0], t[-8000:]
    ups = tail[np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))]
    return run.y[-1], float(np.mean(np.diff(ups)))


@dataclass(frozen=True)
class Apart:
    """How far two cycles are: the matched nontrivial multipliers' largest difference, the periods' relative one."""

    multipliers: float
    period_rel: float

    @classmethod
    def of(cls, a: CycleResult, b: CycleResult) -> Apart:
        return cls(match_multipliers(a.nontrivial_multipliers, b.nontrivial_multipliers),
                   abs(a.period_s - b.period_s) / b.period_s)

    def __str__(self) -> str:
        return f"{self.multipliers:9.2e} {self.period_rel:9.2e}"


@dataclass(frozen=True)
class KinkRow:
    """One step of the study (module docstring); ``engines``: engine name -> its cycle against the stepped one
    (none below :data:`ENGINE_MIN_STEP_S`)."""

    step_s: float
    located_vs_first: Apart
    stepped_vs_located: Apart
    stepped_trivial_error: float
    engines: dict[str, Apart]


def kink_rows(steps_s: tuple[float, ...] = STEPS_S) -> list[KinkRow]:
    """The study at each of ``steps_s`` [s], the first the located cycle's own step."""
    speed = kmh_to_m_s(SPEED_KMH)
    x, period = _guess(speed)
    first = shoot_cycle(_model(BASELINE_ENGINE, steps_s[0]), speed, x, period, monodromy="tangent")
    x, period = first.state, first.period_s
    rows = []
    for h in steps_s:
        located_model = _model(BASELINE_ENGINE, h)
        located = shoot_cycle(located_model, speed, x, period, monodromy="tangent")
        stepped = shoot_cycle(located_model.stepping_across_kinks(), speed, x, period, monodromy="fd-central")
        engines = {e: Apart.of(shoot_cycle(_model(e, h), speed, x, period, monodromy="fd-central"), stepped)
                   for e in engine_names() if e != BASELINE_ENGINE and h >= ENGINE_MIN_STEP_S}
        rows.append(KinkRow(h, Apart.of(located, first), Apart.of(stepped, located), stepped.trivial_error, engines))
    return rows


def main() -> None:
    engines = [e for e in engine_names() if e != BASELINE_ENGINE]
    print(f"cooperrider bogie, {SPEED_KMH:g} km/h: |d mu| (matched, nontrivial) and |dT|/T")
    print(f"{'h [s]':>9} | {'located vs h0':>19} | {'stepped vs located':>19} | "
          + " | ".join(f"{e + ' vs stepped':>19}" for e in engines) + " | stepped trivial |mu - 1|")
    for row in kink_rows():
        cells = [str(row.located_vs_first), str(row.stepped_vs_located),
                 *(str(row.engines[e]) if e in row.engines else f"{'-':>19}" for e in engines)]
        print(f"{row.step_s:9.3g} | " + " | ".join(cells) + f" | {row.stepped_trivial_error:.2e}")


if __name__ == "__main__":
    main()
