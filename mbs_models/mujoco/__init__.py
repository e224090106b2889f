"""The wagon on MuJoCo: the registry's ``mujoco`` engine (:func:`build_model`).

The only code of the project that imports ``mujoco`` (tests/test_architecture.py). Its force laws are written
here from docs/model.md, not imported from the other engines, so that a disagreement between engines is a vote
between independent implementations. The vertical kinds are :class:`MujocoModel`, the lateral ones (docs/model.md
§7) :class:`MujocoLateralModel`.
"""

from mbs_models.mujoco.engine import MujocoModel, build_model
from mbs_models.mujoco.lateral import MujocoLateralModel

__all__ = ["MujocoLateralModel", "MujocoModel", "build_model"]
