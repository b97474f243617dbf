"""episodes.csv: every finished episode's row, one column per metric or condition."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence


def episodes_csv(rows: Sequence[Mapping]) -> str:
    """The rows as CSV, columns in order of first appearance (tracebacks left out)."""
    columns = list(dict.fromkeys(k for r in rows for k in r if k != "error"))
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(columns)
    for r in rows:
        cells = [r.get(c, "") for c in columns]
        writer.writerow([json.dumps(c) if isinstance(c, dict) else c for c in cells])
    return buffer.getvalue()
