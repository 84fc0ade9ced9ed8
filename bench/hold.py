"""The safe state holds the robot: ground-truth drift (mm) over 10 s in ``vertical_glossy``
(μ 0.55, SEAs clamping) after an e-stop mid-climb (joy script ``climb_then_e_stop.yaml``, on
``sim`` and ``can-emulated``) and after the controllers stop publishing (the bridge's watchdog),
through the whole stack at the bringup's default rates (1 kHz). Prints one JSON object.

    python bench/hold.py [--hold-s 10] [--backends sim can-emulated]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from crawler_bringup.compose import Bringup
from crawler_bringup.joy_script import load_joy_script
from crawler_bringup.plan import RunOptions, plan_run
from crawler_bringup.run import execute
from crawler_model.config import config_dir
from crawler_sim_bridge.stdio import stdout_to_stderr

E_STOP_S = 2.0  # the joy script's press


def _drift_mm(t: np.ndarray, x: np.ndarray, from_s: float) -> float:
    return round(1000.0 * float(np.ptp(x[t >= from_s])), 3)


def e_stop(backend: str, hold_s: float) -> dict[str, float | bool]:
    joy = load_joy_script(config_dir() / "joy_scripts" / "climb_then_e_stop.yaml")
    opts = RunOptions("vertical_glossy", backend=backend, duration_s=E_STOP_S + 0.2 + hold_s)
    result = execute(RunOptions(**{**vars(opts), "joy_script": joy}))
    t, x = np.array(result.monitor.t_s), np.array(result.monitor.axial_m)
    return {
        "climbed_before_m": round(float(x[t <= E_STOP_S][-1]), 4),
        "drift_mm": _drift_mm(t, x, E_STOP_S + 0.2),
        "fell": result.report["fell"],
    }


def watchdog(hold_s: float) -> dict[str, float]:
    opts = RunOptions("vertical_glossy", speed_mps=0.1, settle_s=0.2)
    bringup = Bringup(opts, plan_run(opts))
    try:
        bringup.wait_for_discovery()
        bringup.run(1.0, lambda _t: None)
        for node in (bringup.module_sync, bringup.sea):
            bringup.executor.remove_node(node)
        crashed_s = bringup.bridge.now_s()
        bringup.run(hold_s + 0.5, lambda _t: None)
        t, x = np.array(bringup.monitor.t_s), np.array(bringup.monitor.axial_m)
        held_s = crashed_s + bringup.bridge.params["command_timeout_s"] + 0.3
        return {
            "run_on_mm": round(1000.0 * float(x[t <= held_s][-1] - x[t <= crashed_s][-1]), 2),
            "drift_mm": _drift_mm(t, x, held_s),
        }
    finally:
        bringup.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hold-s", type=float, default=10.0)
    parser.add_argument("--backends", nargs="+", default=["sim", "can-emulated"])
    args = parser.parse_args()
    with stdout_to_stderr():
        out = {f"e_stop_{b}": e_stop(b, args.hold_s) for b in args.backends}
        out["watchdog_sim"] = watchdog(args.hold_s)
    print(json.dumps({"hold_s": args.hold_s, **out}))


if __name__ == "__main__":
    main()
