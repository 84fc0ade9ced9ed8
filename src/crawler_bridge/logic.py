"""Pure decision logic of the bridge node (no rclpy): what to actuate, and when to step.

- :class:`CommandGate` holds the newest command of each stream and turns it into the
  :class:`RobotCommand` the backend gets: a stream silent for longer than ``timeout_s`` of
  backend time holds (the watchdog: no motion, the clamping kept), everything holds while the
  e-stop is latched, and only disarming releases (zero).
- :class:`Lockstep` decides whether the controllers have answered the last published state, with
  a wall-clock fallback so that a dead controller can never deadlock the simulation.
- :class:`Pacer` holds backend time to a real-time factor of wall time (0 = as fast as possible).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum, StrEnum

from crawler_msgs_py.messages import ModuleCommand, RobotCommand, SeaCommand
from crawler_msgs_py.names import Topics

#: The command streams a bridge subscribes, by topic name.
STREAMS: tuple[str, ...] = (Topics.MODULE_COMMANDS, Topics.SEA_COMMANDS)
_STREAM_TYPES = {Topics.MODULE_COMMANDS: ModuleCommand, Topics.SEA_COMMANDS: SeaCommand}

#: Stamps are compared with this slack (s): builtin_interfaces/Time rounds to 1 ns.
STAMP_TOLERANCE_S = 1e-6


class StreamStatus(StrEnum):
    IDLE = "idle"  # never commanded since start (or since a disarm released the actuators)
    ACTIVE = "active"
    TIMED_OUT = "timed out"  # holding its last command (also after an e-stop was cleared)


@dataclass
class _Held:
    command: ModuleCommand | SeaCommand | None = None
    received_s: float = -math.inf
    status: StreamStatus = StreamStatus.IDLE
    timeouts: int = 0


class CommandGate:
    """Newest command per stream, the command watchdog, e-stop and arming.

    ``timeout_s`` (backend time, s) must be > 0. A stream not commanded since start (or since a
    disarm) actuates its part of ``idle`` — what the backend does before any command, e.g. the
    sim's SEAs holding their start preload; default zero. The safe state holds the robot: a
    stream whose commands stopped, and every stream while the e-stop is latched, actuates the
    hold of its last command (`ModuleCommand.hold`: drives and roll at zero speed with their
    feed-forward, the SEAs keeping their clamping torque; ``idle`` where nothing was commanded
    yet). After the e-stop is cleared the holds stay until fresh commands arrive. Only disarming
    releases (zero). Events (watchdog trips, resumptions, e-stop and arming changes) are queued
    as one-line texts for the node to log; see :meth:`drain_events`.
    """

    def __init__(self, timeout_s: float, idle: RobotCommand | None = None) -> None:
        self.timeout_s = timeout_s
        idle = RobotCommand.zero() if idle is None else idle
        self._idle = {Topics.MODULE_COMMANDS: idle.module, Topics.SEA_COMMANDS: idle.sea}
        self._zero = {name: cls.zero() for name, cls in _STREAM_TYPES.items()}
        self.e_stop = False
        self.enabled = True
        self._held = {name: _Held() for name in STREAMS}
        self._events: list[str] = []

    @property
    def timeout_s(self) -> float:
        return self._timeout_s

    @timeout_s.setter
    def timeout_s(self, value: float) -> None:
        if not value > 0.0:
            raise ValueError(f"command timeout must be > 0 s, got {value}")
        self._timeout_s = float(value)

    def accept(self, command: ModuleCommand | SeaCommand, now_s: float) -> None:
        """Hold ``command`` (a validated contract dataclass) received at backend time ``now_s``.

        While the e-stop is latched a command only shows that its stream is alive: the hold
        keeps what was actuated when it latched (a controller's own output then, e.g. zero SEA
        torque, must not unclamp the robot).
        """
        stream = next(name for name, cls in _STREAM_TYPES.items() if isinstance(command, cls))
        held = self._held[stream]
        held.received_s = now_s
        if not self.e_stop:
            held.command = command

    def set_e_stop(self, active: bool) -> bool:
        """Latch (True) or clear (False) the e-stop; returns True when the state changed.

        Clearing keeps the robot held: only commands sent after the clear move it.
        """
        if active == self.e_stop:
            return False
        self.e_stop = active
        if active:
            self._events.append("e-stop latched: holding (zero speed, clamping kept)")
        else:
            for held in self._held.values():
                held.received_s = -math.inf
            self._events.append("e-stop cleared: holding until fresh commands arrive")
        return True

    def set_enabled(self, enabled: bool) -> bool:
        """Arm (True) or disarm (False) the actuators; returns True when the state changed.

        Disarming is the one explicit release: every actuator gets zero (the robot is no longer
        clamped) and the held commands are dropped.
        """
        if enabled == self.enabled:
            return False
        self.enabled = enabled
        if not enabled:
            for held in self._held.values():
                held.command, held.received_s, held.status = None, -math.inf, StreamStatus.IDLE
        self._events.append("actuators armed" if enabled else "actuators disarmed: released")
        return True

    def command(self, now_s: float) -> RobotCommand:
        """The command to actuate at backend time ``now_s`` (the hold where motion is not
        allowed, zero when disarmed)."""
        parts = {}
        for stream, held in self._held.items():
            if held.command is not None:
                fresh = now_s - held.received_s <= self._timeout_s
                status = StreamStatus.ACTIVE if fresh else StreamStatus.TIMED_OUT
                if status is not held.status:
                    if status is StreamStatus.TIMED_OUT:
                        held.timeouts += 1
                        self._events.append(
                            f"{stream}: no command for {now_s - held.received_s:.3f} s "
                            f"(> {self._timeout_s} s): holding"
                        )
                    elif held.status is StreamStatus.TIMED_OUT:
                        self._events.append(f"{stream}: commands resumed")
                    held.status = status
            last = self._idle[stream] if held.command is None else held.command
            if not self.enabled:
                parts[stream] = self._zero[stream]
            elif self.e_stop or held.status is StreamStatus.TIMED_OUT:
                parts[stream] = last.hold()
            else:
                parts[stream] = last
        return RobotCommand(module=parts[Topics.MODULE_COMMANDS], sea=parts[Topics.SEA_COMMANDS])

    def status(self, stream: str) -> StreamStatus:
        return self._held[stream].status

    def timeouts(self, stream: str) -> int:
        """How often ``stream``'s watchdog has tripped since start."""
        return self._held[stream].timeouts

    def age_s(self, stream: str, now_s: float) -> float:
        """Backend time since ``stream``'s last command (inf if none is held)."""
        return now_s - self._held[stream].received_s

    @property
    def has_events(self) -> bool:
        return bool(self._events)

    def drain_events(self) -> list[str]:
        events, self._events = self._events, []
        return events


