"""Frozen, validated wagon parameters and the TOML presets they come from.

A :class:`WagonParameters` mirrors the preset schema one-to-one: one frozen
section dataclass per TOML table, one field per key, SI units in every key
name. Everything is checked once, at construction; a value that passes is
never re-checked downstream.

Preset schema (``wagon/presets/*.toml``)::

    extends = "paper"            # optional: start from another preset
    description = "..."          # what the preset changes and why
    [carbody]     mass_kg, pitch_inertia_kg_m2, roll_inertia_kg_m2, yaw_inertia_kg_m2
    [bogie]       mass_kg, pitch_inertia_kg_m2, roll_inertia_kg_m2, yaw_inertia_kg_m2
    [wheelset]    mass_kg, rolling_radius_m, roll_inertia_kg_m2
    [primary]     stiffness_n_per_m, damping_n_s_per_m
    [secondary]   stiffness_n_per_m, damping_n_s_per_m
    [geometry]    bogie_centre_distance_m, axle_distance_m, lever_arms = "half" | "full",
                  contact_half_gauge_m, primary_lateral_semi_spacing_m, secondary_lateral_semi_spacing_m
    [track]       irregularity_depth_m, irregularity_wavelength_m, wheelset_delay = true | false,
                  right_rail_shift_m, right_rail_depth_m   (cosine track; default: the right rail = the left),
                  kind = "cosine" | "random", spectrum = "fra-1" ... "fra-6" | "german-low" | "german-high",
                  band_min_wavelength_m, band_max_wavelength_m, seed   (random track: wagon/random_track.py)
    [environment] gravity_m_per_s2
    [unused]      rail_mass_kg_per_m, sleeper_spacing_m, sleeper_width_m, half_sleeper_mass_kg
    [lateral]     (optional; required by model = "wheelset" | "bogie" and refused by the others, docs/model.md §7)
                  wheelset_mass_kg, wheelset_yaw_inertia_kg_m2, bogie_mass_kg, bogie_yaw_inertia_kg_m2,
                  rolling_radius_m, contact_half_gauge_m, conicity, semi_wheelbase_m, primary_semi_spacing_m,
                  primary_{lateral,longitudinal}_{stiffness_n_per_m,damping_n_s_per_m}, secondary_semi_spacing_m,
                  secondary_{lateral,longitudinal}_{stiffness_n_per_m,damping_n_s_per_m},
                  longitudinal_creep_coefficient_n, lateral_creep_coefficient_n, friction_coefficient,
                  wheel_load_n, flange_stiffness_n_per_m, flange_clearance_m

Symbols (Yang, Wang & Zhao 2022, Table 1 and Eqs. (1)-(9)): m1, J1 car body;
m2, J2 bogie frame; m3.. wheelsets; k2, c2 primary; k1, c1 secondary; l, L
lever arms; R rolling radius; a, d irregularity depth and wavelength.

The roll and yaw inertias, the lateral spacings ``b_0, b_p, b_s`` and the right rail are read only by
the full 3D wagon (``model = "full"``, docs/model.md §2.5); the planar models accept and ignore them. The
paper has no 3D data: the values in ``paper.toml`` are stated assumptions.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from wagon.random_track import DEFAULT_BAND_M, SPECTRUM_NAMES

LeverArms = Literal["half", "full"]
TrackKind = Literal["cosine", "random"]
TRACK_KINDS = ("cosine", "random")

#: ``[track] spectrum`` when a preset names none: FRA class 5, the random track that the report's ride section
#: (reports/html_ride.py) sets against the cosine dip.
DEFAULT_SPECTRUM = "fra-5"

#: Top-level keys that only name and describe a parameter set: labels, never physics (so never
#: part of what a result depends on, see :meth:`WagonParameters.physics_dict`).
LABEL_KEYS = ("name", "description")

#: Hertz coefficient G = HERTZ_G_FACTOR * R**HERTZ_G_EXPONENT  [m/N^(2/3)], R in m.
#: Source: the paper, Section 2.1 (G = 3.86 R^-0.115 x 10^-8).
HERTZ_G_FACTOR = 3.86e-8
HERTZ_G_EXPONENT = -0.115


class ParameterError(ValueError):
    """A parameter or preset is invalid; the message names the field and what was expected."""


def _finite(path: str, value: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{path}: expected a number ({unit}), got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{path}: expected a finite number ({unit}), got {value!r}")
    return value


#: Longest cosine irregularity [m]: EN 13848-1's longest band of track geometry, D3, ends at 200 m. A longer
#: one is a forcing period beyond any the analyses were sized for (T = d / V: 720 s at 1 km/h, against the
#: paper's 38.9 s there), and a run per period that never ends.
MAX_COSINE_WAVELENGTH_M = 200.0


def _positive(path: str, value: Any, unit: str) -> float:
    value = _finite(path, value, unit)
    if value <= 0.0:
        raise ParameterError(f"{path}: expected a positive number ({unit}), got {value!r}")
    return value


def _non_negative(path: str, value: Any, unit: str) -> float:
    value = _finite(path, value, unit)
    if value < 0.0:
        raise ParameterError(f"{path}: expected a number >= 0 ({unit}), got {value!r}")
    return value


@dataclass(frozen=True)
class Body:
    """A rigid body in bounce, pitch and (full model) roll: car body, bogie frame.

    The inertias are about the centre of mass in body axes (the tensor is diagonal there). Roll and yaw
    are read by the full model only; yaw is constrained, but with exact kinematics its inertia enters the
    roll-pitch coupling (docs/model.md §2.5).
    """

    mass_kg: float
    pitch_inertia_kg_m2: float
    roll_inertia_kg_m2: float
    yaw_inertia_kg_m2: float

    def _check(self, section: str) -> None:
        object.__setattr__(self, "mass_kg", _positive(f"{section}.mass_kg", self.mass_kg, "kg"))
        for key in ("pitch_inertia_kg_m2", "roll_inertia_kg_m2", "yaw_inertia_kg_m2"):
            object.__setattr__(self, key, _positive(f"{section}.{key}", getattr(self, key), "kg m^2"))


@dataclass(frozen=True)
class Wheelset:
    """A wheelset in bounce (and roll, full model), with the rolling radius that sets the Hertz coefficient."""

    mass_kg: float
    rolling_radius_m: float
    roll_inertia_kg_m2: float

    def _check(self, section: str) -> None:
        object.__setattr__(self, "mass_kg", _positive(f"{section}.mass_kg", self.mass_kg, "kg"))
        object.__setattr__(
            self, "rolling_radius_m", _positive(f"{section}.rolling_radius_m", self.rolling_radius_m, "m")
        )
        object.__setattr__(
            self, "roll_inertia_kg_m2", _positive(f"{section}.roll_inertia_kg_m2", self.roll_inertia_kg_m2, "kg m^2")
        )


@dataclass(frozen=True)
class Suspension:
    """A linear vertical spring-damper (one per suspension point)."""

    stiffness_n_per_m: float
    damping_n_s_per_m: float

    def _check(self, section: str) -> None:
        object.__setattr__(
            self, "stiffness_n_per_m", _positive(f"{section}.stiffness_n_per_m", self.stiffness_n_per_m, "N/m")
        )
        object.__setattr__(
            self,
            "damping_n_s_per_m",
            _non_negative(f"{section}.damping_n_s_per_m", self.damping_n_s_per_m, "N s/m"),
        )


@dataclass(frozen=True)
class Geometry:
    """Longitudinal geometry.

    ``lever_arms = "half"`` (default, docs/model.md §2.3) uses half the printed
    distances as lever arms from each body's centre; ``"full"`` uses the
    printed distances literally, as the paper's symbols read.

    Lateral geometry (full model only, docs/model.md §2.5): the wheel-rail contacts at ``y = +-b_0``
    (``contact_half_gauge_m``), the primary suspensions at ``+-b_p`` and the secondary ones at ``+-b_s``
    (the ``*_lateral_semi_spacing_m`` keys), ``y`` positive to the left.
    """

    bogie_centre_distance_m: float
    axle_distance_m: float
    contact_half_gauge_m: float
    primary_lateral_semi_spacing_m: float
    secondary_lateral_semi_spacing_m: float
    lever_arms: LeverArms = "half"

    def _check(self, section: str) -> None:
        for key in ("bogie_centre_distance_m", "axle_distance_m", "contact_half_gauge_m",
                    "primary_lateral_semi_spacing_m", "secondary_lateral_semi_spacing_m"):
            object.__setattr__(self, key, _positive(f"{section}.{key}", getattr(self, key), "m"))
        if self.lever_arms not in ("half", "full"):
            raise ParameterError(f'{section}.lever_arms: expected "half" or "full", got {self.lever_arms!r}')


@dataclass(frozen=True)
class Track:
    """The track: the cosine irregularity (depth ``a``, wavelength ``d``, wheels delayed or not) or a random profile.

    ``kind = "cosine"`` (the default, docs/model.md §3.3) uses the first three keys only. ``kind = "random"``
    (docs/model.md §3.3, :mod:`wagon.random_track`) samples ``spectrum`` over the wavelength band
    ``[band_min_wavelength_m, band_max_wavelength_m]`` with ``seed`` into one stored profile that every engine reads.

    The cosine track's right rail (docs/model.md §2.5) is the left one shifted along the track by
    ``right_rail_shift_m`` (>= 0: its dip starts that far behind the left rail's), with depth
    ``right_rail_depth_m``; ``None`` (the default, no key in TOML) means the left depth, so that changing
    ``irregularity_depth_m`` changes both rails of a track with identical rails. The planar models see the
    centre line and so need identical rails (:meth:`wagon.track.CosineTrack.centre_line`).
    """

    irregularity_depth_m: float
    irregularity_wavelength_m: float
    wheelset_delay: bool = True
    right_rail_shift_m: float = 0.0
    right_rail_depth_m: float | None = None
    kind: TrackKind = "cosine"
    spectrum: str = DEFAULT_SPECTRUM
    band_min_wavelength_m: float = DEFAULT_BAND_M[0]
    band_max_wavelength_m: float = DEFAULT_BAND_M[1]
    seed: int = 0

    def _check(self, section: str) -> None:
        object.__setattr__(
            self,
            "irregularity_depth_m",
            _non_negative(f"{section}.irregularity_depth_m", self.irregularity_depth_m, "m"),
        )
        wavelength = _positive(f"{section}.irregularity_wavelength_m", self.irregularity_wavelength_m, "m")
        if wavelength > MAX_COSINE_WAVELENGTH_M:
            raise ParameterError(
                f"{section}.irregularity_wavelength_m: expected at most {MAX_COSINE_WAVELENGTH_M:g} m (the longest "
                f"wavelengths of track geometry, EN 13848's band D3), got {self.irregularity_wavelength_m!r}"
            )
        object.__setattr__(self, "irregularity_wavelength_m", wavelength)
        if not isinstance(self.wheelset_delay, bool):
            raise ParameterError(f"{section}.wheelset_delay: expected true or false, got {self.wheelset_delay!r}")
        object.__setattr__(
            self, "right_rail_shift_m", _non_negative(f"{section}.right_rail_shift_m", self.right_rail_shift_m, "m")
        )
        if self.right_rail_depth_m is not None:
            object.__setattr__(
                self,
                "right_rail_depth_m",
                _non_negative(f"{section}.right_rail_depth_m", self.right_rail_depth_m, "m"),
            )
        if self.kind not in TRACK_KINDS:
            kinds = " or ".join(f'"{k}"' for k in TRACK_KINDS)
            raise ParameterError(f"{section}.kind: expected {kinds}, got {self.kind!r}")
        if not isinstance(self.spectrum, str) or self.spectrum not in SPECTRUM_NAMES:
            name = self.spectrum if isinstance(self.spectrum, str) else ""
            close = difflib.get_close_matches(name, SPECTRUM_NAMES, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(
                f"{section}.spectrum: expected one of {', '.join(SPECTRUM_NAMES)}, got {self.spectrum!r}{hint}"
            )
        low = _positive(f"{section}.band_min_wavelength_m", self.band_min_wavelength_m, "m")
        high = _positive(f"{section}.band_max_wavelength_m", self.band_max_wavelength_m, "m")
        if high <= low:
            raise ParameterError(
                f"{section}.band_max_wavelength_m: expected a wavelength above {section}.band_min_wavelength_m "
                f"({low:g} m), got {self.band_max_wavelength_m!r}"
            )
        object.__setattr__(self, "band_min_wavelength_m", low)
        object.__setattr__(self, "band_max_wavelength_m", high)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"{section}.seed: expected an integer >= 0, got {self.seed!r}")


@dataclass(frozen=True)
class Environment:
    gravity_m_per_s2: float

    def _check(self, section: str) -> None:
        # positive: without weight there is no static equilibrium on the rail (every wheel load is zero),
        # and every analysis starts from it
        object.__setattr__(
            self, "gravity_m_per_s2", _positive(f"{section}.gravity_m_per_s2", self.gravity_m_per_s2, "m/s^2")
        )


@dataclass(frozen=True)
class Unused:
    """Table 1 data the paper's equations do not use (kept for the record, never read by a model)."""

    rail_mass_kg_per_m: float
    sleeper_spacing_m: float
    sleeper_width_m: float
    half_sleeper_mass_kg: float

    def _check(self, section: str) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _non_negative(f"{section}.{f.name}", getattr(self, f.name), "SI"))


