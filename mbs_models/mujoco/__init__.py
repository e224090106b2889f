"""The wagon on MuJoCo: the registry's ``mujoco`` engine (:func:`build_model`).

The only code of the project that imports ``mujoco`` (tests/test_architecture.py). Its force laws are written
here from docs/model.md, not imported from the other engines, so that a disagreement between engines is a vote
between independent implementations.
"""

from mbs_models.mujoco.engine import MujocoModel, build_model

__all__ = ["MujocoModel", "build_model"]
