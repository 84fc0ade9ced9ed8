"""What the four controller nodes share: the robot, declared parameters, topics, diagnostics,
throttled warnings.

A controller node subclasses :class:`ControllerNode` and implements
:meth:`~ControllerNode.parameter_specs` (its ParamSpec table, kept with the pure core),
:meth:`~ControllerNode.make_config` (parameter values → the pure core's config, raising
ValueError for inconsistent combinations), :meth:`~ControllerNode.apply_config` and
:meth:`~ControllerNode.diagnostics`. A runtime change is range-checked by
:func:`crawler_control.params.declare`, then rejected if ``make_config`` refuses the new set,
and applied only after it was accepted. ``/diagnostics`` goes out every second (steady clock,
so a paused simulation still reports) and at once when a level changes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.node import Node

from crawler_control.params import declare, parameter_values
from crawler_model.config import RobotParams
from crawler_model.params import ParamSpec
from crawler_msgs_py.diagnostics import Diagnostic, Level, diagnostic_array
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

WARN_THROTTLE_S = 2.0
#: A jump of the node clock backwards by more than this is a clock reset (a restarted
#: simulation), s.
CLOCK_BACK_S = 0.001
_DIAG_PERIOD_S = 1.0
_DIAG_CHECK_S = 0.1
T = TypeVar("T")


class ControllerNode(Node):
    """Base of the controller nodes. ``robot`` is the robot description (default: the
    installed ``robot.yaml``); ``node_kwargs`` go to :class:`rclpy.node.Node` (``context``,
    ``parameter_overrides``, ``namespace``, ...), so the bringup can compose the nodes in one
    process and tests can give each its own context.

    Raises ValueError for an invalid ``robot.yaml`` or invalid start-up parameters (from
    :func:`crawler_control.params.declare` and :meth:`make_config`).
    """

    def __init__(
        self, node_name: str, *, robot: RobotParams | None = None, **node_kwargs: Any
    ) -> None:
        self.robot = robot if robot is not None else RobotParams.from_yaml()
        super().__init__(node_name, **node_kwargs)
        self.specs = tuple(self.parameter_specs())
        self.params: dict[str, Any] = declare(self, self.specs)
        self.config = self.make_config(self.params)
        self.add_on_set_parameters_callback(self._validate_params)
        self.add_post_set_parameters_callback(self._apply_params)
        self._diag_pub = self.publisher(Topics.DIAGNOSTICS)
        self._command_msgs: dict[Any, Any] = {}  # publisher -> its message, filled per command
        self._diag_levels: dict[str, Level] = {}
        self._diag_last_s = -1e9
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(_DIAG_CHECK_S, self._check_diagnostics, clock=self._steady)
        self.malformed_count = 0
        self.clock_resets = 0
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(
                min_forward=None,
                min_backward=Duration(nanoseconds=-int(CLOCK_BACK_S * 1e9)),
                on_clock_change=False,
            ),
            post_callback=self._on_clock_jump,
        )

    # -- for subclasses -----------------------------------------------------------------------
    def parameter_specs(self) -> Sequence[ParamSpec]:
        """The node's parameter table (``self.robot`` is set)."""
        raise NotImplementedError

    def make_config(self, values: dict[str, Any]) -> Any:
        """The pure core's configuration for these parameter values. Raises ValueError."""
        raise NotImplementedError

    def apply_config(self, config: Any) -> None:
        """Hand an accepted runtime configuration to the core."""
        raise NotImplementedError

    def diagnostics(self) -> list[Diagnostic]:
        """The node's current statuses."""
        raise NotImplementedError

    def clock_reset(self) -> None:
        """The node clock went back (a restarted simulation): forget what was timed or stamped
        on the old clock (the cores' ``clock_reset``), so the node follows the new one."""
        raise NotImplementedError

    def _on_clock_jump(self, jump: TimeJump) -> None:
        self.clock_resets += 1
        back_s = -jump.delta.nanoseconds * 1e-9
        self.get_logger().warning(
            f"clock went back {back_s:.3f} s (a restarted simulation?): timed state reset"
        )
        self.clock_reset()

    def publish_safe_state(self) -> None:
        """Publish what puts the node's actuators in the safe state (default: nothing)."""

    def shutdown(self) -> None:
        """Before the node goes away (`crawler_control.node_runtime.spin_node` calls it, also on
        Ctrl-C): :meth:`publish_safe_state`, unless Ctrl-C already took the context (the bridge
        watchdog zeroes then)."""
        if not self.context.ok():
            return
        try:
            self.publish_safe_state()
        except RuntimeError:  # rclpy's SIGINT handler took the context since the check
            if self.context.ok():
                raise

    def now_s(self) -> float:
        """Node clock (ROS time: sim time with ``use_sim_time``), s."""
        return self.get_clock().now().nanoseconds * 1e-9

    def warn(self, text: str) -> None:
        """A warning, at most once per WARN_THROTTLE_S from the same caller."""
        self.get_logger().warning(text, throttle_duration_sec=WARN_THROTTLE_S)

    def reject(self, topic: str, reason: str) -> None:
        """Count and log (throttled) a rejected message; the node keeps running."""
        self.malformed_count += 1
        self.get_logger().warning(
            f"rejected {topic}: {reason}", throttle_duration_sec=WARN_THROTTLE_S
        )

    def accept(self, topic: str, take: Callable[[], T]) -> T | None:
        """``take()`` (parse a message of ``topic`` and hand it on), or None after a ValueError
        (malformed or refused: MalformedMessageError is one) was counted and logged by
        :meth:`reject`."""
        try:
            return take()
        except ValueError as exc:
            self.reject(topic, str(exc))
            return None

    def publisher(self, topic: str) -> Any:
        """A publisher of the contract ``topic`` (type and QoS from `TOPICS`)."""
        spec = TOPICS[topic]
        return self.create_publisher(spec.msg_type, spec.name, spec.qos)

    def subscribe(self, callbacks: Mapping[str, Callable[[Any], None]]) -> None:
        """Subscribe each contract topic to its callback (type and QoS from `TOPICS`)."""
        for topic, callback in callbacks.items():
            spec = TOPICS[topic]
            self.create_subscription(
                spec.msg_type, spec.name, self.until_shutdown(callback), spec.qos
            )

    def until_shutdown(self, callback: Callable[[Any], None]) -> Callable[[Any], None]:
        """``callback``, quiet when Ctrl-C takes the context under it: rclpy's signal thread
        shuts the context down while a callback publishes, and the publish raises a RuntimeError
        that the executor would log as a FATAL callback error (seen on a launch's Ctrl-C). Any
        error while the context is up propagates."""

        def guarded(msg: Any) -> None:
            try:
                callback(msg)
            except RuntimeError:
                if self.context.ok():
                    raise

        return guarded

    def start_watchdog(
        self, period_s: float, publish: Callable[[Any], None], warning: str = ""
    ) -> None:
        """Every ``period_s`` (node clock) the core's watchdog step ``self.core.tick(now_s)``:
        what it returns (None = nothing to do) goes to ``publish``, after ``warning`` (logged,
        throttled) if one is given."""

        def tick() -> None:
            out = self.core.tick(self.now_s())
            if out is not None:
                if warning:
                    self.warn(warning)
                publish(out)

        self.create_timer(period_s, tick)

    def publish_command(self, publisher: Any, command: Any, stamp_s: float | None = None) -> None:
        """Publish a contract command (``to_msg(stamp_s, msg)``, filling one message kept per
        publisher in place: publish serialises it at once): one answering a state carries that
        state's stamp (lockstep), any other the node clock (s)."""
        stamp_s = max(self.now_s(), 0.0) if stamp_s is None else stamp_s
        msg = command.to_msg(stamp_s, self._command_msgs.get(publisher))
        self._command_msgs[publisher] = msg
        publisher.publish(msg)

    def status(self, part: str, level: Level, message: str, **values: Any) -> Diagnostic:
        """A Diagnostic named ``omnicrawler/<node>: <part>``."""
        return Diagnostic(
            f"omnicrawler/{self.get_name()}: {part}",
            level,
            message,
            {k: str(v) for k, v in values.items()},
        )

    def publish_diagnostics(self) -> list[Diagnostic]:
        """Publish the current statuses now; returns them."""
        entries = self.diagnostics()
        self._diag_pub.publish(
            diagnostic_array(max(self.now_s(), 0.0), entries, self.get_namespace())
        )
        self._diag_levels = {e.name: e.level for e in entries}
        self._diag_last_s = self._steady.now().nanoseconds * 1e-9
        return entries

    # -- internals ----------------------------------------------------------------------------
    def _changes(self, params: list) -> dict[str, Any]:
        return parameter_values(params, {s.name for s in self.specs})

    def _validate_params(self, params: list) -> SetParametersResult:
        try:
            self.make_config({**self.params, **self._changes(params)})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_params(self, params: list) -> None:
        changes = self._changes(params)
        if changes:
            self.params.update(changes)
            self.config = self.make_config(self.params)
            self.apply_config(self.config)

    def _check_diagnostics(self) -> None:
        entries = self.diagnostics()
        levels = {e.name: e.level for e in entries}
        due = self._steady.now().nanoseconds * 1e-9 - self._diag_last_s >= _DIAG_PERIOD_S
        if due or levels != self._diag_levels:
            self.publish_diagnostics()
