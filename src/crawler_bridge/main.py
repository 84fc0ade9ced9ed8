"""``ros2 run omnicrawler bridge --ros-args -p backend:=sim|can|can-emulated``: the robot (the
pybullet world or the CAN bus) on the contract topics, one executable for every backend.

Parameters: config/bridge.yaml (every backend's; a backend reads its own), on the robot with
the profile config/bridge_can.yaml. Exit codes: 0 after SIGINT/shutdown, 1 the backend could
not start (one line), 2 bad parameters.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from crawler_bridge.node import BridgeNode
from crawler_control.node_runtime import spin_node


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``bridge``: spin until SIGINT (the safe state commanded on the way out)."""
    return spin_node(BridgeNode, argv)


if __name__ == "__main__":
    sys.exit(main())
