"""Run the workloads, print the table and write the JSON: ``python -m benchmarks`` / ``wagon-study bench``.

Each workload runs in a fresh ``spawn`` process, so its peak memory
(``ru_maxrss``) is its own and not the maximum of everything before it. A
workload that raises is recorded as one "not available" row with the error;
the others still run.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import sys
import time
import traceback
from pathlib import Path

from benchmarks.core import (
    PeakMemory,
    Row,
    WorkloadOutcome,
    format_notes,
    format_table,
    report_dict,
    write_json,
)
from benchmarks.workloads import SCALES, WORKLOADS, Scale
from reports.cli_common import EXIT_USAGE, UsageError, check_positive
from reports.outputs import output_file

DEFAULT_OUT = "benchmarks.json"


def run_workload(number: int, scale: Scale) -> WorkloadOutcome:
    """Run workload ``number`` in this process (top level, so a spawned process can import it)."""
    name, fn = WORKLOADS[number]
    t0 = time.perf_counter()
    try:
        rows = tuple(fn(scale))
    except Exception as exc:  # noqa: BLE001 - a failed workload is reported in the table, the others go on
        last = traceback.extract_tb(exc.__traceback__)[-1]
        rows = (
            Row(workload=f"{number} {name}", unit="", baseline=None, baseline_label="", ours=None, ours_label="",
                ratio=None, ratio_meaning="", target=None,
                notes=f"error: {type(exc).__name__}: {exc} at {last.filename}:{last.lineno}"),
        )
    return WorkloadOutcome(number=number, name=name, rows=rows, wall_s=time.perf_counter() - t0,
                           memory=PeakMemory.now())


def _child(number: int, scale: Scale, conn) -> None:
    conn.send(run_workload(number, scale))
    conn.close()


def run_isolated(number: int, scale: Scale) -> WorkloadOutcome:
    """:func:`run_workload` in a fresh spawned process (its own peak memory)."""
    context = multiprocessing.get_context("spawn")
    receive, send = context.Pipe(duplex=False)
    proc = context.Process(target=_child, args=(number, scale, send))
    proc.start()
    send.close()
    try:
        outcome = receive.recv()
    except EOFError:
        outcome = None
    proc.join()
    if outcome is None:
        name = WORKLOADS[number][0]
        row = Row(workload=f"{number} {name}", unit="", baseline=None, baseline_label="", ours=None, ours_label="",
                  ratio=None, ratio_meaning="", target=None,
                  notes=f"error: the workload process exited with code {proc.exitcode} before reporting")
        outcome = WorkloadOutcome(number, name, (row,), 0.0, PeakMemory(0.0, 0.0))
    return outcome


def parse_only(text: str) -> list[int]:
    try:
        numbers = sorted({int(part) for part in text.split(",") if part.strip()})
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected workload numbers like 1,3,5, got {text!r}") from None
    bad = [n for n in numbers if n not in WORKLOADS]
    if bad or not numbers:
        raise argparse.ArgumentTypeError(f"workloads are {', '.join(map(str, WORKLOADS))}; got {text!r}")
    return numbers


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--smoke", action="store_true",
                        help="scaled-down workloads (seconds) to check that the benchmark runs; times mean nothing")
    parser.add_argument("--only", type=parse_only, default=None, metavar="N[,N...]",
                        help=f"run only these workloads (of {', '.join(map(str, WORKLOADS))})")
    parser.add_argument("--out", default=DEFAULT_OUT, metavar="FILE.json",
                        help=f"where the JSON is written (default {DEFAULT_OUT})")
    parser.add_argument("--report-timeout", default=None, metavar="S",
                        help="stop each 'wagon-study report' run of workload 6 after S seconds and report it as "
                        "not available (default 900)")
    parser.add_argument("--in-process", action="store_true",
                        help="run the workloads in this process (peak memory then accumulates across workloads)")


def run(args: argparse.Namespace) -> int:
    """Run the workloads and write the JSON; the output path is checked first (``UsageError`` naming ``out``)."""
    out_path = output_file(args.out)  # before the workloads: a bad path would otherwise fail after all of them
    scale_name = "smoke" if args.smoke else "full"
    scale = SCALES[scale_name]
    if args.report_timeout is not None:
        scale = dataclasses.replace(scale, report_timeout_s=check_positive(args.report_timeout, "report-timeout", "s"))
    numbers = args.only or list(WORKLOADS)
    outcomes: list[WorkloadOutcome] = []
    for number in numbers:
        print(f"workload {number}: {WORKLOADS[number][0]} ...", file=sys.stderr, flush=True)
        out = run_workload(number, scale) if args.in_process else run_isolated(number, scale)
        print(f"workload {number}: {out.wall_s:.1f} s", file=sys.stderr, flush=True)
        outcomes.append(out)
    print(format_table(outcomes))
    print()
    print(format_notes(outcomes))
    command = " ".join(["python -m benchmarks", *sys.argv[1:]]) if sys.argv else "python -m benchmarks"
    path = write_json(out_path, report_dict(outcomes, scale=scale_name, command=command))
    print(f"\nwritten: {Path(path)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
