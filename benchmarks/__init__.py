"""Speed benchmarks: ``python -m benchmarks [--smoke] [--only 1,3] [--out FILE.json] [--report-timeout S]``.

Modules: :mod:`benchmarks.workloads` (the workloads and their sizes),
:mod:`benchmarks.baseline` (scipy DOP853 on a plain-Python right-hand side),
:mod:`benchmarks.core` (rows, targets, table, JSON), :mod:`benchmarks.run`
(the entry point), :mod:`benchmarks.cli` (``wagon-study bench``).
"""
