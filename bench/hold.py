"""The safe state holds the robot: ground-truth drift (mm) over 10 s in ``vertical_glossy``
(μ 0.55, SEAs clamping) after an e-stop mid-climb (joy script ``climb_then_e_stop.yaml``, on
``sim`` and ``can-emulated``), after the controllers stop publishing (the bridge's watchdog),
and, on ``can-emulated``, after a 0.5 s bus-off of the host mid-climb (the boards' E2E HOLD)
and a forged bus-off error frame mid-climb (nothing may hold or drop; watched 2 s, climbing on),
through the whole stack at the bringup's default rates (1 kHz). Prints one JSON object.

    python bench/hold.py [--hold-s 10] [--backends sim can-emulated]
"""

from __future__ import annotations

import argparse
import json

import can
import numpy as np

from crawler_bringup.compose import Bringup
from crawler_bringup.joy_script import load_joy_script
from crawler_bringup.plan import RunOptions, plan_run
from crawler_bringup.run import execute
from crawler_hw_bridge.bus import CAN_ERR_BUSOFF
from crawler_model.config import config_dir
from crawler_sim_bridge.stdio import stdout_to_stderr

E_STOP_S = 2.0  # the joy script's press
BUS_FAULT_S = 2.0  # into the climb
BUS_OFF_S = 0.5
FORGED_WATCH_S = 2.0  # it climbs on: watched this long (the pipe ends 1.2 m above the start)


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


def bus_fault(kind: str, hold_s: float) -> dict[str, object]:
    """Climb at 0.1 m/s on ``can-emulated``; at BUS_FAULT_S a BUS_OFF_S bus-off of the host
    (``kind`` "bus_off") or one forged BUSOFF error frame ("forged"), then ``hold_s``."""
    opts = RunOptions("vertical_glossy", backend="can-emulated", speed_mps=0.1, settle_s=0.2)
    bringup = Bringup(opts, plan_run(opts))
    try:
        bringup.wait_for_discovery()
        bringup.run(BUS_FAULT_S, lambda _t: None)
        backend = bringup.bridge.backend
        t0 = backend.now_s()
        if kind == "bus_off":
            backend.emulator.force_bus_off(BUS_OFF_S)
        else:
            forger = can.Bus(interface="virtual", channel=backend.emulator.channel)
            forger.send(can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, dlc=8))
            forger.shutdown()
        bringup.run(hold_s, lambda _t: None)
        t, x = np.array(bringup.monitor.t_s), np.array(bringup.monitor.axial_m)
        x0 = float(x[t <= t0][-1])
        boards = backend.emulator.boards.values()
        first = [next((tr for tr in b.transitions if tr.time_s >= t0), None) for b in boards]
        stats = backend.can.bus.stats
        out: dict[str, object] = {
            "climbed_before_m": round(x0, 4),
            "board_states": sorted({str(b.state) for b in boards}),
            "bus_off_reports": stats.bus_off_reports,
            "bus_off_refuted": stats.bus_off_refuted,
            "bus_off_events": stats.bus_off_events,
        }
        if kind == "bus_off":  # drift: the largest distance from where it was at the fault
            out["drift_mm"] = round(1000.0 * float(np.max(np.abs(x[t >= t0] - x0))), 3)
            out["hold_after_ms"] = round(1000.0 * max(tr.time_s - t0 for tr in first), 1)
            out["first_transitions"] = sorted({str(tr.new) for tr in first})
        else:
            out["climbed_after_m"] = round(float(x[-1]) - x0, 4)
            out["board_transitions"] = sum(tr is not None for tr in first)
        return out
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
        if "can-emulated" in args.backends:
            out["bus_off_can-emulated"] = bus_fault("bus_off", args.hold_s)
            out["forged_bus_off_can-emulated"] = bus_fault("forged", FORGED_WATCH_S)
    print(json.dumps({"hold_s": args.hold_s, **out}))


if __name__ == "__main__":
    main()
