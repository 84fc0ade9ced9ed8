"""Pure decision logic of the bridge node (no rclpy): what to actuate, and when to step.

- :class:`CommandGate` holds the newest command of each stream, clamped to the robot's limits,
  and turns it into the :class:`RobotCommand` the backend gets: a stream silent for longer than
  ``timeout_s`` of backend time holds (the watchdog: no motion, the clamping kept), everything
  holds while the e-stop is latched and until every controller has commanded (arming), and
  only disarming releases (zero).
- :class:`Lockstep` decides whether the controllers have answered the last published state, with
  a wall-clock fallback so that a dead controller can never deadlock the simulation.
- :class:`Pacer` holds backend time to a real-time factor of wall time (0 = as fast as possible).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum, StrEnum

from crawler_bridge.safety import CommandLimits, EStopLatch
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
    commanded: bool = False  # a valid command arrived since start or the last enable
    clamped: int = 0  # commands clamped to the limits since start


class CommandGate:
    """Newest command per stream, the command watchdog, the e-stop latch, arming and clamping.

    ``timeout_s`` (backend time, s) must be > 0. A stream not commanded since start (or since a
    disarm) actuates its part of ``idle`` — what the backend does before any command, e.g. the
    sim's SEAs holding their start preload; default zero. The safe state holds the robot: a
    stream whose commands stopped, every stream while the e-stop is latched and every stream
    until the bridge is *armed* actuates the hold of its last command (`ModuleCommand.hold`:
    drives and roll at zero speed with their feed-forward, the SEAs keeping their clamping
    torque; ``idle`` where nothing was commanded yet). The gate arms once every stream of
    ``arm_streams`` has sent a valid command (empty: at once), again after every enable. The
    e-stop (:class:`~crawler_bridge.safety.EStopLatch`) is latched by anyone and cleared only by
    a named :meth:`reset_e_stop`; after the clear the holds stay until fresh commands arrive.
    Only disarming releases (zero). With ``limits`` every accepted command is first clamped to
    them (counted per stream). Events (watchdog trips, resumptions, e-stop, arming and enable
    changes) are queued as one-line texts for the node to log; see :meth:`drain_events`.

    Raises ValueError for a bad timeout or an unknown stream in ``arm_streams``.
    """

    def __init__(
        self,
        timeout_s: float,
        idle: RobotCommand | None = None,
        *,
        arm_streams: Sequence[str] = STREAMS,
        limits: CommandLimits | None = None,
    ) -> None:
        self.timeout_s = timeout_s
        unknown = sorted(set(arm_streams) - set(STREAMS))
        if unknown:
            raise ValueError(f"arm streams {unknown} are not command streams {STREAMS}")
        self.arm_streams = tuple(s for s in STREAMS if s in arm_streams)
        self.limits = limits
        idle = RobotCommand.zero() if idle is None else idle
        self._idle = {Topics.MODULE_COMMANDS: idle.module, Topics.SEA_COMMANDS: idle.sea}
        self._zero = {name: cls.zero() for name, cls in _STREAM_TYPES.items()}
        self.latch = EStopLatch()
        self.enabled = True
        self._held = {name: _Held() for name in STREAMS}
        self._armed = not self.arm_streams
        #: True once the gate has armed (since start; a disarm does not reset it).
        self.ever_armed = self._armed
        self._events: list[str] = []

    @property
    def timeout_s(self) -> float:
        return self._timeout_s

    @timeout_s.setter
    def timeout_s(self, value: float) -> None:
        if not value > 0.0:
            raise ValueError(f"command timeout must be > 0 s, got {value}")
        self._timeout_s = float(value)

    @property
    def e_stop(self) -> bool:
        """True while the e-stop is latched."""
        return self.latch.latched

    @property
    def armed(self) -> bool:
        """Enabled, and every stream of ``arm_streams`` has commanded since the last enable."""
        return self.enabled and self._armed

    @property
    def waiting_for(self) -> tuple[str, ...]:
        """The arm streams that have not commanded yet (empty once armed)."""
        return tuple(s for s in self.arm_streams if not self._held[s].commanded)

    def accept(self, command: ModuleCommand | SeaCommand, now_s: float) -> tuple[str, ...]:
        """Hold ``command`` (a validated contract dataclass) received at backend time ``now_s``,
        clamped to the limits; returns what the clamp clipped (empty: nothing).

        While the e-stop is latched a command only shows that its stream is alive: the hold
        keeps what was actuated when it latched (a controller's own output then, e.g. zero SEA
        torque, must not unclamp the robot).
        """
        stream = next(name for name, cls in _STREAM_TYPES.items() if isinstance(command, cls))
        held = self._held[stream]
        clipped: tuple[str, ...] = ()
        if self.limits is not None:
            command, clipped = self.limits.clamp(command)
            held.clamped += bool(clipped)
        held.received_s = now_s
        if not self.e_stop:
            held.command = command
        held.commanded = True
        if self.enabled and not self._armed and not self.waiting_for:
            self._armed = self.ever_armed = True
            self._events.append(f"armed: every command stream has commanded {self.arm_streams}")
        return clipped

    def latch_e_stop(self, who: str, now_s: float) -> bool:
        """Latch the e-stop on behalf of ``who`` at backend time ``now_s``; True if it was not
        latched (a repeat changes nothing)."""
        if not self.latch.latch(who, now_s):
            return False
        self._events.append(
            f"e-stop latched: holding (zero speed, clamping kept); by {self.latch.latched_by}"
        )
        return True

    def reset_e_stop(self, who: str, now_s: float) -> tuple[bool, str]:
        """Clear the e-stop on behalf of ``who`` (required); returns (success, message).

        Clearing keeps the robot held: only commands sent after the clear move it.
        """
        was = self.e_stop
        ok, message = self.latch.reset(who, now_s)
        if ok and was:
            for held in self._held.values():
                held.received_s = -math.inf
            self._events.append(f"{message}: holding until fresh commands arrive")
        elif not ok:
            self._events.append(f"e-stop reset {message}")
        return ok, message

    def set_enabled(self, enabled: bool) -> bool:
        """Arm (True) or disarm (False) the actuators; returns True when the state changed.

        Disarming is the one explicit release: every actuator gets zero (the robot is no longer
        clamped) and the held commands are dropped. Enabling arms again once every arm stream
        has sent a fresh command.
        """
        if enabled == self.enabled:
            return False
        self.enabled = enabled
        if enabled:
            self._armed = not self.arm_streams
            for held in self._held.values():
                held.commanded = False
            waiting = f": holding until {self.arm_streams} command" if self.arm_streams else ""
            self._events.append(f"actuators enabled{waiting}")
        else:
            for held in self._held.values():
                held.command, held.received_s, held.status = None, -math.inf, StreamStatus.IDLE
                held.commanded = False
            self._events.append("actuators disarmed: released")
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
            elif self.e_stop or not self._armed or held.status is StreamStatus.TIMED_OUT:
                parts[stream] = last.hold()
            else:
                parts[stream] = last
        return RobotCommand(module=parts[Topics.MODULE_COMMANDS], sea=parts[Topics.SEA_COMMANDS])

    def status(self, stream: str) -> StreamStatus:
        return self._held[stream].status

    def timeouts(self, stream: str) -> int:
        """How often ``stream``'s watchdog has tripped since start."""
        return self._held[stream].timeouts

    def clamped(self, stream: str) -> int:
        """How many of ``stream``'s commands were clamped to the limits since start."""
        return self._held[stream].clamped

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
