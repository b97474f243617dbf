"""The benchmark contract: every registered benchmark returns a BenchmarkTable with its ratio."""

from __future__ import annotations

import json
import subprocess
import sys
from importlib.metadata import EntryPoint

import pytest

from planners import crocoddyl_problem
from planners import guidance_bench as planners_bench  # the tests may; slung_env's bench.py may not
from slung_env.evaluation import benchmarks as bench
from slung_env.evaluation.benchmarks import BenchmarkTable, available_benchmarks, run_benchmarks

# The ratio column of each registered benchmark, and the baseline row that reads 1.00 in it.
RATIO = {
    "integrators": "time / Euler's",
    "guidance": "time / crocoddyl's",
    "world": "speed / 5 segments'",
    "detector": "time / ours (full frame)",
    "env": "speed / true's",
    "vector": "speed / single env's",
    "training": "speed / sync's",
}


def fake_benchmarks(**values: str) -> dict[str, EntryPoint]:
    """Entry points named as given, pointing at functions of this module."""
    return {
        name: EntryPoint(name, f"{__name__}:{fn}", bench.ENTRY_POINT_GROUP)
        for name, fn in values.items()
    }


def returns_rows(quick: bool, progress: bool) -> list:
    return [("a", "1.00")]


def raises(quick: bool, progress: bool) -> BenchmarkTable:
    raise ZeroDivisionError("boom")


def test_every_registered_benchmark_is_in_the_ratio_list():
    assert set(available_benchmarks()) == set(RATIO)


@pytest.fixture(scope="module")
def quick_tables() -> dict[str, BenchmarkTable]:
    return {t.name: t for t in run_benchmarks(None, quick=True, progress=False)}


@pytest.mark.parametrize("name", sorted(RATIO))
def test_quick_run_returns_a_table_with_its_ratio(quick_tables, name):
    table = quick_tables[name]
    assert isinstance(table, BenchmarkTable) and table.rows
    assert all(len(row) == len(table.columns) for row in table.rows)
    ratio = [row[table.columns.index(RATIO[name])] for row in table.rows]
    if name == "guidance" and "crocoddyl not installed" in table.notes:
        assert set(ratio) == {"-"} and "1.00" in [
            row[table.columns.index("time / VI-DDP's")] for row in table.rows
        ]
    else:
        assert "1.00" in ratio  # the baseline, measured beside the others
    markdown = table.to_markdown()
    assert markdown.startswith(f"### {table.title}\n\n| ")
    assert len([ln for ln in markdown.splitlines() if ln.startswith("|")]) == 2 + len(table.rows)
    assert BenchmarkTable(**json.loads(json.dumps(table.to_dict()))) == table


def test_guidance_without_crocoddyl_says_so(monkeypatch):
    monkeypatch.setattr(crocoddyl_problem, "crocoddyl_available", lambda: False)
    table = planners_bench.guidance_table(quick=True, progress=False)
    assert "crocoddyl not installed" in table.notes
    assert not any(row[1].startswith("crocoddyl") for row in table.rows)
    assert {row[table.columns.index(RATIO["guidance"])] for row in table.rows} == {"-"}


def test_unknown_name_lists_the_registered_ones():
    with pytest.raises(ValueError, match=r"'nope'; registered: ") as info:
        run_benchmarks(["world", "nope"], quick=True, progress=False)
    assert all(name in str(info.value) for name in RATIO)


def test_wrong_return_type_is_a_type_error(monkeypatch):
    monkeypatch.setattr(bench, "available_benchmarks", lambda: fake_benchmarks(bad="returns_rows"))
    with pytest.raises(TypeError, match=r"'bad' \(.*returns_rows\) returned list"):
        run_benchmarks(None, quick=True, progress=False)


def test_a_failing_benchmark_raises_with_its_name(monkeypatch):
    monkeypatch.setattr(bench, "available_benchmarks", lambda: fake_benchmarks(broken="raises"))
    with pytest.raises(RuntimeError, match=r"'broken'.*boom") as info:
        run_benchmarks(["broken"], quick=True, progress=False)
    assert isinstance(info.value.__cause__, ZeroDivisionError)


def test_a_row_must_match_the_columns():
    with pytest.raises(ValueError, match="row 1 has 1 cells for 2 columns"):
        BenchmarkTable("x", "X", ("a", "b"), (("1", "2"), ("3",)))
    with pytest.raises(TypeError, match="formatted str"):
        BenchmarkTable("x", "X", ("a",), ((1.0,),))


def test_markdown_right_aligns_numeric_columns_and_ends_with_the_notes():
    table = BenchmarkTable(
        "x", "A title", ("case", "rate", "ratio"), (("a b", "1,234", "0.5x"), ("c", "-", "3/60")),
        notes="crocoddyl not installed: its rows are missing",
    )  # fmt: skip
    assert table.to_markdown().splitlines() == [
        "### A title",
        "",
        "| case | rate | ratio |",
        "|---|---:|---:|",
        "| a b | 1,234 | 0.5x |",
        "| c | - | 3/60 |",
        "",
        "crocoddyl not installed: its rows are missing",
    ]


def test_the_contract_imports_neither_planners_nor_agents():
    code = (
        "import sys, slung_env.evaluation.benchmarks; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'planners', 'agents'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_slung_eval_bench_prints_and_writes_the_tables(tmp_path, capsys):
    from slung_env.evaluation.cli import main

    out = tmp_path / "bench.md"
    assert main(["bench", "world", "--quick", "--no-progress", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "speed / 5 segments'" in printed and out.read_text().strip() == printed.strip()
    with pytest.raises(SystemExit):
        main(["bench", "wrold"])
    assert "registered" in capsys.readouterr().err
