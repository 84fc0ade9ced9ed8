"""The sim's traction WARN against ground-truth slip: precision and recall over runs of the
shipped scenarios with and without SEAs, and with ``--mu`` variations that make some slip.

Per run, detected = a ``traction: slipping`` WARN in the report's ``faults``; ground truth = the
largest slip distance ∫|slip velocity| dt of any module within a sliding window of
``SLIP_WINDOW_S`` (1 s), from the recorded ground-truth contacts while the robot touches the
wall (total normal force ≥ 0.05 N). A run is a positive at a label threshold when that distance
exceeds it: 5 mm, and the WARN's own threshold ``SLIP_WARN_M`` (15 mm). Physics and loop at
``--hz`` (default 240 Hz, so every physics step is recorded). Prints one JSON object.

    python bench/slip_detector.py [--duration 3] [--hz 240]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from crawler_bringup.monitor import CONTACT_LOST_N
from crawler_bringup.plan import RunOptions
from crawler_bringup.run import execute
from crawler_sim_bridge.actuation import SLIP_WARN_M, SLIP_WINDOW_S
from crawler_sim_bridge.stdio import stdout_to_stderr

SCENARIOS = (
    "vertical_acrylic",
    "vertical_glossy",
    "horizontal",
    "bend_90",
    "t_junction",
    "diameter_step",
)
#: (scenario, sea, μ) beyond the shipped μ: vertical pipes near and below the springs' and the
#: SEA schedule's limits, a slippery horizontal pipe
MU_RUNS = (
    ("vertical_acrylic", "off", 0.65),
    ("vertical_acrylic", "off", 0.6),
    ("vertical_acrylic", "off", 0.5),
    ("vertical_glossy", "on", 0.5),
    ("vertical_glossy", "on", 0.45),
    ("vertical_glossy", "on", 0.4),
    ("horizontal", "on", 0.2),
)
LABELS_M = (0.005, SLIP_WARN_M)
WARN = "WARN: omnicrawler/sim_backend: traction: slipping"


def windowed_slip_m(t_s: np.ndarray, slip_mps: np.ndarray, normal_n: np.ndarray) -> float:
    """Largest ∫|slip| dt of any module within ``SLIP_WINDOW_S`` (m); samples (t_s in s, per
    module slip in m/s and normal force in N) without wall contact count no slip."""
    dt = np.diff(t_s, prepend=t_s[0])
    touching = normal_n.sum(axis=1) >= CONTACT_LOST_N
    slid = np.cumsum(np.abs(slip_mps) * (dt * touching)[:, None], axis=0)
    start = np.searchsorted(t_s, t_s - SLIP_WINDOW_S)
    return float((slid - np.where(start[:, None] > 0, slid[start - 1], 0.0)).max())


def run(scenario: str, sea: str, mu: float | None, duration_s: float, hz: float) -> dict[str, Any]:
    """One run: its ground-truth windowed slip (m), whether the WARN came, fell, max_slip_m."""
    opts = RunOptions(scenario, sea=sea, mu=mu, duration_s=duration_s, physics_hz=hz, rate_hz=hz)
    result = execute(opts)
    rec, report = result.monitor.recorder, result.report
    rows = rec.has("slip_mps")
    slip = windowed_slip_m(
        rec.array("t_s", rows), rec.array("slip_mps", rows), rec.array("normal_n", rows)
    )
    return {
        "scenario": scenario,
        "sea": sea,
        "mu": mu,
        "window_slip_mm": round(1000 * slip, 2),
        "warned": any(f.startswith(WARN) for f in report["faults"]),
        "fell": report["fell"],
        "max_slip_m": report["max_slip_m"],
    }


def scores(runs: list[dict[str, Any]], label_m: float) -> dict[str, Any]:
    """Precision and recall of ``warned`` against window slip > ``label_m`` (None: 0 / 0)."""
    truth = [r["window_slip_mm"] > 1000 * label_m for r in runs]
    warned = [r["warned"] for r in runs]
    tp = sum(t and w for t, w in zip(truth, warned, strict=True))
    fp = sum(w and not t for t, w in zip(truth, warned, strict=True))
    fn = sum(t and not w for t, w in zip(truth, warned, strict=True))
    return {
        "label_mm": round(1000 * label_m, 3),
        "tp": tp,
        "fp": fp,
        "fn": fn,
        "tn": len(runs) - tp - fp - fn,
        "precision": round(tp / (tp + fp), 3) if tp + fp else None,
        "recall": round(tp / (tp + fn), 3) if tp + fn else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="s per run")
    parser.add_argument("--hz", type=float, default=240.0, help="physics and loop rate, Hz")
    args = parser.parse_args()
    cases = [(s, sea, None) for s in SCENARIOS for sea in ("on", "off")] + list(MU_RUNS)
    with stdout_to_stderr():
        runs = [run(*case, args.duration, args.hz) for case in cases]
    print(
        json.dumps(
            {
                "warn_threshold_mm": 1000 * SLIP_WARN_M,
                "window_s": SLIP_WINDOW_S,
                "duration_s": args.duration,
                "hz": args.hz,
                "scores": [scores(runs, label) for label in LABELS_M],
                "runs": runs,
            }
        )
    )


if __name__ == "__main__":
    main()
