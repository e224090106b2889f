"""Finding: with a fixed-step Exudyn solver, sampling at times off the step grid moves every later step.

Exudyn's fixed step is ``h = (endTime - startTime) / numberOfSteps``, and ``numberOfSteps`` must be an integer
(Exudyn's documentation, ``timeIntegration.numberOfSteps`` in ``docs/RST/structures/SimulationSettings.rst``;
``CSolverBase::InitializeSolverInitialConditions``), with the step times ``startTime + i h``
(``CSolverExplicitTimeInt::UpdateCurrentTime``). So a solve cannot end between grid points with steps ``h``: a
solve of length ``T`` that is not a whole number of steps takes ``N`` equal steps of ``T / N``, ``N = ceil(T/h)``
for steps no longer than ``h``. Sampling a trajectory at such times by consecutive solves, one ending at each
sample, therefore integrates it on another grid. Both are measured here: the refusal of a fractional
``numberOfSteps``, and the step times (a pre-step user function records them) against the grid ``k h``.

The model: one body on a contact spring to a base moving harmonically, under gravity, with a light damper to
ground. The one-sided spring (no pull: the contact opens) has a kink where the contact opens and closes; the
two-sided spring is smooth. Each is integrated over the same interval (a) in one solve on the grid and (b) in
consecutive solves ending at ``SAMPLES_PER_PERIOD`` samples per forcing period, off the grid. The difference of
their end states (a sample on the grid) relative to the motion's range is the finding: with the contact opening
it is far larger than for the smooth spring, where the two RK4 solutions differ by ``O(h^4)`` only. A
perturbation of the start by 1e-12 of the range grows by a factor ``perturbation_growth`` only, so the difference
is the steps' placement, not a sensitive motion amplifying round-off. ``--partial-steps`` samples as the study
does (``mbs_models/exudyn/engine.py``, ``ExudynModel.simulate``): solves on the grid to the last grid point
before each sample, and one partial step from there to the sample, the trajectory going on from the grid point.
The end states then agree to round-off.

In the study, on the empty wagon's quarter model with contact loss, this step placement alone moved the engine's
Poincaré samples by 1.7e-4 of the motion (``comparison/study/contact_convergence.py``). Here (Exudyn 1.13.6, the
contact open in 56 % of the force evaluations): the one-sided spring's end states differ by 1.8e-4 of the range,
the two-sided spring's by 8.7e-10, and with ``--partial-steps`` by 7e-15 and 7e-16; the perturbation grows by 3.2.
The finding ``reproduces`` when the sampled solves' steps lie off the grid (by more than 1 % of a step) and the
one-sided spring's difference exceeds 1e-6: 180 times below the measured one, so that no change of machine or
round-off flips it, and 1000 times above the smooth spring's, which a mere change of step (``O(h^4)``) gives.

Run: ``python findings/exudyn_offgrid_sampling.py [--partial-steps]``; prints one JSON line: ``engine``,
``exudyn_version``, ``sampling`` (``"stretched"`` or ``"partial-steps"``), ``step_s``, ``samples``,
``sample_spacing_steps`` (the spacing over ``h``), ``fractional_steps_refused`` (Exudyn refused a
``numberOfSteps`` of that spacing), ``sampled_step_s`` (the longest step the trajectory took), ``grid_offset``
(the largest distance of its step times from the grid, over ``h``), ``contact_open_fraction`` (of the one-sided
spring's force evaluations), ``difference_one_sided`` and ``difference_two_sided`` (end states, (b) against (a),
the largest over position and velocity of the difference over that coordinate's range in (a)),
``perturbation_growth``, ``finding``, ``study_action`` and ``reproduces``. Only Exudyn and numpy are used.
"""

from __future__ import annotations

import argparse
import json
import math

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

