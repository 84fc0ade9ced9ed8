"""The ``can`` backend of ``ros2 run omnicrawler bridge``: the robot's CAN bus.

The generic bridge node over a :class:`CanBackend`; parameters: config/bridge.yaml with the
robot profile config/bridge_can.yaml. The e-stop topic and the enable service reach the boards
(e-stop frame, board enabling); shutdown and SIGINT send the e-stop frame. The driver's log
records (state transitions, logged once each) go to the node's rclpy logger.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from rclpy.logging import get_logger

from crawler_bridge.registry import BackendPlugin
from crawler_hw_bridge.backend import CanBackend
from crawler_hw_bridge.config import CAN_SPECS

DRIVER_LOGGER = "crawler_hw_bridge"


class _ToRclpy(logging.Handler):
    """Forwards the driver's log records to an rclpy logger."""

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


def forward_driver_log(node: Any) -> Callable[[], None]:
    """Route the driver's ``logging`` records to ``node``'s logger until the returned cleanup
    runs (records are printed once, by rclpy)."""
    driver_log = logging.getLogger(DRIVER_LOGGER)
    handler = _ToRclpy(get_logger(node.get_name()))
    driver_log.addHandler(handler)
    driver_log.setLevel(logging.INFO)
    driver_log.propagate = False

    def release() -> None:
        driver_log.removeHandler(handler)
        driver_log.propagate = True

    return release


PLUGIN = BackendPlugin(specs=CAN_SPECS, make=CanBackend.from_params, attach=forward_driver_log)
