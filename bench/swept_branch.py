"""Can the chain take a swept side branch? (docs/control.md "Through the pipe network").

`t_junction_swept` with the robot started in the branch's plane (roll −90°: modules 1/3 toward
the branch, +y) and the branch's entry bend radius varied; the SimBackend directly (no ROS),
open loop: all drives at 0.1 m/s with the weight feed-forward, the SEAs holding their start
preload (``--sea-scale`` scales it), for ``--crawl`` s. Per case: where each module's centre
ended (world, m) and how far its axis turned toward the branch (yaw about world z, deg),
whether base_link ended in the branch, the largest wall normal force of the last second (a
wedged chain pushes the drives' stall force into the wall) and the crawl of the last second.
``--y-split``: the main pipe ends at the junction in a Y (the branch and its mirror image).

    python bench/swept_branch.py [--radii 0.2,0.3,0.4,0.6] [--rolls -90,-60] [--sea-scale 1]
        [--y-split]

Prints ONE JSON object. About 1 min per case at 240 Hz on this machine when idle.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np
import yaml

from crawler_bringup.sim_report import record
from crawler_model.config import resolve_config
from crawler_model.scenario import parse_scenario
from crawler_sim_bridge.backend import SimBackend


def scenario(radius_m: float, roll_deg: float, y_split: bool = False) -> Any:
    """t_junction_swept with the entry bend's radius and the robot's start roll replaced; with
    ``y_split`` the main pipe ends at the junction and a mirrored branch sweeps to −y (a Y)."""
    data = yaml.safe_load(resolve_config("scenarios/t_junction_swept.yaml").read_text())
    spec = data["scenario"]
    spec["robot"]["roll_deg"] = roll_deg
    branch = spec["branches"][0]
    for segment in branch["segments"]:
        if "bend" in segment:
            segment["bend"]["radius_m"] = radius_m
    if y_split:
        spec["pipe"]["segments"] = [{"straight": {"length_m": branch["at_m"]}}]
        mirror = yaml.safe_load(yaml.safe_dump(branch))
        mirror["segments"][0]["bend"]["toward"] = [0.0, -1.0, 0.0]
        spec["branches"].append(mirror)
    shape = "y" if y_split else "lateral"
    return parse_scenario(data, f"t_junction_swept_{shape}_r{radius_m:g}_roll{roll_deg:g}")


class _ScaledSea(SimBackend):
    sea_scale = 1.0

    @property
    def sea_hold_effort_nm(self) -> np.ndarray:
        return super().sea_hold_effort_nm * self.sea_scale


def run_case(radius_m: float, roll_deg: float, args: argparse.Namespace) -> dict[str, Any]:
    sc = scenario(radius_m, roll_deg, args.y_split)
    backend = _ScaledSea(sc, physics_hz=args.physics_hz)
    backend.sea_scale = args.sea_scale
    backend.start()
    try:
        record(backend, 0.5)
        rec = record(backend, args.crawl, speed_mps=0.1)
        positions, axes = backend.module_positions(), backend.module_axes()
        base = backend.read().pose.position
        in_branch = backend.world.locate(base)[0] is not sc.main
    finally:
        backend.stop()
    last = rec.window(rec.t_s[-1] - 1.0)
    return {
        "branch_bend_radius_m": radius_m,
        "roll_deg": roll_deg,
        "y_split": args.y_split,
        "sea_scale": args.sea_scale,
        "module_end_m": np.round(positions, 3).tolist(),
        "module_yaw_deg": [round(math.degrees(math.atan2(a[1], a[0])), 1) for a in axes],
        "base_link_in_branch": bool(in_branch),
        "max_normal_last_s_n": round(float(np.nanmax(rec.array("normal_n", last))), 1),
        "speed_last_s_mps": round(rec.speed_mps(rec.t_s[-1] - 1.0), 4),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radii", default="0.2,0.3,0.4,0.6", help="entry bend radii, m")
    parser.add_argument("--rolls", default="-90", help="start rolls, deg")
    parser.add_argument("--sea-scale", type=float, default=1.0)
    parser.add_argument(
        "--y-split", action="store_true", help="the main pipe ends in a Y of two swept branches"
    )
    parser.add_argument("--crawl", type=float, default=11.0, help="crawl time at 0.1 m/s, s")
    parser.add_argument("--physics-hz", type=float, default=240.0)
    args = parser.parse_args(argv)
    cases = [
        run_case(float(r), float(roll), args)
        for r in args.radii.split(",")
        for roll in args.rolls.split(",")
    ]
    print(json.dumps({"scenario": "t_junction_swept", "speed_mps": 0.1, "cases": cases}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
