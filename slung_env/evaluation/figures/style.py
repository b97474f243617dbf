"""The look shared by every figure: the Agg backend, PNG output, the controllers' colours.

`pyplot()` gives matplotlib.pyplot without a display; `save_figure` lays a figure out, writes
it and closes it; `controller_colour` gives each controller label one colour everywhere.
"""

from __future__ import annotations

import zlib
from pathlib import Path
from types import ModuleType

DPI = 120  # [dots per inch] readable on screen and in the report

# Fixed colours of the controllers that slung-eval registers (tab10); other labels get one
# of the remaining colours from a hash of the label, so a label keeps its colour everywhere.
_CONTROLLER_COLOURS = {
    "vi-ddp": "#1f77b4",  # blue
    "euler-ddp": "#d62728",  # red
    "ppo": "#2ca02c",  # green
    "reference": "#ff7f0e",  # orange: the reference follower (unoptimized, Sec. 7.1)
    "damping": "#9467bd",  # purple
    "distilled": "#17becf",  # cyan
    "acados-nmpc": "#8c564b",  # brown
}
_OTHER_COLOURS = ("#e377c2", "#bcbd22", "#7f7f7f")


def pyplot() -> ModuleType:
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path | str, dpi: int = DPI) -> Path:
    """Lay out, write `fig` to `path` (creating its folder) as PNG, and close it."""
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path


def controller_colour(label: str) -> str:
    """A fixed colour for a controller label: the same in every figure and every call.

    The project's controllers ("vi-ddp", "euler-ddp", "ppo", "reference", "damping",
    "distilled", "acados-nmpc") have their own colours; any other label gets one of the
    remaining colours, chosen from a CRC of the label (deterministic, so it does not depend on
    which other labels are plotted).
    """
    key = str(label).strip().lower()
    if key in _CONTROLLER_COLOURS:
        return _CONTROLLER_COLOURS[key]
    return _OTHER_COLOURS[zlib.crc32(key.encode()) % len(_OTHER_COLOURS)]
