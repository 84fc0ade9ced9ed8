"""Thin nodes of the ``omnicrawler run`` bringup besides the bridge and the controllers.

- :class:`RunCommander`: the operator of a scripted run — ``cmd_body`` at a constant crawl speed
  (re-sent every ``refresh_s`` of sim time, so module_sync's ``cmd_timeout_s`` never trips) and
  optionally a latched ``roll_target``.
- :class:`JoyReplayer`: replays a joy script (:mod:`crawler_bringup.joy_script`) on ``joy``,
  stamped with the sim time of the state it is published on (teleop checks the stamp).
- :class:`RunRecorder`: listens to ground truth, joint states, IMU, SEA setpoints and
  ``/diagnostics`` (from the second state on: until the first has been answered, the
  controllers rightly report that they are waiting for it) and feeds the pure
  :class:`crawler_bringup.monitor.ClimbMonitor` (which keeps the time series in its
  :class:`crawler_bringup.recorder.Recorder`) and :class:`crawler_bringup.monitor.TorqueTracking`;
  ``odom``, ``odom/distance`` and ``ground_truth/pose`` feed its
  :class:`crawler_bringup.odometry_check.OdometryCheck`.

The first two are driven by ``joint_states`` (the bridge's cycle), not by timers, so that a
lockstep run does the same thing at the same sim time on every run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import Joy
from std_msgs.msg import Float64

from crawler_bringup.joy_script import JoyPlayer
from crawler_bringup.monitor import ClimbMonitor, TorqueTracking
from crawler_bringup.odometry_check import OdometryCheck
from crawler_msgs_py.diagnostics import Diagnostic, namespace_prefix
from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_msgs_py.messages import BodyCommand, RobotState, SeaSetpoint, s_to_stamp, stamp_to_s
from crawler_msgs_py.names import SEA_JOINTS, Topics
from crawler_msgs_py.odometry import OdometryState
from crawler_msgs_py.topics import TOPICS


def _sub(node: Node, topic: str, callback: Any) -> None:
    spec = TOPICS[topic]
    node.create_subscription(spec.msg_type, spec.name, callback, spec.qos)


def _pub(node: Node, topic: str) -> Any:
    spec = TOPICS[topic]
    return node.create_publisher(spec.msg_type, spec.name, spec.qos)


class RunCommander(Node):
    """``cmd_body`` = (``speed_mps``, 0) from backend time ``start_s`` on, unless ``speed_mps``
    is None; ``roll_target_rad`` (latched) when given; ``on_start`` called once at the first
    state stamped ``start_s`` or later (the route follower's start). Call
    :meth:`publish_command` once the subscribers are matched (it publishes at once when
    ``start_s`` is 0)."""

    def __init__(
        self,
        speed_mps: float | None,
        roll_target_rad: float | None = None,
        start_s: float = 0.0,
        refresh_s: float = 0.1,
        on_start: Callable[[], None] | None = None,
        **node_kwargs: Any,
    ) -> None:
        super().__init__("run_commander", **node_kwargs)
        self.speed_mps, self.start_s, self.refresh_s = speed_mps, start_s, refresh_s
        self._next_s = start_s
        self._on_start = on_start
        if on_start is not None:
            _sub(self, Topics.JOINT_STATES, self._start_when_due)
        if speed_mps is not None:
            self._command = BodyCommand(speed_mps).to_msg()
            self._cmd_pub = _pub(self, Topics.BODY_COMMAND)
            _sub(self, Topics.JOINT_STATES, self._on_state)
        if roll_target_rad is not None:
            _pub(self, Topics.ROLL_TARGET).publish(Float64(data=float(roll_target_rad)))

    def publish_command(self) -> bool:
        """Publish ``cmd_body`` now if the crawl starts at once; True if it did."""
        if self.speed_mps is None or self.start_s > 0.0:
            return False
        self._cmd_pub.publish(self._command)
        self._next_s = self.refresh_s
        return True

    def _start_when_due(self, msg: Any) -> None:
        if self._on_start is not None and stamp_to_s(msg.header.stamp) >= self.start_s - 1e-9:
            start, self._on_start = self._on_start, None
            start()

    def _on_state(self, msg: Any) -> None:
        if stamp_to_s(msg.header.stamp) >= self._next_s - 1e-9:
            self._next_s += self.refresh_s
            self._cmd_pub.publish(self._command)


class JoyReplayer(Node):
    """Publishes ``player``'s Joy messages on ``joy``; script time 0 is backend time
    ``start_s``."""

    def __init__(self, player: JoyPlayer, start_s: float = 0.0, **node_kwargs: Any) -> None:
        super().__init__("joy_replayer", **node_kwargs)
        self.player, self.start_s = player, start_s
        self.sent = 0
        self._pub = _pub(self, Topics.JOY)
        _sub(self, Topics.JOINT_STATES, self._on_state)

    def _on_state(self, msg: Any) -> None:
        t = stamp_to_s(msg.header.stamp)
        due = self.player.due(t - self.start_s)
        if due is not None:
            joy = Joy(axes=[float(a) for a in due[0]], buttons=[int(b) for b in due[1]])
            joy.header.stamp = s_to_stamp(t)
            self._pub.publish(joy)
            self.sent += 1


class RunRecorder(Node):
    """Feeds ``monitor`` and ``tracking`` from the contract topics (joint states for the record
    every ``state_period_s`` of sim time, everything else every sample) and its ``odometry``
    check; keeps the newest IMU orientation; counts what it could not parse."""

    def __init__(
        self,
        monitor: ClimbMonitor,
        tracking: TorqueTracking,
        state_period_s: float = 0.01,
        **node_kwargs: Any,
    ) -> None:
        super().__init__("run_recorder", **node_kwargs)
        self.monitor, self.tracking = monitor, tracking
        self.state_period_s = state_period_s
        self.last_orientation: tuple[float, float, float, float] | None = None
        self._next_state_s = -1.0
        self._sea_index: list[int] | None = None
        self._states = 0
        self.malformed = 0
        self.odometry = OdometryCheck()
        _sub(self, Topics.GROUND_TRUTH_CONTACTS, self._on_contacts)
        _sub(self, Topics.JOINT_STATES, self._on_state)
        _sub(self, Topics.DIAGNOSTICS, self._on_diagnostics)
        _sub(self, Topics.SEA_SETPOINTS, self._on_setpoint)
        _sub(self, Topics.IMU, self._on_imu)
        _sub(self, Topics.BODY_COMMAND, self._on_command)
        _sub(self, Topics.ODOM, self._on_odom)
        _sub(self, Topics.ODOM_DISTANCE, lambda msg: self.odometry.add_distance(msg.data))
        _sub(self, Topics.GROUND_TRUTH_POSE, self._on_pose)

    def _parse(self, parse: Any, msg: Any) -> Any:
        try:
            return parse(msg)
        except MalformedMessageError as exc:
            self.malformed += 1
            self.get_logger().warning(f"ignored: {exc}", throttle_duration_sec=5)
            return None

    def _on_contacts(self, msg: Any) -> None:
        # No header: the monitor dates it with the joint_states stamp of the same cycle.
        contacts = self._parse(ContactTruth.from_msg, msg)
        if contacts is not None:
            self.monitor.add_contacts(contacts)

    def _sea_torques(self, msg: Any) -> tuple[float, ...] | None:
        """j2, j3 effort of a joint_states message (None if absent or not finite); the index
        lookup is cached for the publisher's name order."""
        names, effort = msg.name, msg.effort
        if len(effort) != len(names):
            return None
        idx = self._sea_index
        if idx is None or any(
            i >= len(names) or names[i] != j for i, j in zip(idx, SEA_JOINTS, strict=True)
        ):
            if not all(j in names for j in SEA_JOINTS):
                return None
            idx = self._sea_index = [list(names).index(j) for j in SEA_JOINTS]
        values = tuple(float(effort[i]) for i in idx)
        return values if all(math.isfinite(v) for v in values) else None

    def _on_state(self, msg: Any) -> None:
        self._states += 1
        stamp = stamp_to_s(msg.header.stamp)
        torques = self._sea_torques(msg)
        if torques is not None:
            self.tracking.add(stamp, torques)
        # Every stamp dates the contacts; the joint states are only plotted: sample them.
        if stamp < self._next_state_s:
            self.monitor.set_time(stamp)
            return
        state = self._parse(RobotState.from_msg, msg)
        if state is not None:
            self.monitor.add_state(state)
            self._next_state_s = stamp + self.state_period_s

    def _on_setpoint(self, msg: Any) -> None:
        setpoint = self._parse(SeaSetpoint.from_msg, msg)
        if setpoint is not None:
            self.tracking.set_setpoint(setpoint.effort)

    def _on_command(self, msg: Any) -> None:
        command = self._parse(BodyCommand.from_msg, msg)
        if command is not None:
            self.monitor.command(command.crawl_speed_mps)

    def _on_odom(self, msg: Any) -> None:
        odom = self._parse(OdometryState.from_msg, msg)
        if odom is not None:
            self.odometry.add_odom(odom.stamp_s, odom.position)

    def _on_pose(self, msg: Any) -> None:
        p = msg.pose.position
        self.odometry.add_pose(stamp_to_s(msg.header.stamp), (p.x, p.y, p.z))
        self.monitor.add_pose(stamp_to_s(msg.header.stamp), (p.x, p.y, p.z))

    def _on_imu(self, msg: Any) -> None:
        o = msg.orientation
        self.last_orientation = (o.x, o.y, o.z, o.w)

    def _on_diagnostics(self, msg: Any) -> None:
        if self._states < 2:  # the controllers may still report the wait for the first state
            return
        prefix = namespace_prefix(self.get_namespace())
        for status in msg.status:
            if not status.name.startswith(prefix):
                continue  # another robot's, on the shared /diagnostics
            entry = self._parse(Diagnostic.from_msg, status)
            if entry is not None:
                entry = replace(entry, name=entry.name.removeprefix(prefix))
                self.monitor.add_diagnostic(entry, stamp_to_s(msg.header.stamp))
