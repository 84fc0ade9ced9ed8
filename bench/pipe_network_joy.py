"""The operator's joy scripts through the bend, the swept junction and the pipe network (issue
13; docs/control.md "Through the pipe network"), each through the whole stack on ``sim`` and on
``can-emulated``.

Each run is one ``omnicrawler run --json --log BAG --joy-script ...`` (SEAs on, lockstep). From
the report: climbed (displacement along the route), peak, max slip, faults, verdict; from the
bag's ground truth (to measure only): where base_link ended (world, m), in which pipe (``main``
or ``branches[0]``) and how far along it, and the robot's roll about the pipe axis there, from
its IMU.

    python bench/pipe_network_joy.py [--backends sim,can-emulated] [--only bend_90 ...]
        [--physics-hz 240 --rate 240] [--plots DIR]

Prints ONE JSON object. About 14 min at 240 Hz on this 2-core machine (with other work running).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from bend_posture import read_bag, roll_deg
from crawler_model.config import resolve_config
from crawler_model.pipes import PipeWorld
from crawler_model.scenario import load_scenario

#: name -> (scenario, joy script under config/joy_scripts, duration s)
RUNS = {
    "bend_90": ("pipe_bend_across", "bend_90_roll_through", 16.0),
    "t_junction_straight": ("t_junction_swept", "t_junction_straight", 12.0),
    "t_junction_branch": ("t_junction_swept", "t_junction_branch", 15.0),
    "network_straight": ("pipe_network", "network_straight", 26.5),
    "network_branch": ("pipe_network", "network_branch", 30.0),
}


def end_of_run(bag: Path, scenario: str) -> dict[str, Any]:
    """Where base_link ended (ground truth), in which pipe and how far along it, and the IMU
    roll about that pipe's axis there."""
    data = read_bag(bag)
    end = data["pose_m"][-1]
    sc = load_scenario(scenario)
    path, s, dist = PipeWorld(sc.paths).locate(end)
    return {
        "end_position_m": np.round(end, 4).tolist(),
        "end_pipe": "main" if path is sc.main else path.name,
        "end_along_pipe_m": round(float(s), 4),
        "end_off_axis_m": round(float(dist), 4),
        "end_roll_deg": round(roll_deg(data, scenario, data["pose_t_s"][-1]), 1),
    }


def run_one(name: str, backend: str, directory: Path, args: argparse.Namespace) -> dict[str, Any]:
    scenario, script, duration = RUNS[name]
    script_path = resolve_config(f"joy_scripts/{script}.yaml")
    bag = directory / f"bag_{name}_{backend}"
    command = [
        *("omnicrawler", "run", "--scenario", scenario, "--backend", backend),
        *("--duration", f"{duration:g}", "--joy-script", str(script_path)),
        *("--physics-hz", f"{args.physics_hz:g}", "--rate", f"{args.rate:g}", "--json"),
    ]
    if args.plots is not None:
        command += ["--plot", str(args.plots / f"{name}_{backend}.png")]
    exe = str(Path(sys.executable).with_name("omnicrawler"))
    proc = subprocess.run(
        [exe, *command[1:], "--log", str(bag)], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        return {"command": " ".join(command), "exit": proc.returncode, "stderr": proc.stderr[-800:]}
    report = json.loads(proc.stdout)
    return {
        "command": " ".join(command),
        **{k: report[k] for k in ("climbed_m", "peak_m", "max_slip_m", "fell", "faults")},
        **end_of_run(bag, scenario),
        "verdict": report["verdict"],
        "wall_time_s": report["wall_time_s"],
        "lockstep_stalls": report["lockstep_stalls"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backends", default="sim,can-emulated")
    parser.add_argument("--only", nargs="*", choices=sorted(RUNS), default=None)
    parser.add_argument("--physics-hz", type=float, default=240.0)
    parser.add_argument("--rate", type=float, default=240.0)
    parser.add_argument("--plots", type=Path, default=None, help="write each run's --plot here")
    args = parser.parse_args(argv)
    out: dict[str, Any] = {"physics_hz": args.physics_hz, "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only or RUNS:
            for backend in args.backends.split(","):
                out["runs"][f"{name}/{backend}"] = run_one(name, backend, Path(tmp), args)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
