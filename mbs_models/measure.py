"""Per-step cost of the three contact functions: ``python -m mbs_models.measure``.

Runs each model with ``contact_function`` = symbolic, python and linear (the
built-in linear spring, no user function) over a fixed number of RK44 steps
in one Exudyn solve and prints microseconds per step (best of ``repeats``).
Output is plain text for the report; nothing is written to disk.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mbs_models.engine import build_model
from wagon.model import SolverSettings
from wagon.parameters import load_preset

SPEED_M_S = 100 / 3.6


def step_cost_us(model: str, contact_function: str, steps: int, repeats: int) -> float:
    """Best wall time per RK44 step [us] of one flow of ``steps`` steps of 1e-4 s."""
    m = build_model(
        load_preset("paper"),
        model,
        contact_function=contact_function,
        solver=SolverSettings(method="rk44", max_step_s=1e-4),
    )
    y0 = m.static_equilibrium().state()[None, :]
    period = load_preset("paper").track.irregularity_wavelength_m / SPEED_M_S
    h = period / np.ceil(period / 1e-4)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = m.flow(y0, 0.0, steps * h, SPEED_M_S)
        best = min(best, time.perf_counter() - t0)
        assert res.status.ok, res.message
    return best / steps * 1e6


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    for model in ("quarter", "half"):
        for contact in ("symbolic", "python", "linear"):
            steps = args.steps if contact != "python" else args.steps // 10
            print(f"{model:8s} {contact:9s} {step_cost_us(model, contact, steps, args.repeats):8.2f} us/step")


if __name__ == "__main__":
    main()
