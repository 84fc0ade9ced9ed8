"""The one backend interface behind the bridge node, and the registry that picks one by name.

A backend owns the robot (the pybullet world or the CAN bus); the bridge node only moves
messages. Backends are registered as package entry points in :data:`ENTRY_POINT_GROUP` (see
``setup.cfg``), one per name in :data:`BACKENDS`, so neither this contract nor the bridge node
imports a backend: the packaging metadata wires them, as python-can's interface plugins do.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

from crawler_msgs_py.diagnostics import Diagnostic
from crawler_msgs_py.ground_truth import ContactTruth, GroundTruthPose
from crawler_msgs_py.messages import ImuState, RobotCommand, RobotState


@dataclass(frozen=True)
class BackendSample:
    """One read of the robot. Ground truth exists only in simulation (None on hardware)."""

    state: RobotState
    imu: ImuState | None = None
    pose: GroundTruthPose | None = None
    contacts: ContactTruth | None = None


class Backend(ABC):
    """start → (advance, read, write)* → stop. Implementations must make ``stop`` idempotent
    and leave the actuators in the safe state (drives and SEA torque zero)."""

    #: True when the backend owns time (the bridge then publishes /clock from :meth:`now_s`).
    simulated: bool = False

    @abstractmethod
    def start(self) -> None:
        """Open the world or the bus. Raises the backend's typed error on failure."""

    @abstractmethod
    def stop(self) -> None:
        """Command the safe state and release resources."""

    @abstractmethod
    def now_s(self) -> float:
        """Backend time, s (sim time, or a monotonic clock on hardware)."""

    @abstractmethod
    def advance(self, dt_s: float) -> None:
        """Let ``dt_s`` s of robot time pass (sim: step physics; hardware: service the bus)."""

    @abstractmethod
    def read(self) -> BackendSample:
        """The newest measurements."""

    @abstractmethod
    def write(self, command: RobotCommand) -> None:
        """Set the commands held until the next write (the bridge watchdog zeroes them)."""

    def diagnostics(self) -> list[Diagnostic]:
        """Health of the backend's parts for /diagnostics."""
        return []

    # Optional hooks: the bridge calls them; the defaults do nothing (hence B027).

    def initial_command(self) -> RobotCommand | None:
        """What to actuate on a command stream that was never commanded (None: zero)."""
        return None

    def set_e_stop(self, latched: bool) -> None:  # noqa: B027
        """The contract's e-stop changed or was repeated (idempotent). The bridge already
        actuates the safe state; a backend with its own e-stop (CAN boards) forwards it."""

    def set_enabled(self, enabled: bool) -> None:  # noqa: B027
        """The ``enable`` service was called (idempotent); forwarded like :meth:`set_e_stop`."""


#: The values of the ``backend`` parameter.
BACKENDS: tuple[str, ...] = ("sim", "can", "can-emulated")
#: The entry-point group under which each backend package registers its bridge plugin.
ENTRY_POINT_GROUP = "omnicrawler.backends"
