"""The figure of a run: :func:`plot_climb` draws a :class:`crawler_bringup.recorder.Recorder`
(``omnicrawler run --plot``, the closed-loop harness, the sim report).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from crawler_bringup.figure_canvas import new_figure, save_figure
from crawler_bringup.recorder import Recorder
from crawler_msgs_py.names import MODULES, PASSIVE_JOINTS, SEA_JOINTS


def plot_climb(
    rec: Recorder,
    path: Path,
    title: str = "",
    *,
    commanded: tuple[float, float] | None = None,
    setpoints: Sequence[tuple[float, np.ndarray]] = (),
    route: np.ndarray | None = None,
) -> Path:
    """Axial displacement, per-module wall normal force and joint torques against time, one PNG.

    ``commanded`` = (speed m/s, from s) adds the commanded displacement line from the position at
    that time on. The torque panel shows the applied joint torques (ground truth) with the SEA
    estimates dotted when the record has them, else the joint-state efforts; ``setpoints``
    ((from s, J2/J3 Nm), in time order) are drawn dashed. ``route`` (N×3 world positions of
    base_link, m) adds a side view (x–z) and a top view (x–y) of the path it took. Returns
    ``path``.
    """
    with_route = route is not None and len(route) > 0
    fig = new_figure((13.0, 8.0) if with_route else (9.0, 8.0))
    if with_route:
        axes = fig.subplot_mosaic(
            [["x", "side"], ["n", "side"], ["t", "top"]], width_ratios=[2.0, 1.0]
        )
        ax_x, ax_n, ax_t = axes["x"], axes["n"], axes["t"]
        ax_n.sharex(ax_x)
        ax_t.sharex(ax_x)
        _route_panels(axes["side"], axes["top"], np.asarray(route))
    else:
        ax_x, ax_n, ax_t = fig.subplots(3, 1, sharex=True)
    rows = rec.has("axial_m")
    t, x = rec.array("t_s", rows), rec.array("axial_m", rows)
    if t.size:
        ax_x.plot(t, x, label="ground truth")
        if commanded is not None:
            speed_mps, from_s = commanded
            t0 = max(t[0], from_s)
            line = float(np.interp(t0, t, x)) + speed_mps * np.maximum(t - t0, 0.0)
            ax_x.plot(t, line, "--", label="commanded")
        normal = rec.array("normal_n", rows)
        for i, name in enumerate(MODULES):
            ax_n.plot(t, normal[:, i], label=name)
    truth = bool(rec.has("joint_torque_nm").any())
    column = "joint_torque_nm" if truth else "joint_effort_nm"
    rows = rec.has(column)
    t = rec.array("t_s", rows)
    if t.size:
        torque = rec.array(column, rows)
        for j, name in enumerate(PASSIVE_JOINTS):
            ax_t.plot(t, torque[:, j], label=name)
        if truth:
            est = rec.sea_torque_nm(rows)
            for k in range(len(SEA_JOINTS)):
                label = None if k else "SEA encoder estimates"
                ax_t.plot(t, est[:, k], ls=":", color="grey", label=label)
        if setpoints:
            times = [max(ts, t[0]) for ts, _ in setpoints] + [t[-1]]
            values = np.array([sp for _, sp in setpoints])
            for k in range(len(SEA_JOINTS)):
                ax_t.step(
                    times,
                    [*values[:, k], values[-1, k]],
                    "--",
                    where="post",
                    color="k",
                    lw=0.8,
                    label="J2/J3 setpoints" if k == 0 else None,
                )
    ax_x.set_ylabel("axial displacement [m]")
    ax_n.set_ylabel("wall normal force [N]")
    ax_t.set_ylabel("joint torque [Nm]")
    ax_t.set_xlabel("sim time [s]")
    for ax in (ax_x, ax_n, ax_t):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def _route_panels(side: Any, top: Any, route: np.ndarray) -> None:
    """The path of base_link (world, m) seen from the side (x–z) and from above (x–y)."""
    for ax, k, name in ((side, 2, "z"), (top, 1, "y")):
        ax.plot(route[:, 0], route[:, k], lw=1.5, label="base_link (ground truth)")
        ax.plot(*route[0, [0, k]], "o", color="g", label="start")
        ax.plot(*route[-1, [0, k]], "s", color="r", label="end")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("world x [m]")
        ax.set_ylabel(f"world {name} [m]")
        ax.grid(True, alpha=0.3)
    side.set_title("route, side view (x–z)", fontsize="medium")
    top.set_title("route, top view (x–y)", fontsize="medium")
    side.legend(fontsize="small", loc="best")
