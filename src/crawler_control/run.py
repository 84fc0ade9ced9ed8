"""``omnicrawler run``: a scenario in one process — the bridge and the controllers on one executor.

Today the composition is the bridge over the chosen backend, an open-loop crawl commander
(constant sprocket speed through ``module_commands``) and a recorder that turns the ground-truth
topics into the summary (:class:`ClimbMonitor`, pure). It is built to grow into the bringup of
the control stack: nodes are added to :class:`Bringup` and report fields to the summary dict.

Exit codes: 0 the run completed (whatever the robot did: see ``fell`` and ``faults``), 1 the
backend failed to start (one line), 2 bad arguments (one line on stderr naming the valid
choices), 130 interrupted by SIGINT (the summary of the part that ran is still printed).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from crawler_msgs_py.backend import BACKENDS
from crawler_msgs_py.messages import ContactTruth, Diagnostic, Level, RobotState
from crawler_msgs_py.names import MODULES, PASSIVE_JOINTS, Topics

EXIT_OK, EXIT_BACKEND, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

#: backend name -> its bridge module: BACKEND_SPECS and make_node(**node_kwargs) -> BridgeNode
BRIDGE_MODULES: dict[str, str] = {
    "sim": "crawler_sim_bridge.node",
    "can": "crawler_hw_bridge.node",
    "can-emulated": "crawler_hw_bridge.node",
}
FALL_THRESHOLD_M = 0.05
CONTACT_LOST_N = 0.05  # total wall normal force below this = no contact, N
CONTACT_LOST_S = 0.1  # ... for this long (after contact was made) = lost the wall, s


# ---------------------------------------------------------------------------------- pure core


@dataclass
class ClimbMonitor:
    """Climb figures from ground truth, fed sample by sample (pure).

    ``climbed_m`` is the newest axial displacement of ``base_link`` (+ = toward module 1, up in a
    vertical pipe). Slip per module is the time integral of its slip velocity; ``max_slip_m``
    the largest magnitude any module reached. The robot *fell* when it ended up more than
    ``fall_threshold_m`` behind its best position in the commanded direction — for a climb, it
    slid back that far from its highest point; for a descent, it went that much further down
    than commanded. The wall contact is lost when the total normal force stays below
    ``contact_lost_n`` for ``contact_lost_s`` after contact was made. Diagnostics at WARN or
    above are kept (first message per status name).
    """

    speed_mps: float
    fall_threshold_m: float = FALL_THRESHOLD_M
    contact_lost_n: float = CONTACT_LOST_N
    contact_lost_s: float = CONTACT_LOST_S
    t_s: list[float] = field(default_factory=list)
    axial_m: list[float] = field(default_factory=list)
    normal_n: list[np.ndarray] = field(default_factory=list)
    state_t_s: list[float] = field(default_factory=list)
    joint_torque_nm: list[np.ndarray] = field(default_factory=list)
    _state_stamp_s: float | None = None
    _pending: ContactTruth | None = None
    _slip_m: np.ndarray = field(default_factory=lambda: np.zeros(len(MODULES)))
    _max_slip_m: float = 0.0
    _best_m: float = -math.inf
    _drawdown_m: float = 0.0
    _fell_at_s: float | None = None
    _had_contact: bool = False
    _no_contact_since_s: float | None = None
    _contact_lost_at_s: float | None = None
    _diagnostics: dict[str, Diagnostic] = field(default_factory=dict)

    def set_time(self, t_s: float) -> None:
        """The stamp of the newest state. It dates the ground-truth sample of the same cycle,
        which carries no stamp and may arrive before or after its state."""
        self._state_stamp_s = t_s
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self.add_contacts(pending)

    def add_state(self, state: RobotState) -> None:
        """A state for the joint-torque record (also dates ground truth, see `set_time`)."""
        self.state_t_s.append(state.stamp_s)
        self.joint_torque_nm.append(state.select(PASSIVE_JOINTS, "effort"))
        self.set_time(state.stamp_s)

    def add_contacts(self, contacts: ContactTruth, t_s: float | None = None) -> None:
        """One ground-truth sample at ``t_s`` (default: the newest state stamp not used yet;
        without one the sample waits for the next state)."""
        t = self._state_stamp_s if t_s is None else t_s
        if t is None or (self.t_s and t <= self.t_s[-1]):
            self._pending = contacts
            return
        if self.t_s:
            self._slip_m += contacts.slip_velocity_mps * (t - self.t_s[-1])
            self._max_slip_m = max(self._max_slip_m, float(np.max(np.abs(self._slip_m))))
        x = contacts.axial_position_m
        progress = x - min(self.speed_mps, 0.0) * (t - (self.t_s[0] if self.t_s else t))
        self._best_m = max(self._best_m, progress)
        self._drawdown_m = max(self._drawdown_m, self._best_m - progress)
        if self._fell_at_s is None and self._drawdown_m > self.fall_threshold_m:
            self._fell_at_s = t
        if contacts.normal_force_n.sum() >= self.contact_lost_n:
            self._had_contact, self._no_contact_since_s = True, None
        elif self._had_contact and self._no_contact_since_s is None:
            self._no_contact_since_s = t
        if (
            self._contact_lost_at_s is None
            and self._no_contact_since_s is not None
            and t - self._no_contact_since_s >= self.contact_lost_s
        ):
            self._contact_lost_at_s = self._no_contact_since_s
        self.t_s.append(t)
        self.axial_m.append(x)
        self.normal_n.append(contacts.normal_force_n)

    def add_diagnostic(self, entry: Diagnostic, t_s: float) -> None:
        if entry.level >= Level.WARN and entry.level != Level.STALE:
            self._diagnostics.setdefault(entry.name, entry)

    @property
    def fell(self) -> bool:
        return self._fell_at_s is not None

    def faults(self) -> list[str]:
        out = [f"{d.level.name}: {d.name}: {d.message}" for d in self._diagnostics.values()]
        if self._fell_at_s is not None:
            out.append(
                f"fell: {self._drawdown_m:.3f} m behind its best position "
                f"(first > {self.fall_threshold_m} m at t = {self._fell_at_s:.3f} s)"
            )
        if self._contact_lost_at_s is not None:
            out.append(f"lost wall contact at t = {self._contact_lost_at_s:.3f} s")
        if not self.t_s:
            out.append("no ground truth received (backend without ground truth?)")
        return out

    def report(self) -> dict[str, Any]:
        """climbed_m, mean_speed_mps (over the observed window), max_slip_m, fell, faults."""
        climbed = self.axial_m[-1] if self.axial_m else 0.0
        span = self.t_s[-1] - self.t_s[0] if len(self.t_s) > 1 else 0.0
        moved = climbed - self.axial_m[0] if self.axial_m else 0.0
        return {
            "climbed_m": round(climbed, 6),
            "mean_speed_mps": round(moved / span, 6) if span > 0 else 0.0,
            "max_slip_m": round(self._max_slip_m, 6),
            "fell": self.fell,
            "faults": self.faults(),
        }


class ProgressBar:
    """A one-line progress bar on a terminal (nothing when ``stream`` is not a TTY)."""

    def __init__(self, total: float, stream: TextIO = sys.stderr, width: int = 30) -> None:
        self.total, self.stream, self.width = total, stream, width
        self.enabled = stream.isatty()
        self._shown = -1

    def update(self, done: float, note: str = "") -> None:
        if not self.enabled:
            return
        frac = 1.0 if self.total <= 0 else min(max(done / self.total, 0.0), 1.0)
        cells = round(frac * self.width)
        if cells == self._shown and not note:
            return
        self._shown = cells
        bar = "#" * cells + "." * (self.width - cells)
        self.stream.write(f"\r[{bar}] {frac * 100:5.1f}%  {note}")
        self.stream.flush()

    def finish(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def plot_climb(monitor: ClimbMonitor, path: Path, title: str) -> None:
    """Axial displacement, per-module normal force and joint torques vs time (Agg backend)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax_x, ax_n, ax_t = fig.subplots(3, 1, sharex=True)
    t = np.asarray(monitor.t_s)
    if t.size:
        ax_x.plot(t, monitor.axial_m, label="ground truth")
        ax_x.plot(t, monitor.axial_m[0] + monitor.speed_mps * (t - t[0]), "--", label="commanded")
        normal = np.asarray(monitor.normal_n)
        for i, name in enumerate(MODULES):
            ax_n.plot(t, normal[:, i], label=name)
    if monitor.state_t_s:
        torques = np.asarray(monitor.joint_torque_nm)
        for j, name in enumerate(PASSIVE_JOINTS):
            ax_t.plot(monitor.state_t_s, torques[:, j], label=name)
    ax_x.set_ylabel("axial displacement [m]")
    ax_n.set_ylabel("wall normal force [N]")
    ax_t.set_ylabel("joint torque [Nm]")
    ax_t.set_xlabel("sim time [s]")
    for ax in (ax_x, ax_n, ax_t):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


