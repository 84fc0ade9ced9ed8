"""Can the SEAs comply so that the chain follows module 1 into the swept branch?

`t_junction_swept` (bench/swept_branch.py, docs/control.md "Through the pipe network"), the
SimBackend directly (no ROS), open loop: all drives at the strategy's speed with the weight
feed-forward, the J2/J3 SEA motor torques scheduled per strategy on the **odometry distance**
(mean drive-sprocket angle × sprocket radius since the start: what the robot measures). The
robot starts with module 2 (base_link) at 0.45 m, module 1's front ~0.2 m before the junction
at 0.95 m: module 1's front reaches the entry at d ≈ 0.25 m and, SEAs holding, module 1 turns
into it from d ≈ 0.36 m (R 0.2 m) until its front strikes the crotch (x ≈ 1.12 m) at ≈ 0.39 m.
A schedule is a list of ``(d_from_m, j2_nm, j3_nm)``; ``None`` = the start preload.
With ``yaw_trigger_deg`` the schedule's d counts from the moment module 1's yaw relative to
module 2, j1 + j2 from the joint encoders, first reaches that angle (module 1 turning into the
entry); ``trailing`` scales the drive speed of modules 2/3.

Toward the stack (issue 13): ``axial_m`` moves the start (0.60 m: base_link 0.35 m before the
junction, where the route follower stops), ``hold_nm`` replaces the start preload held until
the trigger (0.144 / 0.159 Nm: the online clamping's), ``roll_from_deg`` starts at that roll
and rolls in place to ``roll_deg`` with the roll actuators (as roll_alignment does at the stop)
before crawling.

Per strategy: where each module ended (world m, pipe: main / branch bend / branch straight),
the largest wall normal force over the run, the track slip (∫|slip| dt per module while it
touches a wall, m), the crawl speed of the last second, the measurable signals at the first
release (odometry distance, J1..J4 angles, IMU gyro) and success (base_link and module 3 in
the branch's straight part, every module in a pipe, slip < 0.1 m per module).
A run stops early once it succeeds or has not moved for 2 s.

    python bench/swept_branch_comply.py [--only NAME,NAME] [--crawl 14] [--list]

Prints ONE JSON object (one entry per strategy; each also to stderr as it finishes). ~7–60 s
per strategy at 240 Hz on this machine, depending on the load (all 66: 6–17 min).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from crawler_bringup.sim_report import crawl_command
from crawler_model.config import resolve_config
from crawler_model.scenario import parse_scenario
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand, roll_about_axis
from crawler_msgs_py.names import ALL_JOINTS, DRIVE_JOINTS, PASSIVE_JOINTS
from crawler_sim_bridge.backend import SimBackend

_DRIVE = [ALL_JOINTS.index(n) for n in DRIVE_JOINTS]
_PASSIVE = [ALL_JOINTS.index(n) for n in PASSIVE_JOINTS]


@dataclass(frozen=True)
class Strategy:
    """SEA torque and crawl-speed schedules on the odometry distance d (m)."""

    name: str
    roll_deg: float = -90.0
    #: the branch's entry bend radius, m
    radius_m: float = 0.2
    #: (d_from_m, j2_nm | None, j3_nm | None); None = the start preload of that SEA
    sea: tuple[tuple[float, float | None, float | None], ...] = ()
    #: (d_from_m, speed_mps)
    speed: tuple[tuple[float, float], ...] = ((0.0, 0.1),)
    #: if set, the SEA schedule's d counts from the odometry at which module 1's yaw relative
    #: to module 2 (j1 + j2, from the joint encoders) first reaches this angle (deg)
    yaw_trigger_deg: float | None = None
    #: (d_from_m, factor): modules 2 and 3 drive at factor × speed (module 1 pulls alone)
    trailing: tuple[tuple[float, float], ...] = ()
    #: base_link's start along the main pipe, m (the junction is at 0.95 m)
    axial_m: float = 0.45
    #: J2, J3 motor torques held until the schedule starts (None: the start preload), Nm
    hold_nm: tuple[float, float] | None = None
    #: start at this roll and roll in place to roll_deg before crawling (None: start at roll_deg)
    roll_from_deg: float | None = None
    note: str = ""


def _at(schedule: tuple[tuple[Any, ...], ...], d_m: float, default: Any) -> Any:
    current = default
    for entry in schedule:
        if d_m >= entry[0]:
            current = entry[1:]
    return current


STRATEGIES: tuple[Strategy, ...] = (
    Strategy("hold", note="baseline: SEAs hold the start preload"),
    Strategy("zero_both_at_0.2", sea=((0.2, 0.0, 0.0),)),
    Strategy("zero_j2_at_0.2", sea=((0.2, 0.0, None),)),
    Strategy("neg0.1_both_at_0.2", sea=((0.2, -0.1, -0.1),)),
    Strategy("neg0.2_both_at_0.2", sea=((0.2, -0.2, -0.2),)),
    Strategy("neg0.3_both_at_0.2", sea=((0.2, -0.3, -0.3),)),
    Strategy("neg0.2_j2_at_0.2", sea=((0.2, -0.2, None),)),
    Strategy("neg0.2_j3_at_0.2", sea=((0.2, None, -0.2),)),
    Strategy("neg0.2_j2_zero_j3_at_0.2", sea=((0.2, -0.2, 0.0),)),
    Strategy(
        "seq_neg0.2_0.25_then_clamp_0.75",
        sea=((0.25, -0.2, -0.2), (0.75, None, None)),
        note="release/close while module 2 passes the crotch, re-clamp inside",
    ),
    Strategy("zero_j2_at_0.3", sea=((0.3, 0.0, None),)),
    Strategy("neg0.2_j2_at_0.3", sea=((0.3, -0.2, None),)),
    Strategy("neg0.2_j2_at_0.35", sea=((0.35, -0.2, None),)),
    Strategy("neg0.4_j2_at_0.3", sea=((0.3, -0.4, None),)),
    Strategy("neg0.2_j2_zero_j3_at_0.3", sea=((0.3, -0.2, 0.0),)),
    Strategy(
        "boost_j2_0.7_at_0.15_neg0.2_at_0.33",
        sea=((0.15, 0.7, None), (0.33, -0.2, None)),
        note="press module 1 into the entry harder, then pull module 2 off the far wall",
    ),
    Strategy(
        "slow0.03_neg0.2_j2_at_0.3",
        sea=((0.3, -0.2, None),),
        speed=((0.0, 0.1), (0.2, 0.03), (0.75, 0.1)),
        note="0.03 m/s from d 0.2 to 0.75 m",
    ),
    Strategy("boost_j2_1.0_at_0.15", sea=((0.15, 1.0, None),)),
    Strategy("boost_j2_1.0_at_0.15_neg0.2_at_0.45", sea=((0.15, 1.0, None), (0.45, -0.2, None))),
    Strategy(
        "m1_pulls_alone_0.25_0.6",
        trailing=((0.25, 0.0), (0.6, 1.0)),
        note="modules 2/3 drives stopped while module 1 turns in (SEAs holding)",
    ),
    Strategy(
        "m1_pulls_alone_boost_j2_1.0",
        sea=((0.15, 1.0, None),),
        trailing=((0.25, 0.0), (0.6, 1.0)),
    ),
    Strategy("r0.3_hold", radius_m=0.3),
    Strategy("r0.3_neg0.2_j2_at_0.4", radius_m=0.3, sea=((0.4, -0.2, None),)),
    Strategy("r0.3_zero_both_at_0.4", radius_m=0.3, sea=((0.4, 0.0, 0.0),)),
    Strategy("r0.3_neg0.2_j2_zero_j3_at_0.4", radius_m=0.3, sea=((0.4, -0.2, 0.0),)),
    Strategy("zero_both_at_0.4", sea=((0.4, 0.0, 0.0),)),
    Strategy("neg0.2_j2_zero_j3_at_0.4", sea=((0.4, -0.2, 0.0),)),
    Strategy("boost_j2_1.0_at_0.15_zero_both_at_0.45", sea=((0.15, 1.0, None), (0.45, 0.0, 0.0))),
    Strategy(
        "boost_j2_1.0_at_0.15_neg0.2_j2_zero_j3_at_0.45",
        sea=((0.15, 1.0, None), (0.45, -0.2, 0.0)),
    ),
    Strategy("zero_both_at_m1yaw12", yaw_trigger_deg=12.0, sea=((0.0, 0.0, 0.0),)),
    Strategy("zero_both_at_m1yaw8", yaw_trigger_deg=8.0, sea=((0.0, 0.0, 0.0),)),
    Strategy("zero_both_at_m1yaw10", yaw_trigger_deg=10.0, sea=((0.0, 0.0, 0.0),)),
    Strategy("zero_both_at_m1yaw14", yaw_trigger_deg=14.0, sea=((0.0, 0.0, 0.0),)),
    Strategy("zero_both_at_0.3", sea=((0.3, 0.0, 0.0),)),
    Strategy("zero_both_at_0.35", sea=((0.35, 0.0, 0.0),)),
    Strategy(
        "zero_both_at_m1yaw12_reclamp_0.5",
        yaw_trigger_deg=12.0,
        sea=((0.0, 0.0, 0.0), (0.5, None, None)),
        note="re-clamp (start preload) 0.5 m after the trigger",
    ),
    Strategy(
        "zero_both_at_m1yaw10_reclamp_0.5",
        yaw_trigger_deg=10.0,
        sea=((0.0, 0.0, 0.0), (0.5, None, None)),
        note="re-clamp (start preload) 0.5 m after the trigger",
    ),
    Strategy("zero_j2_at_m1yaw12", yaw_trigger_deg=12.0, sea=((0.0, 0.0, None),)),
    Strategy("neg0.1_both_at_m1yaw12", yaw_trigger_deg=12.0, sea=((0.0, -0.1, -0.1),)),
    Strategy(
        "slow0.03_zero_both_at_m1yaw12",
        yaw_trigger_deg=12.0,
        sea=((0.0, 0.0, 0.0),),
        speed=((0.0, 0.1), (0.3, 0.03), (0.55, 0.1)),
        note="0.03 m/s from d 0.3 to 0.55 m",
    ),
    Strategy(
        "roll-80_zero_both_at_m1yaw12", roll_deg=-80.0, yaw_trigger_deg=12.0, sea=((0.0, 0.0, 0.0),)
    ),
    Strategy(
        "roll-100_zero_both_at_m1yaw12",
        roll_deg=-100.0,
        yaw_trigger_deg=12.0,
        sea=((0.0, 0.0, 0.0),),
    ),
    *(
        Strategy(
            f"roll{roll:+g}_zero_both_at_m1yaw10",
            roll_deg=roll,
            yaw_trigger_deg=10.0,
            sea=((0.0, 0.0, 0.0),),
        )
        for roll in (-110.0, -100.0, -95.0, -85.0, -70.0, -60.0)
    ),
    Strategy(
        "roll0_straight_on_zero_both_at_m1yaw10",
        roll_deg=0.0,
        yaw_trigger_deg=10.0,
        sea=((0.0, 0.0, 0.0),),
        note="straight-on roll: the trigger must not fire",
    ),
    *(
        Strategy(
            f"r{r:g}_zero_both_at_m1yaw10",
            radius_m=r,
            yaw_trigger_deg=10.0,
            sea=((0.0, 0.0, 0.0),),
        )
        for r in (0.3, 0.4, 0.6)
    ),
    Strategy("r0.3_zero_both_at_0.35", radius_m=0.3, sea=((0.35, 0.0, 0.0),)),
    Strategy("r0.3_zero_both_at_0.5", radius_m=0.3, sea=((0.5, 0.0, 0.0),)),
    Strategy(
        "r0.3_zero_both_at_0.4_reclamp_0.9",
        radius_m=0.3,
        sea=((0.4, 0.0, 0.0), (0.9, None, None)),
        note="re-clamp (start preload) once inside",
    ),
    Strategy(
        "r0.3_zero_both_at_m1yaw30", radius_m=0.3, yaw_trigger_deg=30.0, sea=((0.0, 0.0, 0.0),)
    ),
    Strategy("r0.4_zero_both_at_0.4", radius_m=0.4, sea=((0.4, 0.0, 0.0),)),
    Strategy("r0.6_zero_both_at_0.4", radius_m=0.6, sea=((0.4, 0.0, 0.0),)),
    Strategy("roll+90_zero_both_at_0.2", roll_deg=90.0, sea=((0.2, 0.0, 0.0),)),
    Strategy("roll+90_neg0.2_both_at_0.3", roll_deg=90.0, sea=((0.3, -0.2, -0.2),)),
    *(
        Strategy(
            f"stack{'_rolled' if rolled else ''}_hold{hold[0]:g}_zero_both_at_m1yaw{trigger:g}",
            axial_m=0.6,
            speed=((0.0, 0.05),),
            hold_nm=hold,
            roll_from_deg=0.0 if rolled else None,
            yaw_trigger_deg=trigger,
            sea=((0.0, 0.0, 0.0),),
            note="the route follower's stop (0.35 m before), 0.05 m/s"
            + (", rolled in place from 0°" if rolled else ""),
        )
        for rolled, hold, trigger in (
            (False, (0.144, 0.159), 7.0),
            (True, (0.144, 0.159), 7.0),
            (True, (0.144, 0.159), 10.0),
            (True, (0.366, 0.275), 10.0),
            (True, (0.366, 0.275), 8.0),
        )
    ),
    Strategy(
        "slow0.03_neg0.2_both_at_0.2",
        sea=((0.2, -0.2, -0.2),),
        speed=((0.0, 0.1), (0.15, 0.03), (0.8, 0.1)),
        note="0.03 m/s from d 0.15 to 0.8 m",
    ),
)


def scenario(roll_deg: float, radius_m: float, axial_m: float = 0.45) -> Any:
    """t_junction_swept with the robot's start roll and position and the entry bend's radius
    replaced."""
    data = yaml.safe_load(resolve_config("scenarios/t_junction_swept.yaml").read_text())
    spec = data["scenario"]
    spec["robot"]["roll_deg"] = roll_deg
    spec["robot"]["axial_position_m"] = axial_m
    spec["branches"][0]["segments"][0]["bend"]["radius_m"] = radius_m
    return parse_scenario(data, f"t_junction_swept_r{radius_m:g}_roll{roll_deg:g}")


@dataclass
class _Trace:
    max_normal_n: float = 0.0
    slip_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    progress: list[tuple[float, float]] = field(default_factory=list)  # (t, base x+y)
    trigger: dict[str, Any] | None = None


def _where(backend: SimBackend, point: np.ndarray) -> str:
    """main / branch_bend / branch_straight / outside for a world point."""
    assert backend.world is not None
    path, s, dist = backend.world.locate(point)
    if dist > path.frame_at(s)[3]:
        return "outside"
    if path is backend.world.paths[0]:
        return "main"
    return "branch_straight" if s > path.segments[0].length_m else "branch_bend"


def _roll_in_place(backend: SimBackend, target_deg: float, hold: np.ndarray, dt: float) -> Any:
    """Roll the robot about the main pipe's axis (+x) to ``target_deg`` (IMU, ±0.5°) with the
    roll actuators (≤ 0.6 rad/s, slowing within 27° of it), drives at zero and the SEAs
    holding ``hold``, then 1 s still; returns the last sample."""
    sample = backend.read()

    def step(roll_radps: float) -> Any:
        cmd = crawl_command(backend, sample.contacts.normal_force_n, 0.0, roll_radps)
        backend.write(RobotCommand(cmd.module, SeaCommand(effort=hold)))
        backend.advance(dt)
        return backend.read()

    for _ in range(round(30.0 / dt)):
        roll = math.degrees(roll_about_axis(tuple(sample.imu.orientation), (1.0, 0.0, 0.0)))
        error = roll - target_deg
        if abs(error) < 0.5:
            break
        sample = step(math.copysign(min(0.6, 0.05 + 0.02 * abs(error)), error))
    for _ in range(round(1.0 / dt)):
        sample = step(0.0)
    return sample


def run(strategy: Strategy, crawl_s: float, physics_hz: float) -> dict[str, Any]:
    """Run one strategy; returns its JSON entry."""
    start_roll = strategy.roll_deg if strategy.roll_from_deg is None else strategy.roll_from_deg
    world = scenario(start_roll, strategy.radius_m, strategy.axial_m)
    backend = SimBackend(world, physics_hz=physics_hz)
    backend.start()
    hold = backend.sea_hold_effort_nm if strategy.hold_nm is None else np.array(strategy.hold_nm)
    r = backend.model.robot.sprocket_radius_m
    dt, tr = 0.01, _Trace()
    d_arm: float | None = None
    try:
        sample = backend.read()
        if strategy.roll_from_deg is not None:
            sample = _roll_in_place(backend, strategy.roll_deg, hold, dt)
        drive0 = np.asarray(sample.state.position)[_DRIVE].copy()
        for _ in range(round(crawl_s / dt)):
            d = float(np.mean(np.asarray(sample.state.position)[_DRIVE] - drive0)) * r
            (speed,) = _at(strategy.speed, d, (0.1,))
            joints = np.degrees(np.asarray(sample.state.position)[_PASSIVE])
            if d_arm is None and (
                strategy.yaw_trigger_deg is None
                or joints[0] + joints[1] >= strategy.yaw_trigger_deg
            ):
                d_arm = 0.0 if strategy.yaw_trigger_deg is None else d
            j2, j3 = (None, None) if d_arm is None else _at(strategy.sea, d - d_arm, (None, None))
            sea = np.array([hold[0] if j2 is None else j2, hold[1] if j3 is None else j3])
            if tr.trigger is None and (j2 is not None or j3 is not None):
                tr.trigger = {
                    "t_s": round(backend.now_s(), 2),
                    "odometry_m": round(d, 3),
                    "joint_deg": np.round(joints, 1).tolist(),
                    "m1_relative_yaw_deg": round(float(joints[0] + joints[1]), 1),
                    "base_x_m": round(float(sample.pose.position[0]), 3),
                    "imu_gyro_radps": np.round(sample.imu.angular_velocity, 3).tolist(),
                }
            cmd = crawl_command(backend, sample.contacts.normal_force_n, speed)
            (factor,) = _at(strategy.trailing, d, (1.0,))
            velocity = cmd.module.velocity.copy()
            velocity[2 : len(DRIVE_JOINTS)] *= factor
            module = ModuleCommand(velocity=velocity, effort=cmd.module.effort)
            backend.write(RobotCommand(module, SeaCommand(effort=sea)))
            backend.advance(dt)
            sample = backend.read()
            c = sample.contacts
            tr.max_normal_n = max(tr.max_normal_n, float(np.max(c.normal_force_n)))
            touching = np.asarray(c.normal_force_n) > 0.0
            tr.slip_m += np.abs(np.asarray(c.slip_velocity_mps)) * touching * dt
            pos = np.asarray(sample.pose.position)
            tr.progress.append((backend.now_s(), float(pos[0] + pos[1])))
            where = [_where(backend, p) for p in backend.module_positions()]
            if where[1] == where[2] == "branch_straight" and "outside" not in where:
                break
            t = backend.now_s()
            old = [p for tt, p in tr.progress if tt <= t - 2.0]
            if old and abs(tr.progress[-1][1] - old[-1]) < 0.002:
                break
        positions = backend.module_positions()
        where = [_where(backend, p) for p in positions]
        axes = backend.module_axes()
        t_end = backend.now_s()
        last = [p for tt, p in tr.progress if tt <= t_end - 1.0]
        speed_last = (tr.progress[-1][1] - last[-1]) / 1.0 if last else float("nan")
        joints_end = np.degrees(np.asarray(sample.state.position)[_PASSIVE])
    finally:
        backend.stop()
    success = (
        where[1] == where[2] == "branch_straight"
        and "outside" not in where
        and float(np.max(tr.slip_m)) < 0.1
    )
    return {
        "strategy": strategy.name,
        "roll_deg": strategy.roll_deg,
        "bend_radius_m": strategy.radius_m,
        "yaw_trigger_deg": strategy.yaw_trigger_deg,
        "trailing_schedule": [list(e) for e in strategy.trailing],
        "sea_schedule": [list(e) for e in strategy.sea],
        "speed_schedule": [list(e) for e in strategy.speed],
        "note": strategy.note,
        "start_hold_nm": np.round(hold, 4).tolist(),
        "axial_m": strategy.axial_m,
        "roll_from_deg": strategy.roll_from_deg,
        "trigger": tr.trigger,
        "end_t_s": round(t_end, 2),
        "module_end_m": np.round(positions, 3).tolist(),
        "module_pipe": where,
        "module_yaw_deg": [round(math.degrees(math.atan2(a[1], a[0])), 1) for a in axes],
        "joint_end_deg": np.round(joints_end, 1).tolist(),
        "max_normal_n": round(tr.max_normal_n, 1),
        "slip_m": np.round(tr.slip_m, 3).tolist(),
        "speed_last_s_mps": round(speed_last, 4),
        "success": bool(success),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="comma-separated strategy names")
    parser.add_argument("--crawl", type=float, default=14.0, help="longest run, s")
    parser.add_argument("--physics-hz", type=float, default=240.0)
    parser.add_argument("--list", action="store_true", help="print the strategy names")
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(s.name for s in STRATEGIES))
        return 0
    names = [n for n in args.only.split(",") if n]
    chosen = [s for s in STRATEGIES if not names or s.name in names]
    if names and len(chosen) != len(names):
        parser.error(f"unknown strategy in {names}")
    results = []
    for s in chosen:
        results.append(run(s, args.crawl, args.physics_hz))
        print(json.dumps(results[-1]), file=sys.stderr, flush=True)
    print(json.dumps({"scenario": "t_junction_swept", "strategies": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