@dataclass(frozen=True)
class Lateral:
    """The lateral kinds' wheelsets, bogie frame, suspensions and wheel-rail contact (docs/model.md §7).

    Read by ``model = "wheelset" | "bogie"`` only, which require it; the vertical kinds refuse a parameter set that
    has it (:func:`wagon.layout.layout`). Symbols of docs/model.md §7: ``m_w, I_w`` a wheelset, ``m_b, I_b`` the
    bogie frame, ``r0`` the centred rolling radius, ``l`` the contact points' half gauge, ``lambda`` the conicity,
    ``a`` the semi-wheelbase; per wheelset the primary lateral ``k_py, c_py`` and per axlebox the longitudinal
    ``k_px, c_px`` at ``+-d_p``; the secondary lateral ``k_sy, c_sy`` (both sides together) and longitudinal ``k_sx,
    c_sx`` per side at ``+-d_s``; Kalker's coefficients ``f11, f22``, the friction coefficient ``mu`` and the wheel
    load ``N0``; the flange's stiffness ``k0`` and clearance ``delta``.
    """

    wheelset_mass_kg: float
    wheelset_yaw_inertia_kg_m2: float
    bogie_mass_kg: float
    bogie_yaw_inertia_kg_m2: float
    rolling_radius_m: float
    contact_half_gauge_m: float
    conicity: float
    semi_wheelbase_m: float
    primary_semi_spacing_m: float
    primary_lateral_stiffness_n_per_m: float
    primary_lateral_damping_n_s_per_m: float
    primary_longitudinal_stiffness_n_per_m: float
    primary_longitudinal_damping_n_s_per_m: float
    secondary_semi_spacing_m: float
    secondary_lateral_stiffness_n_per_m: float
    secondary_lateral_damping_n_s_per_m: float
    secondary_longitudinal_stiffness_n_per_m: float
    secondary_longitudinal_damping_n_s_per_m: float
    longitudinal_creep_coefficient_n: float
    lateral_creep_coefficient_n: float
    friction_coefficient: float
    wheel_load_n: float
    flange_stiffness_n_per_m: float
    flange_clearance_m: float

    def _check(self, section: str) -> None:
        for f in fields(self):
            key = f.name
            unit = _unit_of(key)
            # a suspension or flange may be absent (stiffness or damping 0); a mass, length, coefficient or
            # load of 0 is no wheelset (division by r0, by the creep force's saturation bound mu N0)
            check = _non_negative if ("stiffness" in key or "damping" in key) else _positive
            object.__setattr__(self, key, check(f"{section}.{key}", getattr(self, key), unit))


