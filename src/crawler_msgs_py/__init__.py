"""The omnicrawler contract: names, QoS, units and typed conversions over common_interfaces.

Everything that two processes must agree on lives here and nowhere else. No logic, no nodes.
"""

from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.names import (
    ALL_JOINTS,
    DRIVE_JOINTS,
    MODULE_ACTUATORS,
    PASSIVE_JOINTS,
    ROLL_JOINTS,
    SEA_JOINTS,
    SEA_MOTORS,
    Frames,
    Services,
    Topics,
)

__all__ = [
    "ALL_JOINTS",
    "DRIVE_JOINTS",
    "MODULE_ACTUATORS",
    "PASSIVE_JOINTS",
    "ROLL_JOINTS",
    "SEA_JOINTS",
    "SEA_MOTORS",
    "Frames",
    "MalformedMessageError",
    "Services",
    "Topics",
]