#: The body and its contact (SI): 1 kg on a 5 Hz spring, 5 % damping to ground, under gravity.
MASS_KG = 1.0
STIFFNESS_N_PER_M = MASS_KG * (2.0 * math.pi * 5.0) ** 2
DAMPING_N_S_PER_M = 2.0 * 0.05 * math.sqrt(STIFFNESS_N_PER_M * MASS_KG)
GRAVITY_M_S2 = 9.81
#: The base's motion: 20 mm at 4 Hz, a peak acceleration of 1.3 g, so the one-sided contact opens every period.
BASE_AMPLITUDE_M = 0.02
FORCING_HZ = 4.0
#: The step grid and the samples: 32 per forcing period (7.8125 steps apart), over 8 periods (2 s, 2000 steps).
STEP_S = 1.0e-3
SAMPLES_PER_PERIOD = 32
PERIODS = 8
#: Relative round-off allowed when a time is taken to lie on the grid.
GRID_TOLERANCE = 1.0e-9
#: The finding's thresholds (module docstring): steps off the grid by more than this share of a step, and the
#: one-sided spring's end state moved by more than this share of the motion's range.
OFF_GRID = 0.01
THRESHOLD = 1.0e-6
PERTURBATION = 1.0e-12


class Body:
    """The body on its spring as an Exudyn system; records its step times and contact states while it runs."""

    def __init__(self, one_sided: bool) -> None:
        self.sc = exu.SystemContainer()
        self.mbs = mbs = self.sc.AddSystem()
        fixed = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=mbs.AddNode(eii.NodePointGround()), coordinate=0))
        node = mbs.AddNode(eii.Node1D(referenceCoordinates=[0.0]))
        mbs.AddObject(eii.ObjectMass1D(nodeNumber=node, mass=MASS_KG))
        own = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
        self.one_sided = one_sided
        self.recording = True
        self.step_times: list[float] = []
        self.states: list[tuple[float, float]] = []
        self.open_evaluations = 0
        self.evaluations = 0
        mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(markerNumbers=[fixed, own],
                                                                 springForceUserFunction=self.spring))
        mbs.AddLoad(eii.LoadCoordinate(markerNumber=own, load=-MASS_KG * GRAVITY_M_S2))
        mbs.SetPreStepUserFunction(self.pre_step)
        mbs.Assemble()
        self.solver = exu.MainSolverExplicit()
        self.settings = ss = exu.SimulationSettings()
        ss.solution.file.write = False
        ss.solution.sensors.active = False
        ti = ss.timeIntegration
        ti.verboseMode = 0
        ti.solverType = exu.DynamicSolverType.RK44
        ti.automaticStepSize = False
        ti.adaptiveStep = False
        ti.explicit.computeEndOfStepAccelerations = False

    def spring(self, mbs, t, item, u, u_t, stiffness, damping, offset) -> float:
        """Exudyn applies minus the returned force to ``u`` (up positive): the contact's push up, less the damper."""
        compression = BASE_AMPLITUDE_M * math.sin(2.0 * math.pi * FORCING_HZ * t) - u
        if self.one_sided:
            self.evaluations += 1
            self.open_evaluations += compression < 0.0
            compression = max(compression, 0.0)
        return -(STIFFNESS_N_PER_M * compression - DAMPING_N_S_PER_M * u_t)

    def pre_step(self, mbs, t) -> bool:
        if self.recording:  # RK44 passes the time where the step ends; the state is where it starts
            self.step_times.append(float(t))
            self.states.append((mbs.systemData.GetODE2Coordinates()[0], mbs.systemData.GetODE2Coordinates_t()[0]))
        return True

    def solve(self, y: np.ndarray, t_a: float, t_b: float, steps: float) -> np.ndarray:
        """The state at ``t_b`` from ``y`` at ``t_a`` in ``steps`` equal steps (Exudyn's fixed-step solve)."""
        self.mbs.systemData.SetODE2Coordinates([float(y[0])], exu.ConfigurationType.Initial)
        self.mbs.systemData.SetODE2Coordinates_t([float(y[1])], exu.ConfigurationType.Initial)
        ti = self.settings.timeIntegration
        ti.startTime, ti.endTime, ti.numberOfSteps = t_a, t_b, steps
        if not self.solver.SolveSystem(self.mbs, self.settings):
            raise RuntimeError(f"Exudyn's solve from {t_a} s to {t_b} s failed")
        return np.array([self.mbs.systemData.GetODE2Coordinates()[0], self.mbs.systemData.GetODE2Coordinates_t()[0]])


def start() -> np.ndarray:
    """At rest where gravity compresses the spring, the base at its mean position."""
    return np.array([-MASS_KG * GRAVITY_M_S2 / STIFFNESS_N_PER_M, 0.0])


def end_s() -> float:
    return PERIODS / FORCING_HZ


