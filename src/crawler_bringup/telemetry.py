"""Telemetry log: a rosbag2 bag in MCAP storage, written with `rosbags` (``omnicrawler run
--log`` records `LOG_TOPICS`).

``ros2 bag info``, Foxglove and rosbags read it. Messages are recorded as the CDR bytes that
arrived over DDS (raw subscriptions), so recording costs no (de)serialisation. The bag is a
:class:`crawler_bringup.bag.BagWriter` checkpointed every `CHECKPOINT_S` of wall time: a
process that is killed leaves a readable bag missing at most that last stretch.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile
from rosbags.typesys import Stores, get_typestore

from crawler_bringup.bag import BagWriter
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

#: Wall time between checkpoints of the bag (about what a killed process loses), s.
CHECKPOINT_S = 0.25
#: Topics of the telemetry bag (``--log``); the ones a backend does not produce stay empty.
LOG_TOPICS: tuple[str, ...] = (
    Topics.JOINT_STATES,
    Topics.IMU,
    Topics.BODY_COMMAND,
    Topics.MODULE_COMMANDS,
    Topics.SEA_COMMANDS,
    Topics.SEA_SETPOINTS,
    Topics.E_STOP,
    Topics.E_STOP_STATE,
    Topics.DIAGNOSTICS,
    Topics.JOY,
    Topics.ROLL_TARGET,
    Topics.ROLL_COMMAND,
    Topics.GROUND_TRUTH_POSE,
    Topics.GROUND_TRUTH_CONTACTS,
    Topics.ODOM,
    Topics.ODOM_DISTANCE,
)


def ros_type_name(msg_type: type) -> str:
    """'sensor_msgs/msg/JointState' for the rclpy class sensor_msgs.msg.JointState."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


class TelemetryLog:
    """Append-only bag. Use as a context manager, or call :meth:`close` (idempotent).

    Raises FileExistsError if ``path`` exists (rosbag2 never overwrites a bag).
    """

    def __init__(self, path: str | Path, topics: dict[str, str]) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists; a bag is never overwritten")
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = BagWriter(self.path)
        self._writer.open()
        self._connections = {
            topic: self._writer.add_connection(topic, type_name, typestore=self._typestore)
            for topic, type_name in topics.items()
        }
        self._writer.checkpoint()  # metadata.yaml names every topic from the start
        self.counts: Counter[str] = Counter()
        self._open = True

    def write(self, topic: str, stamp_ns: int, cdr: bytes) -> None:
        """Record one serialised message of a declared topic at ``stamp_ns`` (ns)."""
        if self._open:
            self._writer.write(self._connections[topic], stamp_ns, cdr)
            self.counts[topic] += 1

    def checkpoint(self) -> None:
        """Write what has been recorded so far to the bag file and metadata.yaml."""
        if self._open:
            self._writer.checkpoint()

    def close(self) -> None:
        """Flush and close the bag (writes the index and metadata.yaml)."""
        if self._open:
            self._open = False
            self._writer.close()

    def __enter__(self) -> TelemetryLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def record_topics(node: Any, path: str | Path, topic_names: Iterable[str]) -> TelemetryLog:
    """Subscribe ``node`` to contract topics (raw CDR) and log them with the node's clock.

    Uses each topic's contract QoS with a deeper history so that nothing is dropped between
    executor turns; checkpoints the bag every `CHECKPOINT_S` of wall time (a steady timer).
    """
    specs = [TOPICS[name] for name in topic_names]
    log = TelemetryLog(path, {s.name: ros_type_name(s.msg_type) for s in specs})
    for spec in specs:
        profile = QoSProfile(
            depth=max(spec.qos.depth, 100),
            reliability=spec.qos.reliability,
            durability=spec.qos.durability,
        )

        def _on_msg(cdr: bytes, topic: str = spec.name) -> None:
            log.write(topic, node.get_clock().now().nanoseconds, cdr)

        node.create_subscription(spec.msg_type, spec.name, _on_msg, profile, raw=True)
    node.create_timer(CHECKPOINT_S, log.checkpoint, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return log
