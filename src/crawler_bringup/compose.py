"""The one-process composition of a run (:class:`Bringup`): the bridge over the chosen
backend and the control stack on one executor, each node from its YAML under ``config/`` with
the plan's overrides, plus the operator (a fixed crawl command, a joy script or the route
follower), the recorder and optionally the telemetry bag. One run, one robot: a run refuses to
start, or stops, when anything else on its ROS domain publishes on its state or command topics
(:class:`crawler_bringup.domain_guard.DomainGuard`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from crawler_bridge.node import BridgeNode
from crawler_bringup.domain_guard import DomainGuard
from crawler_bringup.joy_script import JoyPlayer
from crawler_bringup.launch_args import clock_remappings
from crawler_bringup.monitor import ClimbMonitor, TorqueTracking
from crawler_bringup.plan import RunOptions, RunPlan
from crawler_bringup.run_nodes import JoyReplayer, RunCommander, RunRecorder
from crawler_bringup.telemetry import LOG_TOPICS, record_topics
from crawler_control.module_sync_node import ModuleSyncNode
from crawler_control.node_runtime import make_executor
from crawler_control.odometry_node import OdometryNode
from crawler_control.roll_alignment import Phase
from crawler_control.roll_alignment_node import RollAlignmentNode
from crawler_control.route_follower_node import RouteFollowerNode
from crawler_control.route_io import State as RouteState
from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
from crawler_control.teleop_node import TeleopNode
from crawler_model.config import config_dir
from crawler_msgs_py.messages import roll_about_axis
from crawler_msgs_py.names import Topics

#: Wall time the bridge waits for the controllers' answers before stepping anyway, s.
LOCKSTEP_TIMEOUT_S = 5.0


def namespace_arguments(namespace: str) -> list[str]:
    """The run's global ROS arguments: every node under ``namespace`` (absolute), and the
    simulated clock with it (``/clock`` is absolute; two sims on one domain each need their own,
    and a node's time source follows the same remapping)."""
    if namespace == "/":
        return []
    rules = [("__ns", namespace), *clock_remappings(namespace.strip("/"))]
    return ["--ros-args", *(arg for name, to in rules for arg in ("-r", f"{name}:={to}"))]


class Bringup:
    """The nodes of one run on one executor, on ROS domain ``domain_id`` (None: the
    environment's). Close with :meth:`close` (idempotent).

    Raises ValueError (bad parameters, a joy script the pad cannot play), DomainConflictError
    (something else publishes on the guarded topics: checked for `DISCOVERY_S` before the run
    creates its own publishers, and after each node: :class:`DomainGuard`), and whatever the
    backend raises when it starts.
    """

    def __init__(self, opts: RunOptions, plan: RunPlan, domain_id: int | None = None) -> None:
        self.opts, self.plan = opts, plan
        self.context = rclpy.Context()
        # No rclpy signal handlers: `execute` handles SIGINT itself (rclpy's handler does not
        # stop a spin on a non-default context).
        rclpy.init(
            args=namespace_arguments(opts.namespace),
            context=self.context,
            domain_id=domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.domain_id = self.context.get_domain_id()
        self.nodes: list[Any] = []
        self.log: Any = None
        self.stepping_wall_s = 0.0
        ctx = self.context
        sim_time = [Parameter("use_sim_time", value=True)] if plan.sim_time else []
        try:
            self.executor, self.executor_name = make_executor(ctx)
            guard = self.add(rclpy.create_node("run_guard", context=ctx))
            self.guard = DomainGuard(guard, self.nodes, self.domain_id)
            self.guard.refuse_if_not_alone()
            lockstep = [Topics.MODULE_COMMANDS] + (
                [Topics.SEA_COMMANDS] if opts.sea == "on" else []
            )
            overrides = {
                "backend": opts.backend,
                "scenario": opts.scenario,
                "sea": opts.sea,
                "gui": opts.gui,
                "mode": opts.mode,
                "real_time_factor": opts.rtf,
                "lockstep_topics": lockstep,
                # One process: a controller cannot die without the run; a late answer is only
                # a loaded machine, and stepping without it would make the run depend on load.
                "lockstep_timeout_s": LOCKSTEP_TIMEOUT_S,
                "arm_streams": lockstep,  # the robot holds until each controller has commanded
                # (discovered before the run starts: no states published again while waiting)
                "wait_for_controllers": False,
                "publish_rate_hz": opts.rate_hz,
                "physics_hz": opts.physics_hz,
                "mu": opts.mu,
                "log_file": None if opts.can_log is None else str(opts.can_log),
            }
            # (a backend ignores the overrides of parameters it does not declare)
            params = [Parameter(k, value=v) for k, v in overrides.items() if v is not None]
            self.bridge = self.add(BridgeNode(context=ctx, parameter_overrides=params, paused=True))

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
            self.odometry = controller(OdometryNode, "odometry", "odometry.yaml")
            self.sea = None
            if opts.sea == "on":
                self.sea = controller(
                    SeaTorqueControllerNode, "sea_torque_controller", "sea_torque_controller.yaml"
                )
            self.route_follower = None
            if opts.route is not None:
                self.route_follower = controller(
                    RouteFollowerNode, "route_follower", "route_follower.yaml"
                )
            joy = opts.joy_script
            roll = None if opts.roll_target_deg is None else math.radians(opts.roll_target_deg)
            self.commander = self.add(
                RunCommander(
                    None if joy is not None or opts.route is not None else opts.speed_mps,
                    roll,
                    self.bridge.now_s() + opts.settle_s,
                    on_start=None if self.route_follower is None else self._start_route,
                    context=ctx,
                    parameter_overrides=sim_time,
                )
            )
            self.replayer = None
            if joy is not None:
                player = JoyPlayer(joy.bind(self.teleop.config), joy.rate_hz)
                self.replayer = self.add(JoyReplayer(player, self.bridge.now_s(), context=ctx))
            self.monitor = (
                ClimbMonitor(0.0)
                if joy is not None or opts.route is not None
                else ClimbMonitor(opts.speed_mps, self.bridge.now_s() + opts.settle_s)
            )
            self.tracking = TorqueTracking(self.bridge.now_s() + opts.settle_s)
            self.recorder = self.add(RunRecorder(self.monitor, self.tracking, context=ctx))
            if opts.log_dir is not None:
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
        if getattr(self, "guard", None) is not None:
            self.guard.look_around()
        return node

    def _ready(self) -> bool:
        b = self.bridge
        states = 3 + (self.sea is not None) + (self.log is not None)
        states += self.replayer is not None or self.commander.speed_mps is not None
        states += 2 * (self.route_follower is not None)  # the follower and the commander's start
        clocks = sum(1 for n in self.nodes if n is not b and n.get_parameter("use_sim_time").value)

        def subscribers(topic: str) -> int:  # the name as remapped (the clock, by --namespace)
            return b.count_subscribers(b.resolve_topic_name(topic))

        def publishers(topic: str) -> int:
            return b.count_publishers(b.resolve_topic_name(topic))

        return (
            subscribers(Topics.JOINT_STATES) >= states
            and publishers(Topics.MODULE_COMMANDS) >= 1
            and (self.sea is None or publishers(Topics.SEA_COMMANDS) >= 1)
            and subscribers(Topics.GROUND_TRUTH_CONTACTS) >= 1
            and subscribers(Topics.CLOCK) >= clocks
            and subscribers(Topics.BODY_COMMAND) >= 1
            and (self.replayer is None or subscribers(Topics.JOY) >= 1)
        )

    def wait_for_discovery(self, timeout_s: float = 10.0) -> bool:
        """Spin until the nodes see each other, then until the inputs of the start have arrived
        (the crawl command at module_sync, the SEA schedule at the recorder — online setpoints
        come with the first joint state —, the roll target at roll_alignment), so that every run
        starts alike. False on timeout. Raises DomainConflictError (`DomainGuard.check_alone`) if
        something else published on the guarded topics meanwhile."""

        deadline = time.monotonic() + timeout_s
        while not self._ready():
            if time.monotonic() > deadline:
                self.guard.check_alone()
                return False
            self.executor.spin_once(timeout_sec=0.02)
        speed = self.commander.speed_mps if self.commander.publish_command() else None
        checks = [
            lambda: speed is None or self.module_sync.core.references(0.0)[0] == speed,
            lambda: (
                self.sea is None
                or self.sea.params["setpoint_source"] == "online"
                or self.tracking.setpoint_nm is not None
            ),
            lambda: (
                self.opts.roll_target_deg is None
                or self.roll_alignment.core.phase is Phase.ALIGNING
            ),
        ]
        while not all(check() for check in checks):
            if time.monotonic() > deadline:
                self.guard.check_alone()
                return False
            self.executor.spin_once(timeout_sec=0.02)
        self.guard.check_alone()
        return True

    def run(
        self,
        duration_s: float,
        progress: Callable[[float], None],
        should_stop: Callable[[], bool] = lambda: False,
    ) -> bool:
        """Step ``duration_s`` of backend time; ``progress`` gets the elapsed backend time about
        every 0.1 s of wall time. Returns False if ``should_stop`` ended it early. Raises
        DomainConflictError (after stopping) when something else starts publishing on the
        guarded topics (`DomainGuard.check_alone`: every 0.1 s of wall time and at the end)."""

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
            if self.guard.look_around() or should_stop() or elapsed >= duration_s - 1e-9:
                # (elapsed ≥ duration also when there is nothing to step)
                _finish()

        timer = bridge.create_timer(0.1, _watch, clock=Clock(clock_type=ClockType.STEADY_TIME))
        bridge.on_end = _finish
        if self.route_follower is not None:

            def _route_finished() -> None:  # the route is done or failed: the run ends there
                bridge.end_time_s = bridge.now_s()
                _finish()

            self.route_follower.on_finished = _route_finished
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
        self.guard.check_alone()
        return bridge.now_s() >= bridge.end_time_s - 1e-9

    def _drain(self, quiet_s: float = 0.05) -> None:
        """Let the last published samples reach the recorder."""
        deadline = time.monotonic() + quiet_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def _start_route(self) -> None:
        ok, message = self.route_follower.start()
        if not ok:
            self.route_follower.get_logger().error(f"route not started: {message}")

    def route_report(self) -> dict[str, Any] | None:
        """With ``--route``: ``completed`` (the route's end reached and stopped),
        ``segments_done``, ``end_error_m`` (|true distance along the pipe − the route's length|:
        ground truth, for the report only), ``state``, ``error``, ``length_m`` and the
        follower's own ``route_m`` (odometry)."""
        if self.route_follower is None:
            return None
        core, route = self.route_follower.core, self.opts.route
        axial = self.monitor.axial_m
        return {
            "completed": core.state is RouteState.DONE,
            "segments_done": core.segments_done,
            "end_error_m": round(abs(axial[-1] - route.length_m), 4) if axial else None,
            "state": core.state.value,
            "error": core.error,
            "length_m": round(route.length_m, 4),
            "route_m": round(core.route_m, 4),
        }

    def roll_error_deg(self) -> float | None:
        """Roll target − measured roll about the pipe axis at the end (IMU), deg."""
        orientation = self.recorder.last_orientation
        if self.opts.roll_target_deg is None or orientation is None:
            return None
        roll = math.degrees(roll_about_axis(orientation, self.plan.pipe.axis))
        return round(math.remainder(self.opts.roll_target_deg - roll, 360.0), 3)

    def close(self) -> None:
        """Shut the nodes down (safe commands), flush and close the bag, destroy the nodes."""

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
