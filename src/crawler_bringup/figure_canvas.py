"""The canvas every figure of the project is drawn on: a matplotlib Figure on the Agg backend,
no pyplot state. matplotlib is the ``[plots]`` extra, imported when a figure is drawn so that a
hardware install without it still runs. The figures: :mod:`crawler_bringup.climb_plot`,
:mod:`crawler_bringup.statics_plots`, :mod:`crawler_bringup.envelope_plot`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def new_figure(size_in: tuple[float, float]) -> Any:
    """An empty figure of ``size_in`` (width, height in inches), constrained layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Any, path: Path) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, 110 dpi), creating its directory;
    returns ``path``."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out
