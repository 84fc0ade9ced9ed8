"""A fake `Backend` for bridge tests where the physics is beside the point: it records what
the bridge writes and the hooks it calls, and keeps time."""

from __future__ import annotations

from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.messages import RobotCommand, RobotState


class FakeBackend(Backend):
    """Time advances by what the bridge asks; every write and hook call is recorded."""

    simulated = True

    def __init__(self) -> None:
        self.t_s = 0.0
        self.started = self.stopped = False
        self.writes: list[RobotCommand] = []
        self.e_stops: list[bool] = []
        self.enables: list[bool] = []

    def start(self) -> None:
        self.started = True

    def stop(self) -> None:
        self.stopped = True

    def now_s(self) -> float:
        return self.t_s

    def advance(self, dt_s: float) -> None:
        self.t_s += dt_s

    def read(self) -> BackendSample:
        return BackendSample(RobotState.zeros(self.t_s))

    def write(self, command: RobotCommand) -> None:
        self.writes.append(command)

    def set_e_stop(self, latched: bool) -> None:
        self.e_stops.append(latched)

    def set_enabled(self, enabled: bool) -> None:
        self.enables.append(enabled)
