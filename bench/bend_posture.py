"""The posture through the 90° bend: joint torques against the 1 Nm limit and the actuators'
energy, zig-zag plane aligned with the bend plane vs across it (docs/control.md "The posture
through the bend").

Each case is one ``omnicrawler run --json --log BAG`` (the whole stack, SEAs on, lockstep) of
``pipe_bend_across`` (bend_90 with a 1.0 m horizontal run) started at roll 0° (aligned: the
zig-zag plane in the bend plane) or 90° (across), crawling at 0.1 m/s after a 1 s settle for
``--crawl`` s. From the bag (what the robot measured, ``joint_states``; ground truth only for the
position along the pipe, to line the runs up):

* the largest |τ1..τ4| (J1/J4 spring torques, J2/J3 SEA spring estimates) against the 1 Nm limit
  (the SEA motors' stall torque, robot.yaml), over the run and while the chain is in the bend;
* the energy the actuators put in, ∫ Σ max(τ ω, 0) dt over the six drives, three roll joints
  and the two SEA motors (each joint's effort × velocity; braking is not credited back), over
  the crawl and while the chain is in the bend, and per metre.

    python bench/bend_posture.py [--physics-hz 240 --rate 240] [--plot docs/img/bend_posture.png]

Prints ONE JSON object. About 1.5 min at 240 Hz.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.highlevel import AnyReader

from crawler_model.config import resolve_config
from crawler_model.pipes import PipeWorld
from crawler_model.scenario import load_scenario
from crawler_msgs_py.messages import roll_about_axis

TORQUE_LIMIT_NM = 1.0  # the SEA motors' stall torque at the gearbox output (robot.yaml `sea`)
HALF_CHAIN_M = 0.27  # base_link (module 2's centre) to module 1's front / module 3's back, ≈
PASSIVE = ("j1", "j2", "j3", "j4")
DRIVES = tuple(f"m{i}_drive_{s}" for i in (1, 2, 3) for s in ("left", "right"))
ROLLS = ("m1_roll", "m2_roll", "m3_roll")
SEA_MOTORS = ("j2_sea_motor", "j3_sea_motor")
GROUPS = {"drives": DRIVES, "roll": ROLLS, "sea_motors": SEA_MOTORS}


def read_bag(bag: Path) -> dict[str, Any]:
    """``joint_states`` (``t_s``; per joint name position / velocity / effort arrays), the
    ground-truth position of base_link (``pose_t_s``, ``pose_m`` N×3) and the IMU orientation
    (``imu_t_s``, ``imu_xyzw`` N×4) of a run's bag."""
    t, pos, vel, eff, names = [], [], [], [], None
    pose_t, pose, imu_t, imu = [], [], [], []
    topics = ("joint_states", "ground_truth/pose", "imu")
    with AnyReader([bag]) as reader:
        wanted = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=wanted):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            if conn.topic == "joint_states":
                names = list(msg.name)
                t.append(stamp)
                pos.append(msg.position)
                vel.append(msg.velocity)
                eff.append(msg.effort)
            elif conn.topic == "imu":
                o = msg.orientation
                imu_t.append(stamp)
                imu.append((o.x, o.y, o.z, o.w))
            else:
                p = msg.pose.position
                pose_t.append(stamp)
                pose.append((p.x, p.y, p.z))
    assert names is not None, f"{bag}: no joint_states"
    cols = {n: i for i, n in enumerate(names)}
    arr = {k: np.array(v) for k, v in (("position", pos), ("velocity", vel), ("effort", eff))}
    return {
        "t_s": np.array(t),
        "joint": {n: {k: a[:, i] for k, a in arr.items()} for n, i in cols.items()},
        "pose_t_s": np.array(pose_t),
        "pose_m": np.array(pose),
        "imu_t_s": np.array(imu_t),
        "imu_xyzw": np.array(imu),
    }