# ---------------------------------------------------------------------------------- arguments


def _scenario(text: str) -> str:
    """A scenario name or YAML path, validated by loading it (the sim's scenario format)."""
    from crawler_sim_bridge.scenario import ScenarioError, load_scenario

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
        help="crawl speed, m/s (+ = toward module 1; %(default)s)",
    )
    parser.add_argument(
        "--duration", type=_non_negative, default=10.0, help="sim time, s (%(default)s)"
    )
    parser.add_argument("--backend", choices=sorted(BACKENDS), default="sim", help="(%(default)s)")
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
    parser.add_argument("--mu", type=_non_negative, help="override the scenario's friction (sim)")
    parser.add_argument("--gui", action="store_true", help="open the pybullet GUI (sim)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="write the climb plot here")


@dataclass(frozen=True)
class RunOptions:
    scenario: str
    speed_mps: float
    duration_s: float
    backend: str
    mode: str
    rtf: float
    rate_hz: float | None
    physics_hz: float | None
    mu: float | None
    gui: bool

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RunOptions:
        return cls(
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
        )


class BackendStartError(RuntimeError):
    """The run's backend failed to start; the text names the original error."""


def _usage_error(message: str) -> Exception:
    from crawler_control.cli import UsageError

    return UsageError(f"omnicrawler run: error: {message}")


# ---------------------------------------------------------------------------------- composition


def _bridge_module(backend: str) -> Any:
    try:
        return importlib.import_module(BRIDGE_MODULES[backend])
    except ImportError as exc:
        raise _usage_error(
            f"backend {backend!r} is not available ({exc}); available: "
            f"{', '.join(n for n in BRIDGE_MODULES if _importable(BRIDGE_MODULES[n]))}"
        ) from None


def _importable(module: str) -> bool:
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def _make_executor(context: Any) -> tuple[Any, str]:
    """EventsExecutor where it works, else the SingleThreadedExecutor (and its name)."""
    from rclpy.executors import SingleThreadedExecutor

    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context), "EventsExecutor"
    except (ImportError, AttributeError, RuntimeError, TypeError):
        return SingleThreadedExecutor(context=context), "SingleThreadedExecutor"


