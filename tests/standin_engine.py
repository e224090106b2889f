"""A stand-in second engine under test: the reference's equations integrated by scipy's ``solve_ivp``.

A genuinely independent integrator (adaptive DOP853 with its own error control, restarted at each wheel's
entry into the irregularity) on the same right-hand side, so its engine error against reference/exact (the
compiled fixed-step RK4) is the two integrators' difference. It offers no exact tangent: its Floquet
multipliers come from central differences through the adaptive steps, which differ from copy to copy, so
they are only as good as ``rtol`` over the FD step allows (reference_ode.model says so of every adaptive
method). Registered by :data:`SPEC` in the tests that need a second engine (tests/test_second_engine.py):
its one registry entry is all the study and the report need.
"""

from __future__ import annotations

from typing import Any

import reference_ode
from comparison.pipeline.registry import EngineSpec
from wagon.model import SolverSettings
from wagon.parameters import WagonParameters

#: The stand-in's name on the command line, in task keys and in comparison names.
NAME = "scipy"


def build_model(params: WagonParameters, model: str, *, kinematics: str, solver: SolverSettings | None,
                **options: Any) -> reference_ode.ReferenceModel:
    """The reference model of ``params`` under the name :data:`NAME`, integrated by scipy's DOP853."""
    if options:
        raise TypeError(f"{NAME}: unexpected options {sorted(options)}")
    settings = solver if solver is not None else SolverSettings(method="dop853")
    return reference_ode.ReferenceModel(params=params, model=model, kinematics=kinematics, solver=settings,
                                        engine=NAME)


SPEC = EngineSpec(
    name=NAME, label="scipy DOP853 (stand-in)", factory="tests.standin_engine:build_model", source_package="tests",
    models=("quarter", "half", "full"), kinematics=("exact",), methods=("dop853",),
    # a Python-driven adaptive integrator: measured about 100x the compiled RK4 per unit of simulated time
    relative_cost=100.0, distributions=("scipy",),
)
