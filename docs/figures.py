"""Regenerate the statics figures and print the comparison table of docs/statics.md.

    PYTHONPATH=src .venv/bin/python docs/figures.py

Writes docs/img/freebody.png (geometry, notation and the free-body solution for Ø75 mm,
vertical, μ = 0.7: `crawler_bringup.statics_plots.plot_freebody`) and
docs/img/stiffness_sweep.png (``omnicrawler stiffness --sweep``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crawler_bringup import cli
from crawler_bringup.statics_plots import plot_freebody
from crawler_model import geometry, statics
from crawler_model.config import RobotParams

IMG = Path(__file__).resolve().parent / "img"


def comparison_table(params: RobotParams) -> str:
    """Markdown table: both models at Ø75 mm vertical, μ = 0.7 and 0.55, beside the paper."""
    fmt = "| {} | {} | {} | {} | {} | {} |"
    rows = [
        fmt.format(
            "variant", "μ", "F1, F2, F3 [N]", "N1, N2, N3 [N]", "τ1..τ4 [Nm]", "k1..k4 [Nm/deg]"
        ),
        fmt.format(*["---"] * 6),
    ]
    k_paper = geometry.stiffness_from_torques(params, 0.075, statics.PAPER_TORQUES_NM)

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
                join(geometry.stiffness_from_torques(params, 0.075, envelope), 5),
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
    plot_freebody(params, IMG / "freebody.png")
    cli.main(["stiffness", "--sweep", "--plot", str(IMG / "stiffness_sweep.png")])
    print(comparison_table(params))


if __name__ == "__main__":
    main()
