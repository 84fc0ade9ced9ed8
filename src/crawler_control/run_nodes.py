"""Thin nodes of the ``omnicrawler run`` composition besides the bridge.

- :class:`CrawlCommander`: the open-loop stand-in for teleop + module_sync — answers every
  ``joint_states`` with one constant ``module_commands`` message stamped like that state (so the
  bridge's lockstep counts it as the answer).
- :class:`RunRecorder`: listens to ground truth, joint states and ``/diagnostics`` and feeds the
  pure :class:`crawler_control.run.ClimbMonitor`.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from crawler_control.run import ClimbMonitor
from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.messages import (
    ContactTruth,
    Diagnostic,
    ModuleCommand,
    RobotState,
    stamp_to_s,
)
from crawler_msgs_py.names import DRIVE_JOINTS, MODULE_ACTUATORS, Topics
from crawler_msgs_py.topics import TOPICS


def _sub(node: Node, topic: str, callback: Any) -> None:
    spec = TOPICS[topic]
    node.create_subscription(spec.msg_type, spec.name, callback, spec.qos)


class CrawlCommander(Node):
    """Constant crawl: every drive at ``sprocket_radps`` (+ = toward module 1), roll held at 0."""

    def __init__(self, sprocket_radps: float, **node_kwargs: Any) -> None:
        super().__init__("crawl_commander", **node_kwargs)
        velocity = [sprocket_radps if n in DRIVE_JOINTS else 0.0 for n in MODULE_ACTUATORS]
        self._command = ModuleCommand(velocity=velocity)
        spec = TOPICS[Topics.MODULE_COMMANDS]
        self._pub = self.create_publisher(spec.msg_type, spec.name, spec.qos)
        _sub(self, Topics.JOINT_STATES, self._on_state)

    def _on_state(self, msg: Any) -> None:
        self._pub.publish(self._command.to_msg(stamp_to_s(msg.header.stamp)))


class RunRecorder(Node):
    """Feeds ``monitor`` from the contract topics (joint states every ``state_period_s`` of
    sim time, ground truth every sample); counts what it could not parse."""

    def __init__(
        self, monitor: ClimbMonitor, state_period_s: float = 0.01, **node_kwargs: Any
    ) -> None:
        super().__init__("run_recorder", **node_kwargs)
        self.monitor = monitor
        self.state_period_s = state_period_s
        self._next_state_s = -1.0
        self.malformed = 0
        _sub(self, Topics.GROUND_TRUTH_CONTACTS, self._on_contacts)
        _sub(self, Topics.JOINT_STATES, self._on_state)
        _sub(self, Topics.DIAGNOSTICS, self._on_diagnostics)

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

    def _on_state(self, msg: Any) -> None:
        # Every stamp dates the contacts; the joint torques are only plotted: sample them.
        stamp = stamp_to_s(msg.header.stamp)
        if stamp < self._next_state_s:
            self.monitor.set_time(stamp)
            return
        state = self._parse(RobotState.from_msg, msg)
        if state is not None:
            self.monitor.add_state(state)
            self._next_state_s = stamp + self.state_period_s

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            entry = self._parse(Diagnostic.from_msg, status)
            if entry is not None:
                self.monitor.add_diagnostic(entry, stamp_to_s(msg.header.stamp))
