"""One run, one robot: :class:`DomainGuard` watches the run's ROS domain for publishers outside
the run on its state and command topics (:data:`GUARDED_TOPICS`) — another robot or run there
would mix into what the controllers see or the robot does — and raises
:class:`DomainConflictError` when it finds one."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

from crawler_msgs_py.names import Topics

#: The run's state and command topics: a publisher on one of them outside this run (another
#: robot, another run) would mix into what the controllers see or the robot does. Not among
#: them: ``e_stop`` (anyone may latch it) and ``/diagnostics``.
GUARDED_TOPICS: tuple[str, ...] = (
    Topics.CLOCK,
    Topics.ROBOT_DESCRIPTION,
    Topics.JOINT_STATES,
    Topics.IMU,
    Topics.GROUND_TRUTH_POSE,
    Topics.GROUND_TRUTH_CONTACTS,
    Topics.JOY,
    Topics.BODY_COMMAND,
    Topics.MODULE_COMMANDS,
    Topics.SEA_COMMANDS,
    Topics.SEA_SETPOINTS,
    Topics.ROLL_TARGET,
    Topics.ROLL_COMMAND,
    Topics.E_STOP_STATE,
    Topics.ODOM,
    Topics.ODOM_DISTANCE,
)
#: How long a run listens for others on its domain before it creates its own publishers, s
#: (wall; DDS discovery on the loopback takes 30–150 ms here, now and then seconds).
DISCOVERY_S = 0.3
#: How long a run that found another one keeps its publishers before it leaves, so that the
#: other one finds it too, s (wall).
LINGER_S = 2.0


class DomainConflictError(RuntimeError):
    """Something outside the run publishes on its guarded topics; the text says what and
    where (one line)."""


class DomainGuard:
    """Looks at the graph through ``node`` (one of the run's nodes, on ROS domain
    ``domain_id``); ``nodes`` is the run's list of nodes, whose own publishers do not count
    (the list itself: the nodes added to it later count as the run's too)."""

    def __init__(self, node: Any, nodes: Sequence[Any], domain_id: int) -> None:
        self.node, self.nodes, self.domain_id = node, nodes, domain_id
        self._seen: list[str] = []  # guarded topics seen with a foreign publisher

    def refuse_if_not_alone(self) -> None:
        """Listen for `DISCOVERY_S` before the run has publishers of its own; raise
        DomainConflictError at the first foreign publisher (the other run is not disturbed)."""
        deadline = time.monotonic() + DISCOVERY_S
        while not self.look_around() and time.monotonic() < deadline:
            time.sleep(0.01)
        if self._seen:
            raise self._conflict()

    def foreign_publishers(self) -> list[str]:
        """The guarded topics with more publishers on the domain than the run's nodes own."""
        guard = self.node
        ours = Counter(p.topic_name for node in self.nodes for p in node.publishers)
        names = ((topic, guard.resolve_topic_name(topic)) for topic in GUARDED_TOPICS)
        return [t for t, name in names if guard.count_publishers(name) > ours[name]]

    def look_around(self) -> list[str]:
        """Add what `foreign_publishers` finds now to what was seen; returns what was seen."""
        self._seen = list(dict.fromkeys([*self._seen, *self.foreign_publishers()]))
        return self._seen

    def _conflict(self) -> DomainConflictError:
        return DomainConflictError(
            f"another robot or run publishes on ROS_DOMAIN_ID {self.domain_id} "
            f"({', '.join(self._seen)}): one run per domain — leave ROS_DOMAIN_ID unset and "
            "each run picks a free one"
        )

    def check_alone(self) -> None:
        """Raise DomainConflictError if anything else publishes, or published since the run
        began, on the guarded topics — after `LINGER_S`, so that the other run sees this one."""
        if self.look_around():
            time.sleep(LINGER_S)
            raise self._conflict()