class Bringup:
    """The nodes of one run on one executor. Close with :meth:`close` (idempotent)."""

    def __init__(self, opts: RunOptions) -> None:
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        from crawler_control.bridge_node import BRIDGE_SPECS
        from crawler_control.config import RobotParams
        from crawler_control.run_nodes import CrawlCommander, RunRecorder

        bridge_module = _bridge_module(opts.backend)
        self.opts = opts
        self.context = rclpy.Context()
        # No rclpy signal handlers: `execute` handles SIGINT itself (rclpy's handler does not
        # stop a spin on a non-default context).
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.nodes: list[Any] = []
        self.stepping_wall_s = 0.0
        try:
            self.executor, self.executor_name = _make_executor(self.context)
            overrides = {
                "backend": opts.backend,
                "scenario": opts.scenario,
                "gui": opts.gui,
                "mode": opts.mode,
                "real_time_factor": opts.rtf,
                "lockstep_topics": [Topics.MODULE_COMMANDS],
                "publish_rate_hz": opts.rate_hz,
                "physics_hz": opts.physics_hz,
                "mu": opts.mu,
            }
            names = {spec.name for spec in (*BRIDGE_SPECS, *bridge_module.BACKEND_SPECS)}
            params = [Parameter(k, value=v) for k, v in overrides.items() if v is not None]
            self.bridge = bridge_module.make_node(
                context=self.context,
                parameter_overrides=[p for p in params if p.name in names],
                paused=True,
            )
            self.add(self.bridge)
            radius = RobotParams.from_yaml().sprocket_radius_m
            self.monitor = ClimbMonitor(opts.speed_mps)
            self.add(CrawlCommander(opts.speed_mps / radius, context=self.context))
            self.recorder = self.add(RunRecorder(self.monitor, context=self.context))
        except BaseException:
            self.close()
            raise

    def add(self, node: Any) -> Any:
        """Put ``node`` on the run's executor (closed with the run)."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def wait_for_discovery(self, timeout_s: float = 10.0) -> bool:
        """Spin until the bridge and the commander see each other (False on timeout)."""
        deadline = time.monotonic() + timeout_s
        bridge = self.bridge
        while time.monotonic() < deadline:
            if (
                bridge.count_subscribers(Topics.JOINT_STATES) >= 2
                and bridge.count_publishers(Topics.MODULE_COMMANDS) >= 1
                and bridge.count_subscribers(Topics.GROUND_TRUTH_CONTACTS) >= 1
            ):
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return False

    def run(
        self,
        duration_s: float,
        progress: Callable[[float], None],
        should_stop: Callable[[], bool] = lambda: False,
    ) -> bool:
        """Step ``duration_s`` of backend time; ``progress`` gets the elapsed backend time about
        every 0.1 s of wall time. Returns False if ``should_stop`` ended it early."""
        from rclpy.clock import Clock, ClockType
        from rclpy.task import Future

        bridge = self.bridge
        start = bridge.now_s()
        bridge.end_time_s = start + duration_s
        done = Future()

        def _finish() -> None:
            if not done.done():
                done.set_result(True)

        def _watch() -> None:
            elapsed = bridge.now_s() - start
            progress(elapsed)
            if should_stop() or elapsed >= duration_s - 1e-9:  # (also: nothing to step)
                _finish()

        timer = bridge.create_timer(0.1, _watch, clock=Clock(clock_type=ClockType.STEADY_TIME))
        bridge.on_end = _finish
        wall0 = time.monotonic()
        bridge.paused = False
        try:
            # Bounded waits: EventsExecutor's spin_until_future_complete without a timeout
            # busy-spins past the future's completion (rclpy Jazzy).
            while not done.done() and not should_stop() and self.context.ok():
                self.executor.spin_until_future_complete(done, timeout_sec=0.5)
            bridge.paused = True
            self.stepping_wall_s = (bridge.ended_wall_s or time.monotonic()) - wall0
            progress(bridge.now_s() - start)
            self._drain()
        finally:
            bridge.on_end = None
            timer.destroy()
        return bridge.now_s() >= bridge.end_time_s - 1e-9

    def _drain(self, quiet_s: float = 0.05) -> None:
        """Let the last published samples reach the recorder."""
        deadline = time.monotonic() + quiet_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        import rclpy

        for node in reversed(self.nodes):
            getattr(node, "shutdown", lambda: None)()
        executor = getattr(self, "executor", None)
        if executor is not None:
            executor.shutdown()
        for node in reversed(self.nodes):
            node.destroy_node()
        self.nodes = []
        rclpy.try_shutdown(context=self.context)


@dataclass
class RunResult:
    report: dict[str, Any]
    monitor: ClimbMonitor
    completed: bool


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
    from crawler_control.cli import UsageError

    wall0 = time.monotonic()
    try:
        bringup = Bringup(opts)
    except UsageError:
        raise
    except ValueError as exc:  # parameters the bridge or the backend rejected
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
            "speed_cmd_mps": opts.speed_mps,
            "mode": opts.mode,
            "publish_rate_hz": bridge.params["publish_rate_hz"],
            "executor": bringup.executor_name,
            "wall_time_s": round(time.monotonic() - wall0, 3),
            "real_time_factor": round(sim_time / stepping, 3),
            "loop_rate_hz": round(bridge.cycles / stepping, 1),
            "lockstep_stalls": bridge.lockstep_stalls,
        }
        if not discovered:
            report["faults"].append("controllers not discovered within 10 s wall (ran anyway)")
        if not completed:
            report["faults"].append("interrupted")
        return RunResult(report, bringup.monitor, completed)
    finally:
        bringup.close()


def _scenario_label(scenario: str) -> str:
    return Path(scenario).stem if scenario.endswith((".yaml", ".yml")) else scenario


def _human(report: dict[str, Any]) -> str:
    faults = report["faults"]
    return "\n".join(
        [
            f"omnicrawler run: {report['scenario']} on {report['backend']}: "
            f"{report['sim_time_s']:.2f} s sim in {report['wall_time_s']:.1f} s wall "
            f"({report['real_time_factor']}× real time, {report['mode']})",
            f"  climbed {report['climbed_m']:+.4f} m, mean {report['mean_speed_mps']:+.4f} m/s "
            f"(commanded {report['speed_cmd_mps']:+.3f}); max slip {report['max_slip_m']:.4f} m; "
            f"fell: {'YES' if report['fell'] else 'no'}",
            "  faults: " + ("none" if not faults else "; ".join(faults)),
        ]
    )


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send file descriptor 1 to stderr meanwhile: pybullet's C code prints on stdout, and
    ``--json`` promises exactly one JSON object there."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def handler(args: argparse.Namespace) -> int:
    """``omnicrawler run``: returns 0 (ran), 1 (the backend failed to start), 130 (interrupted);
    bad arguments raise UsageError (exit 2)."""
    opts = RunOptions.from_args(args)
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
    finally:
        progress.finish()
    report = result.report
    if args.plot is not None:
        plot_climb(
            result.monitor,
            args.plot,
            f"{report['scenario']}: {report['speed_cmd_mps']:+.3f} m/s commanded "
            f"({report['backend']}, {report['mode']})",
        )
        report["plot"] = str(args.plot)
    print(json.dumps(report) if args.json else _human(report))
    return EXIT_OK if result.completed else EXIT_INTERRUPTED
