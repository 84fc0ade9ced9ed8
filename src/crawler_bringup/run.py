"""``omnicrawler run``: the bringup — a scenario in one process, the bridge and the control stack
on one executor (:mod:`crawler_bringup.compose`), planned from the scenario and
``config/run.yaml`` (:mod:`crawler_bringup.plan`), summarised from the contract topics
(:mod:`crawler_bringup.monitor`); its arguments: :mod:`crawler_bringup.run_args`.

Exit codes: 0 the run completed (whatever the robot did: see ``fell`` and ``faults``), 1 the
backend failed to start, the design case is infeasible, or another robot or run publishes on
the run's ROS domain (one line), 2 bad arguments (one line on stderr naming the valid choices
or range), 130 interrupted by SIGINT (the summary of the part that ran is still printed; a
second SIGINT ends the process at once).

The run's ROS domain: ``ROS_DOMAIN_ID`` if set, else a free one picked for the run
(:mod:`crawler_bringup.domain`), reported as ``ros_domain_id``. With ``--namespace NS`` every node,
topic, service and the sim's clock live under ``/NS``, and several runs share one domain.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crawler_bringup.climb_plot import plot_climb
from crawler_bringup.compose import Bringup
from crawler_bringup.domain import DomainError, run_domain
from crawler_bringup.domain_guard import DomainConflictError
from crawler_bringup.errors import UsageError
from crawler_bringup.monitor import ClimbMonitor, TorqueTracking, verdict
from crawler_bringup.plan import InfeasibleError, RunOptions, plan_run
from crawler_bringup.progress import ProgressBar
from crawler_bringup.run_args import add_arguments as add_arguments  # the registry's entry
from crawler_bringup.run_args import check_backend_options, options_from_args
from crawler_sim_bridge.stdio import stdout_to_stderr

EXIT_OK, EXIT_BACKEND, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_INFEASIBLE = 1  # the design case cannot be held: refused before starting
EXIT_CONFLICT = 1  # another robot or run on the ROS domain: refused, or stopped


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


def execute(
    opts: RunOptions,
    progress: Callable[[float], None] = lambda _t: None,
    domain_id: int | None = None,
) -> RunResult:
    """Run the scenario on ROS domain ``domain_id`` (None: the environment's); ``progress``
    gets the elapsed backend time about every 0.1 s wall.

    The first SIGINT ends the run early (the summary covers what ran), a second one ends the
    process at once with exit code 130 (no summary; the bag holds what its last checkpoint
    wrote; a real robot's boards fall to their watchdog and hold). Raises UsageError for bad
    parameters, BackendStartError when the backend cannot start, DomainConflictError when
    something else publishes on the run's topics (crawler_bringup.domain_guard.GUARDED_TOPICS).
    """
    interrupted = threading.Event()

    def on_sigint(_signum: int, _frame: Any) -> None:
        if interrupted.is_set():
            # Not KeyboardInterrupt: raised inside an executor callback, pybind11 turns it into
            # a RuntimeError with a traceback.
            os.write(sys.stderr.fileno(), b"omnicrawler run: aborted (second Ctrl-C)\n")
            os._exit(EXIT_INTERRUPTED)
        interrupted.set()

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        return _execute(opts, progress, interrupted.is_set, domain_id)
    finally:
        signal.signal(signal.SIGINT, previous)


def _execute(
    opts: RunOptions,
    progress: Callable[[float], None],
    should_stop: Callable[[], bool],
    domain_id: int | None,
) -> RunResult:

    wall0 = time.monotonic()
    try:
        plan = plan_run(opts)
        bringup = Bringup(opts, plan, domain_id)
    except (UsageError, InfeasibleError, DomainConflictError):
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
            **bringup.recorder.odometry.report(bringup.monitor.t_s, bringup.monitor.axial_m),
            "sea_setpoints_nm": None
            if plan.sea_setpoints_nm is None
            else [round(v, 6) for v in plan.sea_setpoints_nm],
            "speed_cmd_mps": None
            if opts.joy_script is not None or opts.route is not None
            else opts.speed_mps,
            "settle_s": opts.settle_s,
            "mode": opts.mode,
            "publish_rate_hz": bridge.params["publish_rate_hz"],
            "executor": bringup.executor_name,
            "ros_domain_id": bringup.domain_id,
            "namespace": opts.namespace,
            "wall_time_s": round(time.monotonic() - wall0, 3),
            "real_time_factor": round(sim_time / stepping, 3),
            "loop_rate_hz": round(bridge.cycles / stepping, 1),
            "lockstep_stalls": bridge.lockstep_stalls,
        }
        if opts.roll_target_deg is not None:
            report["roll_error_deg"] = bringup.roll_error_deg()
        if opts.route is not None:
            report["route"] = bringup.route_report()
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
        + (
            f"(commanded {commanded:+.3f})"
            if commanded is not None
            else "(route)"
            if "route" in report
            else "(joy script)"
        )
        + f"; max slip {report['max_slip_m']:.4f} m; fell: {'YES' if report['fell'] else 'no'}",
    ]
    if report["sea_setpoints_nm"] is not None:
        j2, j3 = report["sea_setpoints_nm"]
        tracking = "n/a" if rms is None else f"{1000 * rms[0]:.2f} / {1000 * rms[1]:.2f} mNm"
        lines.append(f"  SEA setpoints J2/J3 {j2:.3f} / {j3:.3f} Nm, RMS tracking error {tracking}")
    if "route" in report:
        r = report["route"]
        lines.append(
            f"  route: {r['state']}, {r['segments_done']} segments done, end error "
            + ("n/a" if r["end_error_m"] is None else f"{1000 * r['end_error_m']:.1f} mm")
            + (f"; {r['error']}" if r["error"] else "")
        )
    if "roll_error_deg" in report:
        lines.append(f"  roll error at the end: {report['roll_error_deg']}°")
    if report.get("odom_error_pct") is not None and report["odom_position_error_m"] is not None:
        lines.append(
            f"  odometry {report['odom_distance_m']:+.4f} m along the pipe, error "
            f"{1000 * report['odom_error_m']:+.1f} mm ({report['odom_error_pct']:.2f} % of "
            f"{report['odom_travelled_m']:.3f} m), position error "
            f"{1000 * report['odom_position_error_m']:.1f} mm"
        )
    lines.append("  faults: " + ("none" if not faults else "; ".join(faults)))
    if "log" in report:
        lines.append(f"  telemetry: {report['log']} ({sum(report['log_messages'].values())} msgs)")
    lines.append(f"  verdict: {report['verdict']}")
    return "\n".join(lines)


def _plot(path: Path, result: RunResult) -> None:
    report, monitor = result.report, result.monitor
    commanded = report["speed_cmd_mps"]
    plot_climb(
        monitor.recorder,
        path,
        f"{report['scenario']}, SEAs {report['sea']}: "
        + (
            f"{commanded:+.3f} m/s commanded"
            if commanded is not None
            else "route"
            if "route" in report
            else "joy script"
        )
        + f" ({report['backend']}, {report['mode']})",
        commanded=None if commanded is None else (monitor.speed_mps, monitor.speed_from_s),
        setpoints=result.tracking.setpoints,
        route=monitor.route_m,
    )


def handler(args: argparse.Namespace) -> int:
    """``omnicrawler run``: returns 0 (ran), 1 (the backend failed to start, the design case
    is infeasible: one line "infeasible: ...", or another robot or run on the ROS domain),
    130 (interrupted); bad arguments raise UsageError (exit 2)."""
    check_backend_options(args)
    opts = options_from_args(args)
    progress = ProgressBar(opts.duration_s)
    try:
        with run_domain() as (domain_id, picked), stdout_to_stderr():
            if picked:
                print(f"omnicrawler run: on ROS_DOMAIN_ID {domain_id} (picked)", file=sys.stderr)
            result = execute(
                opts, lambda t: progress.update(t, f"t = {t:.2f} s"), domain_id=domain_id
            )
    except DomainError as exc:
        raise _usage_error(str(exc)) from None
    except BackendStartError as exc:
        print(
            f"omnicrawler run: error: backend {opts.backend!r} did not start: {exc}",
            file=sys.stderr,
        )
        return EXIT_BACKEND
    except InfeasibleError as exc:
        print(exc, file=sys.stderr)
        return EXIT_INFEASIBLE
    except DomainConflictError as exc:
        print(f"omnicrawler run: error: {exc}", file=sys.stderr)
        return EXIT_CONFLICT
    finally:
        progress.finish()
    report = result.report
    if args.plot is not None:
        try:
            _plot(args.plot, result)
            report["plot"] = str(args.plot)
        except (OSError, ValueError) as exc:  # checked before the run; a disk can still fill
            report["faults"].append(f"plot not written: {exc}")
    print(json.dumps(report) if args.json else _human(report))
    return EXIT_OK if result.completed else EXIT_INTERRUPTED