def _unit_of(key: str) -> str:
    """The unit a key's name ends in (docs/model.md §4.1: SI units in every key name)."""
    for suffix, unit in (("_n_s_per_m", "N s/m"), ("_n_per_m", "N/m"), ("_kg_m2", "kg m^2"), ("_kg", "kg"),
                         ("_m", "m"), ("_n", "N")):
        if key.endswith(suffix):
            return unit
    return "-"


#: Sections a parameter set may lack: absent, the field is ``None`` and the TOML has no table.
OPTIONAL_SECTIONS: dict[str, type] = {"lateral": Lateral}

_SECTIONS: dict[str, type] = {
    "carbody": Body,
    "bogie": Body,
    "wheelset": Wheelset,
    "primary": Suspension,
    "secondary": Suspension,
    "geometry": Geometry,
    "track": Track,
    "environment": Environment,
    "unused": Unused,
}


@dataclass(frozen=True)
class WagonParameters:
    """All physical parameters of the wagon, validated at construction.

    Sections and keys follow the preset schema (module docstring). Derived
    quantities used by the models are properties, so they cannot drift from
    the data they come from.
    """

    carbody: Body
    bogie: Body
    wheelset: Wheelset
    primary: Suspension
    secondary: Suspension
    geometry: Geometry
    track: Track
    environment: Environment
    unused: Unused
    name: str = "custom"
    description: str = ""
    lateral: Lateral | None = None

    def __post_init__(self) -> None:
        for key in LABEL_KEYS:
            value = getattr(self, key)
            if not isinstance(value, str):
                raise ParameterError(f"{key}: expected a string, got {type(value).__name__} {value!r}")
        for section, cls in _SECTIONS.items():
            value = getattr(self, section)
            if not isinstance(value, cls):
                raise ParameterError(f"{section}: expected a {cls.__name__} section, got {type(value).__name__}")
            value._check(section)
        for section, cls in OPTIONAL_SECTIONS.items():
            value = getattr(self, section)
            if value is not None:
                if not isinstance(value, cls):
                    raise ParameterError(f"{section}: expected a {cls.__name__} section or None, got "
                                         f"{type(value).__name__}")
                value._check(section)

    # -- derived quantities (SI) -------------------------------------------------
    @property
    def secondary_lever_arm_m(self) -> float:
        """``l``: lever arm of the secondary suspensions from the car body centre [m]."""
        d = self.geometry.bogie_centre_distance_m
        return 0.5 * d if self.geometry.lever_arms == "half" else d

    @property
    def primary_lever_arm_m(self) -> float:
        """``L``: lever arm of the primary suspensions from the bogie centre [m]."""
        d = self.geometry.axle_distance_m
        return 0.5 * d if self.geometry.lever_arms == "half" else d

    @property
    def right_rail_depth_m(self) -> float:
        """Depth of the right rail's dip [m]: ``track.right_rail_depth_m``, or the left depth when it is unset."""
        depth = self.track.right_rail_depth_m
        return self.track.irregularity_depth_m if depth is None else depth

    @property
    def hertz_coefficient(self) -> float:
        """``G = 3.86 R^-0.115 1e-8`` [m/N^(2/3)] (paper, Section 2.1)."""
        return HERTZ_G_FACTOR * self.wheelset.rolling_radius_m**HERTZ_G_EXPONENT

    # -- conversion ----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Nested dict in the preset schema (no ``extends``), TOML/JSON ready."""
        return {key: getattr(self, key) for key in LABEL_KEYS} | self.physics_dict()

    def physics_dict(self) -> dict[str, Any]:
        """The sections only, without the labels (:data:`LABEL_KEYS`): everything a model can depend on.

        Two parameter sets with equal physics dicts are the same wagon, whatever they are called.
        """
        return {section: dataclasses.asdict(getattr(self, section)) for section in self._present_sections()}

    def _present_sections(self) -> tuple[str, ...]:
        """The required sections, then the optional ones this set has (an absent one is no key at all, so a
        vertical wagon's physics, and every key hashed from it, is what it was before the optional sections)."""
        return (*_SECTIONS, *(s for s in OPTIONAL_SECTIONS if getattr(self, s) is not None))

    def to_toml(self) -> str:
        """The resolved parameters as a self-contained TOML preset."""
        lines = [f"name = {_toml_value(self.name)}", f"description = {_toml_value(self.description)}"]
        for section in self._present_sections():
            lines.append("")
            lines.append(f"[{section}]")
            for key, value in dataclasses.asdict(getattr(self, section)).items():
                if value is not None:  # an optional key left unset (TOML has no null): absent, as in the preset
                    lines.append(f"{key} = {_toml_value(value)}")
        return "\n".join(lines) + "\n"

    def replace(self, overrides: Mapping[str, Any]) -> WagonParameters:
        """A validated copy with ``{"section.key": value}`` overrides applied."""
        data = self.to_dict()
        for dotted, value in overrides.items():
            section, key = _split_key(dotted)
            data[section][key] = value
        return from_dict(data, name=data["name"])


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    escaped = str(value).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def _suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1)
    return f" (did you mean {close[0]!r}?)" if close else f" (expected one of: {', '.join(options)})"


