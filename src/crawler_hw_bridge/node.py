"""``ros2 run omnicrawler hw_bridge``: the robot's CAN bus on the contract topics.

The generic :class:`~crawler_control.bridge_node.BridgeNode` over a :class:`CanBackend`
(``backend:=can``, the real bus) or an :class:`EmulatedCanBackend` (``backend:=can-emulated``:
emulated boards driving the pybullet plant, configured by the sim_bridge's scenario
parameters). Parameters: config/hw_bridge.yaml (``--ros-args --params-file``). The e-stop
topic and the enable service reach the boards (e-stop frame, board enabling); shutdown and
SIGINT send the e-stop frame. A CAN error at start (interface missing, DBC broken) ends the
process with one line and exit code 1.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from typing import Any

from crawler_control.bridge_node import BridgeNode
from crawler_control.node_runtime import spin_node
from crawler_control.params import ParamSpec
from crawler_hw_bridge.backend import NODE_NAME, CanBackend, CanConfig, can_specs
from crawler_hw_bridge.errors import CrawlerCanError
from crawler_msgs_py.backend import Backend
from crawler_sim_bridge import node as sim_node

HW_BACKENDS = ("can", "can-emulated")
_PLANT_PARAMS = ("scenario", "physics_hz", "gui", "mu")

#: Parameters of the hw_bridge node beyond the bridge's own (defaults: config/hw_bridge.yaml).
BACKEND_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "backend",
        "can",
        "can: the robot's bus; can-emulated: emulated boards driving the pybullet plant",
        read_only=True,
        choices=HW_BACKENDS,
    ),
    *can_specs(),
    *(s for s in sim_node.BACKEND_SPECS if s.name in _PLANT_PARAMS),
)


def make_backend(params: Mapping[str, Any]) -> Backend:
    """The backend named by ``params['backend']`` ('can' or 'can-emulated').

    Raises:
        ValueError: another backend name or an invalid parameter.
        CanInitError: the DBC cannot be loaded (the bus opens in ``start``).
    """
    if params["backend"] not in HW_BACKENDS:
        raise ValueError(
            f"backend {params['backend']!r}: hw_bridge runs {list(HW_BACKENDS)}; "
            "use sim_bridge for the simulation"
        )
    if params["backend"] == "can":
        return CanBackend.from_params(params)
    from crawler_hw_bridge.emulated import EmulatedCanBackend

    config = CanConfig.from_params(params)
    plant = sim_node.make_backend({**params, "backend": "sim"})
    return EmulatedCanBackend(plant, config=config)


class HwBridgeNode(BridgeNode):
    """BridgeNode that also tells the boards about e-stop and arming (frames on the bus)."""

    def _on_e_stop(self, msg: Any) -> None:
        super()._on_e_stop(msg)
        self.backend.set_e_stop(bool(msg.data))

    def _on_enable(self, request: Any, response: Any) -> Any:
        response = super()._on_enable(request, response)
        self.backend.set_enabled(bool(request.data))
        return response


def make_node(**node_kwargs: Any) -> HwBridgeNode:
    """The hw_bridge node (keyword arguments go to `BridgeNode`, e.g. ``context``)."""
    return HwBridgeNode(
        make_backend, node_name=NODE_NAME, backend_specs=BACKEND_SPECS, **node_kwargs
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``hw_bridge``: spin until SIGINT (e-stop frame sent on the way out).

    Exit codes: 0 after SIGINT/shutdown, 1 a CAN error at start, 2 bad parameters.
    """
    try:
        return spin_node(make_node, argv)
    except CrawlerCanError as exc:
        import rclpy

        print(f"error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1


if __name__ == "__main__":
    sys.exit(main())
