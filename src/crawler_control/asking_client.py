"""Clients for services a node asks something of and goes on either way, whatever the answer:
sea_torque_controller's branch release (route_follower, teleop) and roll_alignment's snap and
cancel (teleop)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from std_srvs.srv import SetBool

from crawler_control.controller_node import ControllerNode


class AskingClient:
    """One service of type ``srv_type`` at ``srv_name`` (relative to ``node``'s namespace),
    asked on behalf of ``node``; ``label`` names what it serves in the log."""

    def __init__(self, node: ControllerNode, srv_type: Any, srv_name: str, label: str) -> None:
        self._node = node
        self._label = label
        self._client = node.create_client(srv_type, srv_name)

    @property
    def srv_name(self) -> str:
        return self._client.srv_name

    def ask(self, request: Any, what: str, answered: Callable[[bool], None] | None = None) -> None:
        """Ask for something with ``request`` (``what`` it does, for the log):
        ``answered(accepted)``, if given, gets the answer (False also when the service is
        missing); a refusal or a missing service is a throttled warning."""
        self._send(request, what, True, answered)

    def end(self, request: Any, what: str) -> None:
        """End something with ``request``: a refusal (nothing left to end) is info, a missing
        service a throttled warning."""
        self._send(request, what, False, None)

    def _send(
        self, request: Any, what: str, asking: bool, answered: Callable[[bool], None] | None
    ) -> None:
        if not self._client.service_is_ready():
            self._node.warn(f"{self.srv_name} not available: cannot {what} the {self._label}")
            if answered is not None:
                answered(False)
            return

        def done(future: Any) -> None:
            result = future.result()
            accepted = result is not None and result.success
            message = "no answer" if result is None else result.message
            if answered is not None:
                answered(accepted)
            if asking and not accepted:
                self._node.warn(f"{self._label} ({what}) refused: {message}")
            else:
                self._node.get_logger().info(f"{self._label} ({what}): {message}")

        self._client.call_async(request).add_done_callback(done)


class BranchReleaseClient(AskingClient):
    """Arms or ends the branch release of ``sea_node`` (``<sea_node>/branch_release``,
    std_srvs/SetBool)."""

    def __init__(self, node: ControllerNode, sea_node: str) -> None:
        super().__init__(node, SetBool, f"{sea_node}/branch_release", "branch release")

    def request(self, arm: bool, answered: Callable[[bool], None] | None = None) -> None:
        """Arm (True; ``answered(accepted)``, if given, gets the answer) or end (False)."""
        if arm:
            self.ask(SetBool.Request(data=True), "arm", answered)
        else:
            self.end(SetBool.Request(data=False), "end")
