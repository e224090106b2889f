"""Typed results of the nonlinear-dynamics analyses, with an exact JSON round-trip.

Every analysis in ``comparison`` (orbits, Lyapunov exponents, brute-force
bifurcation, regimes, signals) returns one of the frozen dataclasses below.
Each carries a :class:`wagon.model.Status` so that a failed analysis in a batch
is recorded, not raised, and each converts to and from a JSON-compatible dict:

* ``to_dict()`` gives plain ``dict``/``list``/``str``/``float``/``int``/``bool``/``None``
  values only; ``json.dumps(result.to_dict(), allow_nan=False)`` always works.
* ``from_dict(d)`` rebuilds an equal object; floats round-trip exactly because
  Python's ``json`` writes the shortest repr that reads back bit for bit, and
  non-finite floats are written as the strings ``"nan"``, ``"inf"``, ``"-inf"``.
* Arrays are stored as ``{"dtype", "shape", "data"}`` with ``data`` flat
  (complex arrays as ``[re, im]`` pairs).
* ``from_dict`` is strict: a missing field, a value of the wrong JSON type
  (a string where a number belongs, a number where an array belongs), an
  array whose data does not fill its shape, or an unknown status raises
  :class:`ResultFormatError` naming the field (``"brute.samples: ..."``). So a
  dict that rebuilds is a result, and the store can trust an entry by
  rebuilding it (:func:`result_from_dict`).
* Every subclass of :class:`AnalysisResult` with a ``result_type`` registers
  itself in :data:`RESULT_TYPES` when its module is imported; ``result_from_dict``
  rebuilds any registered type from the ``"type"`` it stores.

Units are SI throughout (m, rad, s, m/s, Hz, 1/s); speeds in m/s.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any, ClassVar, Union

import numpy as np

from wagon.model import Status

# ---------------------------------------------------------------------------
# Generic encoding
# ---------------------------------------------------------------------------

_NON_FINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def _encode_float(x: float) -> float | str:
    x = float(x)
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _encode_array(a: np.ndarray) -> dict[str, Any]:
    a = np.asarray(a)
    if np.iscomplexobj(a):
        data: list[Any] = [[_encode_float(z.real), _encode_float(z.imag)] for z in a.ravel()]
    elif a.dtype.kind == "b":
        data = [bool(x) for x in a.ravel()]
    elif a.dtype.kind in "iu":
        data = [int(x) for x in a.ravel()]
    else:
        data = [_encode_float(x) for x in a.ravel()]
    return {"dtype": a.dtype.str, "shape": list(a.shape), "data": data}


class ResultFormatError(ValueError):
    """A result dict does not match its class; the message names the field and what is wrong.

    Attributes
    ----------
    reason : str
        What is wrong with the value.
    field : str
        Dotted path of the field inside the result (``""`` for the dict itself).
    """

    def __init__(self, reason: str, field: str = "") -> None:
        self.reason = reason
        self.field = field
        super().__init__(f"{field}: {reason}" if field else reason)


def _kind(value: Any) -> str:
    return "null" if value is None else type(value).__name__


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _decode_float(v: Any) -> float:
    if isinstance(v, str):
        if v not in _NON_FINITE:
            raise ResultFormatError(f"expected a number or one of {tuple(_NON_FINITE)}, got {v!r}")
        return _NON_FINITE[v]
    if not _is_number(v):
        raise ResultFormatError(f"expected a number, got {_kind(v)}")
    return float(v)


def _decode_int(v: Any) -> int:
    # an integral float is accepted: an int field given a float value is encoded as that float
    if isinstance(v, float) and v.is_integer():
        return int(v)
    if not isinstance(v, int) or isinstance(v, bool):
        raise ResultFormatError(f"expected an integer, got {_kind(v)} {v!r}")
    return v


def _decode_bool(v: Any) -> bool:
    if not isinstance(v, bool):
        raise ResultFormatError(f"expected true or false, got {_kind(v)} {v!r}")
    return v


#: dtype kinds an encoded array may have: bool, signed and unsigned int, float, complex.
_ARRAY_KINDS = "biufc"


def _decode_array(d: Any) -> np.ndarray:
    if not isinstance(d, dict) or not {"dtype", "shape", "data"} <= d.keys():
        raise ResultFormatError(f'expected an array {{"dtype", "shape", "data"}}, got {_kind(d)}')
    if not isinstance(d["dtype"], str):
        raise ResultFormatError(f"dtype: expected a string, got {_kind(d['dtype'])}")
    try:
        dtype = np.dtype(d["dtype"])
    except TypeError:
        raise ResultFormatError(f"dtype: {d['dtype']!r} is not a numpy dtype") from None
    if dtype.kind not in _ARRAY_KINDS:
        raise ResultFormatError(f"dtype: expected a numeric dtype, got {d['dtype']!r}")
    shape, data = d["shape"], d["data"]
    if not isinstance(shape, list) or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape):
        raise ResultFormatError(f"shape: expected a list of non-negative integers, got {shape!r}")
    if not isinstance(data, list) or len(data) != math.prod(shape):
        size = len(data) if isinstance(data, list) else _kind(data)
        raise ResultFormatError(f"data: expected a list of {math.prod(shape)} values for shape {shape}, got {size}")
    if dtype.kind == "c":
        if not all(isinstance(z, list) and len(z) == 2 for z in data):
            raise ResultFormatError("data: expected [re, im] pairs for a complex array")
        values: list[Any] = [complex(_decode_float(re), _decode_float(im)) for re, im in data]
    elif dtype.kind == "f":
        values = [_decode_float(x) for x in data]
    elif dtype.kind == "b":
        values = [_decode_bool(x) for x in data]
    else:
        values = [_decode_int(x) for x in data]
    try:
        return np.array(values, dtype=dtype).reshape(shape)
    except OverflowError:
        raise ResultFormatError(f"data: a value does not fit dtype {d['dtype']!r}") from None


def _encode(value: Any) -> Any:
    if isinstance(value, AnalysisResult):
        return value.to_dict()
    if isinstance(value, np.ndarray):
        return _encode_array(value)
    if isinstance(value, Status):
        return value.value
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _encode_float(value)
    if isinstance(value, (tuple, list)):
        return [_encode(v) for v in value]
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"cannot encode {type(value).__name__} in a result")


#: The stored spellings of a ``Status``.
_STATUS_VALUES = tuple(s.value for s in Status)


def _decode(hint: Any, value: Any) -> Any:
    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _decode(inner, value)
    if origin is tuple:
        if not isinstance(value, list):
            raise ResultFormatError(f"expected a list, got {_kind(value)}")
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_decode(args[0], v) for v in value)
        if len(value) != len(args):
            raise ResultFormatError(f"expected a list of {len(args)} values, got {len(value)}")
        return tuple(_decode(a, v) for a, v in zip(args, value, strict=True))
    if hint is np.ndarray:
        return _decode_array(value)
    if hint is Status:
        if value not in _STATUS_VALUES:
            raise ResultFormatError(f"expected a status, one of {_STATUS_VALUES}, got {value!r}")
        return Status(value)
    if hint is float:
        return _decode_float(value)
    if hint is int:
        return _decode_int(value)
    if hint is bool:
        return _decode_bool(value)
    if hint is str:
        if not isinstance(value, str):
            raise ResultFormatError(f"expected a string, got {_kind(value)}")
        return value
    if isinstance(hint, type) and issubclass(hint, AnalysisResult):
        return hint.from_dict(value)
    raise TypeError(f"cannot decode a field of type {hint!r}")


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if isinstance(a, AnalysisResult):
        return a == b
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


class AnalysisResult:
    """Mixin: JSON round-trip and array-aware equality for frozen result dataclasses."""

    #: Stored under ``"type"`` in ``to_dict()`` and checked by ``from_dict()``.
    result_type: ClassVar[str] = ""
    #: field -> its dimensions, as the docstring states them (``("n_s", "2n_dof")``): ``from_dict`` checks each
    #: non-empty array's rank, and that a dimension named in several fields has one size (``"2x"`` is twice
    #: ``"x"``). An entry of the wrong shape would otherwise pass and fail far away, in whatever indexes it.
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.result_type:
            _register(cls)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-compatible dict (no NaN/inf floats, no numpy objects)."""
        out: dict[str, Any] = {"type": self.result_type}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            out[f.name] = _encode(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]):
        """Inverse of :meth:`to_dict` (exact for floats and arrays).

        Raises
        ------
        ResultFormatError
            ``data`` is not a dict of this class: wrong ``"type"``, a required
            field missing, or a value of the wrong type (the message names the field).
        """
        if not isinstance(data, dict):
            raise ResultFormatError(f"expected a {cls.result_type!r} object, got {_kind(data)}")
        if data.get("type", cls.result_type) != cls.result_type:
            raise ResultFormatError(f"result type: expected {cls.result_type!r}, got {data.get('type')!r}")
        hints = typing.get_type_hints(cls)
        kwargs: dict[str, Any] = {}
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            if f.name not in data:
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    raise ResultFormatError("missing (required)", f.name)
                continue
            try:
                kwargs[f.name] = _decode(hints[f.name], data[f.name])
            except ResultFormatError as exc:
                raise ResultFormatError(exc.reason, f"{f.name}.{exc.field}" if exc.field else f.name) from None
        _check_shapes(cls, kwargs)
        try:
            return cls(**kwargs)
        except (TypeError, ValueError) as exc:  # a __post_init__ check of the class
            raise ResultFormatError(str(exc)) from None

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            _equal(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)  # type: ignore[arg-type]
        )

    __hash__ = None  # type: ignore[assignment]  # arrays inside: not hashable


