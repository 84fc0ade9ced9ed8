"""The host's parts made from its CAN parameters (:class:`CanConfig`): the codec of
``dbc_file`` re-based on ``node_ids``, the J1/J4 spring model of the torque estimate, and the
bus with its fault handling and the optional log file (``log_file``)."""

from __future__ import annotations

import math
from collections.abc import Callable

import can

from crawler_hw_bridge.bus import CanBus
from crawler_hw_bridge.codec import Codec
from crawler_hw_bridge.config import CanConfig
from crawler_hw_bridge.errors import CanInitError
from crawler_hw_bridge.host_rx import SpringModel
from crawler_hw_bridge.wiring import BOARDS
from crawler_model.config import RobotSpec, resolve_config


def load_codec(cfg: CanConfig) -> Codec:
    """The codec of ``cfg.dbc_file`` (in the config directory, or a path) with ``cfg.node_ids``.

    Raises:
        CanInitError: the DBC is missing, unparsable or inconsistent with the node ids.
    """
    try:
        path = resolve_config(cfg.dbc_file)
    except FileNotFoundError as exc:
        raise CanInitError(str(exc)) from exc
    return Codec.from_file(path, dict(zip(BOARDS, cfg.node_ids, strict=True)))


def default_spring_model(robot: RobotSpec, cfg: CanConfig) -> SpringModel:
    """J1/J4 spring ``(stiffness Nm/rad, preload Nm, reference rad)``: robot.yaml stiffness,
    the configured preload and reference."""
    k_deg = robot.springs.stiffness_nm_per_deg
    return (
        [math.degrees(k_deg[0]), math.degrees(k_deg[-1])],
        cfg.spring_preload_nm,
        cfg.spring_reference_rad,
    )


def host_bus(
    cfg: CanConfig, open_bus: Callable[[], can.BusABC], clock: Callable[[], float]
) -> CanBus:
    """The host's bus (not yet open) with ``cfg``'s fault handling, logging every frame to
    ``cfg.log_file`` if set.

    Raises:
        CanInitError: the log file cannot be written.
    """
    listeners = []
    if cfg.log_file:
        try:
            listeners.append(can.Logger(cfg.log_file))
        except (OSError, ValueError) as exc:
            raise CanInitError(f"cannot log to {cfg.log_file!r}: {exc}") from exc
    return CanBus(
        open_bus,
        clock,
        tx_timeout_s=cfg.tx_timeout_s,
        error_threshold=cfg.bus_error_threshold,
        backoff_initial_s=cfg.reopen_backoff_initial_s,
        backoff_max_s=cfg.reopen_backoff_max_s,
        listeners=listeners,
    )