def _split_key(dotted: str) -> tuple[str, str]:
    if dotted.count(".") != 1:
        raise ParameterError(f"{dotted!r}: expected a key of the form section.key, e.g. carbody.mass_kg")
    section, key = dotted.split(".")
    every = _SECTIONS | OPTIONAL_SECTIONS
    if section not in every:
        raise ParameterError(f"{dotted}: unknown section {section!r}{_suggest(section, list(every))}")
    names = [f.name for f in fields(every[section])]
    if key not in names:
        raise ParameterError(f"{dotted}: unknown key {key!r}{_suggest(key, names)}")
    return section, key


def from_dict(data: Mapping[str, Any], name: str = "custom") -> WagonParameters:
    """Build parameters from a nested dict in the preset schema.

    Unknown sections or keys, and missing ones, are errors naming the field.
    """
    allowed_top = set(_SECTIONS) | set(OPTIONAL_SECTIONS) | {"name", "description", "extends"}
    for top in data:
        if top not in allowed_top:
            raise ParameterError(f"{top}: unknown section{_suggest(top, sorted(allowed_top))}")
    sections: dict[str, Any] = {}
    for section, cls in (_SECTIONS | OPTIONAL_SECTIONS).items():
        table = data.get(section)
        if section in OPTIONAL_SECTIONS and table is None:
            continue
        if not isinstance(table, Mapping):
            raise ParameterError(f"{section}: missing section (expected a [{section}] table)")
        names = [f.name for f in fields(cls)]
        for key in table:
            if key not in names:
                raise ParameterError(f"{section}.{key}: unknown key{_suggest(key, names)}")
        required = [f.name for f in fields(cls) if f.default is dataclasses.MISSING]
        for key in required:
            if key not in table:
                raise ParameterError(f"{section}.{key}: missing (required)")
        sections[section] = cls(**dict(table))
    # the labels are checked by WagonParameters (strings, not converted: name = 5 is an error)
    return WagonParameters(**sections, name=data.get("name", name), description=data.get("description", ""))


