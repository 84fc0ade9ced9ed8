"""Experiments on the simulated robot for the tests, docs/simulation.md and its pictures.

* `crawl_command`: the small open-loop command the tests use — all drives at v/r, the weight
  feed-forward shared by normal force (ground truth), the SEAs holding their start preload.
* `record`: run a backend under that command and keep the time series (a
  `crawler_bringup.recorder.Recorder`).
* `statics_check`: compare a settled vertical hold with the free-body statics model
  (`crawler_model.equilibrium.freebody_system`) in both directions.
* ``--plot``: height, per-module normal force and joint torques against time
  (`crawler_bringup.climb_plot.plot_climb`).

``python -m crawler_bringup.sim_report --snapshot docs/img/vertical_acrylic.png --plot
docs/img/climb.png --tables`` regenerates the pictures and prints the tables of the docs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from crawler_bringup.climb_plot import plot_climb
from crawler_bringup.closed_loop import record_sample
from crawler_bringup.recorder import Recorder
from crawler_model import equilibrium, geometry, statics, statics_lp
from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand
from crawler_msgs_py.names import DRIVE_JOINTS, MODULES, PASSIVE_JOINTS
from crawler_sim_bridge.backend import SimBackend


def weight_share_nm(backend: SimBackend, normal_n: np.ndarray) -> list[float]:
    """Drive-motor torque feed-forward (Nm per motor, module-major) that carries the weight's
    component along the pipe, shared between the modules in proportion to their normal force."""
    params = backend.model.robot
    axis = backend.module_axes().mean(axis=0)
    along = params.total_weight_n * float(axis[2]) / float(np.linalg.norm(axis))
    total = float(np.sum(normal_n))
    motors = params.motors_per_module
    if total <= 0.0:
        return [0.0] * len(DRIVE_JOINTS)
    per_motor = [along * n / total * params.sprocket_radius_m / motors for n in normal_n]
    return [tau for tau in per_motor for _ in range(motors)]


def crawl_command(
    backend: SimBackend,
    normal_n: np.ndarray | None = None,
    speed_mps: float = 0.0,
    roll_radps: float = 0.0,
    feedforward: bool = True,
) -> RobotCommand:
    """Drives at ``speed_mps`` (sprocket v/r), every roll actuator at ``roll_radps`` (joint rad/s),
    the weight feed-forward (when ``feedforward`` and ``normal_n`` are given), SEAs holding."""
    r = backend.model.robot.sprocket_radius_m
    ff = (
        weight_share_nm(backend, normal_n)
        if feedforward and normal_n is not None
        else [0.0] * len(DRIVE_JOINTS)
    )
    n_roll = len(MODULES)
    return RobotCommand(
        ModuleCommand(
            velocity=[speed_mps / r] * len(DRIVE_JOINTS) + [roll_radps] * n_roll,
            effort=ff + [0.0] * n_roll,
        ),
        SeaCommand(effort=backend.sea_hold_effort_nm),
    )


def record(
    backend: SimBackend,
    duration_s: float,
    control_dt_s: float = 0.01,
    speed_mps: float = 0.0,
    roll_radps: float = 0.0,
    feedforward: bool = True,
    out: Recorder | None = None,
) -> Recorder:
    """Run ``backend`` (started) for ``duration_s`` under `crawl_command`, re-sent every
    ``control_dt_s`` with the latest normal forces; appends to ``out`` if given (the roll about
    the pipe axis where this call starts)."""
    rec = out if out is not None else Recorder()
    sample = backend.read()
    axis = backend.pipe_axis_at(sample.pose.position)[1]
    for _ in range(round(duration_s / control_dt_s)):
        backend.write(
            crawl_command(
                backend, sample.contacts.normal_force_n, speed_mps, roll_radps, feedforward
            )
        )
        backend.advance(control_dt_s)
        sample = backend.read()
        record_sample(rec, backend, sample, axis)
    return rec


def statics_check(backend: SimBackend) -> dict[str, list[float]]:
    """Cross-check a settled hold in a vertical straight pipe with the free-body model.

    Forward: with the simulated track forces F and joint torques τ, the model's equilibrium gives
    the normal forces N_model (least squares over its 15 rows). Backward: with F and the
    simulated normal forces (split between a module's ends by its contact centroid), it gives
    the joint torques τ_model. Returns per-module and per-joint lists (N, Nm).
    """
    params = backend.model.robot
    ch = geometry.chain(params, backend.diameter_m)
    case = statics.PipeCase(backend.diameter_m, backend.mu, 90.0, backend.scenario.roll_deg)
    a, b = equilibrium.freebody_system(params, ch, statics_lp.gravity_xy(params, case))
    n_mod, n_j = len(MODULES), len(PASSIVE_JOINTS)
    cols_f = list(range(n_mod))
    cols_n = list(range(n_mod, 3 * n_mod))
    cols_t = list(range(3 * n_mod, 3 * n_mod + n_j))
    cols_r = list(range(3 * n_mod + n_j, a.shape[1]))
    sample = backend.read()
    f_sim = np.asarray(sample.contacts.traction_force_n)
    n_sim = np.asarray(sample.contacts.normal_force_n)
    tau_sim = backend.joint_torque_nm
    # Split each module's normal force between its ends by where the contact centroid sits.
    centre = backend.module_positions()
    axes = backend.module_axes()
    u = np.einsum("ij,ij->i", backend.contact_points_m - centre, axes) / params.module_length_m
    ends = np.column_stack([n_sim * (0.5 + u), n_sim * (0.5 - u)]).ravel()

    def solve(known: list[int], values: np.ndarray, unknown: list[int]) -> np.ndarray:
        z, *_ = np.linalg.lstsq(a[:, unknown], b - a[:, known] @ values, rcond=None)
        return z

    z = solve(cols_f + cols_t, np.concatenate([f_sim, tau_sim]), cols_n + cols_r)
    n_model = z[: 2 * n_mod].reshape(n_mod, 2).sum(axis=1)
    z = solve(cols_f + cols_n, np.concatenate([f_sim, ends]), cols_t + cols_r)
    tau_model = z[:n_j]
    return {
        "normal_sim_n": n_sim.tolist(),
        "normal_model_n": n_model.tolist(),
        "traction_sim_n": f_sim.tolist(),
        "torque_sim_nm": tau_sim.tolist(),
        "torque_model_nm": tau_model.tolist(),
    }


def _hold_drift_mm(
    mu: float, preload_from: tuple[str, float, float], hz: float, settle_s: float, hold_s: float
) -> tuple[float, bool]:
    backend = SimBackend(
        "vertical_acrylic",
        physics_hz=hz,
        mu=mu,
        preload_from=preload_from,
        joints={"j2": {"mode": "spring"}, "j3": {"mode": "spring"}},
    )
    backend.start()
    try:
        rec = record(backend, settle_s + hold_s)
        x = rec.array("axial_m")
        return 1000.0 * float(x[-1] - x[rec.window(settle_s).start]), all(rec.in_pipe)
    finally:
        backend.stop()


def slip_scan(model: str, mus: list[float], hz: float = 1000.0) -> list[dict[str, float]]:
    """Drift over 2 s (after 0.5 s) of springs at the LP-minimal torques of ``model`` for μ* 0.7
    (margin 1), in the vertical acrylic pipe at each μ."""
    rows = []
    for mu in mus:
        drift, inside = _hold_drift_mm(mu, (model, 0.7, 1.0), hz, 0.5, 2.0)
        rows.append({"mu": mu, "drift_mm": drift, "in_pipe": inside})
    return rows


def _run(scenario: str, hz: float, steps: list[tuple[float, dict]], **kwargs) -> Recorder:
    backend = SimBackend(scenario, physics_hz=hz, **kwargs)
    backend.start()
    try:
        rec = Recorder()
        for duration, command in steps:
            record(backend, duration, out=rec, **command)
        return rec
    finally:
        backend.stop()


def _acceptance(hz: float) -> dict:
    """The numbers behind the acceptance tests (docs/simulation.md, "Results")."""
    out: dict = {}
    springs = {"j2": {"mode": "spring"}, "j3": {"mode": "spring"}}
    for label, joints in (("springs", springs), ("seas", {})):
        rec = _run(
            "vertical_acrylic", hz, [(6.0, {})], preload_from=("freebody", 0.7, 1.2), joints=joints
        )
        x = rec.array("axial_m")
        out[f"hold_{label}"] = {"sag_mm": 1000 * x[99], "drift_5s_mm": 1000 * (x[-1] - x[99])}
    for rate in (1000.0, 240.0):
        for ff in (True, False):
            rec = _run(
                "vertical_acrylic",
                rate,
                [(0.5, {"feedforward": ff}), (3.0, {"speed_mps": 0.1, "feedforward": ff})],
            )
            out[f"climb_{rate:g}hz_ff_{ff}"] = {
                "mean_speed_mps": rec.speed_mps(1.5),
                "max_slip_mps": float(rec.array("slip_mps").max()),
            }
        rec = _run("vertical_acrylic", rate, [(0.5, {}), (3.0, {"speed_mps": -0.1})])
        out[f"descend_{rate:g}hz"] = {"mean_speed_mps": rec.speed_mps(1.5)}
    rec = _run("vertical_acrylic", hz, [(1.0, {"speed_mps": 0.1})], mu=0.35)
    inside = np.array(rec.in_pipe)
    out["low_mu_0.35"] = {
        "left_pipe_at_s": rec.t_s[int(np.argmin(inside))] if not inside.all() else None,
        "max_slip_in_pipe_mps": float(rec.array("slip_mps")[inside].max()),
    }
    sim = SimBackend("vertical_acrylic")
    ratio = sim.diameter_m / sim.model.robot.module_diameter_m  # roll joint angle per robot roll
    for target in (30.0, 90.0):
        rec = _run(
            "vertical_acrylic",
            hz,
            [(0.3, {}), (math.radians(target) * ratio, {"roll_radps": -1.0}), (0.5, {})],
        )
        roll = np.degrees(rec.array("roll_rad"))
        out[f"roll_{target:g}deg"] = {
            "rolled_deg": float(roll[-1] - roll[0]),
            "min_normal_n": float(rec.array("normal_n").min()),
            "axial_drift_mm": 1000 * (rec.axial_m[-1] - rec.axial_m[0]),
        }
    return out


def _tables(hz: float) -> dict:
    out: dict = {"acceptance": _acceptance(hz)}
    params = SimBackend("vertical_acrylic").model.robot
    for model in statics.MODELS:
        res = statics.solve(params, statics.PipeCase(0.075, 0.7), model=model)
        out[f"lp_{model}"] = {
            "torque_nm": res.torque_nm,
            "holding_mu_freebody": statics.holding_mu(params, 0.075, res.torque_nm, "freebody"),
            "holding_mu_paper": statics.holding_mu(params, 0.075, res.torque_nm, "paper"),
            "sim": slip_scan(model, [0.6, 0.62, 0.64, 0.65, 0.66, 0.68, 0.7, 0.75], hz),
        }
    for label, preload in (
        ("paper_springs", None),
        ("freebody_margin_1.2", ("freebody", 0.7, 1.2)),
    ):
        backend = SimBackend(
            "vertical_acrylic",
            physics_hz=hz,
            preload_from=preload,
            joints={"j2": {"mode": "spring"}, "j3": {"mode": "spring"}},
        )
        backend.start()
        record(backend, 2.0)
        out[f"statics_{label}"] = statics_check(backend)
        backend.stop()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Regenerate the simulation pictures and tables")
    parser.add_argument("--snapshot", type=Path, help="PNG of the robot in the vertical pipe")
    parser.add_argument("--plot", type=Path, help="PNG of a 0.1 m/s climb")
    parser.add_argument("--tables", action="store_true", help="print the docs' numbers as JSON")
    parser.add_argument("--hz", type=float, default=1000.0, help="physics rate (Hz)")
    args = parser.parse_args(argv)
    if args.snapshot or args.plot:
        backend = SimBackend("vertical_acrylic", physics_hz=args.hz)
        backend.start()
        rec = record(backend, 1.0)
        if args.snapshot:
            print(backend.snapshot(args.snapshot))
        if args.plot:
            record(backend, 4.0, speed_mps=0.1, out=rec)
            record(backend, 1.0, out=rec)
            print(
                plot_climb(rec, args.plot, "vertical Ø75 mm, μ 0.7: hold, climb at 0.1 m/s, hold")
            )
        backend.stop()
    if args.tables:
        json.dump(_tables(args.hz), sys.stdout, indent=1, default=float)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
