"""The paper's equations implemented directly: matrices, right-hand sides, statics, modes, RK4.

Public API
----------
build_model(params, model="quarter", *, kinematics="paper", solver=None) -> ReferenceModel
assemble(params, model) -> Matrices            (M, C, K, H, Fg of the paper's Eq. (1))
topology(params, model) -> Topology            (bodies and spring-dampers, docs/model.md §2)
newton(residual, jacobian, x0, ...) -> NewtonResult
"""

from __future__ import annotations

from reference_ode.lateral import LateralReferenceModel
from reference_ode.matrices import Matrices, Topology, assemble, topology
from reference_ode.model import ReferenceModel
from reference_ode.newton import NewtonResult, newton
from wagon.layout import LATERAL_KINDS
from wagon.model import SolverSettings
from wagon.parameters import WagonParameters


def build_model(
    params: WagonParameters,
    model: str = "quarter",
    *,
    kinematics: str | None = "paper",
    solver: SolverSettings | None = None,
    **options: object,
) -> ReferenceModel | LateralReferenceModel:
    """The reference model of ``params``: a vertical kind ("quarter", "half", "full") on its cosine or random
    track, or a lateral one ("wheelset", "bogie", docs/model.md §7) on straight, perfect track.

    Parameters
    ----------
    params : WagonParameters
    model : {"quarter", "half", "full", "wheelset", "bogie"}
    kinematics : {"paper", "exact"} or None
        ``None`` means the default, ``"paper"`` (the paper's small-angle matrices).
    solver : SolverSettings or None
        ``None`` means ``SolverSettings()``: compiled RK4 with ``max_step_s = 1e-4`` s
        (accuracy: ``reference_ode.model`` module docstring).
    """
    if options:
        # the registry's factory signature takes engine options; the reference has none, and one it ignored would
        # be a setting that silently did nothing
        raise ValueError(f"options: the reference engine takes no options, got {', '.join(sorted(options))}")
    if model in LATERAL_KINDS:
        return LateralReferenceModel(params=params, model=model, kinematics=kinematics or "paper",
                                     solver=solver if solver is not None else SolverSettings())
    return ReferenceModel(
        params=params,
        model=model,
        kinematics=kinematics or "paper",
        solver=solver if solver is not None else SolverSettings(),
    )


__all__ = ["LateralReferenceModel", "Matrices", "NewtonResult", "ReferenceModel", "Topology", "assemble", "build_model",
           "newton", "topology"]
