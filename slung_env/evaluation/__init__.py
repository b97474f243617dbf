"""Evaluation: studies of controllers x maneuvers x seeds x conditions, their metrics,
reports and benchmarks (`slung-eval`). Controllers and benchmarks are found through entry
points; this package never imports `planners` or `agents`.

study.py (what to run), runner.py (how, on which backend), trace.py and store.py (what is
written, crash-safe), metrics.py (per-episode scores on the truth), report.py with tables.py,
report_figures.py, document.py and csv_export.py (the report), paper_results.py (the paper's
numbers), figures/ (every figure), benchmarks.py (the benchmark contract), cli.py
(`slung-eval`).
"""