def roll_deg(data: dict[str, Any], scenario: str, at_s: float) -> float:
    """The IMU roll (deg) about the axis of the pipe where base_link is at ``at_s`` (s)."""
    world = PipeWorld(load_scenario(scenario).paths)
    k = min(int(np.searchsorted(data["pose_t_s"], at_s)), len(data["pose_t_s"]) - 1)
    path, s, _ = world.locate(data["pose_m"][k])
    i = min(int(np.searchsorted(data["imu_t_s"], at_s)), len(data["imu_t_s"]) - 1)
    return math.degrees(roll_about_axis(tuple(data["imu_xyzw"][i]), path.frame_at(s)[1]))


def positive_work_j(data: dict[str, Any], joints: tuple[str, ...], mask: np.ndarray) -> float:
    """∫ Σ max(τ ω, 0) dt over ``joints`` for the samples in ``mask``, J."""
    t = data["t_s"]
    dt = np.diff(t, prepend=t[0])
    power = sum(
        np.maximum(data["joint"][j]["effort"] * data["joint"][j]["velocity"], 0.0) for j in joints
    )
    return float(np.sum((power * dt)[mask]))


def along_pipe_m(data: dict[str, Any], scenario: str) -> np.ndarray:
    """Arc length of base_link along the main pipe at each joint_states stamp, m."""
    main = load_scenario(scenario).main
    s = np.array([main.project(p)[0] for p in data["pose_m"]])
    return np.interp(data["t_s"], data["pose_t_s"], s)


def bend_window_m(scenario: str) -> tuple[float, float]:
    """The base_link arc lengths (m) between which some of the chain is in the bend."""
    main = load_scenario(scenario).main
    bend = next(seg for seg in main.segments if seg.kind == "bend")
    return bend.s0_m - HALF_CHAIN_M, bend.s0_m + bend.length_m + HALF_CHAIN_M


def analyse(data: dict[str, Any], scenario: str, settle_s: float) -> dict[str, Any]:
    """The figures of one run (see the module docstring)."""
    t = data["t_s"]
    s = along_pipe_m(data, scenario)
    lo, hi = bend_window_m(scenario)
    crawl = t >= settle_s
    in_bend = crawl & (s >= lo) & (s <= hi)
    tau = np.abs(np.column_stack([data["joint"][j]["effort"] for j in PASSIVE]))
    out: dict[str, Any] = {
        "travelled_m": round(float(s[-1] - s[crawl][0]), 4),
        "passed_bend": bool(s[-1] > hi),
        "max_abs_torque_nm": dict(zip(PASSIVE, np.round(tau.max(axis=0), 4).tolist(), strict=True)),
        "max_abs_torque_in_bend_nm": (
            dict(zip(PASSIVE, np.round(tau[in_bend].max(axis=0), 4).tolist(), strict=True))
            if in_bend.any()
            else None
        ),
        "torque_limit_nm": TORQUE_LIMIT_NM,
        "roll_deg_start_end": [
            round(roll_deg(data, scenario, t[0]), 1),
            round(roll_deg(data, scenario, t[-1]), 1),
        ],
        "time_in_bend_s": round(float(np.ptp(t[in_bend])) if in_bend.any() else 0.0, 3),
    }
    for name, window in (("crawl", crawl), ("bend", in_bend)):
        energy = {g: positive_work_j(data, joints, window) for g, joints in GROUPS.items()}
        energy["total"] = sum(energy.values())
        out[f"energy_{name}_j"] = {k: round(v, 4) for k, v in energy.items()}
    metres = out["travelled_m"]
    out["energy_per_m_jpm"] = round(out["energy_crawl_j"]["total"] / metres, 4) if metres else None
    out["_series"] = {"s_m": s, "t_s": t, "tau_nm": tau, "crawl": crawl}
    return out


def cases(directory: Path) -> dict[str, Path]:
    """name -> scenario file: pipe_bend_across at roll 0° (aligned) and 90° (across)."""
    data = yaml.safe_load(resolve_config("scenarios/pipe_bend_across.yaml").read_text())
    out = {}
    for name, roll in (("aligned", 0.0), ("across", 90.0)):
        data["scenario"]["robot"]["roll_deg"] = roll
        path = directory / f"bend_90_{name}.yaml"
        path.write_text(yaml.safe_dump(data))
        out[name] = path
    return out


