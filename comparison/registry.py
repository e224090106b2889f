"""The registry of Model factories: the only way ``comparison`` and the CLI reach an engine.

Engines are named here as ``module:function`` strings and imported on first
use, so importing ``comparison`` never imports Exudyn, and a new engine (a 3D
wagon, say) is one line.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from wagon.model import Model, SolverSettings
from wagon.parameters import WagonParameters

#: engine name -> "module:factory". Each factory has the signature
#: ``factory(params, model="quarter", *, kinematics=None, solver=None, **options) -> Model``
#: where ``None`` means the engine's default.
ENGINES: dict[str, str] = {
    "reference": "reference_ode:build_model",
    "exudyn": "mbs_models:build_model",
}

#: Kinematics each engine supports; the first is its default.
ENGINE_KINEMATICS: dict[str, tuple[str, ...]] = {
    "reference": ("paper", "exact"),
    "exudyn": ("exact",),
}


def engine_names() -> tuple[str, ...]:
    return tuple(ENGINES)


def _factory(engine: str) -> Callable[..., Model]:
    if engine not in ENGINES:
        raise ValueError(f"engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
    module_name, func_name = ENGINES[engine].split(":")
    return getattr(importlib.import_module(module_name), func_name)


def check_engine_options(engine: str, model: str, kinematics: str | None) -> str:
    """Validate engine/model/kinematics before anything is built; return the kinematics to use."""
    if engine not in ENGINES:
        raise ValueError(f"engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
    if model not in ("quarter", "half"):
        raise ValueError(f"model: expected quarter or half, got {model!r}")
    allowed = ENGINE_KINEMATICS[engine]
    if kinematics is None:
        return allowed[0]
    if kinematics not in allowed:
        raise ValueError(f"kinematics: engine {engine!r} supports {' or '.join(allowed)}, got {kinematics!r}")
    return kinematics


def build_model(
    engine: str,
    params: WagonParameters,
    model: str = "quarter",
    *,
    kinematics: str | None = None,
    solver: SolverSettings | None = None,
    **options: Any,
) -> Model:
    """Build ``model`` ("quarter" or "half") on ``engine`` ("reference" or "exudyn")."""
    kin = check_engine_options(engine, model, kinematics)
    return _factory(engine)(params, model, kinematics=kin, solver=solver, **options)
