"""``omnicrawler run``: the bringup — a scenario in one process, the bridge and the control stack
on one executor (:mod:`crawler_bringup.compose`), planned from the scenario and
``config/run.yaml`` (:mod:`crawler_bringup.plan`), summarised from the contract topics
(:mod:`crawler_bringup.monitor`).

Exit codes: 0 the run completed (whatever the robot did: see ``fell`` and ``faults``), 1 the
backend failed to start (one line), 2 bad arguments (one line on stderr naming the valid
choices), 130 interrupted by SIGINT (the summary of the part that ran is still printed).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crawler_bringup.compose import Bringup
from crawler_bringup.errors import UsageError
from crawler_bringup.joy_script import JoyScriptError, load_joy_script
from crawler_bringup.monitor import ClimbMonitor, TorqueTracking, verdict
from crawler_bringup.plan import SEA_MODES, InfeasibleError, RunOptions, plan_run
from crawler_bringup.plots import plot_climb
from crawler_bringup.progress import ProgressBar
from crawler_model.scenario import ScenarioError, load_scenario
from crawler_msgs_py.backend import BACKENDS
from crawler_sim_bridge.stdio import stdout_to_stderr

EXIT_OK, EXIT_BACKEND, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_INFEASIBLE = 1  # the design case cannot be held: refused before starting


def _scenario(text: str) -> str:
    """A scenario name or YAML path, validated by loading it (the sim's scenario format)."""

    try:
        scenario = load_scenario(text)
    except ScenarioError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return str(scenario.source) if scenario.source and Path(text).is_file() else text


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def _positive(text: str) -> float:
    value = _non_negative(text)
    if value == 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _rtf(text: str) -> float:
    return 0.0 if text == "max" else _non_negative(text)


def _joy_script(text: str) -> Any:

    try:
        return load_joy_script(text)
    except JoyScriptError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _new_path(text: str) -> Path:
    path = Path(text)
    if path.exists():
        raise argparse.ArgumentTypeError(f"{text} exists; a bag is never overwritten")
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``omnicrawler run`` (errors go through ``parser.error``: one line, exit 2)."""
    parser.add_argument(
        "--scenario",
        type=_scenario,
        default="vertical_acrylic",
        help="a name from config/scenarios/ or a path to a scenario YAML (%(default)s)",
    )
    parser.add_argument(
        "--speed",
        type=_finite,
        default=0.1,
        help="crawl speed sent on cmd_body, m/s (+ = toward module 1; %(default)s)",
    )
    parser.add_argument(
        "--duration", type=_non_negative, default=10.0, help="sim time, s (%(default)s)"
    )
    parser.add_argument(
        "--settle",
        type=_non_negative,
        default=0.0,
        metavar="S",
        help="hold this long (sim time) before crawling at --speed, s (%(default)s)",
    )
    parser.add_argument("--backend", choices=BACKENDS, default="sim", help="(%(default)s)")
    parser.add_argument(
        "--sea",
        choices=SEA_MODES,
        default="on",
        help="on: SEA torque control at J2/J3, scheduled for the pipe; off: passive springs "
        "instead (the paper's spring-only robot; simulated backends only) (%(default)s)",
    )
    parser.add_argument(
        "--joy-script",
        type=_joy_script,
        metavar="FILE",
        help="replay this joy script through teleop instead of crawling at --speed",
    )
    parser.add_argument(
        "--roll-target-deg",
        type=_finite,
        metavar="DEG",
        help="align the roll about the pipe axis to this angle (roll_alignment), deg",
    )
    parser.add_argument(
        "--mode",
        choices=("lockstep", "free_run"),
        default="lockstep",
        help="lockstep (deterministic, default) or free-running at --rtf",
    )
    parser.add_argument(
        "--rtf", type=_rtf, default=0.0, help="real-time factor, 'max' or 0 = as fast as possible"
    )
    parser.add_argument(
        "--rate", type=_non_negative, help="state publish / control rate, Hz (bridge default)"
    )
    parser.add_argument("--physics-hz", type=_non_negative, help="physics rate, Hz (sim)")
    parser.add_argument(
        "--mu", type=_non_negative, help="override the pipe's true friction (sim; not the SEAs')"
    )
    parser.add_argument(
        "--design-mu",
        type=_positive,
        metavar="MU",
        help="friction the SEA clamping is sized for (default: config/run.yaml sea_online)",
    )
    parser.add_argument("--gui", action="store_true", help="open the pybullet GUI (sim)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="write the climb plot here")
    parser.add_argument(
        "--log",
        type=_new_path,
        metavar="DIR",
        help="record the contract topics to a rosbag2 bag (MCAP) in this new directory",
    )
    parser.add_argument(
        "--can-log",
        type=Path,
        metavar="FILE",
        help="log every CAN frame (.asc or .blf; can and can-emulated backends)",
    )


def options_from_args(args: argparse.Namespace) -> RunOptions:
    """The options of a parsed ``omnicrawler run`` command line."""
    return RunOptions(
        args.scenario,
        args.speed,
        args.duration,
        args.backend,
        args.mode,
        args.rtf,
        args.rate,
        args.physics_hz,
        args.mu,
        args.gui,
        args.sea,
        args.joy_script,
        args.roll_target_deg,
        args.log,
        args.can_log,
        args.settle,
        args.design_mu,
    )


class BackendStartError(RuntimeError):
    """The run's backend failed to start; the text names the original error."""


def _usage_error(message: str) -> Exception:

    return UsageError(f"omnicrawler run: error: {message}")


@dataclass
class RunResult:
    report: dict[str, Any]
    monitor: ClimbMonitor
    completed: bool
    tracking: TorqueTracking = field(default_factory=TorqueTracking)


def execute(opts: RunOptions, progress: Callable[[float], None] = lambda _t: None) -> RunResult:
    """Run the scenario; ``progress`` gets the elapsed backend time about every 0.1 s wall.

    The first SIGINT ends the run early (the summary covers what ran), a second one raises
    KeyboardInterrupt. Raises UsageError for bad parameters, BackendStartError when the
    backend cannot start.
    """
    interrupted = threading.Event()

    def on_sigint(_signum: int, _frame: Any) -> None:
        if interrupted.is_set():
            raise KeyboardInterrupt
        interrupted.set()

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        return _execute(opts, progress, interrupted.is_set)
    finally:
        signal.signal(signal.SIGINT, previous)


def _execute(
    opts: RunOptions, progress: Callable[[float], None], should_stop: Callable[[], bool]
) -> RunResult:

    wall0 = time.monotonic()
    try:
        plan = plan_run(opts)
        bringup = Bringup(opts, plan)
    except (UsageError, InfeasibleError):
        raise
    except ValueError as exc:  # parameters the nodes or the backend rejected, an infeasible plan
        raise _usage_error(str(exc)) from None
    except Exception as exc:  # the backend did not start (no bus, no world): one line
        raise BackendStartError(f"{type(exc).__name__}: {exc}") from exc
    try:
        discovered = bringup.wait_for_discovery()
        bridge = bringup.bridge
        t0 = bridge.now_s()
        completed = bringup.run(opts.duration_s, progress, should_stop)
        sim_time = bridge.now_s() - t0
        stepping = max(bringup.stepping_wall_s, 1e-9)
        report: dict[str, Any] = {
            "scenario": _scenario_label(opts.scenario),
            "backend": opts.backend,
            "sim_time_s": round(sim_time, 6),
            **bringup.monitor.report(),
            "sea": opts.sea,
            "torque_rms_error_nm": bringup.tracking.rms_error_nm(),
            "sea_setpoints_nm": None
            if plan.sea_setpoints_nm is None
            else [round(v, 6) for v in plan.sea_setpoints_nm],
            "speed_cmd_mps": None if opts.joy_script is not None else opts.speed_mps,
            "settle_s": opts.settle_s,
            "mode": opts.mode,
            "publish_rate_hz": bridge.params["publish_rate_hz"],
            "executor": bringup.executor_name,
            "wall_time_s": round(time.monotonic() - wall0, 3),
            "real_time_factor": round(sim_time / stepping, 3),
            "loop_rate_hz": round(bridge.cycles / stepping, 1),
            "lockstep_stalls": bridge.lockstep_stalls,
        }
        if opts.roll_target_deg is not None:
            report["roll_error_deg"] = bringup.roll_error_deg()
        if opts.joy_script is not None:
            report["joy_script"] = opts.joy_script.source
            report["joy_messages"] = bringup.replayer.sent
        if not discovered:
            report["faults"].append("controllers not discovered within 10 s wall (ran anyway)")
        if not completed:
            report["faults"].append("interrupted")
    finally:
        bringup.close()
    if opts.log_dir is not None:
        report["log"] = str(opts.log_dir)
        report["log_messages"] = dict(bringup.log.counts)
    report["verdict"] = verdict(report)
    return RunResult(report, bringup.monitor, completed, bringup.tracking)


def _scenario_label(scenario: str) -> str:
    return Path(scenario).stem if scenario.endswith((".yaml", ".yml")) else scenario


def _human(report: dict[str, Any]) -> str:
    faults = report["faults"]
    commanded = report["speed_cmd_mps"]
    rms = report["torque_rms_error_nm"]
    lines = [
        f"omnicrawler run: {report['scenario']} on {report['backend']}, SEAs {report['sea']}: "
        f"{report['sim_time_s']:.2f} s sim in {report['wall_time_s']:.1f} s wall "
        f"({report['real_time_factor']}× real time, {report['loop_rate_hz']:.0f} Hz loop, "
        f"{report['mode']})",
        f"  climbed {report['climbed_m']:+.4f} m, mean {report['mean_speed_mps']:+.4f} m/s "
        + (f"(commanded {commanded:+.3f})" if commanded is not None else "(joy script)")
        + f"; max slip {report['max_slip_m']:.4f} m; fell: {'YES' if report['fell'] else 'no'}",
    ]
    if report["sea_setpoints_nm"] is not None:
        j2, j3 = report["sea_setpoints_nm"]
        tracking = "n/a" if rms is None else f"{1000 * rms[0]:.2f} / {1000 * rms[1]:.2f} mNm"
        lines.append(f"  SEA setpoints J2/J3 {j2:.3f} / {j3:.3f} Nm, RMS tracking error {tracking}")
    if "roll_error_deg" in report:
        lines.append(f"  roll error at the end: {report['roll_error_deg']}°")
    lines.append("  faults: " + ("none" if not faults else "; ".join(faults)))
    if "log" in report:
        lines.append(f"  telemetry: {report['log']} ({sum(report['log_messages'].values())} msgs)")
    lines.append(f"  verdict: {report['verdict']}")
    return "\n".join(lines)


def handler(args: argparse.Namespace) -> int:
    """``omnicrawler run``: returns 0 (ran), 1 (the backend failed to start, or the design case
    is infeasible: one line "infeasible: ..."), 130 (interrupted); bad arguments raise
    UsageError (exit 2)."""
    opts = options_from_args(args)
    progress = ProgressBar(opts.duration_s)
    try:
        with stdout_to_stderr():
            result = execute(opts, lambda t: progress.update(t, f"t = {t:.2f} s"))
    except BackendStartError as exc:
        print(
            f"omnicrawler run: error: backend {opts.backend!r} did not start: {exc}",
            file=sys.stderr,
        )
        return EXIT_BACKEND
    except InfeasibleError as exc:
        print(exc, file=sys.stderr)
        return EXIT_INFEASIBLE
    finally:
        progress.finish()
    report = result.report
    if args.plot is not None:
        monitor = result.monitor
        plot_climb(
            monitor.recorder,
            args.plot,
            f"{report['scenario']}, SEAs {report['sea']}: "
            + (
                f"{report['speed_cmd_mps']:+.3f} m/s commanded"
                if report["speed_cmd_mps"] is not None
                else "joy script"
            )
            + f" ({report['backend']}, {report['mode']})",
            commanded=None
            if report["speed_cmd_mps"] is None
            else (monitor.speed_mps, monitor.speed_from_s),
            setpoints=result.tracking.setpoints,
        )
        report["plot"] = str(args.plot)
    print(json.dumps(report) if args.json else _human(report))
    return EXIT_OK if result.completed else EXIT_INTERRUPTED
