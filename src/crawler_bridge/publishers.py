"""The bridge's outputs: one publisher per contract topic the backend feeds, and each backend
sample converted to their messages."""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.messages import s_to_stamp
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS


class BridgePublishers:
    """Publishers of ``node`` on the contract topics (name, type and QoS from `TOPICS`), each
    created on its first use unless `create` made it earlier."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._pubs: dict[str, Any] = {}

    def _publisher(self, topic: str) -> Any:
        pub = self._pubs.get(topic)
        if pub is None:
            spec = TOPICS[topic]
            pub = self._pubs[topic] = self._node.create_publisher(
                spec.msg_type, spec.name, spec.qos
            )
        return pub

    def create(self, sample: BackendSample, simulated: bool) -> None:
        """Publishers of every topic a backend feeds (``/clock`` if ``simulated``, the optional
        topics present in its first ``sample``), created before the first publication so that
        subscribers can match them in time."""
        optional = (
            (Topics.CLOCK, simulated),
            (Topics.IMU, sample.imu is not None),
            (Topics.GROUND_TRUTH_POSE, sample.pose is not None),
            (Topics.GROUND_TRUTH_CONTACTS, sample.contacts is not None),
        )
        for topic in (Topics.JOINT_STATES, Topics.DIAGNOSTICS):
            self._publisher(topic)
        for topic, present in optional:
            if present:
                self._publisher(topic)

    def publish(self, topic: str, msg: Any) -> None:
        """Publish ``msg`` on ``topic``; dropped when the context was shut down meanwhile
        (SIGINT), raised otherwise."""
        pub = self._pubs.get(topic) or self._publisher(topic)
        try:
            pub.publish(msg)
        except Exception:
            if self._node.context.ok():
                raise
            # The context was shut down (SIGINT) while this callback ran: drop the message.

    def publish_sample(self, sample: BackendSample, clock_s: float | None) -> None:
        """``/clock`` at ``clock_s`` (backend time, s; None: not published), ``joint_states``
        and the optional topics ``sample`` carries."""
        if clock_s is not None:
            self.publish(Topics.CLOCK, ClockMsg(clock=s_to_stamp(clock_s)))
        self.publish(Topics.JOINT_STATES, sample.state.to_msg())
        if sample.imu is not None:
            self.publish(Topics.IMU, sample.imu.to_msg())
        if sample.pose is not None:
            self.publish(Topics.GROUND_TRUTH_POSE, sample.pose.to_msg())
        if sample.contacts is not None:
            self.publish(Topics.GROUND_TRUTH_CONTACTS, sample.contacts.to_msg())
