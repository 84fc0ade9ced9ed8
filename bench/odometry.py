"""The odometry against the simulation's ground truth (docs/control.md "Odometry").

Each case is one ``omnicrawler run --json`` (the whole stack, the odometry node among it, SEAs
on, lockstep) whose report compares the odometry's last ``odom`` / ``odom/distance`` with the
ground truth at that stamp:

* ``vertical_acrylic``: climb 0.8 m at 0.1 m/s;
* ``bend_90``: start across the bend plane (roll 90°, the scenario with ``robot.roll_deg: 90``),
  roll alignment to 0°, then crawl 1 m at 0.1 m/s through the bend into the horizontal run;
* ``t_junction``: crawl 0.9 m at 0.1 m/s straight across the branch opening.

Prints ONE JSON object: per case the command, the true path length, the odometry's distance,
the error (m and % of the path length), the final position error and the run's verdict; the
target is ≤ 2 % of the distance travelled. ``--physics-hz`` / ``--rate`` are passed on (bridge
defaults otherwise: 1 kHz). Takes ~3 min on this machine at 1 kHz.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from crawler_model.config import resolve_config

TARGET_PCT = 2.0


def _bend_across(directory: Path) -> Path:
    """bend_90 with the robot started across the bend plane (roll 90°)."""
    data = yaml.safe_load(resolve_config("scenarios/bend_90.yaml").read_text())
    data["scenario"]["robot"]["roll_deg"] = 90.0
    data["scenario"]["description"] += " Started at roll 90° (across the bend plane)."
    path = directory / "bend_90_roll_90.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def cases(directory: Path) -> dict[str, list[str]]:
    """name -> the ``omnicrawler run`` arguments of each case."""
    return {
        "vertical_acrylic": [
            *("--scenario", "vertical_acrylic", "--settle", "0.5", "--duration", "8.5")
        ],
        "bend_90": [
            *("--scenario", str(_bend_across(directory)), "--roll-target-deg", "0"),
            *("--settle", "6.5", "--duration", "16.5"),
        ],
        "t_junction": ["--scenario", "t_junction", "--settle", "0.5", "--duration", "9.5"],
    }


def run_case(args: list[str]) -> dict:
    """One ``omnicrawler run --json``; its odometry figures. Raises RuntimeError if it fails."""
    command = [sys.executable, "-m", "crawler_bringup.cli", "run", *args, "--json"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=1800)
    if result.returncode != 0:
        raise RuntimeError(f"{shlex.join(command)}: exit {result.returncode}: {result.stderr}")
    report = json.loads(result.stdout)
    error, distance = report["odom_error_m"], report["odom_distance_m"]
    return {
        "command": shlex.join(["omnicrawler", "run", *args, "--json"]),
        "travelled_m": report["odom_travelled_m"],
        "truth_distance_m": round(distance - error, 6),
        "odom_distance_m": distance,
        "error_m": error,
        "error_pct": report["odom_error_pct"],
        "position_error_m": report["odom_position_error_m"],
        "position_error_pct": round(
            100 * report["odom_position_error_m"] / report["odom_travelled_m"], 3
        ),
        "verdict": report["verdict"],
        "faults": report["faults"],
        "wall_s": report["wall_time_s"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--physics-hz", help="passed to omnicrawler run")
    parser.add_argument("--rate", help="passed to omnicrawler run")
    parser.add_argument("--only", choices=("vertical_acrylic", "bend_90", "t_junction"))
    args = parser.parse_args(argv)
    extra = [
        a
        for flag, v in (("--physics-hz", args.physics_hz), ("--rate", args.rate))
        if v
        for a in (flag, v)
    ]
    t0 = time.perf_counter()
    out: dict = {"target_pct": TARGET_PCT, "cases": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, case in cases(Path(tmp)).items():
            if args.only in (None, name):
                out["cases"][name] = run_case(case + extra)
    out["within_target"] = all(c["error_pct"] <= TARGET_PCT for c in out["cases"].values())
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
