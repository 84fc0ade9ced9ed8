"""The figures of the free-body statics model: :func:`plot_sweep` (``omnicrawler stiffness
--sweep --plot``) and :func:`plot_freebody`, the free-body diagram of docs/statics.md
(``docs/figures.py``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from crawler_bringup.figure_canvas import new_figure, save_figure
from crawler_model import geometry, statics
from crawler_model.config import RobotParams
from crawler_model.sweep import Sweep

FORCE_SCALE_M_PER_N = 0.012  # arrow length per newton in the free-body force panel


def plot_sweep(sw: Sweep, path: Path) -> Path:
    """Chart of joint torque (Nm) and stiffness (Nm/deg) vs pipe diameter (mm), one line per μ,
    one column per joint, with the paper's published Ø75 mm design for reference. Returns
    ``path``."""
    fig = new_figure((13.0, 6.5))
    axes = fig.subplots(2, 4, sharex=True, sharey="row")
    d_mm = sw.diameters_m * 1e3
    for j in range(4):
        top, bottom = axes[0, j], axes[1, j]
        for k, mu in enumerate(sw.mus):
            top.plot(d_mm, sw.torque_nm[:, k, j], label=f"μ = {mu:g}")
            bottom.plot(d_mm, sw.stiffness_nm_per_deg[:, k, j])
        top.plot(75.0, statics.PAPER_TORQUES_NM[j], "kx", label="paper, μ = 0.7")
        bottom.plot(75.0, statics.PAPER_STIFFNESS_NM_PER_DEG[j], "kx")
        top.set_title(f"J{j + 1}")
        bottom.set_xlabel("pipe diameter D [mm]")
        for ax in (top, bottom):
            ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("joint torque τ [Nm]")
    axes[1, 0].set_ylabel("spring stiffness k [Nm/deg]")
    axes[0, 0].legend(fontsize="small")
    fig.suptitle(
        f"Minimal joint torques and spring stiffness vs pipe diameter ({sw.model} model, "
        f"incline {sw.incline_deg:g}°, roll {sw.roll_deg:g}°, margin {sw.margin:g}; "
        "gaps = infeasible)"
    )
    return save_figure(fig, path)


def _draw_chain(ax: Any, params: RobotParams, ch: geometry.Chain) -> None:
    from matplotlib.patches import Rectangle

    d, length = params.module_diameter_m, params.module_length_m
    top = ch.module_ends[0, 0, 1]
    for x, name in ((ch.wall_x[0], "wall A"), (ch.wall_x[1], "wall B")):
        ax.axvline(x, color="0.3", lw=3)
        ax.text(x, top + 0.012, name, ha="center", fontsize=9)
    for i, ends in enumerate(ch.module_ends):
        x, bottom = ends[1]
        ax.add_patch(Rectangle((x - d / 2, bottom), d, length, fc="#cfe3f3", ec="#1f5f8b"))
        ax.text(
            x,
            bottom + length / 2,
            f"module {i + 1}",
            ha="center",
            va="center",
            rotation=90,
            fontsize=9,
        )
    for k in range(2):
        (x0, y0), (x1, y1) = ch.joints[2 * k], ch.joints[2 * k + 1]
        ax.plot([x0, x1], [y0, y1], color="#444", lw=5, solid_capstyle="round")
        ax.text((x0 + x1) / 2 + 0.004, (y0 + y1) / 2, f"link {k + 1}", fontsize=8, ha="left")
    for j, (x, y) in enumerate(ch.joints):
        ax.plot(x, y, "o", ms=7, mfc="white", mec="k", zorder=5)
        ax.text(
            x + (0.006 if x > 0 else -0.006),
            y,
            f"J{j + 1}",
            ha="left" if x > 0 else "right",
            va="center",
            fontsize=9,
            weight="bold",
        )
    ax.set_aspect("equal")
    ax.set_xlim(ch.wall_x[1] - 0.075, ch.wall_x[0] + 0.075)
    ax.set_ylim(-0.035, top + 0.03)
    ax.set_xlabel("x across the pipe [m]")
    ax.set_ylabel("y along the pipe axis [m]")


def _torque_arrow(ax: Any, centre: np.ndarray, positive: bool, color: str, label: str) -> None:
    from matplotlib.patches import FancyArrowPatch

    r = 0.011
    start, end = centre + np.array([r, 0.0]), centre + np.array([0.0, r])
    if not positive:
        start, end = end, start
    ax.add_patch(
        FancyArrowPatch(
            start,
            end,
            connectionstyle="arc3,rad=0.5",
            arrowstyle="-|>",
            mutation_scale=10,
            color=color,
            lw=1.5,
            zorder=6,
        )
    )
    ax.text(*(centre + np.array([r, r])), label, color=color, fontsize=8)


def _notation_panel(ax: Any, params: RobotParams, ch: geometry.Chain) -> None:
    _draw_chain(ax, params, ch)
    t1, t2 = ch.theta_deg
    j1, j2, j3, j4 = ch.joints
    wall_a = ch.wall_x[0]
    ax.text(
        0.0,
        -0.025,
        f"module axes at x = ±c, c = (D − d)/2 = {ch.offset_m * 1e3:.1f} mm",
        ha="center",
        fontsize=7,
        color="0.3",
    )
    notes = [
        (j1[1], f"J1: Δθ = θ1 − 90° = {t1 - 90:.1f}°"),
        (j2[1], f"J2: Δθ = θ2 = {t2:.1f}°"),
        (j3[1], f"J3: Δθ = θ2 = {t2:.1f}°"),
        (j4[1], f"J4: Δθ = θ1 − 90° = {t1 - 90:.1f}°"),
    ]
    for y, text in notes:
        ax.text(wall_a + 0.004, y, text, fontsize=7, color="#8b1f1f", va="center")
    ax.text(wall_a + 0.004, (j1[1] + j2[1]) / 2, f"(link 1 at {t2:.1f}° from x)", fontsize=7)
    ax.text(wall_a + 0.004, (j3[1] + j4[1]) / 2, f"(link 2 at {t1:.1f}° from x)", fontsize=7)
    for j, centre in enumerate(ch.joints):
        _torque_arrow(ax, centre, True, "#b35900", f"+τ{j + 1}")
    origin = np.array([ch.wall_x[1] - 0.06, 0.0])
    for tip, name in ((origin + np.array([0.0, 0.03]), "y"), (origin + np.array([0.03, 0.0]), "x")):
        ax.annotate("", tip, origin, arrowprops={"arrowstyle": "->"})
        ax.text(*(tip + 0.003), name, fontsize=9)
    ax.set_title(
        "Geometry and sign convention\n(+τj: moment of the body above Jj on the body "
        "below;\nccw = preload sense)",
        fontsize=9,
    )


def _force_panel(
    ax: Any, params: RobotParams, ch: geometry.Chain, r: statics.StaticsResult
) -> None:
    from matplotlib.patches import FancyArrowPatch

    _draw_chain(ax, params, ch)
    s = FORCE_SCALE_M_PER_N
    arrow = {"arrowstyle": "-|>", "mutation_scale": 10, "lw": 1.6, "zorder": 7}
    for i, ends in enumerate(ch.module_ends):
        wall = ch.wall_x[i]
        away = -np.sign(wall)
        for (_, y), n in zip(ends, r.normal_ends_n[i], strict=True):
            if n > 1e-6:
                tail = wall - away * n * s  # drawn pushing from outside the wall
                ax.add_patch(FancyArrowPatch((tail, y), (wall, y), color="#1f8b3a", **arrow))
                ax.text(tail, y + 0.006, f"{n:.2f} N", color="#1f8b3a", fontsize=7, ha="center")
        f = r.friction_n[i]
        yc = ends.mean(axis=0)[1]
        if abs(f) > 1e-6:
            ax.add_patch(FancyArrowPatch((wall, yc), (wall, yc + f * s), color="#8b1f1f", **arrow))
            ax.text(
                wall - away * 0.004,
                yc + f * s / 2,
                f"F{i + 1} = {f:.2f} N",
                color="#8b1f1f",
                fontsize=7,
                ha="left" if wall > 0 else "right",
                va="center",
            )
        w = params.module_mass_kg * params.gravity_mps2
        xc = ends[0][0]
        yw = yc + 0.045
        ax.add_patch(FancyArrowPatch((xc, yw), (xc, yw - w * s), color="0.35", **arrow))
        ax.text(xc + 0.003, yw, f"{w:.2f} N", color="0.35", fontsize=7)
    for j, centre in enumerate(ch.joints):
        tau = r.torque_nm[j]
        if abs(tau) > 1e-6:
            _torque_arrow(ax, centre, tau > 0, "#b35900", f"τ{j + 1} = {tau:.3f} Nm")
    ax.set_title(
        f"Free-body LP, Ø{ch.diameter_m * 1e3:.0f} mm vertical, μ = {r.case.mu:g}\n"
        f"green: wall normal forces on the modules (line contact = its two ends),\n"
        f"red: crawler force F, grey: weight; arrows {s * 1e3:.0f} mm/N",
        fontsize=9,
    )


def plot_freebody(params: RobotParams, path: Path) -> Path:
    """The two-panel free-body diagram of docs/statics.md: geometry and sign convention, and the
    free-body LP solution for the design pipe, vertical, μ = 0.7 (Agg backend)."""
    ch = geometry.chain(params, params.design_pipe_diameter_m)
    result = statics.solve(params, statics.PipeCase(params.design_pipe_diameter_m, 0.7))
    fig = new_figure((10.0, 7.5))
    left, right = fig.subplots(1, 2)
    _notation_panel(left, params, ch)
    _force_panel(right, params, ch, result)
    return save_figure(fig, path)
