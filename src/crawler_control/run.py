"""``omnicrawler run``: the bringup — a scenario in one process, the bridge and the control stack
on one executor.

The composition (:class:`Bringup`): the bridge over the chosen backend (lockstep by default);
teleop, module_sync, roll_alignment and — with ``--sea on`` — sea_torque_controller, each from
its YAML under ``config/`` with the pipe-dependent parameters set from the scenario
(:func:`plan_run`, pure); the operator: a :class:`~crawler_control.run_nodes.RunCommander`
publishing ``cmd_body`` at ``--speed`` (and ``roll_target`` for ``--roll-target-deg``) or a
:class:`~crawler_control.run_nodes.JoyReplayer` replaying ``--joy-script``; a recorder that turns
the contract topics into the summary (:class:`ClimbMonitor`, :class:`TorqueTracking`, pure);
optionally the telemetry bag (``--log``). How the simulated robot is set up (springs, SEA
schedule) comes from ``config/run.yaml``.

Exit codes: 0 the run completed (whatever the robot did: see ``fell`` and ``faults``), 1 the
backend failed to start (one line), 2 bad arguments (one line on stderr naming the valid
choices), 130 interrupted by SIGINT (the summary of the part that ran is still printed).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from crawler_control.stdio import stdout_to_stderr
from crawler_msgs_py.backend import BACKENDS
from crawler_msgs_py.messages import ContactTruth, Diagnostic, Level, RobotState, roll_about_axis
from crawler_msgs_py.names import MODULES, PASSIVE_JOINTS, SEA_JOINTS, Topics

EXIT_OK, EXIT_BACKEND, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

#: backend name -> its bridge module: BACKEND_SPECS and make_node(**node_kwargs) -> BridgeNode
BRIDGE_MODULES: dict[str, str] = {
    "sim": "crawler_sim_bridge.node",
    "can": "crawler_hw_bridge.node",
    "can-emulated": "crawler_hw_bridge.node",
}
SEA_MODES = ("on", "off")
#: Topics of the telemetry bag (``--log``); the ones a backend does not produce stay empty.
LOG_TOPICS: tuple[str, ...] = (
    Topics.JOINT_STATES,
    Topics.IMU,
    Topics.BODY_COMMAND,
    Topics.MODULE_COMMANDS,
    Topics.SEA_COMMANDS,
    Topics.SEA_SETPOINTS,
    Topics.E_STOP,
    Topics.DIAGNOSTICS,
    Topics.JOY,
    Topics.ROLL_TARGET,
    Topics.ROLL_COMMAND,
    Topics.GROUND_TRUTH_POSE,
    Topics.GROUND_TRUTH_CONTACTS,
)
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
    speed_from_s: float = 0.0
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
        t0 = max(self.t_s[0] if self.t_s else t, self.speed_from_s)
        progress = x - min(self.speed_mps, 0.0) * max(t - t0, 0.0)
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
        """climbed_m, mean_speed_mps (over the observed window from ``speed_from_s``),
        max_slip_m, fell, faults."""
        climbed = self.axial_m[-1] if self.axial_m else 0.0
        first = int(np.searchsorted(self.t_s, self.speed_from_s - 1e-9))
        first = min(first, max(len(self.t_s) - 1, 0))
        span = self.t_s[-1] - self.t_s[first] if len(self.t_s) > 1 else 0.0
        moved = climbed - self.axial_m[first] if self.axial_m else 0.0
        return {
            "climbed_m": round(climbed, 6),
            "mean_speed_mps": round(moved / span, 6) if span > 0 else 0.0,
            "max_slip_m": round(self._max_slip_m, 6),
            "fell": self.fell,
            "faults": self.faults(),
        }


@dataclass
class TorqueTracking:
    """SEA torque tracking (pure): the spring torque estimates of J2/J3 (``joint_states``
    effort) against the newest setpoint on ``sea_setpoints``, over the samples from ``from_s``
    (backend time) on that have a setpoint."""

    from_s: float = 0.0
    setpoint_nm: np.ndarray | None = None
    setpoints: list[tuple[float, np.ndarray]] = field(default_factory=list)
    _sum_sq: np.ndarray = field(default_factory=lambda: np.zeros(len(SEA_JOINTS)))
    _count: int = 0
    _last_t_s: float = 0.0

    def set_setpoint(self, effort_nm: Any) -> None:
        """A new setpoint (Nm, J2, J3), valid from the newest sample's time on."""
        self.setpoint_nm = np.asarray(effort_nm, dtype=float).copy()
        self.setpoints.append((self._last_t_s, self.setpoint_nm))

    def add(self, t_s: float, torque_nm: Any) -> None:
        """One sample of the measured torques (Nm, J2, J3) at ``t_s``."""
        self._last_t_s = t_s
        if self.setpoint_nm is not None and t_s >= self.from_s - 1e-9:
            self._sum_sq += (np.asarray(torque_nm, dtype=float) - self.setpoint_nm) ** 2
            self._count += 1

    def rms_error_nm(self) -> list[float] | None:
        """RMS of measured − setpoint per SEA (Nm), None before any setpoint sample."""
        if self._count == 0:
            return None
        return [round(float(v), 6) for v in np.sqrt(self._sum_sq / self._count)]