def _merge(base: dict[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in base.items()}
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


def _resolve(data: Mapping[str, Any], origin: str, seen: tuple[str, ...]) -> dict[str, Any]:
    parent = data.get("extends")
    if parent is None:
        return dict(data)
    if not isinstance(parent, str):
        raise ParameterError(f"{origin}: extends: expected a preset name, got {parent!r}")
    if parent in seen:
        raise ParameterError(f"{origin}: extends: cycle through preset {parent!r}")
    base = _resolve(_read_preset_table(parent), parent, seen + (parent,))
    merged = _merge(base, {k: v for k, v in data.items() if k != "extends"})
    return merged


def preset_names() -> list[str]:
    """Names of the presets shipped in ``wagon/presets``."""
    folder = resources.files("wagon") / "presets"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def _read_preset_table(name: str) -> dict[str, Any]:
    names = preset_names()
    if not isinstance(name, str) or not name.strip():
        raise ParameterError(f"preset: expected one of {', '.join(names)}, got {name!r}")
    if name not in names:
        raise ParameterError(f"preset: unknown preset {name!r}{_suggest(name, names)}")
    text = (resources.files("wagon") / "presets" / f"{name}.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def load_preset(name: str = "paper") -> WagonParameters:
    """Load a shipped preset by name (``extends`` resolved)."""
    data = _resolve(_read_preset_table(name), name, (name,))
    return from_dict(data, name=name)


#: Largest parameter file read [bytes]: a preset is about 2 kB; a file beyond this is not one (a device that
#: never ends would otherwise grow memory without bound).
MAX_PARAMS_FILE_BYTES = 1 << 20

#: The UTF-8 byte-order mark some editors write at the start of a file.
UTF8_BOM = b"\xef\xbb\xbf"


def load_params_file(path: str | Path) -> WagonParameters:
    """Load parameters from a TOML file in the preset schema (may ``extends`` a shipped preset).

    Only a regular file of at most :data:`MAX_PARAMS_FILE_BYTES` is read (a FIFO would block, a device
    need never end); a UTF-8 byte-order mark is refused by name (TOML forbids it).
    """
    path = Path(path)
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):
            raise ParameterError(f"params: {str(path)!r} is not a regular file (a folder, device, FIFO or socket)")
        if st.st_size > MAX_PARAMS_FILE_BYTES:
            raise ParameterError(f"params: {str(path)!r} has {st.st_size} bytes, expected at most "
                                 f"{MAX_PARAMS_FILE_BYTES} (a TOML parameter file)")
        with path.open("rb") as fh:
            raw = fh.read(MAX_PARAMS_FILE_BYTES + 1)  # the file may grow after the check
    except OSError as exc:
        raise ParameterError(f"params: cannot read {str(path)!r}: {exc.strerror}") from None
    if len(raw) > MAX_PARAMS_FILE_BYTES:
        raise ParameterError(
            f"params: {str(path)!r} has more than {MAX_PARAMS_FILE_BYTES} bytes (a TOML parameter file)"
        )
    if raw.startswith(UTF8_BOM):
        raise ParameterError(f"params: {str(path)!r} starts with a UTF-8 byte-order mark, which TOML does not allow; "
                             "save it as UTF-8 without BOM")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"params: {str(path)!r} is not UTF-8 text (byte {raw[exc.start]:#04x} at offset {exc.start})"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"params: {str(path)!r} is not valid TOML: {exc}") from None
    return from_dict(_resolve(data, str(path), ()), name=path.stem)


