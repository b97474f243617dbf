"""The benchmark contract: what `slung-eval bench` and `slung-bench` collect and print.

A benchmark is a function registered in the entry-point group `slung_env.benchmarks`
(pyproject.toml), called as `fn(quick=quick, progress=progress)`, that measures its cases side
by side in one process and returns one `BenchmarkTable`: already formatted cells, at least one
column a ratio to a baseline measured in the same run (speed is reported as ratios, never
asserted in a test). `quick=True` takes a few repeats and short runs (seconds each); the full
run is what docs/speed.md quotes.

The benchmarks live in `planners` and `slung_env`; this module finds them by entry point only
and never imports `planners` or `agents` (the layering of the README's Tour).

    tables = run_benchmarks(["world", "env"], quick=True, progress=False)
    print("\\n\\n".join(t.to_markdown() for t in tables))
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from importlib.metadata import EntryPoint, entry_points

ENTRY_POINT_GROUP = "slung_env.benchmarks"


@dataclass(frozen=True)
class BenchmarkTable:
    """One benchmark's result: a titled table of formatted cells.

    Parameters
    ----------
    name : the entry point's name, e.g. "integrators".
    title : one line saying what was measured.
    columns : the column headers; the ratio columns say their baseline ("time / Euler's").
    rows : one tuple of formatted cells per row, as many as `columns`.
    notes : what a reader needs besides the table: settings, missing optional rows.

    Lists are accepted and stored as tuples, so `BenchmarkTable(**table.to_dict())` rebuilds a
    table from its JSON.
    """

    name: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    notes: str = ""

    def __post_init__(self) -> None:
        for field in ("name", "title", "notes"):
            if not isinstance(getattr(self, field), str):
                raise TypeError(f"{field}: must be a str, got {getattr(self, field)!r}")
        if not self.name:
            raise ValueError("name: must not be empty")
        columns = tuple(self.columns)
        rows = tuple(tuple(row) for row in self.rows)
        if not columns:
            raise ValueError(f"{self.name}: columns: must not be empty")
        for i, row in enumerate(rows):
            if len(row) != len(columns):
                raise ValueError(
                    f"{self.name}: row {i} has {len(row)} cells for {len(columns)} columns"
                )
        for cell in (*columns, *(c for row in rows for c in row)):
            if not isinstance(cell, str):
                raise TypeError(f"{self.name}: cells must be formatted str, got {cell!r}")
            if "\n" in cell:
                raise ValueError(f"{self.name}: a cell must be one line, got {cell!r}")
        object.__setattr__(self, "columns", columns)
        object.__setattr__(self, "rows", rows)

    def to_markdown(self) -> str:
        """A `### title` line, the table (numeric columns right-aligned) and the notes."""

        def line(cells) -> str:
            return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

        align = [
            "---:" if self.rows and all(_numeric(row[j]) for row in self.rows) else "---"
            for j in range(len(self.columns))
        ]
        parts = [
            f"### {self.title}",
            "\n".join([line(self.columns), "|" + "|".join(align) + "|", *map(line, self.rows)]),
        ]
        if self.notes:
            parts.append(self.notes)
        return "\n\n".join(parts)

    def to_dict(self) -> dict:
        """JSON-ready: the fields, with lists for the tuples."""
        data = asdict(self)
        data["columns"] = list(self.columns)
        data["rows"] = [list(row) for row in self.rows]
        return data


def _numeric(cell: str) -> bool:
    """Whether a cell reads as a number: "1,234", "0.43", "471x", "4.2%", "3/60", or "-"."""
    text = cell.strip().removesuffix("x").removesuffix("%").replace(",", "")
    if text == "-":
        return True
    try:
        [float(part) for part in text.split("/")]
    except ValueError:
        return False
    return True


def available_benchmarks() -> dict[str, EntryPoint]:
    """The registered benchmarks by name, in the order the installed metadata lists them.

    Raises
    ------
    RuntimeError
        If two installed distributions register the same name.
    """
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in found and found[ep.name].value != ep.value:
            raise RuntimeError(
                f"benchmark {ep.name!r} is registered twice: {found[ep.name].value} and {ep.value}"
            )
        found[ep.name] = ep
    return found


def run_benchmarks(names: list[str] | None, quick: bool, progress: bool) -> list[BenchmarkTable]:
    """Run the named benchmarks (all registered ones for None), in the given order.

    Parameters
    ----------
    names : entry-point names in `slung_env.benchmarks`, or None for all.
    quick : a few repeats and short runs (seconds per benchmark) instead of the full run.
    progress : show the benchmarks' progress bars (stderr).

    Raises
    ------
    ValueError
        An unknown name (the message lists the registered ones), or an empty list.
    TypeError
        A benchmark that returns anything but a BenchmarkTable.
    RuntimeError
        A benchmark that fails to load or raises; the message names it, the original error is
        its cause.
    """
    registry = available_benchmarks()
    registered = ", ".join(registry) or "none (is the project installed? pip install -e .)"
    if names is None:
        names = list(registry)
    elif not names:
        raise ValueError(f"names: empty; None runs all registered benchmarks ({registered})")
    unknown = [n for n in names if n not in registry]
    if unknown:
        unknown_list = ", ".join(map(repr, unknown))
        raise ValueError(f"unknown benchmark(s) {unknown_list}; registered: {registered}")
    tables = []
    for name in names:
        ep = registry[name]
        try:
            table = ep.load()(quick=quick, progress=progress)
        except Exception as err:
            raise RuntimeError(f"benchmark {name!r} ({ep.value}) failed: {err!r}") from err
        if not isinstance(table, BenchmarkTable):
            raise TypeError(
                f"benchmark {name!r} ({ep.value}) returned {type(table).__name__}, "
                "expected a BenchmarkTable"
            )
        if table.name != name:
            raise ValueError(
                f"benchmark {name!r} ({ep.value}) returned a table named {table.name!r}"
            )
        tables.append(table)
    return tables
