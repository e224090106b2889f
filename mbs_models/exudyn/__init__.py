"""The wagon as a real multibody model in Exudyn (docs/architecture.md §1).

The only package that imports Exudyn. Its public face is :func:`build_model`,
returning an :class:`ExudynModel` that implements :class:`wagon.model.Model`;
Exudyn's systems, item indices and settings objects stay inside.
"""

from mbs_models.exudyn.engine import ExudynModel, build_model

__all__ = ["ExudynModel", "build_model"]