def parse_override(text: str) -> tuple[str, Any]:
    """Parse one ``section.key=value`` override; the value is read as a TOML value.

    Bare words that are not TOML (``lever_arms=full``) are taken as strings.
    """
    if "=" not in text:
        raise ParameterError(f"--set {text!r}: expected section.key=value")
    dotted, raw = (part.strip() for part in text.split("=", 1))
    _split_key(dotted)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return dotted, value


def resolve_parameters(
    preset: str | None = None,
    params_file: str | Path | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> WagonParameters:
    """The one way every entry point builds parameters: preset or file, then ``--set`` overrides."""
    if preset is not None and params_file is not None:
        raise ParameterError("preset/params: give either a preset name or a parameter file, not both")
    # only an absent preset means the default: an empty name is an error (load_preset says so)
    params = load_params_file(params_file) if params_file is not None else load_preset(
        "paper" if preset is None else preset
    )
    if overrides:
        params = params.replace(dict(parse_override(o) for o in overrides))
    return params


__all__ = [
    "LABEL_KEYS",
    "OPTIONAL_SECTIONS",
    "Body",
    "Environment",
    "Geometry",
    "Lateral",
    "ParameterError",
    "Suspension",
    "TRACK_KINDS",
    "Track",
    "Unused",
    "WagonParameters",
    "Wheelset",
    "from_dict",
    "load_params_file",
    "load_preset",
    "parse_override",
    "preset_names",
    "resolve_parameters",
]
