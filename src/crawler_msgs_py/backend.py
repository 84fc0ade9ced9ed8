"""The one backend interface behind the bridge node, and the registry that picks one by name.

A backend owns the robot (the pybullet world or the CAN bus); the bridge node only moves
messages. The registry maps the ``backend`` parameter to an implementation by import path, so
this contract layer never imports a backend (python-can's interface registry works the same way).
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass

from crawler_msgs_py.messages import (
    ContactTruth,
    Diagnostic,
    GroundTruthPose,
    ImuState,
    RobotCommand,
    RobotState,
)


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


#: backend parameter value -> "module:Class"
BACKENDS: dict[str, str] = {
    "sim": "crawler_sim_bridge.backend:SimBackend",
    "can": "crawler_hw_bridge.backend:CanBackend",
    "can-emulated": "crawler_hw_bridge.emulated:EmulatedCanBackend",
}


def load_backend(name: str) -> type[Backend]:
    """The Backend class registered as ``name``.

    Raises ValueError for an unknown name (listing the valid ones) and ImportError when the
    backend's package is not installed or not yet implemented.
    """
    try:
        target = BACKENDS[name]
    except KeyError:
        raise ValueError(f"unknown backend {name!r}; valid: {sorted(BACKENDS)}") from None
    module_name, _, class_name = target.partition(":")
    cls = getattr(importlib.import_module(module_name), class_name)
    if not (isinstance(cls, type) and issubclass(cls, Backend)):
        raise TypeError(f"{target} is not a Backend")
    return cls