def _check_shapes(cls: type[AnalysisResult], values: dict[str, Any]) -> None:
    """Raise :class:`ResultFormatError` where an array of ``values`` contradicts ``cls.array_shapes``.

    Empty arrays are not checked: a failed run stores its arrays empty, whatever their rank.
    """
    sizes: dict[str, tuple[int, str]] = {}  # dimension -> (size, the field that fixed it)
    for name, dims in cls.array_shapes.items():
        a = values.get(name)
        if not isinstance(a, np.ndarray) or a.size == 0:
            continue
        if a.ndim != len(dims):
            raise ResultFormatError(f"expected {len(dims)} dimensions ({', '.join(dims)}), got shape {list(a.shape)}",
                                    name)
        for dim, n in zip(dims, a.shape, strict=True):
            factor, base = (2, dim[1:]) if dim.startswith("2") else (1, dim)
            if n % factor:
                raise ResultFormatError(f"dimension {dim}: expected an even size, got {n}", name)
            known = sizes.setdefault(base, (n // factor, name))
            if known[0] != n // factor:
                raise ResultFormatError(
                    f"dimension {dim}: size {n} disagrees with {known[1]}'s ({known[0] * factor})", name
                )


#: ``result_type`` -> class, for every imported subclass of :class:`AnalysisResult` (filled by ``_register``).
RESULT_TYPES: dict[str, type[AnalysisResult]] = {}


def _register(cls: type[AnalysisResult]) -> None:
    known = RESULT_TYPES.get(cls.result_type)
    # the same class imported again (a reloaded module) replaces itself; two classes may not share a type
    if known is not None and (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
        raise TypeError(
            f"result type {cls.result_type!r} of {cls.__module__}.{cls.__qualname__} is already "
            f"{known.__module__}.{known.__qualname__}"
        )
    RESULT_TYPES[cls.result_type] = cls


def _empty() -> np.ndarray:
    return np.zeros(0)


# ---------------------------------------------------------------------------
# Periodic orbits and bifurcations (comparison.dynamics.orbits)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class OrbitResult(AnalysisResult):
    """A period-n orbit found by shooting at one speed.

    Attributes
    ----------
    speed : float
        Train speed [m/s].
    period_n : int
        Number of forcing periods of the orbit (1 = period-1).
    period_s : float
        Forcing period ``T = d / V`` [s]; the orbit's period is ``period_n * T``.
    t0_s : float
        Section time ``n0 T`` [s] at which ``poincare_state`` lies (all wheels on the irregularity).
    converged : bool
        Newton reached ``residual <= tol``.
    residual : float
        ``||P^n(x) - x||_inf`` at the returned state, SI units of the state (m, rad, m/s, rad/s).
    iterations : int
        Newton iterations taken.
    poincare_state : ndarray, shape (2 n_dof,)
        Fixed point of ``P^n`` (state at ``t0_s``).
    monodromy : ndarray, shape (2 n_dof, 2 n_dof)
        ``dP^n/dx`` at ``poincare_state``.
    multipliers : ndarray, shape (2 n_dof,), complex
        Floquet multipliers (eigenvalues of ``monodromy``), sorted by decreasing modulus.
    stable : bool
        All multipliers strictly inside the unit circle (``|mu| < 1``).
    mle_per_s : float
        ``ln|mu_max| / (period_n T)`` [1/s], the orbit's largest Lyapunov exponent.
    monodromy_method : str
        ``"tangent"`` (exact tangent-linear flow) or ``"fd-central"`` / ``"fd-forward"``.
    fd_rel_step : float
        Relative finite-difference step (0 for ``"tangent"``).
    tol : float
        Newton tolerance on ``residual``.
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "orbit"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "poincare_state": ("2n_dof",),
        "monodromy": ("2n_dof", "2n_dof"),
        "multipliers": ("2n_dof",),
    }

    speed: float
    period_n: int
    period_s: float
    t0_s: float
    converged: bool
    residual: float
    iterations: int
    poincare_state: np.ndarray
    monodromy: np.ndarray
    multipliers: np.ndarray
    stable: bool
    mle_per_s: float
    monodromy_method: str
    fd_rel_step: float
    tol: float
    status: Status
    message: str = ""


@dataclass(frozen=True, eq=False)
class BifurcationPoint(AnalysisResult):
    """A multiplier leaving the unit circle between two speeds, located by bisection.

    Attributes
    ----------
    kind : str
        ``"period_doubling"`` (real multiplier through -1), ``"fold"`` (real
        multiplier through +1: saddle-node, pitchfork or transcritical) or
        ``"neimark_sacker"`` (complex pair through the unit circle).
    speed : float
        Located speed [m/s]: the midpoint of the final bracket.
    speed_low, speed_high : float
        Final bracket [m/s]; its width is at most ``speed_tol`` when ``converged``.
    speed_tol : float
        Bisection tolerance [m/s].
    multiplier : complex
        The crossing multiplier (largest modulus among those that changed side)
        at the bracket end nearest to the circle.
    n_outside_low, n_outside_high : int
        Number of multipliers with ``|mu| > 1`` at each end of the bracket.
    period_n : int
        Period of the orbit branch on which it was detected.
    converged : bool
        Bracket reduced to ``speed_tol`` with every shooting converged.
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "bifurcation_point"

    kind: str
    speed: float
    speed_low: float
    speed_high: float
    speed_tol: float
    multiplier_re: float
    multiplier_im: float
    n_outside_low: int
    n_outside_high: int
    period_n: int
    converged: bool
    status: Status
    message: str = ""

    @property
    def multiplier(self) -> complex:
        return complex(self.multiplier_re, self.multiplier_im)


@dataclass(frozen=True, eq=False)
class OrbitContinuation(AnalysisResult):
    """Natural continuation of a period-n orbit along speed.

    Attributes
    ----------
    speeds : ndarray, shape (n_speeds,)
        Speeds in the order continued [m/s].
    orbits : tuple of OrbitResult
        One per speed, same order (``converged`` False where shooting failed).
    bifurcations : tuple of BifurcationPoint
        Detected between consecutive converged speeds, in order of continuation.
    seed_transient_periods : int
        Forcing periods simulated from the static state to seed the first speed.
    status : Status
        The first integration failure along the branch (BLOWUP, SOLVER_FAILURE),
        else SUCCESS; speeds where Newton did not converge are listed in ``message``.
    message : str
    """

    result_type: ClassVar[str] = "orbit_continuation"

    speeds: np.ndarray
    orbits: tuple[OrbitResult, ...]
    bifurcations: tuple[BifurcationPoint, ...]
    seed_transient_periods: int
    status: Status
    message: str = ""


# ---------------------------------------------------------------------------
# Lyapunov exponents (comparison.dynamics.lyapunov)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LyapunovResult(AnalysisResult):
    """A maximum Lyapunov exponent (and, for the tangent method, the spectrum).

    Attributes
    ----------
    speed : float
        [m/s].
    method : str
        ``"benettin"``, ``"tangent-qr"``, ``"floquet"`` (``ln|mu_max|/T`` of a
        periodic orbit) or ``"rosenstein:<coordinate>"`` (the paper's
        per-coordinate reading from one scalar time series: not the exponent of
        the whole system).
    mle_per_s : float
        Estimate [1/s].
    uncertainty_per_s : float
        Convergence estimate [1/s]: the standard error of the mean over
        ``n_blocks`` equal blocks of renormalisation intervals (Benettin,
        tangent), the fit's slope standard error (Rosenstein), 0 for Floquet.
    spectrum_per_s : ndarray, shape (k,)
        Full Lyapunov spectrum, decreasing [1/s] (tangent-qr only; empty otherwise).
    n_periods : int
        Forcing periods averaged over (after the transient).
    transient_periods : int
        Forcing periods discarded first.
    renorm_periods : int
        Renormalisation interval in forcing periods.
    period_s : float
        Forcing period [s].
    d0 : float
        Benettin initial separation (Euclidean norm of the SI state); 0 otherwise.
    n_blocks : int
        Blocks used for ``uncertainty_per_s``.
    running_time_s : ndarray, shape (m,)
        Averaging time at each renormalisation (or fit time lags for Rosenstein) [s].
    running_per_s : ndarray, shape (m,)
        Running estimate (or Rosenstein's mean log divergence, dimensionless) at those times.
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "lyapunov"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "spectrum_per_s": ("k",),
        "running_time_s": ("m",),
        "running_per_s": ("m",),
    }

    speed: float
    method: str
    mle_per_s: float
    uncertainty_per_s: float
    n_periods: int
    transient_periods: int
    renorm_periods: int
    period_s: float
    status: Status
    spectrum_per_s: np.ndarray = field(default_factory=_empty)
    d0: float = 0.0
    n_blocks: int = 0
    running_time_s: np.ndarray = field(default_factory=_empty)
    running_per_s: np.ndarray = field(default_factory=_empty)
    message: str = ""


# ---------------------------------------------------------------------------
# Brute-force bifurcation (comparison.dynamics.bifurcation)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BruteForceResult(AnalysisResult):
    """Stroboscopic samples at one speed after a transient (one column of a bifurcation diagram).

    Attributes
    ----------
    speed : float
        [m/s].
    period_s : float
        Forcing period ``T`` [s].
    mode : str
        ``"fixed"`` (stated transient) or ``"settled"`` (transient extended until
        the settling criterion held, or ``max_transient_periods`` was reached).
    samples : ndarray, shape (n_s, 2 n_dof)
        States at ``t_n = t_first + n T``, ``n = 0 .. n_s - 1``.
    sample_times_s : ndarray, shape (n_s,)
    q_static : ndarray, shape (n_dof,)
        Static equilibrium displacements [m, rad] the ``*_rel_static`` fields refer to.
    period_max_rel_static, period_min_rel_static : ndarray, shape (n_s, n_dof)
        Signed max / min of ``q(t) - q_static`` over each sampled period
        ``[t_n, t_n + T)`` from ``samples_per_period`` equally spaced samples.
    max_rel_static : ndarray, shape (n_dof,)
        ``max |q(t) - q_static|`` over the whole sampled window.
    transient_periods : int
        Forcing periods actually discarded before the first sample.
    samples_per_period : int
    settled_criterion : str
        The criterion in words, with its tolerance.
    settled : bool
        ``mode == "settled"``: the criterion held. ``"fixed"``: whether it holds at the end (information only).
    settled_period : int
        The smallest ``p <= max_check_period`` that met the criterion (0 if none).
    residual : float
        ``min_p max_n ||x_{n+p} - x_n||_2 / size`` over the last checked window (dimensionless),
        ``size`` being the Euclidean norm of per-coordinate half-ranges of the densely sampled motion.
    end_state : ndarray, shape (2 n_dof,)
        State at ``end_time_s`` (a multiple of ``T``): seeds the next speed of a sweep.
    end_time_s : float
    status : Status
    message : str
    contact_loss_fraction : ndarray, shape (n_wheels,)
        Fraction of the dense samples of the sampled window with zero wheel-rail force, per wheel
        (from the same run as the samples; NaN where the run failed).
    min_contact_force_n, max_contact_force_n : float
        Extremes over all wheels and the sampled window's dense samples [N] (NaN without wheels or on failure).
    """

    result_type: ClassVar[str] = "brute_force"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "samples": ("n_s", "2n_dof"),
        "sample_times_s": ("n_s",),
        "q_static": ("n_dof",),
        "period_max_rel_static": ("n_s", "n_dof"),
        "period_min_rel_static": ("n_s", "n_dof"),
        "max_rel_static": ("n_dof",),
        "end_state": ("2n_dof",),
        "contact_loss_fraction": ("n_wheels",),
    }

    speed: float
    period_s: float
    mode: str
    samples: np.ndarray
    sample_times_s: np.ndarray
    q_static: np.ndarray
    period_max_rel_static: np.ndarray
    period_min_rel_static: np.ndarray
    max_rel_static: np.ndarray
    transient_periods: int
    samples_per_period: int
    settled_criterion: str
    settled: bool
    settled_period: int
    residual: float
    end_state: np.ndarray
    end_time_s: float
    status: Status
    message: str = ""
    contact_loss_fraction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    min_contact_force_n: float = math.nan
    max_contact_force_n: float = math.nan


# ---------------------------------------------------------------------------
# Regimes (comparison.dynamics.regimes)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RegimeResult(AnalysisResult):
    """Classification of a motion from its Poincaré points and its Lyapunov sign.

    Attributes
    ----------
    regime : str
        ``"periodic"``, ``"quasi_periodic"``, ``"chaotic"`` or ``"unresolved"``
        (not periodic within ``max_period`` and no Lyapunov exponent, or a clearly
        negative exponent with scattered points: a transient not yet decayed).
    period : int
        ``n`` of a period-n motion; 0 otherwise.
    n_clusters : int
        Clusters found with radius ``cluster_tol_rel * size``.
    size : float
        Attractor size: Euclidean norm of the per-coordinate half-ranges of the points (SI).
    cluster_tol_rel : float
        Cluster radius relative to ``size``.
    abs_size_floor : float
        Below this size (SI) the set is one point (period-1).
    max_period : int
        Largest period searched.
    mle_per_s : float
        Exponent used for the sign (NaN if none given) [1/s].
    mle_uncertainty_per_s : float
    mle_zero_tol_per_s : float
        ``|mle| <= max(mle_zero_tol_per_s, 3 * uncertainty)`` counts as zero.
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "regime"

    regime: str
    period: int
    n_clusters: int
    size: float
    cluster_tol_rel: float
    abs_size_floor: float
    max_period: int
    mle_per_s: float
    mle_uncertainty_per_s: float
    mle_zero_tol_per_s: float
    status: Status
    message: str = ""


# ---------------------------------------------------------------------------
# Signals (comparison.dynamics.signals)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SignalsResult(AnalysisResult):
    """Time history, phase plane, Poincaré section, spectrum and contact at one speed.

    Attributes
    ----------
    speed : float
        [m/s].
    period_s : float
        Forcing period ``T`` [s].
    state_names : tuple of str
    t : ndarray, shape (n,)
        Sample times [s] (``samples_per_period`` per period, over ``n_periods`` whole periods).
    y : ndarray, shape (n, 2 n_dof)
        States (absolute, SI). Phase plane of coordinate j: ``(y[:, j], y[:, n_dof + j])``.
    q_static : ndarray, shape (n_dof,)
    contact_forces : ndarray, shape (n, n_wheels)
        Wheel-rail forces [N].
    poincare_times_s : ndarray, shape (n_p,)
    poincare_states : ndarray, shape (n_p, 2 n_dof)
        States at ``t = n T``.
    frequencies_hz : ndarray, shape (n_f,)
        One-sided frequency axis [Hz], spacing ``resolution_hz``.
    amplitude : ndarray, shape (n_f, n_dof)
        One-sided amplitude spectrum of ``q - q_static`` [m or rad]: a sine of
        amplitude A at a bin frequency reads A; the DC bin reads the mean.
    window : str
        ``"rectangular"`` (over an integer number of forcing periods, so forcing
        harmonics fall on bins) or ``"hann"`` (amplitudes divided by its coherent gain 0.5).
    resolution_hz : float
        Bin spacing ``1 / (n dt)`` [Hz].
    contact_loss_fraction : ndarray, shape (n_wheels,)
        Fraction of samples with zero wheel-rail force, per wheel.
    transient_periods : int
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "signals"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "t": ("n",),
        "y": ("n", "2n_dof"),
        "q_static": ("n_dof",),
        "contact_forces": ("n", "n_wheels"),
        "poincare_times_s": ("n_p",),
        "poincare_states": ("n_p", "2n_dof"),
        "frequencies_hz": ("n_f",),
        "amplitude": ("n_f", "n_dof"),
        "contact_loss_fraction": ("n_wheels",),
    }

    speed: float
    period_s: float
    state_names: tuple[str, ...]
    t: np.ndarray
    y: np.ndarray
    q_static: np.ndarray
    contact_forces: np.ndarray
    poincare_times_s: np.ndarray
    poincare_states: np.ndarray
    frequencies_hz: np.ndarray
    amplitude: np.ndarray
    window: str
    resolution_hz: float
    contact_loss_fraction: np.ndarray
    transient_periods: int
    status: Status
    message: str = ""


def result_from_dict(data: dict[str, Any]) -> AnalysisResult:
    """Rebuild any registered result from its ``to_dict()`` using the stored ``"type"``.

    Raises
    ------
    ResultFormatError
        ``data`` is not a dict, its ``"type"`` is not registered (its module
        not imported), or it does not rebuild (:meth:`AnalysisResult.from_dict`).
    """
    if not isinstance(data, dict):
        raise ResultFormatError(f"expected a result object, got {_kind(data)}")
    cls = RESULT_TYPES.get(data.get("type"))  # type: ignore[arg-type]
    if cls is None:
        raise ResultFormatError(f"result type: expected one of {tuple(RESULT_TYPES)}, got {data.get('type')!r}")
    return cls.from_dict(data)
