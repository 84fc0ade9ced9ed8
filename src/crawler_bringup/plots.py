"""Every figure of the project (matplotlib, the ``[plots]`` extra, imported when a figure is
drawn so that a hardware install without it still runs; Agg backend, no pyplot state).

* :func:`plot_climb`: a run's :class:`crawler_bringup.recorder.Recorder` (``omnicrawler run
  --plot``, the closed-loop harness, the sim report);
* :func:`plot_sweep`: ``omnicrawler stiffness --sweep --plot``;
* :func:`plot_freebody`: the free-body diagram of docs/statics.md (``docs/figures.py``);
* :func:`plot_envelope`: the heat map of ``omnicrawler envelope --plot``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from crawler_bringup.envelope import OUTCOMES, Robot
from crawler_bringup.recorder import Recorder
from crawler_model import geometry, statics
from crawler_model.config import RobotParams
from crawler_model.sweep import Sweep
from crawler_msgs_py.names import MODULES, PASSIVE_JOINTS, SEA_JOINTS

FORCE_SCALE_M_PER_N = 0.012  # arrow length per newton in the free-body force panel


def _figure(size_in: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: Path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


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
    fig = _figure((13.0, 8.0) if with_route else (9.0, 8.0))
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
    return _save(fig, path)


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


def plot_sweep(sw: Sweep, path: Path) -> Path:
    """Chart of joint torque (Nm) and stiffness (Nm/deg) vs pipe diameter (mm), one line per μ,
    one column per joint, with the paper's published Ø75 mm design for reference. Returns
    ``path``."""
    fig = _figure((13.0, 6.5))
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
    return _save(fig, path)


# ---------------------------------------------------------------------------------- free body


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
    fig = _figure((10.0, 7.5))
    left, right = fig.subplots(1, 2)
    _notation_panel(left, params, ch)
    _force_panel(right, params, ch, result)
    return _save(fig, path)


# ---------------------------------------------------------------------------------- envelope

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
    fig = _figure((width, 1.9 + 0.55 * len(mus) * len(robots)))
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
    return _save(fig, path)