class Decision(Enum):
    WAIT = "wait"  # the controllers have not answered yet
    STEP = "step"  # every awaited stream answered (or none is awaited)
    STALL = "stall"  # the wall-clock fallback fired: step anyway


@dataclass
class Lockstep:
    """Lockstep bookkeeping over the awaited command ``streams``.

    After the bridge publishes the state stamped t (:meth:`published`), a stream has answered
    when a command arrives stamped ≥ t, or unstamped (stamp 0) and after the publication
    (:meth:`answer`). When ``timeout_s`` of wall time passes without all answers,
    :meth:`decide` returns STALL; the streams that missed it are then *absent* and not awaited
    until they answer again, so a dead controller costs one timeout, not one per step.
    """

    streams: Sequence[str]
    timeout_s: float
    stalls: int = 0
    absent: set[str] = field(default_factory=set)
    _stamp_s: float | None = None
    _published_wall_s: float = 0.0
    _answered: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.streams) - set(STREAMS))
        if unknown:
            raise ValueError(f"lockstep streams {unknown} are not command streams {STREAMS}")
        if not self.timeout_s > 0.0:
            raise ValueError(f"lockstep timeout must be > 0 s, got {self.timeout_s}")
        self.streams = tuple(self.streams)

    @property
    def awaited(self) -> tuple[str, ...]:
        """Streams lockstep waits for (not absent)."""
        return tuple(s for s in self.streams if s not in self.absent)

    @property
    def waiting(self) -> tuple[str, ...]:
        """Awaited streams that have not answered the last published state."""
        return tuple(s for s in self.awaited if s not in self._answered)

    def published(self, stamp_s: float, wall_s: float) -> None:
        """The state stamped ``stamp_s`` (backend time) was published at ``wall_s``."""
        self._stamp_s, self._published_wall_s = stamp_s, wall_s
        self._answered = set()

    def answer(self, stream: str, stamp_s: float) -> bool:
        """A valid command of ``stream`` stamped ``stamp_s`` (0 = unstamped) was received.

        Returns True if it answers the last published state. A stale answer (stamped before it)
        does not count, and does not bring an absent stream back.
        """
        if stream not in self.streams or self._stamp_s is None:
            return False
        if stamp_s != 0.0 and stamp_s < self._stamp_s - STAMP_TOLERANCE_S:
            return False
        self._answered.add(stream)
        self.absent.discard(stream)
        return True

    def decide(self, wall_s: float) -> Decision:
        """Whether the bridge may step now (after a STALL the missing streams are absent)."""
        if self._stamp_s is None or not self.waiting:
            return Decision.STEP
        if wall_s - self._published_wall_s < self.timeout_s:
            return Decision.WAIT
        self.stalls += 1
        self.absent.update(self.waiting)
        return Decision.STALL


class Pacer:
    """Holds backend time at ``rtf`` × wall time (``rtf`` 0 = as fast as possible).

    When the loop falls more than ``max_lag_s`` of backend time behind, the reference is moved
    (counted in ``overruns``) instead of bursting to catch up.
    """

    def __init__(self, rtf: float, max_lag_s: float = 0.05) -> None:
        if not (rtf >= 0.0 and math.isfinite(rtf)):
            raise ValueError(f"real-time factor must be finite and >= 0, got {rtf}")
        self.rtf = rtf
        self.max_lag_s = max_lag_s
        self.overruns = 0
        self._anchor: tuple[float, float] | None = None  # (wall_s, backend_s)

    def reset(self) -> None:
        """Re-anchor at the next call (after a pause or a change of rate)."""
        self._anchor = None

    def allowed(self, wall_s: float, backend_s: float) -> bool:
        """True if backend time ``backend_s`` is not ahead of the real-time target at ``wall_s``."""
        if self.rtf == 0.0:
            return True
        if self._anchor is None:
            self._anchor = (wall_s, backend_s)
        target_s = self._anchor[1] + (wall_s - self._anchor[0]) * self.rtf
        if target_s - backend_s > self.max_lag_s:
            self.overruns += 1
            self._anchor = (wall_s, backend_s)
            return True
        return backend_s <= target_s
