"""Every result type of the project is registered for the JSON round trip, and each one round-trips.

The store trusts an entry only when :func:`comparison.dynamics.results.result_from_dict` rebuilds it
(comparison/pipeline/store.py), so a result class that is not in ``RESULT_TYPES``, or whose fields do
not survive ``to_dict`` -> JSON -> ``result_from_dict``, would make its stored entries read as corrupt
and be recomputed on every run. The classes are found by walking the project's packages, not listed
here, so a new result type is covered the day it is written.
"""

from __future__ import annotations

import dataclasses
import importlib
import itertools
import json
import math
import pkgutil
import types
import typing
from pathlib import Path

import numpy as np
import pytest

from comparison.dynamics.results import RESULT_TYPES, AnalysisResult, result_from_dict
from wagon.model import Status

ROOT = Path(__file__).resolve().parents[1]
#: The project's packages (pyproject.toml's setuptools include); test stand-ins are not project types.
PROJECT = ("wagon", "reference_ode", "mbs_models", "comparison", "reports", "benchmarks")


def _import_project() -> list[str]:
    """Import every module of the project (so every result class defines itself); ``__main__`` modules run."""
    names = []
    for package in PROJECT:
        pkg = importlib.import_module(package)
        for info in pkgutil.walk_packages(pkg.__path__, prefix=f"{package}."):
            if info.name.rsplit(".", 1)[-1] == "__main__":
                continue  # `python -m` entry points run when imported
            importlib.import_module(info.name)
            names.append(info.name)
    return names


def _subclasses(cls: type) -> list[type]:
    out = []
    for sub in cls.__subclasses__():
        out += [sub, *_subclasses(sub)]
    return out


_import_project()
PROJECT_RESULTS = sorted(
    {c for c in _subclasses(AnalysisResult) if c.__module__.split(".")[0] in PROJECT},
    key=lambda c: (c.__module__, c.__qualname__),
)


def _name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


# -- representative values ------------------------------------------------------------------------

#: Floats that stress the encoding: non-finite (stored as strings), signed zero, subnormal-adjacent,
#: a value with no short decimal form, a huge one.
FLOATS = (math.nan, math.inf, -math.inf, -0.0, 1.0 / 3.0, 5e-324, -2.5e300, 0.1 + 0.2)


def _arrays():
    """Arrays of every kind a result holds, in turn: 2-D float with NaN/inf, complex with NaN parts, int, empty."""
    rng = np.random.default_rng(9)
    while True:
        a = rng.standard_normal((3, 4))
        a[0, 1], a[2, 3], a[1, 0] = math.nan, math.inf, -0.0
        yield a
        z = rng.standard_normal(5) + 1j * rng.standard_normal(5)
        z[1] = complex(math.nan, 2.0)
        z[3] = complex(-math.inf, -0.0)
        yield z
        yield np.array([-3, 0, 7, 2**40], dtype=np.int64)
        yield np.zeros(0)
        yield np.array([True, False, True])


class _Values:
    """A supply of field values, cycling so that fields of one type get different representatives."""

    def __init__(self) -> None:
        self.floats = itertools.cycle(FLOATS)
        self.ints = itertools.cycle((3, -1, 0, 2**40))
        self.bools = itertools.cycle((True, False))
        self.statuses = itertools.cycle(tuple(Status))
        self.strs = itertools.cycle(("", 'a "quoted", unicode text: µ, ≤ 1e-6 m/s²', "line\nbreak"))
        self.arrays = _arrays()


def build(cls: type[AnalysisResult], optional_none: bool, values: _Values | None = None) -> AnalysisResult:
    """One instance of ``cls`` with a value for every field (nested results built in turn).

    ``optional_none``: fields typed ``X | None`` hold ``None`` (else an ``X``).
    """
    values = values or _Values()
    hints = typing.get_type_hints(cls)
    kwargs = {f.name: _value(hints[f.name], f"{_name(cls)}.{f.name}", optional_none, values)
              for f in dataclasses.fields(cls)}
    for name, dims in cls.array_shapes.items():  # the documented shapes, which from_dict checks
        kwargs[name] = _shaped(kwargs[name], dims)
    return cls(**kwargs)


#: Sizes of the named dimensions of the shaped fields (``"2x"`` is twice ``x``): small, and distinct, so that
#: an array filled in the wrong order would not pass by symmetry.
DIM_SIZES = {"n_dof": 2, "n_wheels": 3}
OTHER_DIM_SIZE = 5


