"""The figure of ``omnicrawler envelope --plot``: :func:`plot_envelope`, the heat map of an
envelope result.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from crawler_bringup.envelope import OUTCOMES, Robot
from crawler_bringup.figure_canvas import new_figure, save_figure

ENVELOPE_COLOURS = dict(
    zip(OUTCOMES, ("#5cb85c", "#f0ad4e", "#d9534f", "#b8b8b8", "#404040"), strict=True)
)


def _margin_text(model: dict[str, Any]) -> str:
    margin = model["grip_margin"]
    if margin is None:
        return "—" if model["outcome"] == "refused" else "no eq."
    if margin == "inf" or margin >= 10.0:
        return "≥10"
    return f"{math.floor(100.0 * margin) / 100.0:.2f}"  # rounded down: 1.00 only if ≥ 1


def plot_envelope(result: dict[str, Any], path: Path) -> Path:
    """Heat map of an ``omnicrawler envelope`` result (its JSON dict): one panel per robot
    (rows) and (incline, roll) (columns), pipe diameter × true μ, coloured by what the run did,
    annotated with the free-body model's grip margin (true μ / holding μ; > 1 = the model
    predicts a hold), framed where the model predicts otherwise. Cells not run stay white.
    Returns ``path``."""
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Patch, Rectangle

    g = result["grid"]
    ds, mus, robots = g["diameters_mm"], g["mus"], g["robots"]
    columns = [(inc, roll) for inc in g["inclines_deg"] for roll in g["rolls_deg"]]
    cells = {
        (c["robot"], c["incline_deg"], c["roll_deg"], c["diameter_mm"], c["mu"]): c
        for c in result["cells"]
    }
    width = max(8.0, 1.1 + 0.62 * len(ds) * len(columns))
    fig = new_figure((width, 1.9 + 0.55 * len(mus) * len(robots)))
    axes = fig.subplots(len(robots), len(columns), squeeze=False, sharex=True, sharey=True)
    for row, robot in enumerate(robots):
        for col, (inc, roll) in enumerate(columns):
            ax = axes[row, col]
            image = np.ones((len(mus), len(ds), 3))
            for i, mu in enumerate(mus):
                for j, d in enumerate(ds):
                    cell = cells.get((robot, inc, roll, d, mu))
                    if cell is None:
                        continue
                    image[i, j] = to_rgb(ENVELOPE_COLOURS[cell["outcome"]])
                    colour = "white" if cell["outcome"] == "error" else "black"
                    ax.text(
                        j,
                        i,
                        _margin_text(cell["model"]),
                        ha="center",
                        va="center",
                        fontsize=7,
                        color=colour,
                    )
                    if cell["agrees"] is False:
                        ax.add_patch(
                            Rectangle((j - 0.45, i - 0.45), 0.9, 0.9, fill=False, lw=2.0, ec="k")
                        )
            ax.imshow(image, origin="lower", aspect="auto")
            ax.set_xticks(range(len(ds)), [f"{d:g}" for d in ds], fontsize=7)
            ax.set_yticks(range(len(mus)), [f"{mu:g}" for mu in mus], fontsize=7)
            if row == 0:
                ax.set_title(f"incline {inc:g}°, roll {roll:g}°", fontsize=8)
            if row == len(robots) - 1:
                ax.set_xlabel("D [mm]", fontsize=8)
            if col == 0:
                ax.set_ylabel(f"{Robot.parse(robot).label}\ntrue μ", fontsize=8)
    labels = {"falls": "falls or leaves the pipe"}
    handles = [Patch(fc=ENVELOPE_COLOURS[o], label=labels.get(o, o)) for o in OUTCOMES]
    handles.append(Patch(fill=False, ec="k", lw=2.0, label="free-body model predicts otherwise"))
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8)
    run = result["run"]
    fig.suptitle(
        f"omnicrawler envelope (simulation): hold {run['settle_s']:g} s, then climb at "
        f"{run['speed_mps']:g} m/s to {run['duration_s']:g} s, {run['physics_hz']:g} Hz\n"
        "colour: what the run did; number: free-body grip margin = true μ / holding μ "
        "(≥ 1: the model predicts a hold)",
        fontsize=9,
    )
    return save_figure(fig, path)
