"""The bridge's e-stop and enable interfaces (rclpy): the ``e_stop`` topic and services, the
latch's state on ``e_stop_state`` (latched, so that a node started late learns it), and the
``enable`` service. The decisions are the gate's (:class:`crawler_bridge.logic.CommandGate`).

- ``e_stop`` (std_msgs/Bool): ``true`` latches, from anyone; ``false`` is counted and ignored.
- ``e_stop`` service (diagnostic_msgs/AddDiagnostics): latches; ``load_namespace`` names the
  caller (may be empty).
- ``reset_e_stop`` service (same type): the only clear; ``load_namespace`` must name who clears.
- ``enable`` service (std_srvs/SetBool): arm (true) / disarm (false, the one release).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.srv import AddDiagnostics
from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from crawler_bridge.logic import CommandGate
from crawler_msgs_py.names import Services, Topics
from crawler_msgs_py.topics import TOPICS

#: Type of the ``e_stop`` and ``reset_e_stop`` services: a name in, success and a message out.
LatchService = AddDiagnostics
_THROTTLE_S = 5.0


class SafetyInterfaces:
    """The interfaces above on ``node``, over ``gate``. ``now_s`` is backend time (s);
    ``hook(name, value)`` calls the backend's ``set_e_stop`` / ``set_enabled``; ``changed()``
    runs after every change (the node logs the gate's events and reports /diagnostics)."""

    def __init__(
        self,
        node: Node,
        gate: CommandGate,
        now_s: Callable[[], float],
        hook: Callable[[str, bool], None],
        changed: Callable[[], None],
    ) -> None:
        self._node, self._gate, self._now_s, self._hook, self._changed = (
            node,
            gate,
            now_s,
            hook,
            changed,
        )
        spec = TOPICS[Topics.E_STOP]
        self._sub = node.create_subscription(spec.msg_type, spec.name, self._on_topic, spec.qos)
        state = TOPICS[Topics.E_STOP_STATE]
        self._state_pub = node.create_publisher(state.msg_type, state.name, state.qos)
        node.create_service(LatchService, Services.E_STOP, self._on_latch)
        node.create_service(LatchService, Services.RESET_E_STOP, self._on_reset)
        node.create_service(SetBool, Services.ENABLE, self._on_enable)
        self.publish_state()

    def publish_state(self) -> None:
        """The latch's state on ``e_stop_state``."""
        self._state_pub.publish(Bool(data=self._gate.e_stop))

    def latch(self, who: str) -> bool:
        """Latch on behalf of ``who``; True if it was not latched. The backend hears of every
        latch request (idempotent there too)."""
        changed = self._gate.latch_e_stop(who, self._now_s())
        self._hook("set_e_stop", True)
        if changed:
            self.publish_state()
            self._changed()
        return changed

    def reset(self, who: str) -> tuple[bool, str]:
        """Clear on behalf of ``who`` (required); (success, message)."""
        was = self._gate.e_stop
        ok, message = self._gate.reset_e_stop(who, self._now_s())
        if ok and was:
            self._hook("set_e_stop", False)
            self.publish_state()
        self._changed()
        return ok, message

    def _on_topic(self, msg: Any) -> None:
        if msg.data:
            self.latch(f"e_stop topic (publishers: {', '.join(self._publishers()) or 'gone'})")
            return
        self._gate.latch.ignore_clear()
        self._node.get_logger().warning(
            f"ignored false on {self._sub.topic_name}: only the {Services.RESET_E_STOP} service "
            "clears the e-stop",
            throttle_duration_sec=_THROTTLE_S,
        )
        self._changed()

    def _publishers(self) -> list[str]:
        infos = self._node.get_publishers_info_by_topic(self._sub.topic_name)
        return sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos)

    def _on_latch(self, request: Any, response: Any) -> Any:
        who = request.load_namespace.strip()
        self.latch(f"{Services.E_STOP} service ({who or 'unnamed'})")
        response.success, response.message = True, "e-stop latched"
        return response

    def _on_reset(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.reset(request.load_namespace)
        return response

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> Any:
        self._gate.set_enabled(bool(request.data))
        self._hook("set_enabled", bool(request.data))
        self._changed()
        response.success = True
        response.message = "armed" if self._gate.enabled else "disarmed"
        return response
