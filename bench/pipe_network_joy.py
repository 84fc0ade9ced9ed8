"""The operator's joy scripts through the bend, the swept junction and the pipe network (issue
13; docs/control.md "Through the pipe network"), each through the whole stack on ``sim`` and on
``can-emulated``.

Each run is one ``omnicrawler run --json --log BAG --joy-script ...`` (SEAs on, lockstep). From
the report: climbed (displacement along the route), peak, max slip, faults, verdict; from the
bag's ground truth (to measure only): where base_link ended (world, m), in which pipe (``main``
or ``branches[0]``) and how far along it, and the robot's roll about the pipe axis there, from
its IMU; from the bag's ``/diagnostics``: the phases of sea_torque_controller's branch release
(the operator's button), module 1's yaw j1 + j2 while it was armed (the release fires on its
rising crossing of ``release.trigger_deg``) and when and where (base_link) it let go, and
roll_alignment's phases
(the roll snap button) with their targets and errors.

    python bench/pipe_network_joy.py [--backends sim,can-emulated] [--only bend_90 ...]
        [--physics-hz 240 --rate 240] [--plots DIR] [--bags DIR]

Without ``--physics-hz`` / ``--rate`` the runs take ``omnicrawler run``'s defaults (1 kHz
physics, 200 Hz control). Prints ONE JSON object. About 14 min at 240 Hz on this 2-core machine
(with other work running).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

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
    "network_branch": ("pipe_network", "network_branch", 34.0),
}


def end_of_run(bag: Path, scenario: str) -> dict[str, Any]:
    """Where base_link ended (ground truth), in which pipe and how far along it, the IMU roll
    about that pipe's axis there, and the branch release (:func:`branch_release`)."""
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
        **branch_release(bag, data),
        "roll_alignments": roll_alignments(bag),
    }


def statuses(bag: Path, name_end: str) -> Iterator[tuple[float, dict[str, str]]]:
    """(stamp s, values) of each ``/diagnostics`` status whose name ends with ``name_end``."""
    with AnyReader([bag]) as reader:
        wanted = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _, raw in reader.messages(connections=wanted):
            msg = reader.deserialize(raw, conn.msgtype)
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            for status in msg.status:
                if status.name.endswith(name_end):
                    yield t, {kv.key: kv.value for kv in status.values}


def roll_alignments(bag: Path) -> list[dict[str, Any]]:
    """Each change of roll_alignment's phase on ``/diagnostics`` (the operator's roll snaps): sim
    time (s), phase, target and error (deg, as the node reported them)."""
    out: list[dict[str, Any]] = []
    for t, v in statuses(bag, "roll_alignment: alignment"):
        if not out or out[-1]["phase"] != v["phase"]:
            keys = ("phase", "target_deg", "error_deg")
            out.append({"t_s": round(t, 2), **{k: v[k] for k in keys}})
    return out


def branch_release(bag: Path, data: dict[str, Any]) -> dict[str, Any]:
    """The phases sea_torque_controller's ``torque control`` status reported for its branch
    release, in order, and the sim time (s) and base_link's position (m) at the first
    ``released``."""
    phases: list[str] = []
    released_s = holding_s = None
    for t, v in statuses(bag, "sea_torque_controller: torque control"):
        phase = v.get("branch_release")
        if phase is not None and (not phases or phases[-1] != phase):
            phases.append(phase)
            if phase == "released" and released_s is None:
                released_s = t
            if phase == "holding" and holding_s is None:
                holding_s = t
    out: dict[str, Any] = {"release_phases": phases, "released_s": released_s}
    if holding_s is not None:  # module 1's yaw (j1 + j2) while armed, up to the release
        t = data["t_s"]
        armed = (t >= holding_s) & (t <= (released_s if released_s is not None else t[-1]))
        yaw = np.degrees(data["joint"]["j1"]["position"] + data["joint"]["j2"]["position"])[armed]
        if yaw.size:  # the roll takes it down; module 1 turning in brings it back up
            low = int(yaw.argmin())
            out["armed_yaw_deg"] = {
                "first": round(float(yaw[0]), 1),
                "min": round(float(yaw[low]), 1),
                "peak_after_min": round(float(yaw[low:].max()), 1),
            }
    if released_s is not None:
        k = min(int(np.searchsorted(data["pose_t_s"], released_s)), len(data["pose_t_s"]) - 1)
        out["released_at_m"] = np.round(data["pose_m"][k], 4).tolist()
    return out


def run_one(name: str, backend: str, directory: Path, args: argparse.Namespace) -> dict[str, Any]:
    scenario, script, duration = RUNS[name]
    script_path = resolve_config(f"joy_scripts/{script}.yaml")
    bag = directory / f"bag_{name}_{backend}"
    command = [
        *("omnicrawler", "run", "--scenario", scenario, "--backend", backend),
        *("--duration", f"{duration:g}", "--joy-script", str(script_path), "--json"),
    ]
    for option, value in (("--physics-hz", args.physics_hz), ("--rate", args.rate)):
        if value is not None:
            command += [option, f"{value:g}"]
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
    parser.add_argument("--physics-hz", type=float, default=None, help="(the run's default)")
    parser.add_argument("--rate", type=float, default=None, help="(the run's default)")
    parser.add_argument("--plots", type=Path, default=None, help="write each run's --plot here")
    parser.add_argument("--bags", type=Path, default=None, help="keep each run's bag here")
    args = parser.parse_args(argv)
    out: dict[str, Any] = {"physics_hz": args.physics_hz, "rate_hz": args.rate, "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        bags = Path(tmp) if args.bags is None else args.bags
        bags.mkdir(parents=True, exist_ok=True)
        for name in args.only or RUNS:
            for backend in args.backends.split(","):
                out["runs"][f"{name}/{backend}"] = run_one(name, backend, bags, args)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
