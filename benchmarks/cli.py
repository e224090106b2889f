"""``wagon-study bench``: the speed benchmarks of :mod:`benchmarks` (same options as ``python -m benchmarks``)."""

from __future__ import annotations

import argparse

from benchmarks.run import add_arguments, run


def register(subparsers: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    """Add ``bench``; it needs no preset or model options (the workloads fix them: paper preset, quarter model)."""
    p = subparsers.add_parser(
        "bench",
        help="run the benchmark workloads (brute force vs scipy, shooting, Exudyn contact cost, Lyapunov, "
        "parallel scaling, report); print the table and write it as JSON",
    )
    add_arguments(p)
    p.set_defaults(func=run)
