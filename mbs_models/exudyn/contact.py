"""Hertz wheel-rail force as Exudyn spring-force user functions (docs/model.md §3.2).

Each wheelset has an ``ObjectConnectorCoordinateSpringDamper`` from a ground
coordinate (marker 0) to its vertical coordinate ``u`` (marker 1, Exudyn ``y``
displacement, up positive). Exudyn calls the user function with
``displacement = u - 0`` and applies **minus** the returned value to ``u``
(a spring pulls its markers together), so the function returns ``-F_w``:

    delta = z_w - eta_i(t) = -u - eta_i(t)         (our z is down, z_w = -u)
    F_w   = (max(delta, 0) / G)^(3/2)               (loss of contact: F_w = 0)
    eta_i = a/2 (1 - cos(2 pi max(V t - s_i, 0) / d))  (flat track before the wheel arrives)

Writing the two switches as ``max(., 0)`` is exact (``cos 0 = 1`` gives
``eta = 0``; ``0^(3/2) = 0``) and branch-free, so the expression compiles
into Exudyn's symbolic tree and runs without a Python callback per step.

Three implementations, chosen by ``contact_function``:

* ``"symbolic"``: the expression above in ``exudyn.symbolic`` (compiled expression tree);
* ``"python"``: a Python callback calling the one definition,
  :func:`wagon.contact.hertz_force` and :func:`wagon.track.irregularity`
  (the checked fallback; a test shows it agrees with the symbolic one);
* ``"linear"``: no user function at all: a built-in linear spring with the
  Hertz tangent stiffness at static equilibrium, ``F = F_s + k_s (delta - delta_s)``,
  no loss of contact and **no irregularity** (a built-in spring cannot see
  time). It exists to measure the per-step cost of the user functions.

Random track (a stored profile, docs/model.md §3.3): ``eta_i(t)`` is the linear interpolant of the profile's
grid, :func:`wagon.track.profile_irregularity`, the one the reference compiles. A symbolic expression cannot
index a table, so ``"symbolic"`` reads the three profile segments around each wheel from named symbolic
variables (:class:`ProfileSegments`) that a pre-step user function sets once per time step; the expression
picks the segment with ``IfThenElse`` and interpolates with the reference's own operations:

    u   = max(V t - s_i, 0) / dx
    eta = u < j0 ? vm + (u - jm) (v0 - vm)
        : u < j1 ? v0 + (u - j0) (v1 - v0)
        :          v1 + (u - j1) (v2 - v1)        (j0 the segment at the call's time, jm = j0 - 1, j1 = j0 + 1)

Exact, not an approximation, as long as a wheel moves less than one grid step ``dx`` during a step (``V h <
dx``: 2.8 mm against 0.25 m at 100 km/h and 1e-4 s; checked before integrating): the window reaches one whole
segment behind and ahead, so it holds every stage of the step whether Exudyn passes the pre-step function the
step's start or its end time (RK44 passes the end: measured). ``"python"`` calls
:func:`wagon.track.profile_irregularity` in a Python spring user function (the checked fallback). The full
wagon's wheels (:mod:`mbs_models.exudyn.spatial`) use the same laws on their own rail (left or right) with their
``hertz_scale``, on the vertical components of a Cartesian spring-damper. Both, their
cost and the third candidate (the profile's harmonic sum inside the symbolic function) are measured by
``python -m benchmarks.random_track_exudyn`` (docs/model.md §3.3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import exudyn as exu
import numpy as np

from wagon.contact import hertz_force
from wagon.track import irregularity, profile_irregularity

ContactFunction = Literal["symbolic", "python", "linear"]
CONTACT_FUNCTIONS: tuple[str, ...] = ("symbolic", "python", "linear")


@dataclass(frozen=True)
class WheelContact:
    """What one wheel's contact law needs (SI units).

    ``depth_m = 0`` gives a flat track (static equilibrium, linear modes).
    """

    offset_m: float
    speed_m_s: float
    depth_m: float
    wavelength_m: float
    hertz_coefficient: float
    #: Factor on the law, ``F = hertz_scale (delta / G)^(3/2)``: 1 planar, 1/2 per wheel of a full wheelset
    #: (wagon.layout.Contact). Multiplying by 1/2 is exact, so two equal wheels carry the planar force bit for bit.
    hertz_scale: float = 1.0


def check_profile_step(speed_m_s: float, dx_m: float, step_s: float) -> None:
    """``ValueError`` naming ``solver.max_step_s`` unless a wheel moves less than ``dx_m`` in one step ``step_s``.

    :class:`ProfileSegments` holds two grid segments per wheel from each step's start, so a step must not
    carry a wheel past both (``V h < dx`` leaves a margin of a whole segment).
    """
    if not speed_m_s * step_s < dx_m:
        raise ValueError(
            f"solver.max_step_s: at {speed_m_s:g} m/s a step of {step_s:g} s passes the random profile's grid step "
            f"{dx_m:g} m; use a step below {dx_m / speed_m_s:g} s"
        )


@dataclass(frozen=True, eq=False)
class ProfileWheel:
    """What one wheel's contact law needs on a sampled profile (SI units).

    ``values_m`` is the profile at ``x_j = j dx_m`` (the rail the wheel runs on,
    :meth:`wagon.random_track.TrackProfile.rail_m`), read-only.
    """

    offset_m: float
    speed_m_s: float
    dx_m: float
    values_m: np.ndarray
    hertz_coefficient: float
    #: Factor on the law, as :attr:`WheelContact.hertz_scale` (1 planar, 1/2 per wheel of a full wheelset).
    hertz_scale: float = 1.0

    def segment(self, t: float) -> tuple[float, ...]:
        """``(jm, j0, j1, vm, v0, v1, v2)``: the grid segment holding the wheel at ``t`` and its neighbours.

        ``j0 = min(floor(u), last - 1)`` as in :func:`wagon.track.profile_irregularity`; before the first point
        and past the last the neighbour is flat (``u >= 0`` always, and the engine refuses runs past the end).
        """
        u = max(self.speed_m_s * t - self.offset_m, 0.0) / self.dx_m
        last = self.values_m.shape[0] - 1
        j0 = min(int(math.floor(u)), last - 1)
        v = self.values_m
        vm = v[j0 - 1] if j0 >= 1 else v[j0]
        v2 = v[j0 + 2] if j0 + 2 <= last else v[j0 + 1]
        return float(j0 - 1), float(j0), float(j0 + 1), float(vm), float(v[j0]), float(v[j0 + 1]), float(v2)


def python_profile_user_function(wheel: ProfileWheel) -> Callable[..., float]:
    """A Python spring-force user function on a sampled profile, returning ``-F_w`` [N] (the one interpolant)."""

    def hertz_spring_force(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):  # noqa: ARG001
        eta = profile_irregularity(t, wheel.speed_m_s, wheel.offset_m, wheel.dx_m, wheel.values_m)
        force = hertz_force(-displacement - eta, wheel.hertz_coefficient)
        return -(force if wheel.hertz_scale == 1.0 else wheel.hertz_scale * force)

    return hertz_spring_force


class ProfileSegments:
    """Named symbolic variables ``(jm, j0, j1, vm, v0, v1, v2)`` per wheel, set once per step (module docstring).

    Exact while no wheel passes a whole grid step within one time step (:func:`check_profile_step`).

    Parameters
    ----------
    wheels : sequence of ProfileWheel
    tag : str
        Names the variables (one set per system; the name only labels them in Exudyn's printouts).
    """

    def __init__(self, wheels: tuple[ProfileWheel, ...], tag: str) -> None:
        self.wheels = tuple(wheels)
        esym = exu.symbolic
        names = ("jm", "j0", "j1", "vm", "v0", "v1", "v2")
        self.variables = tuple(
            tuple(esym.Real(f"{tag}_w{i}_{name}", 0.0) for name in names) for i in range(len(self.wheels))
        )
        self._centre = [math.nan] * len(self.wheels)  # each wheel's j0 as set: NaN, so the first update sets all
        self.update(0.0)

    def update(self, t: float) -> None:
        """Set the segments of each wheel at ``t`` [s] (only of wheels that moved to another segment).

        A wheel changes segment once every ``dx / (V h)`` steps (90 at 100 km/h and 1e-4 s), so most calls set
        nothing: the pre-step function then costs one Python call (measured in benchmarks/random_track_exudyn.py).
        """
        for i, wheel in enumerate(self.wheels):
            segment = wheel.segment(t)
            if segment[1] == self._centre[i]:
                continue
            self._centre[i] = segment[1]
            for var, value in zip(self.variables[i], segment, strict=True):
                var.SetValue(value)

    def pre_step(self, mbs, t) -> bool:  # noqa: ARG002
        """Exudyn's pre-step user function: called at the start of every time step."""
        self.update(t)
        return True

    def recording_function(self, i: int) -> Callable[..., Any]:
        """Wheel ``i``'s Hertz law on its segments, with ``exudyn.symbolic`` operations, for recording."""
        esym = exu.symbolic
        wheel = self.wheels[i]
        jm, j0, j1, vm, v0, v1, v2 = self.variables[i]
        zero = esym.Real(0.0)
        inv_g = 1.0 / wheel.hertz_coefficient

        def hertz_spring_force(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):  # noqa: ARG001
            u = esym.max(wheel.speed_m_s * t - wheel.offset_m, zero) / wheel.dx_m
            eta = esym.IfThenElse(
                u < j0,
                vm + (u - jm) * (v0 - vm),
                esym.IfThenElse(u < j1, v0 + (u - j0) * (v1 - v0), v1 + (u - j1) * (v2 - v1)),
            )
            compression = esym.max(-displacement - eta, zero)
            force = (compression * inv_g) ** 1.5
            # the planar wheel's tree stays exactly what it was (no multiplication by 1)
            return -(force if wheel.hertz_scale == 1.0 else wheel.hertz_scale * force)

        return hertz_spring_force


def python_user_function(wheel: WheelContact) -> Callable[..., float]:
    """A Python spring-force user function returning ``-F_w`` [N] (module docstring)."""

    def hertz_spring_force(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):  # noqa: ARG001
        eta = irregularity(t, wheel.speed_m_s, wheel.offset_m, wheel.depth_m, wheel.wavelength_m)
        force = hertz_force(-displacement - eta, wheel.hertz_coefficient)
        return -(force if wheel.hertz_scale == 1.0 else wheel.hertz_scale * force)

    return hertz_spring_force


def _symbolic_recording_function(wheel: WheelContact) -> Callable[..., Any]:
    """The same law written with ``exudyn.symbolic`` operations, for recording into a tree."""
    esym = exu.symbolic
    zero = esym.Real(0.0)
    wavenumber = 2.0 * math.pi / wheel.wavelength_m
    half_depth = 0.5 * wheel.depth_m
    inv_g = 1.0 / wheel.hertz_coefficient

    def hertz_spring_force(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):  # noqa: ARG001
        x = esym.max(wheel.speed_m_s * t - wheel.offset_m, zero)
        eta = half_depth * (1.0 - esym.cos(wavenumber * x))
        compression = esym.max(-displacement - eta, zero)
        force = (compression * inv_g) ** 1.5
        # the planar wheel's tree stays exactly what it was (no multiplication by 1)
        return -(force if wheel.hertz_scale == 1.0 else wheel.hertz_scale * force)

    return hertz_spring_force


def _vertical(scalar: Callable[..., Any]) -> Callable[..., Any]:
    """The scalar law on the ``y`` (vertical) components of a Cartesian spring-damper's vectors; 0 along x, z."""

    def hertz_vertical_force(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):  # noqa: ARG001
        return [0.0, scalar(mbs, t, itemNumber, displacement[1], velocity[1], stiffness[1], damping[1], offset[1]),
                0.0]

    return hertz_vertical_force


def contact_user_function(
    mbs: exu.MainSystem,
    connector: exu.ObjectIndex,
    implementation: str,
    wheel: WheelContact | ProfileWheel,
    *,
    segments: ProfileSegments | None = None,
    index: int = 0,
    vertical: bool = False,
) -> Any:
    """One wheel's Hertz law as ``connector``'s spring-force user function, composed from its parts.

    The law is the rail input ``eta_i(t)`` of the wheel's track (the cosine rail of a :class:`WheelContact`, or
    a sampled profile: a :class:`ProfileWheel`, symbolically through wheel ``index`` of ``segments``) under the
    Hertz law of the compression (module docstring), in one ``implementation`` (``"symbolic"``: a recorded
    expression tree; ``"python"``: a callback calling :mod:`wagon.contact` and :mod:`wagon.track`). ``vertical``
    puts it on the ``y`` components of a Cartesian spring-damper (the 3D wagon) instead of a coordinate spring.

    Returns the object that must stay alive as long as the system (Exudyn's requirement for user functions).
    """
    if implementation == "symbolic":
        # Imported here: exudyn.utilities pulls in the whole utility stack, needed only when building.
        from exudyn.utilities import CreateSymbolicUserFunction

        if isinstance(wheel, ProfileWheel) and segments is None:
            raise ValueError("contact: a symbolic law on a sampled profile reads it from its ProfileSegments")
        law = segments.recording_function(index) if segments is not None else _symbolic_recording_function(wheel)
        return CreateSymbolicUserFunction(mbs, _vertical(law) if vertical else law, "springForceUserFunction",
                                          connector)
    if implementation == "python":
        law = python_profile_user_function(wheel) if isinstance(wheel, ProfileWheel) else python_user_function(wheel)
        return _vertical(law) if vertical else law
    raise ValueError(f"contact_function: expected symbolic or python for a user function, got {implementation!r}")


def linear_spring_coefficients(static_force_n: float, static_compression_m: float, tangent_stiffness_n_per_m: float):
    """``(stiffness, offset)`` of a built-in coordinate spring giving ``F = F_s + k_s (delta - delta_s)``.

    With ``delta = -u`` the force on ``u`` is ``-k (u - offset)``; matching gives
    ``k = k_s`` and ``offset = F_s / k_s - delta_s``.
    """
    return tangent_stiffness_n_per_m, static_force_n / tangent_stiffness_n_per_m - static_compression_m


def evaluate_symbolic(wheel: WheelContact, times_s, displacements_m):
    """Evaluate the recorded symbolic function on a grid, for checking it against the one definition.

    Parameters
    ----------
    times_s : array_like, shape (n,)
    displacements_m : array_like, shape (m,)
        Exudyn wheelset coordinate ``u`` (up positive) [m].

    Returns
    -------
    ndarray, shape (n, m)
        The user function's value ``-F_w`` [N].
    """
    import exudyn.itemInterface as eii
    import numpy as np

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    node = mbs.AddNode(eii.NodePointGround())
    marker = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
    connector = mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(markerNumbers=[marker, marker]))
    func = contact_user_function(mbs, connector, "symbolic", wheel)
    return np.array(
        [[func.Evaluate(mbs, float(t), 0, float(u), 0.0, 0.0, 0.0, 0.0) for u in displacements_m] for t in times_s]
    )