def on_grid(body: Body, y0: np.ndarray) -> np.ndarray:
    """(a): one solve over the whole interval, a whole number of steps."""
    return body.solve(y0, 0.0, end_s(), round(end_s() / STEP_S))


def sampled(body: Body, y0: np.ndarray, partial_steps: bool) -> np.ndarray:
    """(b): consecutive solves, one ending at each sample; the state at the last sample (the interval's end)."""
    y, t_prev = y0, 0.0
    for k in range(1, PERIODS * SAMPLES_PER_PERIOD + 1):
        t = k / (FORCING_HZ * SAMPLES_PER_PERIOD)
        if not partial_steps:
            m = (t - t_prev) / STEP_S  # whole steps when the spacing is a whole number of them, else ceil(m)
            y, t_prev = body.solve(y, t_prev, t, round(m) if abs(m - round(m)) <= GRID_TOLERANCE * m
                                   else math.ceil(m)), t
            continue
        t_grid = max(math.floor(t / STEP_S + GRID_TOLERANCE) * STEP_S, t_prev)
        if t_grid > t_prev:
            y, t_prev = body.solve(y, t_prev, t_grid, round((t_grid - t_prev) / STEP_S)), t_grid
        if t - t_prev > GRID_TOLERANCE * STEP_S:  # the sample: one partial step, which the trajectory leaves
            body.recording = False
            body.solve(y, t_prev, t, 1)
            body.recording = True
    return y


def fractional_steps_refused(spacing_steps: float) -> bool:
    """Whether Exudyn refuses a solve of one sample spacing in ``spacing_steps`` (not an integer) steps."""
    body = Body(one_sided=True)
    try:
        body.solve(start(), 0.0, spacing_steps * STEP_S, spacing_steps)
    except (exu.ExudynError, ValueError, RuntimeError):
        return True
    return False


def relative(a: np.ndarray, b: np.ndarray, ranges: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / ranges))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--partial-steps", action="store_true",
                        help="stay on the grid and take one partial step to each sample (the study's sampling)")
    args = parser.parse_args()
    y0 = start()
    differences, growth = {}, 0.0
    for one_sided in (True, False):
        grid_body = Body(one_sided)
        grid_end = on_grid(grid_body, y0)
        ranges = np.ptp(np.array(grid_body.states), axis=0)
        body = Body(one_sided)
        differences[one_sided] = relative(sampled(body, y0, args.partial_steps), grid_end, ranges)
        if one_sided:
            contact_open = grid_body.open_evaluations / grid_body.evaluations
            times = np.array(body.step_times)
            steps = np.diff(np.concatenate([[0.0], times]))  # the first recorded time ends the first step
            grid_offset = float(np.max(np.abs(times / STEP_S - np.round(times / STEP_S))))
            nudged = y0 + np.array([PERTURBATION * ranges[0], 0.0])
            growth = relative(on_grid(Body(one_sided), nudged), grid_end, ranges) / PERTURBATION
    spacing = 1.0 / (FORCING_HZ * SAMPLES_PER_PERIOD * STEP_S)
    print(json.dumps({
        "engine": "Exudyn", "exudyn_version": exu.__version__,
        "sampling": "partial-steps" if args.partial_steps else "stretched", "step_s": STEP_S,
        "samples": PERIODS * SAMPLES_PER_PERIOD, "sample_spacing_steps": spacing,
        "fractional_steps_refused": fractional_steps_refused(spacing), "sampled_step_s": float(np.max(steps)),
        "grid_offset": grid_offset, "contact_open_fraction": contact_open,
        "difference_one_sided": differences[True], "difference_two_sided": differences[False],
        "perturbation_growth": growth,
        "finding": "A fixed-step solve takes numberOfSteps equal steps, an integer, so consecutive solves that end "
                   "at samples off the step grid integrate on another grid (every later step moves). Where a "
                   "contact opens, one solve on the grid and sampled solves over the same interval end far "
                   "apart; with a smooth spring, by O(h^4) only.",
        "study_action": "The Exudyn engine's simulate stays on the grid t0 + k h and takes one partial step to each "
                        "off-grid sample (mbs_models/exudyn/engine.py; the --partial-steps run of this script), "
                        "as the reference's RK4 does (comparison/study/contact_convergence.py).",
        "reproduces": bool(grid_offset > OFF_GRID and differences[True] > THRESHOLD),
    }))


if __name__ == "__main__":
    main()
