"""Shared vocabulary of wagon-study: parameters, track, contact law, the Model protocol.

Imports nothing else of the project; every other package imports it.
"""

from wagon.parameters import ParameterError, WagonParameters, load_preset, preset_names, resolve_parameters

__all__ = ["ParameterError", "WagonParameters", "load_preset", "preset_names", "resolve_parameters"]
