"""A stand-in for a study plan and its store, for the metrics' tests: planned tasks as plain records, a store as a
dict from them to results (``comparison.study.metrics.ok_result`` patched to read it)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from comparison.study.config import Variant


@dataclass(frozen=True)
class Planned:
    """One planned task: what the metrics select on (``perturbation`` tells a floor's runs apart)."""

    variant: Variant
    role: str
    speed_kmh: float
    perturbation: int = 0


class StandInPlan:
    """``select`` and ``find`` of :class:`comparison.study.plan.StudyPlan` over ``tasks`` (case and model ignored)."""

    def __init__(self, tasks: Iterable[Planned]) -> None:
        self.tasks = list(tasks)

    def select(self, case, model, variant, role):
        return [t for t in self.tasks if t.variant == variant and t.role == role]

    def find(self, case, model, variant, role, speed):
        return next((t for t in self.select(case, model, variant, role) if t.speed_kmh == speed), None)


def read_from_dict(monkeypatch) -> None:
    """Make the metrics read a planned task's result from a dict store."""
    import comparison.study.metrics as mt

    monkeypatch.setattr(mt, "ok_result", lambda store, planned, cls: store.get(planned))
