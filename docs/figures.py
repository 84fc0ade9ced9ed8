"""Regenerate the statics figures and print the comparison table of docs/statics.md.

    PYTHONPATH=src .venv/bin/python docs/figures.py

Writes docs/img/freebody.png (geometry, notation and the free-body solution for Ø75 mm,
vertical, μ = 0.7) and docs/img/stiffness_sweep.png (``omnicrawler stiffness --sweep``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, Rectangle

from crawler_bringup import cli
from crawler_model import statics
from crawler_model.config import RobotParams

IMG = Path(__file__).resolve().parent / "img"
FORCE_SCALE_M_PER_N = 0.012  # arrow length per newton in the force panel


def _draw_chain(ax, params: RobotParams, ch: statics.Chain) -> None:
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


def _torque_arrow(ax, centre: np.ndarray, positive: bool, color: str, label: str) -> None:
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


def _notation_panel(ax, params: RobotParams, ch: statics.Chain) -> None:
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


def _force_panel(ax, params: RobotParams, ch: statics.Chain, r: statics.StaticsResult) -> None:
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


def freebody_figure(params: RobotParams, path: Path) -> None:
    """The two-panel free-body diagram."""
    ch = statics.chain(params, params.design_pipe_diameter_m)
    result = statics.solve(params, statics.PipeCase(params.design_pipe_diameter_m, 0.7))
    fig = Figure(figsize=(10.0, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2)
    _notation_panel(left, params, ch)
    _force_panel(right, params, ch, result)
    fig.savefig(path, dpi=110)


def comparison_table(params: RobotParams) -> str:
    """Markdown table: both models at Ø75 mm vertical, μ = 0.7 and 0.55, beside the paper."""
    fmt = "| {} | {} | {} | {} | {} | {} |"
    rows = [
        fmt.format(
            "variant", "μ", "F1, F2, F3 [N]", "N1, N2, N3 [N]", "τ1..τ4 [Nm]", "k1..k4 [Nm/deg]"
        ),
        fmt.format(*["---"] * 6),
    ]
    k_paper = statics.stiffness_from_torques(params, 0.075, statics.PAPER_TORQUES_NM)

    def join(values, digits):
        return ", ".join(f"{v:.{digits}f}" for v in values)

    rows.append(
        fmt.format(
            "paper, published",
            "0.7",
            "—",
            "—",
            join(statics.PAPER_TORQUES_NM, 4),
            join(statics.PAPER_STIFFNESS_NM_PER_DEG, 4) + f" (recomputed: {join(k_paper, 5)})",
        )
    )
    for mu in (0.7, 0.55):
        for model, preload_only, label in (
            ("paper", True, "paper, printed rows (LP)"),
            ("freebody", True, "free body (default, τ ≥ 0)"),
            ("freebody", False, "free body, either sign"),
        ):
            r = statics.solve(params, statics.PipeCase(0.075, mu), model, preload_only=preload_only)
            rows.append(
                fmt.format(
                    label,
                    mu,
                    join(r.friction_n, 3),
                    join(r.normal_n, 3),
                    join(r.torque_nm, 4),
                    join(r.stiffness_nm_per_deg, 5),
                )
            )
        envelope = orientation_envelope(params, mu)
        rows.append(
            fmt.format(
                "free body, envelope over incline 0–90°, roll 0–180°",
                mu,
                "—",
                "—",
                join(envelope, 4),
                join(statics.stiffness_from_torques(params, 0.075, envelope), 5),
            )
        )
    return "\n".join(rows)


def orientation_envelope(params: RobotParams, mu: float) -> np.ndarray:
    """Per-joint largest free-body torque (Nm) over inclines 0..90° and rolls 0..180°, Ø75 mm."""
    torques = [
        statics.solve(params, statics.PipeCase(0.075, mu, incline, roll)).torque_nm
        for incline in range(0, 91, 5)
        for roll in range(0, 181, 15)
    ]
    return np.max(np.array(torques), axis=0)


def main() -> None:
    params = RobotParams.from_yaml()
    IMG.mkdir(parents=True, exist_ok=True)
    freebody_figure(params, IMG / "freebody.png")
    cli.main(["stiffness", "--sweep", "--plot", str(IMG / "stiffness_sweep.png")])
    print(comparison_table(params))


if __name__ == "__main__":
    main()