def run_case(scenario: Path, bag: Path, args: argparse.Namespace) -> tuple[list[str], dict]:
    """One ``omnicrawler run``; returns its command and JSON report."""
    command = [
        *("omnicrawler", "run", "--scenario", str(scenario), "--speed", "0.1"),
        *("--settle", str(args.settle), "--duration", str(args.settle + args.crawl)),
        *("--physics-hz", str(args.physics_hz), "--rate", str(args.rate)),
        *("--json", "--log", str(bag)),
    ]
    exe = str(Path(sys.executable).with_name("omnicrawler"))
    proc = subprocess.run([exe, *command[1:]], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)}: exit {proc.returncode}: {proc.stderr[-2000:]}")
    return command, json.loads(proc.stdout)


def plot(results: dict[str, dict[str, Any]], scenario: str, path: Path) -> None:
    """|τ1..τ4| against the position along the pipe (aligned | across) and the energy used."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplot_mosaic([["aligned", "across"], ["energy", "energy"]], sharex=True)
    lo, hi = bend_window_m(scenario)
    for name, res in results.items():
        ser = res["_series"]
        ax = axes[name]
        for j, joint in enumerate(PASSIVE):
            ax.plot(ser["s_m"][ser["crawl"]], ser["tau_nm"][ser["crawl"], j], label=joint)
        ax.axhline(TORQUE_LIMIT_NM, color="r", ls="--", lw=1, label="1 Nm limit")
        ax.axvspan(lo, hi, color="grey", alpha=0.15, label="chain in the bend")
        ax.set_title(f"{name} (start roll {'0' if name == 'aligned' else '90'}°)")
        ax.set_ylabel("|joint torque| [Nm]")
        ax.set_ylim(0, 1.1)
        ax.tick_params(labelbottom=True)
        ax.legend(fontsize="small", loc="upper left")
        ax.grid(True, alpha=0.3)
        t, crawl = ser["t_s"], ser["crawl"]
        cum = np.zeros_like(t)
        for joints in GROUPS.values():
            for j in joints:
                power = np.maximum(res["_joint"][j]["effort"] * res["_joint"][j]["velocity"], 0.0)
                cum += power * np.diff(t, prepend=t[0]) * crawl
        axes["energy"].plot(
            ser["s_m"][crawl], np.cumsum(cum)[crawl], label=f"{name}: actuators' energy"
        )
    axes["energy"].axvspan(lo, hi, color="grey", alpha=0.15)
    axes["energy"].set_ylabel("energy since the crawl started [J]")
    axes["energy"].set_xlabel("base_link along the pipe [m] (ground truth)")
    axes["energy"].legend(fontsize="small")
    axes["energy"].grid(True, alpha=0.3)
    fig.suptitle("bend_90: joint torques and energy, zig-zag plane aligned vs across the bend")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--physics-hz", type=float, default=240.0)
    parser.add_argument("--rate", type=float, default=240.0)
    parser.add_argument("--settle", type=float, default=1.0)
    parser.add_argument("--crawl", type=float, default=11.0, help="crawl time at 0.1 m/s, s")
    parser.add_argument("--plot", type=Path, default=None)
    args = parser.parse_args(argv)
    out: dict[str, Any] = {"scenario": "pipe_bend_across", "speed_mps": 0.1, "cases": {}}
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, scenario in cases(Path(tmp)).items():
            bag = Path(tmp) / f"bag_{name}"
            command, report = run_case(scenario, bag, args)
            data = read_bag(bag)
            res = analyse(data, "pipe_bend_across", args.settle)
            res["_joint"] = data["joint"]
            results[name] = res
            out["cases"][name] = {
                "command": " ".join(command),
                "climbed_m": report["climbed_m"],
                "max_slip_m": report["max_slip_m"],
                "faults": report["faults"],
                "verdict": report["verdict"],
                **{k: v for k, v in res.items() if not k.startswith("_")},
            }
    if args.plot is not None:
        plot(results, "pipe_bend_across", args.plot)
        out["plot"] = str(args.plot)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
