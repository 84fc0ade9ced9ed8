"""The ``can-emulated`` backend of ``ros2 run omnicrawler bridge``: the CAN parameters (the
interface and channel are replaced by a private virtual bus) plus the pybullet plant's; the
plant's pipe on ``pipe_markers`` as in the sim."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from rclpy.logging import get_logger

from crawler_bridge.registry import BackendPlugin
from crawler_can_emulated.backend import EmulatedCanBackend
from crawler_hw_bridge.config import CAN_SPECS, CanConfig
from crawler_hw_bridge.plugin import forward_driver_log
from crawler_sim_bridge.plugin import PLANT_SPECS, attach_pipe_markers, make_plant


def make_backend(params: Mapping[str, Any]) -> EmulatedCanBackend:
    """Emulated boards (SEAs at J2/J3) driving the pybullet plant of the parameters.

    Raises ValueError (bad parameters), CanInitError (the DBC cannot be loaded).
    """
    return EmulatedCanBackend(
        make_plant({**params, "sea": "on"}, get_logger("bridge").warning),
        config=CanConfig.from_params(params),
    )


def _attach(node: Any) -> Callable[[], None]:
    attach_pipe_markers(node)
    return forward_driver_log(node)


PLUGIN = BackendPlugin(
    specs=(*CAN_SPECS, *PLANT_SPECS),
    make=make_backend,
    attach=_attach,
    extra="sim",
)