def verdict(report: dict[str, Any]) -> str:
    """One line on what the robot physically did (from the report's fields)."""
    if report["fell"]:
        return f"SLIPS: lost its grip (net {report['climbed_m']:+.3f} m, see faults)"
    if any(f.startswith("lost wall contact") for f in report["faults"]):
        return "LOST THE WALL: no wall contact (see faults)"
    if abs(report["climbed_m"]) < 0.005:
        return f"HOLDS: net {1000 * report['climbed_m']:+.1f} mm"
    way = "climbs" if report["climbed_m"] > 0 else "descends"
    return (
        f"HOLDS and {way} {report['climbed_m']:+.3f} m at {report['mean_speed_mps']:+.4f} m/s "
        f"mean, max slip {report['max_slip_m']:.4f} m"
    )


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


def plot_climb(
    monitor: ClimbMonitor,
    path: Path,
    title: str,
    tracking: TorqueTracking | None = None,
    commanded: bool = True,
) -> None:
    """Axial displacement (with the commanded line), per-module normal force and joint torques
    (with the SEA setpoints, dashed) vs time (Agg backend)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax_x, ax_n, ax_t = fig.subplots(3, 1, sharex=True)
    t = np.asarray(monitor.t_s)
    if t.size:
        ax_x.plot(t, monitor.axial_m, label="ground truth")
        if commanded:
            t0 = max(t[0], monitor.speed_from_s)
            x0 = float(np.interp(t0, t, monitor.axial_m))
            line = x0 + monitor.speed_mps * np.maximum(t - t0, 0.0)
            ax_x.plot(t, line, "--", label="commanded")
        normal = np.asarray(monitor.normal_n)
        for i, name in enumerate(MODULES):
            ax_n.plot(t, normal[:, i], label=name)
    if monitor.state_t_s:
        torques = np.asarray(monitor.joint_torque_nm)
        for j, name in enumerate(PASSIVE_JOINTS):
            ax_t.plot(monitor.state_t_s, torques[:, j], label=name)
        if tracking is not None and tracking.setpoints:
            end = monitor.state_t_s[-1]
            times = [max(ts, monitor.state_t_s[0]) for ts, _ in tracking.setpoints] + [end]
            values = np.array([sp for _, sp in tracking.setpoints])
            for k in range(len(SEA_JOINTS)):
                ys = [*values[:, k], values[-1, k]]
                ax_t.step(
                    times,
                    ys,
                    "--",
                    where="post",
                    color="k",
                    lw=0.8,
                    label="J2/J3 setpoints" if k == 0 else None,
                )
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


def _joy_script(text: str) -> Any:
    from crawler_control.joy_script import JoyScriptError, load_joy_script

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
    parser.add_argument("--backend", choices=sorted(BACKENDS), default="sim", help="(%(default)s)")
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
    parser.add_argument("--mu", type=_non_negative, help="override the scenario's friction (sim)")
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


@dataclass(frozen=True)
class RunOptions:
    """What ``omnicrawler run`` was asked to do (see :func:`add_arguments`)."""

    scenario: str
    speed_mps: float = 0.1
    duration_s: float = 10.0
    backend: str = "sim"
    mode: str = "lockstep"
    rtf: float = 0.0
    rate_hz: float | None = None
    physics_hz: float | None = None
    mu: float | None = None
    gui: bool = False
    sea: str = "on"
    joy_script: Any = None  # a crawler_control.joy_script.JoyScript
    roll_target_deg: float | None = None
    log_dir: Path | None = None
    can_log: Path | None = None
    settle_s: float = 0.0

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
            args.sea,
            args.joy_script,
            args.roll_target_deg,
            args.log,
            args.can_log,
            args.settle,
        )


class BackendStartError(RuntimeError):
    """The run's backend failed to start; the text names the original error."""


