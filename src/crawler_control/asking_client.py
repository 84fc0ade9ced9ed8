"""The client side of sea_torque_controller's branch release (``<sea_controller_node>/
branch_release``, std_srvs/SetBool), for the nodes that ask for it: route_follower and teleop."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from std_srvs.srv import SetBool

from crawler_control.controller_node import ControllerNode


class BranchReleaseClient:
    """Arms or ends the branch release of ``sea_node`` (a name relative to ``node``'s
    namespace) for ``node``; the asking node goes on either way."""

    def __init__(self, node: ControllerNode, sea_node: str) -> None:
        self._node = node
        self._client = node.create_client(SetBool, f"{sea_node}/branch_release")

    @property
    def srv_name(self) -> str:
        return self._client.srv_name

    def request(self, arm: bool, answered: Callable[[bool], None] | None = None) -> None:
        """Arm (True) or end (False). ``answered(accepted)`` gets the answer to an arm (False
        also when the service is missing). A missing service or a refused arm is a throttled
        warning; a refused end is one the controller already ended (e-stop, incline): info."""
        what = "arm" if arm else "end"
        if not self._client.service_is_ready():
            self._node.warn(f"{self.srv_name} not available: cannot {what} the branch release")
            if arm and answered is not None:
                answered(False)
            return

        def done(future: Any) -> None:
            result = future.result()
            accepted = result is not None and result.success
            message = "no answer" if result is None else result.message
            if arm and answered is not None:
                answered(accepted)
            if arm and not accepted:
                self._node.warn(f"branch release (arm) refused: {message}")
            else:
                self._node.get_logger().info(f"branch release ({what}): {message}")

        self._client.call_async(SetBool.Request(data=arm)).add_done_callback(done)
