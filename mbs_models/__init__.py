"""The multibody engines, one subpackage each (docs/architecture.md §1).

- :mod:`mbs_models.exudyn`: the wagon in Exudyn.
- :mod:`mbs_models.mujoco`: the wagon in MuJoCo.

Each subpackage is the only code that imports its engine library, and none imports another engine's
subpackage or ``reference_ode``. Each is registered on its own (``comparison.pipeline.registry``, factory
``mbs_models.<engine>:build_model``), and its code version hashes only its own subpackage. So this file holds
no code: it is not under any engine's source package, and importing one engine must not import another.
"""
