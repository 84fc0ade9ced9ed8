"""The bridge's outputs: one publisher per contract topic the backend feeds, and each backend
sample converted to their messages."""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.messages import s_to_stamp
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

#: The topics `BridgePublishers.publish_sample` publishes, each from one message it reuses.
_SAMPLE_TOPICS = (
    Topics.CLOCK,
    Topics.JOINT_STATES,
    Topics.IMU,
    Topics.GROUND_TRUTH_POSE,
    Topics.GROUND_TRUTH_CONTACTS,
)


class BridgePublishers:
    """Publishers of ``node`` on the contract topics (name, type and QoS from `TOPICS`), each
    created on its first use unless `create` made it earlier. `publish_sample` fills one message
    per topic in place, cycle after cycle (``publish`` serialises it before it returns)."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._pubs: dict[str, Any] = {}
        self._msgs: dict[str, Any] = {topic: TOPICS[topic].msg_type() for topic in _SAMPLE_TOPICS}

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
        msgs = self._msgs
        if clock_s is not None:
            clock = msgs[Topics.CLOCK]
            s_to_stamp(clock_s, clock.clock)
            self.publish(Topics.CLOCK, clock)
        parts = (
            (Topics.JOINT_STATES, sample.state),
            (Topics.IMU, sample.imu),
            (Topics.GROUND_TRUTH_POSE, sample.pose),
            (Topics.GROUND_TRUTH_CONTACTS, sample.contacts),
        )
        for topic, part in parts:
            if part is not None:
                self.publish(topic, part.to_msg(msgs[topic]))