def _shaped(a: np.ndarray, dims: tuple[str, ...]) -> np.ndarray:
    """``a``'s values (and dtype), cycled into the shape ``dims`` names; an empty ``a`` stays empty."""
    if a.size == 0:
        return a
    shape = tuple((2 if d.startswith("2") else 1) * DIM_SIZES.get(d.removeprefix("2"), OTHER_DIM_SIZE) for d in dims)
    return np.resize(a.ravel(), shape)


def _value(hint, where: str, optional_none: bool, values: _Values):
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        inner = [a for a in args if a is not type(None)]
        if type(None) in args and optional_none:
            return None
        assert len(inner) == 1, f"{where}: a union of {inner} has no single encoding"
        return _value(inner[0], where, optional_none, values)
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_value(args[0], where, optional_none, values) for _ in range(2))
        return tuple(_value(a, where, optional_none, values) for a in args)
    if hint is np.ndarray:
        return next(values.arrays)
    if hint is Status:
        return next(values.statuses)
    if hint is float:
        return next(values.floats)
    if hint is bool:
        return next(values.bools)
    if hint is int:
        return next(values.ints)
    if hint is str:
        return next(values.strs)
    if isinstance(hint, type) and issubclass(hint, AnalysisResult):
        return build(hint, optional_none, values)
    raise AssertionError(f"{where}: no representative value for a field of type {hint!r}")


# -- the tests ------------------------------------------------------------------------------------


def test_the_project_has_the_result_types_its_store_reads():
    # the walk found the analyses' and the runners' results (a broken walk would make the tests below vacuous)
    found = {c.__qualname__ for c in PROJECT_RESULTS}
    assert {"OrbitResult", "LyapunovResult", "BruteForceResult", "SignalsResult", "OrbitPoint",
            "StaticModesResult", "SettlingResult"} <= found, found


@pytest.mark.parametrize("cls", PROJECT_RESULTS, ids=_name)
def test_every_result_type_is_registered(cls):
    assert cls.result_type, f"{_name(cls)} has no result_type: it is not registered for the JSON round trip"
    registered = RESULT_TYPES.get(cls.result_type)
    assert registered is cls, (
        f"{_name(cls)}: RESULT_TYPES[{cls.result_type!r}] is {registered and _name(registered)}, not the class"
    )


def test_every_registered_type_is_a_project_class():
    strays = [f"{t}: {_name(c)}" for t, c in RESULT_TYPES.items()
              if c.__module__.split(".")[0] in PROJECT and c not in PROJECT_RESULTS]
    assert not strays, strays


@pytest.mark.parametrize("optional_none", [False, True], ids=["optionals-set", "optionals-none"])
@pytest.mark.parametrize("cls", PROJECT_RESULTS, ids=_name)
def test_every_result_type_round_trips_through_json(cls, optional_none):
    x = build(cls, optional_none)
    text = json.dumps(x.to_dict(), allow_nan=False)  # strict JSON: no NaN/inf literals
    back = result_from_dict(json.loads(text))
    assert type(back) is cls, f"{_name(cls)} came back as {_name(type(back))}"
    assert back == x, f"{_name(cls)} does not round-trip: " + "; ".join(
        f.name for f in dataclasses.fields(cls) if not _same(getattr(back, f.name), getattr(x, f.name)))
    # and the comparison can tell results apart (else the assertion above could not fail)
    f = next(f for f in dataclasses.fields(cls) if typing.get_type_hints(cls)[f.name] is Status)
    other = dataclasses.replace(x, **{f.name: next(s for s in Status if s is not getattr(x, f.name))})
    assert other != x


def _same(a, b) -> bool:
    """Field equality for the failure message: arrays by dtype, shape and values (NaN equal to NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def test_a_nested_result_array_keeps_its_dtype_shape_and_bits():
    from comparison.pipeline.runners import OrbitPoint

    x = build(OrbitPoint, optional_none=False)
    back = result_from_dict(json.loads(json.dumps(x.to_dict(), allow_nan=False)))
    for name in ("poincare_state", "monodromy", "multipliers"):
        a, b = getattr(x.orbit, name), getattr(back.orbit, name)
        # bit for bit: -0.0 keeps its sign, the shortest repr reads back the same double
        assert (a.dtype, a.shape, a.tobytes()) == (b.dtype, b.shape, b.tobytes()), name
