"""Closed-loop control figures of docs/control.md, measured in the pybullet simulation.

The pure controllers run in lockstep with SimBackend (`crawler_bringup.closed_loop`, no ROS):

* SEA torque steps and sine sweeps in the vertical pipe (1 kHz physics; the SEA loop at the
  boards' rate, robot.yaml control_rates.sea_hz, 200 Hz, or ``--sea-hz``);
* roll alignment 0° → 90° in the horizontal and the vertical pipe (240 Hz);
* module 2 without traction for 2 s while climbing at 0.1 m/s (500 Hz);
* the headline: springs designed for μ 0.7 hold at 0.7 and slip at 0.55, the SEAs scheduled for
  μ 0.55 hold and climb 0.5 m (240 Hz);
* bend_90 after aligning the roll to the bend plane, t_junction in the horizontal pipe (240 Hz).

Prints ONE JSON object. ``--quick`` skips the bandwidth bisections, bend and T-junction;
``--plot PNG`` draws the headline SEA climb (`crawler_bringup.climb_plot.plot_climb`).
Takes ~100 s (``--quick`` ~15 s) on one core of this machine.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from crawler_bringup.climb_plot import plot_climb
from crawler_bringup.closed_loop import (
    HEADLINE_SEA_SCHEDULE,
    HEADLINE_SPRINGS,
    SINGULAR_SEA_SCHEDULE,
    build,
    statics_load_share,
)
from crawler_bringup.control_experiments import (
    align_roll,
    bandwidth_hz,
    sine_gain,
    speed_bound_hz,
    step_response,
    traction_loss,
)
from crawler_control.sea_schedule import scheduled_setpoints
from crawler_model.config import RobotParams, load_robot_file
from crawler_model.scenario import load_scenario

PARAMS = RobotParams.from_yaml()
D = 0.075
SPRING_DESIGN = HEADLINE_SPRINGS
SEA_SCHEDULE = HEADLINE_SEA_SCHEDULE
SINGULAR_SCHEDULE = SINGULAR_SEA_SCHEDULE


def _round(value, digits=4):
    if isinstance(value, float):
        return round(value, digits)
    if isinstance(value, dict):
        return {k: _round(v, digits) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_round(v, digits) for v in value]
    return value


def sea_steps(sizes: list[float], control_hz: float) -> dict:
    loop = build("vertical_acrylic", physics_hz=1000.0, control_hz=control_hz)
    loop.run(0.3)
    base = loop.backend.sea_hold_effort_nm.copy()
    rows = []
    for size in sizes:
        for before, after in ((base, base + size), (base + size, base)):
            for joint, r in zip(("j2", "j3"), step_response(loop, before, after), strict=True):
                rows.append(
                    {
                        "joint": joint,
                        "from_nm": r.before_nm,
                        "to_nm": r.after_nm,
                        "rise_ms": 1000 * r.rise_s,
                        "overshoot_pct": 100 * r.overshoot,
                        "steady_state_error_pct": 100 * r.steady_state_error,
                    }
                )
    x = loop.trace.array("axial_m")
    return {
        "base_nm": base.tolist(),
        "steps": rows,
        "axial_drift_mm": 1000 * float(x[-1] - x[0]),
    }


def sea_bandwidth(amplitudes: list[float], bisect: bool, control_hz: float) -> list[dict]:
    loop = build("vertical_acrylic", physics_hz=1000.0, control_hz=control_hz)
    loop.run(0.3)
    base = loop.backend.sea_hold_effort_nm.copy()
    rows = []
    for a in amplitudes:
        bound = speed_bound_hz(a)
        centre = base + a + 0.01  # the torque stays above the start preload: the robot holds
        g = sine_gain(loop, centre, a, 0.8 * bound)
        row = {"amplitude_nm": a, "bound_hz": bound, "gain_at_0.8_bound": g.tolist()}
        if bisect:
            f3 = bandwidth_hz(loop, centre, a, 0.1 * bound, 2.0 * bound)
            row |= {"minus_3db_hz": f3, "fraction_of_bound": f3 / bound}
        rows.append(row)
    return rows


def roll(scenario: str) -> dict:
    loop = build(scenario, physics_hz=240.0, roll_alignment=True)
    loop.run(0.3)
    return asdict(align_roll(loop, loop.trace.roll_rad[-1] + math.pi / 2))


def singular() -> dict:
    out = {}
    sched = scheduled_setpoints(PARAMS, D, **SINGULAR_SCHEDULE).effort
    share = statics_load_share(PARAMS, D, SINGULAR_SCHEDULE["mu"], "paper")
    cases = {
        "clamped_for_two_modules": {
            "sea_setpoint_nm": sched,
            "load_share": share,
            "backend_kwargs": {"preload_from": SPRING_DESIGN},
        },
        "paper_springs": {"load_share": (1.0, 2.0, 1.0)},
    }
    for label, kw in cases.items():
        loop = build("vertical_acrylic", physics_hz=500.0, **kw)
        loop.run(0.5)
        res = asdict(traction_loss(loop, 1, 0.1))
        res["sea_setpoint_nm"] = loop.sea.setpoint_nm.tolist()
        res["min_normal_in_window_n"] = loop.trace.array("normal_n", slice(-1500, -500)).min(0)
        out[label] = res
    return out


def headline(plot: Path | None = None) -> dict:
    out = {}
    spring = {
        "preload_from": SPRING_DESIGN,
        "joints": {"j2": {"mode": "spring"}, "j3": {"mode": "spring"}},
    }
    share = statics_load_share(PARAMS, D, SPRING_DESIGN[1], "paper")
    for mu in (0.7, 0.55):
        loop = build(
            "vertical_glossy",
            physics_hz=240.0,
            load_share=share,
            backend_kwargs={**spring, "mu": mu},
        )
        loop.run(2.0)
        tr = loop.trace
        x = tr.array("axial_m")
        out[f"springs_mu_{mu}"] = {
            "torques_nm": loop.backend.preload_nm.tolist(),
            "drift_1_to_2s_mm": 1000 * float(x[-1] - x[tr.window(1.0).start]),
            "in_pipe": all(tr.in_pipe),
        }
    sched = scheduled_setpoints(PARAMS, D, **SEA_SCHEDULE).effort
    loop = build(
        "vertical_glossy",
        physics_hz=240.0,
        sea_setpoint_nm=sched,
        load_share=statics_load_share(PARAMS, D, SEA_SCHEDULE["mu"], "paper"),
        backend_kwargs={"preload_from": SPRING_DESIGN},
    )
    loop.run(1.0)
    tr = loop.trace
    x_hold, t_crawl = tr.axial_m[-1], loop.backend.now_s()
    loop.crawl_mps = 0.1
    loop.run(5.5)
    if plot is not None:
        plot_climb(
            tr,
            plot,
            "vertical_glossy, μ 0.55, SEAs scheduled for μ 0.55: hold 1 s, climb at 0.1 m/s",
            commanded=(loop.crawl_mps, t_crawl),
            setpoints=[(0.0, sched)],
        )
    out["seas_mu_0.55"] = {
        "sea_setpoint_nm": sched.tolist(),
        "j1_j4_springs_nm": loop.backend.preload_nm[[0, 3]].tolist(),
        "sag_after_1s_mm": 1000 * x_hold,
        "climbed_m": tr.axial_m[-1] - x_hold,
        "speed_mps": tr.speed_mps(2.0),
        "max_slip_mps": float(tr.array("slip_mps").max()),
        "in_pipe": all(tr.in_pipe),
    }
    return out


def bend_and_junction() -> dict:
    scenario = replace(load_scenario("bend_90"), roll_deg=90.0)
    loop = build(scenario, physics_hz=240.0, roll_alignment=True)
    loop.run(0.3)
    aligned = align_roll(loop, 0.0)
    k = len(loop.trace.t_s)
    x0 = loop.trace.axial_m[-1]
    loop.crawl_mps = 0.1
    loop.run(10.0)
    tr = loop.trace
    rows = slice(k, None)
    angle = np.degrees(tr.array("joint_angle_rad", rows))
    bend = {
        "roll_alignment": asdict(aligned),
        "advance_m": tr.axial_m[-1] - x0,
        "end_position_m": loop.sample.pose.position.tolist(),
        "max_joint_torque_nm": np.abs(tr.array("joint_torque_nm", rows)).max(0),
        "joint_angle_range_deg": (angle.max(0) - angle.min(0)),
        "max_normal_n": tr.array("normal_n", rows).max(0),
        "sea_fault": loop.sea.fault,
        "in_pipe": all(tr.in_pipe),
    }
    loop = build("t_junction", physics_hz=240.0)
    loop.run(0.5)
    loop.crawl_mps = 0.1
    loop.run(9.0)
    tr = loop.trace
    rows = tr.window(0.6)
    junction = {
        "advance_m": tr.axial_m[-1] - tr.axial_m[rows.start],
        "module_x_m": loop.backend.module_positions()[:, 0].tolist(),
        "branch_at_m": 0.95,
        "min_normal_n": tr.array("normal_n", rows).min(0),
        "speed_mps": tr.speed_mps(1.0),
        "in_pipe": all(tr.in_pipe),
    }
    return {"bend_90_from_roll_90": bend, "t_junction": junction}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--quick", action="store_true", help="skip bisections, bend, junction")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="plot of the headline SEA climb")
    parser.add_argument(
        "--sea-hz",
        type=float,
        default=load_robot_file().robot.control_rates.sea_hz,
        help="SEA loop rate of the steps and sines, Hz (robot.yaml control_rates.sea_hz)",
    )
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    out: dict = {
        "sea_hz": args.sea_hz,
        "sea_steps": sea_steps([0.02, 0.05, 0.1, 0.2], args.sea_hz),
        "sea_bandwidth": sea_bandwidth([0.005, 0.02, 0.05, 0.1, 0.15], not args.quick, args.sea_hz),
        "roll_vertical": roll("vertical_acrylic"),
        "roll_horizontal": roll("horizontal"),
        "singular_module": singular(),
        "headline": headline(args.plot),
    }
    if not args.quick:
        out |= bend_and_junction()
    out["wall_s"] = time.perf_counter() - t0
    json.dump(_round(out), sys.stdout, default=lambda v: _round(np.asarray(v).tolist()))
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
