"""The route follower's states, what it takes in and what it puts out (pure, no rclpy):
`crawler_control.route_follower.RouteFollower` steps on a :class:`RouteMeasurement` and returns
a :class:`RouteCommand`."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.spatial.transform import Rotation


class State(Enum):
    IDLE = "idle"
    CRAWLING = "crawling"
    STOPPING = "stopping"
    ALIGNING = "aligning"
    TRAVERSING = "traversing"
    PAUSED = "paused"
    CANCELLED = "cancelled"
    FAILED = "failed"
    DONE = "done"


ACTIVE = (State.CRAWLING, State.STOPPING, State.ALIGNING, State.TRAVERSING)


@dataclass(frozen=True)
class RouteMeasurement:
    """What the robot measures: ``stamp_s`` (s), the odometry's ``distance_m`` along the pipe
    and ``speed_mps``, the IMU ``orientation`` (x, y, z, w in world) and ``pipe_direction`` (the
    pipe's direction in base_link, unit, from the joint angles)."""

    stamp_s: float
    distance_m: float
    speed_mps: float
    orientation: tuple[float, float, float, float]
    pipe_direction: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def axis(self) -> np.ndarray:
        """The pipe axis in world (unit, toward the robot's front)."""
        a = Rotation.from_quat(self.orientation).apply(self.pipe_direction)
        return a / np.linalg.norm(a)


@dataclass(frozen=True)
class RollRequest:
    """Roll the robot to ``target_rad`` about ``axis`` (world, unit)."""

    axis: tuple[float, float, float]
    target_rad: float


@dataclass(frozen=True)
class RouteCommand:
    """``crawl_speed_mps`` for cmd_body (None = publish nothing), ``roll`` a request to send
    once, ``cancel_roll`` cancel the running roll alignment, ``sea_release`` arm (True) or end
    (False) the SEAs' branch release (None = no change)."""

    crawl_speed_mps: float | None
    roll: RollRequest | None = None
    cancel_roll: bool = False
    sea_release: bool | None = None
