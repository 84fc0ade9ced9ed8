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

import logging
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


class _ToRclpy(logging.Handler):
    """Forwards the driver's log records (state transitions, logged once each) to the node."""

    def __init__(self, logger: Any) -> None:
        super().__init__(logging.INFO)
        self._logger = logger

    def emit(self, record: logging.LogRecord) -> None:
        # one call site per severity: rclpy refuses to change a call site's severity
        message = record.getMessage()
        if record.levelno >= logging.ERROR:
            self._logger.error(message)
        elif record.levelno >= logging.WARNING:
            self._logger.warning(message)
        else:
            self._logger.info(message)


class HwBridgeNode(BridgeNode):
    """BridgeNode that logs the driver's events through its rclpy logger. E-stop and arming
    reach the boards through the Backend hooks ``set_e_stop`` / ``set_enabled``, which the
    bridge calls."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        import rclpy.logging

        self._driver_log = logging.getLogger("crawler_hw_bridge")
        self._log_handler = _ToRclpy(rclpy.logging.get_logger(kwargs.get("node_name", NODE_NAME)))
        self._driver_log.addHandler(self._log_handler)
        self._driver_log.setLevel(logging.INFO)
        self._driver_log.propagate = False  # printed once, by rclpy
        try:
            super().__init__(*args, **kwargs)
        except BaseException:  # incl. SIGINT during start: the boards still get the e-stop
            backend = getattr(self, "backend", None)
            if backend is not None:
                backend.stop()
            self._release_log()
            raise

    def _release_log(self) -> None:
        self._driver_log.removeHandler(self._log_handler)
        self._driver_log.propagate = True

    def shutdown(self) -> None:
        super().shutdown()
        self._release_log()


def make_node(**node_kwargs: Any) -> HwBridgeNode:
    """The hw_bridge node (keyword arguments go to `BridgeNode`, e.g. ``context``)."""
    return HwBridgeNode(
        make_backend, node_name=NODE_NAME, backend_specs=BACKEND_SPECS, **node_kwargs
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``hw_bridge``: spin until SIGINT (e-stop frame sent on the way out).

    Exit codes: 0 after SIGINT/shutdown, 1 a CAN error at start, 2 bad parameters.
    """
    import rclpy

    try:
        return spin_node(make_node, argv)
    except CrawlerCanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    except KeyboardInterrupt:  # SIGINT while starting (spin_node handles it while spinning)
        rclpy.try_shutdown()
        return 0
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT while starting: rclpy's handler shut the context down under the constructor
        # (which has already sent the e-stop frame and stopped the backend)
        return 0


if __name__ == "__main__":
    sys.exit(main())
