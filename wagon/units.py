"""Unit conversions at the edges: the one place for km/h, mm and mrad (docs/architecture.md §7).

Everything inside the code is SI (m, rad, m/s, N); the command line takes speeds in km/h, and the
report and the CLI's JSON show displacements in mm and angles in mrad. Those edges import the
factors and functions here, so each conversion is written once.
"""

from __future__ import annotations

#: km/h per m/s (exact: 3600 s / 1000 m).
KMH_PER_M_S = 3.6

#: mm per m, and mrad per rad: the report's and the CLI's display units of displacements and angles.
MM_PER_M = 1.0e3
MRAD_PER_RAD = 1.0e3


def kmh_to_m_s(speed_kmh: float) -> float:
    """A speed in km/h as m/s."""
    return float(speed_kmh) / KMH_PER_M_S


def m_s_to_kmh(speed_m_s: float) -> float:
    """A speed in m/s as km/h."""
    return float(speed_m_s) * KMH_PER_M_S


def display_scale(state_name: str) -> tuple[float, str]:
    """Factor and unit that show a state coordinate at the edges: mrad for angles (and their rates),
    mm for displacements (and theirs).

    The state names are those of docs/model.md §1.3, ``<body>_<coordinate>`` (and ``..._dot``); the coordinate
    says whether it is an angle (:func:`wagon.layout.is_rotation`).
    """
    # local: wagon.layout imports the parameters, which import this module
    from wagon.layout import coordinate_of, is_rotation

    if is_rotation(coordinate_of(state_name)):
        return MRAD_PER_RAD, "mrad"
    return MM_PER_M, "mm"
