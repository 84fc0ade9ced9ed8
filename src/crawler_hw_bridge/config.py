"""The CAN parameters of the ``can`` and ``can-emulated`` bridge backends (pure: no rclpy, no bus).

:data:`CAN_SPECS` is their schema (names, defaults, descriptions, ranges; all read-only: the bus
and the protocol cannot change under a running robot); ``config/bridge.yaml`` holds the same
defaults and docs/interfaces.md describes them. :class:`CanConfig` is a checked set of values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from crawler_hw_bridge.enums import ConfigKey
from crawler_hw_bridge.wiring import BOARDS
from crawler_model.params import ParamSpec, check_all, defaults


def _can(
    name: str, default: Any, description: str, lo: float | None = None, hi: float | None = None
) -> ParamSpec:
    return ParamSpec(name, default, description, lo=lo, hi=hi, read_only=True)


CAN_SPECS: tuple[ParamSpec, ...] = (
    _can(
        "interface", "socketcan", "python-can interface (socketcan on the robot, virtual in tests)"
    ),
    _can("channel", "can0", "CAN channel of the interface"),
    _can("bitrate", 1_000_000, "bus bit rate, bit/s", 10_000, 1_000_000),
    _can(
        "dbc_file",
        "omnicrawler.dbc",
        "protocol description (DBC) in the config directory, or a path",
    ),
    _can(
        "node_ids",
        [1, 2, 3, 4, 5],
        "CAN node ids of boards M1, M2, M3, SEA_J2, SEA_J3 (1..63)",
        1,
        63,
    ),
    _can("tx_timeout_s", 0.002, "longest a single send may block, s", 0.0, 0.1),
    _can("bus_error_threshold", 3, "consecutive send/receive failures taken as bus-off", 1, 1000),
    _can(
        "reopen_backoff_initial_s",
        0.1,
        "bus-off recovery: first re-open delay, s (doubles)",
        0.001,
        60.0,
    ),
    _can("reopen_backoff_max_s", 2.0, "bus-off recovery: longest re-open delay, s", 0.001, 600.0),
    _can("log_file", "", "log every frame to this .asc/.blf file ('' = off)"),
    _can(
        "rx_timeout_s",
        0.05,
        "a board silent this long is stale and sent the hold, s",
        0.005,
        10.0,
    ),
    _can(
        "board_heartbeat_timeout_s",
        0.3,
        "board watchdog on the host heartbeat (sent to boards), s",
        0.01,
        10.0,
    ),
    _can(
        "board_setpoint_timeout_s",
        0.1,
        "board watchdog on each setpoint frame (sent to boards), s",
        0.01,
        10.0,
    ),
    _can("auto_enable", True, "enable the boards as soon as every board is ready"),
    _can(
        "sea_zero_offset_rad",
        [0.0, 0.0],
        "J2, J3 motor minus joint angle at zero spring torque, rad",
        -math.pi,
        math.pi,
    ),
    _can(
        "spring_preload_nm",
        [0.0, 0.0],
        "J1, J4 spring torque at spring_reference_rad, Nm",
        -10.0,
        10.0,
    ),
    _can(
        "spring_reference_rad",
        [0.0, 0.0],
        "J1, J4 joint angle at which the preload is given, rad",
        -math.pi,
        math.pi,
    ),
)
_LENGTHS = {
    "node_ids": len(BOARDS),
    "sea_zero_offset_rad": 2,
    "spring_preload_nm": 2,
    "spring_reference_rad": 2,
}


@dataclass(frozen=True)
class CanConfig:
    """The CAN parameters (:data:`CAN_SPECS`; docs/interfaces.md gives the units)."""

    interface: str
    channel: str
    bitrate: int
    dbc_file: str
    node_ids: tuple[int, ...]
    tx_timeout_s: float
    bus_error_threshold: int
    reopen_backoff_initial_s: float
    reopen_backoff_max_s: float
    log_file: str
    rx_timeout_s: float
    board_heartbeat_timeout_s: float
    board_setpoint_timeout_s: float
    auto_enable: bool
    sea_zero_offset_rad: tuple[float, ...]
    spring_preload_nm: tuple[float, ...]
    spring_reference_rad: tuple[float, ...]

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> CanConfig:
        """From a parameter dict (keys that are not CAN parameters are ignored; missing ones
        take the :data:`CAN_SPECS` defaults).

        Raises:
            ValueError: a value fails its ParamSpec (type, range), a list has the wrong
                length, or the back-off starts above its maximum.
        """
        names = {f.name for f in fields(cls)}
        values = {**defaults(CAN_SPECS), **{k: v for k, v in params.items() if k in names}}
        errors = check_all(CAN_SPECS, values)
        errors += [
            f"{name}: expected {size} values, got {len(values[name])}"
            for name, size in _LENGTHS.items()
            if isinstance(values[name], list | tuple) and len(values[name]) != size
        ]
        if values["reopen_backoff_initial_s"] > values["reopen_backoff_max_s"]:
            errors.append("reopen_backoff_initial_s must be <= reopen_backoff_max_s")
        if errors:
            raise ValueError("invalid CAN parameters: " + "; ".join(errors))
        return cls(**{k: tuple(v) if k in _LENGTHS else v for k, v in values.items()})

    def board_timeout_s(self, key: ConfigKey) -> float:
        """The value the host sets for the board parameter ``key`` (a watchdog timeout), s."""
        if key is ConfigKey.HEARTBEAT_TIMEOUT:
            return self.board_heartbeat_timeout_s
        return self.board_setpoint_timeout_s