def _usage_error(message: str) -> Exception:
    from crawler_control.cli import UsageError

    return UsageError(f"omnicrawler run: error: {message}")


# ---------------------------------------------------------------------------------- the plan


@dataclass(frozen=True)
class Pipe:
    """The pipe at the robot's start (from the scenario): diameter (m), friction, incline
    (deg, 90 = vertical), robot roll (deg) and the unit axis toward the robot's front."""

    diameter_m: float
    mu: float
    incline_deg: float
    roll_deg: float
    axis: tuple[float, float, float]

    @classmethod
    def of(cls, scenario: Any, mu: float | None = None) -> Pipe:
        """From a `crawler_sim_bridge.scenario.Scenario`; ``mu`` replaces its friction."""
        _, tangent, _, _ = scenario.main.frame_at(scenario.start_s_m)
        axis = tuple(float(v) for v in np.asarray(tangent) / np.linalg.norm(tangent))
        incline = math.degrees(math.asin(float(np.clip(axis[2], -1.0, 1.0))))
        return cls(
            scenario.start_diameter_m,
            float(scenario.mu if mu is None else mu),
            round(incline, 9),
            scenario.roll_deg,
            axis,  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class RunPlan:
    """What the bringup derives from the options, the scenario and ``config/run.yaml`` (pure).

    ``sim_kwargs``: SimBackend ``joints`` / ``preload_from`` for simulated backends (empty for
    ``can``); ``params``: parameter overrides per node name (on top of the node's YAML);
    ``sea_model`` / ``sea_setpoints_nm``: the schedule (None with ``--sea off``);
    ``load_share``: module_sync's load share (the statics normal forces of the clamping case).
    """

    pipe: Pipe
    sim_kwargs: dict[str, Any]
    params: dict[str, dict[str, Any]]
    sea_model: str | None
    sea_setpoints_nm: tuple[float, float] | None
    load_share: tuple[float, float, float]
    sim_time: bool


def _solve(params: Any, case: Any, model: str, fallback: str, margin: float = 1.0) -> Any:
    """The statics optimum with ``model``, or with ``fallback`` where ``model`` does not apply
    (the paper model is vertical-only). Raises ValueError if infeasible."""
    from crawler_control import statics

    try:
        result = statics.solve(params, case, model=model, margin=margin)
    except ValueError:
        model = fallback
        result = statics.solve(params, case, model=model, margin=margin)
    if not result.feasible or result.torque_nm is None:
        raise ValueError(
            f"statics ({model}) for D = {case.diameter_m} m, μ = {case.mu}, incline "
            f"{case.incline_deg:g}°: {result.message}"
        )
    return result, model


def spring_joints(params: Any, design: dict[str, Any], diameter_m: float) -> dict[str, Any]:
    """SimBackend ``joints`` overrides for torsion springs designed as ``design`` (statics
    model, μ, margin) in a vertical pipe of the robot's design diameter, with the paper's
    stiffness k = τ/Δθ, wound up by the wind-up of a pipe of ``diameter_m``. Raises ValueError
    if the design case is infeasible."""
    from crawler_control import statics

    case = statics.PipeCase(params.design_pipe_diameter_m, float(design["mu"]), 90.0, 0.0)
    result, _ = _solve(params, case, design["model"], design["model"], float(design["margin"]))
    k_deg = np.abs(
        np.array(result.torque_nm) / np.array(statics.windup_deg(params, case.diameter_m))
    )
    preload = k_deg * np.array(statics.windup_deg(params, diameter_m))
    return {
        j: {"preload_nm": float(t), "stiffness_nm_per_rad": float(math.degrees(k))}
        for j, t, k in zip(PASSIVE_JOINTS, preload, k_deg, strict=True)
    }


def plan_run(opts: RunOptions, config: dict[str, Any] | None = None) -> RunPlan:
    """The plan of a run. ``config`` is the ``run`` mapping of ``config/run.yaml`` (default:
    that file). Raises ValueError for an infeasible schedule or spring design, or ``--sea off``
    on the real bus."""
    from crawler_control import statics
    from crawler_control.config import RobotParams, load_yaml
    from crawler_sim_bridge.scenario import load_scenario

    cfg = config if config is not None else load_yaml("run.yaml")["run"]
    robot = RobotParams.from_yaml()
    scenario = load_scenario(opts.scenario)
    pipe = Pipe.of(scenario, opts.mu)
    simulated = opts.backend != "can"
    if opts.sea == "off" and not simulated:
        raise ValueError("--sea off swaps the SEAs for springs: simulated backends only")
    springs, schedule = cfg["springs"], cfg["sea_schedule"]
    joints: dict[str, Any] = {}
    if simulated and scenario.preload_from is None:
        joints = spring_joints(robot, springs, pipe.diameter_m)
    if opts.sea == "off":
        for j in SEA_JOINTS:
            joints[j] = {**joints.get(j, {}), "mode": "spring"}
    case = statics.PipeCase(pipe.diameter_m, pipe.mu, pipe.incline_deg, pipe.roll_deg)
    if opts.sea == "on":
        result, sea_model = _solve(
            robot, case, schedule["model"], schedule["fallback_model"], float(schedule["margin"])
        )
        setpoints = (float(result.torque_nm[1]), float(result.torque_nm[2]))
        share_case = case
        share_model = sea_model
    else:
        sea_model, setpoints = None, None
        share_case = statics.PipeCase(
            pipe.diameter_m, float(springs["mu"]), pipe.incline_deg, pipe.roll_deg
        )
        share_model = springs["model"]
    shared, _ = _solve(robot, share_case, share_model, schedule["fallback_model"])
    normal = np.asarray(shared.normal_n, dtype=float)
    share = tuple(float(v) for v in (normal / normal.max() if normal.max() > 0 else normal + 1))
    params: dict[str, dict[str, Any]] = {
        "module_sync": {
            "pipe_diameter_m": pipe.diameter_m,
            "load.incline_deg": pipe.incline_deg,
            "load.share": list(share),
        },
        "roll_alignment": {"pipe_axis": list(pipe.axis)},
    }
    if opts.sea == "on":
        params["sea_torque_controller"] = {
            "setpoint_source": "schedule",
            "schedule.diameter_m": pipe.diameter_m,
            "schedule.mu": pipe.mu,
            "schedule.incline_deg": pipe.incline_deg,
            "schedule.roll_deg": pipe.roll_deg,
            "schedule.margin": float(schedule["margin"]),
            "schedule.model": sea_model,
        }
    return RunPlan(
        pipe,
        {"joints": joints} if simulated else {},
        params,
        sea_model,
        setpoints,
        share,  # type: ignore[arg-type]
        simulated,
    )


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


def _make_bridge(opts: RunOptions, plan: RunPlan, module: Any, **node_kwargs: Any) -> Any:
    """The bridge node; for simulated backends with the SimBackend set up as planned."""
    if opts.backend == "can":
        return module.make_node(**node_kwargs)
    from crawler_sim_bridge.node import make_backend

    def plant(params: dict[str, Any]) -> Any:
        return make_backend({**params, "backend": "sim"}, **plan.sim_kwargs)

    if opts.backend == "sim":
        from crawler_control.bridge_node import BridgeNode

        return BridgeNode(
            plant, node_name=module.NODE_NAME, backend_specs=module.BACKEND_SPECS, **node_kwargs
        )
    from crawler_hw_bridge.backend import CanConfig
    from crawler_hw_bridge.emulated import EmulatedCanBackend

    return module.HwBridgeNode(
        lambda p: EmulatedCanBackend(plant(p), config=CanConfig.from_params(p)),
        node_name=module.NODE_NAME,
        backend_specs=module.BACKEND_SPECS,
        **node_kwargs,
    )


class Bringup:
    """The nodes of one run on one executor. Close with :meth:`close` (idempotent).

    Raises ValueError (bad parameters, a joy script the pad cannot play), and whatever the
    backend raises when it starts.
    """

    def __init__(self, opts: RunOptions, plan: RunPlan) -> None:
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        from crawler_control.bridge_node import BRIDGE_SPECS
        from crawler_control.config import config_dir
        from crawler_control.module_sync_node import ModuleSyncNode
        from crawler_control.roll_alignment_node import RollAlignmentNode
        from crawler_control.run_nodes import JoyReplayer, RunCommander, RunRecorder
        from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
        from crawler_control.teleop_node import TeleopNode

        bridge_module = _bridge_module(opts.backend)
        self.opts, self.plan = opts, plan
        self.context = rclpy.Context()
        # No rclpy signal handlers: `execute` handles SIGINT itself (rclpy's handler does not
        # stop a spin on a non-default context).
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.nodes: list[Any] = []
        self.log: Any = None
        self.stepping_wall_s = 0.0
        ctx = self.context
        sim_time = [Parameter("use_sim_time", value=True)] if plan.sim_time else []
        try:
            self.executor, self.executor_name = _make_executor(ctx)
            lockstep = [Topics.MODULE_COMMANDS] + (
                [Topics.SEA_COMMANDS] if opts.sea == "on" else []
            )
            overrides = {
                "backend": opts.backend,
                "scenario": opts.scenario,
                "gui": opts.gui,
                "mode": opts.mode,
                "real_time_factor": opts.rtf,
                "lockstep_topics": lockstep,
                "publish_rate_hz": opts.rate_hz,
                "physics_hz": opts.physics_hz,
                "mu": opts.mu,
                "log_file": None if opts.can_log is None else str(opts.can_log),
            }
            names = {spec.name for spec in (*BRIDGE_SPECS, *bridge_module.BACKEND_SPECS)}
            params = [Parameter(k, value=v) for k, v in overrides.items() if v is not None]
            self.bridge = self.add(
                _make_bridge(
                    opts,
                    plan,
                    bridge_module,
                    context=ctx,
                    parameter_overrides=[p for p in params if p.name in names],
                    paused=True,
                )
            )

            def controller(cls: type, name: str, *files: str) -> Any:
                args = ["--ros-args"]
                for f in files:
                    args += ["--params-file", str(config_dir() / f)]
                values = plan.params.get(name, {})
                return self.add(
                    cls(
                        context=ctx,
                        cli_args=args,
                        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()]
                        + sim_time,
                    )
                )

            self.teleop = controller(TeleopNode, "teleop", "teleop.yaml", "teleop_xbox.yaml")
            self.module_sync = controller(ModuleSyncNode, "module_sync", "module_sync.yaml")
            self.roll_alignment = controller(
                RollAlignmentNode, "roll_alignment", "roll_alignment.yaml"
            )
            self.sea = None
            if opts.sea == "on":
                self.sea = controller(
                    SeaTorqueControllerNode, "sea_torque_controller", "sea_torque_controller.yaml"
                )
            joy = opts.joy_script
            roll = None if opts.roll_target_deg is None else math.radians(opts.roll_target_deg)
            self.commander = self.add(
                RunCommander(
                    None if joy is not None else opts.speed_mps,
                    roll,
                    self.bridge.now_s() + opts.settle_s,
                    context=ctx,
                    parameter_overrides=sim_time,
                )
            )
            self.replayer = None
            if joy is not None:
                from crawler_control.joy_script import JoyPlayer

                player = JoyPlayer(joy.bind(self.teleop.config), joy.rate_hz)
                self.replayer = self.add(JoyReplayer(player, self.bridge.now_s(), context=ctx))
            self.monitor = (
                ClimbMonitor(0.0)
                if joy is not None
                else ClimbMonitor(opts.speed_mps, self.bridge.now_s() + opts.settle_s)
            )
            self.tracking = TorqueTracking(self.bridge.now_s() + opts.settle_s)
            self.recorder = self.add(RunRecorder(self.monitor, self.tracking, context=ctx))
            if opts.log_dir is not None:
                from crawler_control.telemetry import record_topics

                logger = self.add(
                    rclpy.create_node("telemetry", context=ctx, parameter_overrides=sim_time)
                )
                self.log = record_topics(logger, opts.log_dir, LOG_TOPICS)
        except BaseException:
            self.close()
            raise

    def add(self, node: Any) -> Any:
        """Put ``node`` on the run's executor (closed with the run)."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def _ready(self) -> bool:
        b = self.bridge
        states = 2 + (self.sea is not None) + (self.log is not None)
        states += self.replayer is not None or self.commander.speed_mps is not None
        clocks = sum(1 for n in self.nodes if n is not b and n.get_parameter("use_sim_time").value)
        return (
            b.count_subscribers(Topics.JOINT_STATES) >= states
            and b.count_publishers(Topics.MODULE_COMMANDS) >= 1
            and (self.sea is None or b.count_publishers(Topics.SEA_COMMANDS) >= 1)
            and b.count_subscribers(Topics.GROUND_TRUTH_CONTACTS) >= 1
            and b.count_subscribers(Topics.CLOCK) >= clocks
            and b.count_subscribers(Topics.BODY_COMMAND) >= 1
            and (self.replayer is None or b.count_subscribers(Topics.JOY) >= 1)
        )

    def wait_for_discovery(self, timeout_s: float = 10.0) -> bool:
        """Spin until the nodes see each other, then until the inputs of the start have arrived
        (the crawl command at module_sync, the SEA schedule at the recorder, the roll target at
        roll_alignment), so that every run starts alike. False on timeout."""
        from crawler_control.roll_alignment import Phase

        deadline = time.monotonic() + timeout_s
        while not self._ready():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        speed = self.commander.speed_mps if self.commander.publish_command() else None
        checks = [
            lambda: speed is None or self.module_sync.core.references(0.0)[0] == speed,
            lambda: self.sea is None or self.tracking.setpoint_nm is not None,
            lambda: (
                self.opts.roll_target_deg is None
                or self.roll_alignment.core.phase is Phase.ALIGNING
            ),
        ]
        while not all(check() for check in checks):
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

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

    def roll_error_deg(self) -> float | None:
        """Roll target − measured roll about the pipe axis at the end (IMU), deg."""
        orientation = self.recorder.last_orientation
        if self.opts.roll_target_deg is None or orientation is None:
            return None
        roll = math.degrees(roll_about_axis(orientation, self.plan.pipe.axis))
        return round(math.remainder(self.opts.roll_target_deg - roll, 360.0), 3)

    def close(self) -> None:
        """Shut the nodes down (safe commands), flush and close the bag, destroy the nodes."""
        import rclpy

        for node in reversed(self.nodes):
            getattr(node, "shutdown", lambda: None)()
        executor = getattr(self, "executor", None)
        if executor is not None:
            executor.shutdown()
        if self.log is not None:
            self.log.close()
        for node in reversed(self.nodes):
            node.destroy_node()
        self.nodes = []
        rclpy.try_shutdown(context=self.context)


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
    from crawler_control.cli import UsageError

    wall0 = time.monotonic()
    try:
        plan = plan_run(opts)
        bringup = Bringup(opts, plan)
    except UsageError:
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
            f"{report['scenario']}, SEAs {report['sea']}: "
            + (
                f"{report['speed_cmd_mps']:+.3f} m/s commanded"
                if report["speed_cmd_mps"] is not None
                else "joy script"
            )
            + f" ({report['backend']}, {report['mode']})",
            result.tracking,
            commanded=report["speed_cmd_mps"] is not None,
        )
        report["plot"] = str(args.plot)
    print(json.dumps(report) if args.json else _human(report))
    return EXIT_OK if result.completed else EXIT_INTERRUPTED
