"""``CanBackend``: the robot's boards over CAN behind the contract's Backend interface.

Each :meth:`advance` services the bus: bus-fault supervision and re-open, receive and decode,
board supervision, then the host's cyclic frames that are due (host heartbeat, drive/roll/SEA
setpoints at their DBC cycle times, the e-stop frame while latched). The safe state holds the
robot (the boards hold through e-stop, watchdogs and bus faults, docs/can_protocol.md); only an
explicit disable releases. Safety rules:

- Host heartbeat always; command frames always, so the boards' setpoint watchdogs are fed only
  while the host is alive. A board that may not move gets the *hold* of the command
  (`RobotCommand.hold`: zero speed, feed-forward and SEA torques kept), zeros only after an
  explicit :meth:`set_enabled` (False).
- No board is enabled before every board has reported READY (fresh heartbeat, watchdog
  configuration acknowledged); ``auto_enable`` then enables them, else :meth:`set_enabled`.
- The boards' measurement and heartbeat frames are E2E-checked (counter, CRC; positions also
  for plausibility, `crawler_hw_bridge.host_rx`): a rejected frame is counted and ignored, and
  while any of a board's streams is invalid (a rejected frame, or frames missing for
  ``E2EMaxDeltaCounter`` + ½ cycles) the board is sent the hold, until each has passed
  ``E2ERecoveryFrames`` checks in a row. While the bus is off, or reported off by an error frame
  that is neither confirmed nor refuted yet, every board gets the hold.
- A board silent for more than ``rx_timeout_s`` is stale: it is sent the hold, ``/diagnostics``
  reports it STALE, and its joints keep their last values.
- A board in HOLD (its command frames failed the E2E check) is sent the hold and returns by
  itself. A board that leaves ENABLED/HOLD without being asked (fault, watchdog, reboot, stale)
  is *lost*: the hold until an explicit :meth:`set_enabled` (True), whose ENABLE also clears a
  latched fault (the board resumes from its hold). While any board holds, every board holds:
  the chain is one mechanism, and modules driving against a braked one crept the robot 7 mm
  (bench/faults.py, board silence).
- :meth:`set_e_stop` sends the broadcast e-stop frame at once and every 100 ms while latched;
  :meth:`stop` sends it too (the node's shutdown, also on SIGINT, calls :meth:`stop`): the
  boards hold.
- :meth:`set_enabled` (False) is the release: zero setpoints and SetState(IDLE) to every board.
- Commands outside the DBC ranges are clamped and reported; unknown ids, wrong DLCs and
  out-of-range payloads are counted and ignored; bus-off is recovered by re-opening with back-off.

This module decides what is safe to send; `crawler_hw_bridge.host_supervision` follows the
boards, `crawler_hw_bridge.host_tx` sends the frames and `crawler_hw_bridge.host_setup` makes
the codec and the bus from the parameters.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import can

from crawler_hw_bridge.bus import BusHealth, CanBus, bus_opener
from crawler_hw_bridge.codec import HOST, Codec
from crawler_hw_bridge.config import CanConfig
from crawler_hw_bridge.enums import BoardState, EStopAction
from crawler_hw_bridge.errors import CanInitError, CanTimeoutError
from crawler_hw_bridge.host_rx import Feedback, SpringModel
from crawler_hw_bridge.host_setup import default_spring_model, host_bus, load_codec
from crawler_hw_bridge.host_status import (
    PROTOCOL_WARN_HOLD_S,
    BoardLink,
    SafetyFlags,
    board_diagnostic,
    bus_diagnostic,
    protocol_diagnostic,
    safety_diagnostic,
)
from crawler_hw_bridge.host_supervision import BoardSupervisor
from crawler_hw_bridge.host_tx import HostTx
from crawler_hw_bridge.schedule import check_schedule
from crawler_hw_bridge.wiring import BOARDS
from crawler_model.config import RobotSpec, load_robot_file
from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.diagnostics import Diagnostic
from crawler_msgs_py.messages import RobotCommand

_LOG = logging.getLogger("crawler_hw_bridge")
#: After start and after an e-stop release, boards still in ESTOP are sent RELEASE for this
#: long, s. Outside it the host never releases an e-stop it did not latch itself.
RELEASE_WINDOW_S = 1.0
_HEALTHY = (BusHealth.ACTIVE, BusHealth.ERROR_PASSIVE)


class CanBackend(Backend):
    """The boards of ``omnicrawler.dbc`` on a python-can bus.

    Args:
        config: CAN parameters (default: the `crawler_hw_bridge.config.CAN_SPECS` defaults).
        open_bus: bus factory (default: ``can.Bus(interface, channel, bitrate)`` from config).
        clock: monotonic time source, s (sim time under emulation).
        log_clock: time stamps for frames the host sends (default: ``clock``; wall time suits
            logs of a real bus, whose received frames carry kernel time).
        codec: the protocol (default: ``config.dbc_file`` with ``config.node_ids``).
        robot: the ``robot`` section of robot.yaml (default: the installed one, see
            `crawler_model.config.load_robot_file`) for torque constants, SEA and spring
            stiffness.
        spring_model: J1/J4 spring ``(stiffness Nm/rad, preload Nm, reference rad)``, two
            values each, for their torque estimate τ = preload − k (q − reference); default:
            robot.yaml stiffness with the configured preload/reference.

    Raises:
        CanInitError: the DBC cannot be loaded or does not match the node ids.
        ValueError: the default robot.yaml is invalid.
    """

    simulated = False

    def __init__(
        self,
        config: CanConfig | None = None,
        *,
        open_bus: Callable[[], can.BusABC] | None = None,
        clock: Callable[[], float] = time.monotonic,
        log_clock: Callable[[], float] | None = None,
        codec: Codec | None = None,
        robot: RobotSpec | None = None,
        spring_model: SpringModel | None = None,
    ):
        self.config = config if config is not None else CanConfig.from_params({})
        cfg = self.config
        if codec is None:
            codec = load_codec(cfg)
        self.codec = codec
        missing = sorted(set(BOARDS) - set(codec.boards))
        if missing:
            raise CanInitError(f"DBC lacks board(s) {missing}")
        if robot is None:
            robot = load_robot_file().robot
        check_schedule(codec, robot.control_rates)
        if spring_model is None:
            spring_model = default_spring_model(robot, cfg)
        self.feedback = Feedback(codec, robot, cfg.sea_zero_offset_rad, spring_model)
        self._supervisor = BoardSupervisor(codec, self.feedback, cfg)
        self._clock = clock
        self._tx = HostTx(codec, cfg, clock, log_clock if log_clock is not None else clock)
        self._open_bus = open_bus or bus_opener(cfg.interface, cfg.channel, cfg.bitrate)
        self.bus: CanBus | None = None
        self.boards = {b: BoardLink(b, codec.node_ids[b]) for b in BOARDS}
        self._command = RobotCommand.zero()
        self._release_until_s = -math.inf
        self.e_stop_latched = False
        self.enable_requested = cfg.auto_enable
        self.released = False  # explicitly disabled: zeros and IDLE instead of the hold
        self.armed = False
        self._last_protocol_event_s = -math.inf
        self._seen_rejected = 0
        self._started = False
        self._stopped = False
        self.started_s = 0.0

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> CanBackend:
        """A CanBackend from node parameters (see `crawler_hw_bridge.config.CAN_SPECS`).
        Raises ValueError for bad parameters (see `CanConfig.from_params`)."""
        return cls(CanConfig.from_params(params), log_clock=time.time)

    # --- Backend ------------------------------------------------------------------------------

    def start(self) -> None:
        """Open the bus (and the log file). Raises CanInitError if either fails."""
        cfg = self.config
        self.bus = host_bus(cfg, self._open_bus, self._clock)
        try:
            self.bus.open()
        except CanInitError as exc:
            self.bus.close()
            raise CanInitError(
                f"{exc} (interface {cfg.interface!r}, channel {cfg.channel!r}, {cfg.bitrate} "
                "bit/s: the bridge parameters interface, channel, bitrate)"
            ) from exc
        now = self._clock()
        self.started_s = now
        self._tx.start(self.bus, now)
        self._release_until_s = now + RELEASE_WINDOW_S
        self._started, self._stopped = True, False
        _LOG.info("CAN bus open (%s %s, %d bit/s)", cfg.interface, cfg.channel, cfg.bitrate)

    def stop(self) -> None:
        """Send the e-stop frame, then close the bus and the log (idempotent)."""
        if not self._started or self._stopped:
            return
        self._stopped = True
        self.e_stop_latched = True
        self.armed = False
        self._tx.send(HOST, "EStop", {"Active": EStopAction.STOP})
        self.bus.close()
        _LOG.info("CAN backend stopped (e-stop sent)")

    def now_s(self) -> float:
        return self._clock()

    def advance(self, dt_s: float) -> None:
        """Service the bus once: receive, supervise, send what is due (never blocks on faults)."""
        if not self._started or self._stopped:
            return
        self.poll()
        self._transmit(self._clock())

    def poll(self) -> None:
        """Receive and decode every waiting frame and supervise the boards (no sending)."""
        if not self._started or self._stopped:
            return
        self.bus.service()
        now = self._clock()
        leave_expected = self.e_stop_latched or not self.armed or self._stopped
        for msg in self.bus.receive():
            decoded = self.codec.decode(
                msg.arbitration_id,
                msg.data,
                is_extended_id=msg.is_extended_id,
                is_remote_frame=msg.is_remote_frame,
            )
            link = None if decoded is None else self.boards.get(decoded.board)
            if link is not None and not self._supervisor.on_frame(
                link, decoded, now, leave_expected
            ):
                self._last_protocol_event_s = now  # failed the E2E check
        if self.codec.stats.rejected != self._seen_rejected:
            self._seen_rejected = self.codec.stats.rejected
            self._last_protocol_event_s = now
        self._supervise(now)

    def read(self) -> BackendSample:
        """Newest measurements (stale boards keep their last values; see diagnostics)."""
        return self.feedback.sample(self._clock())

    def write(self, command: RobotCommand) -> None:
        self._command = command

    # --- safety API ---------------------------------------------------------------------------

    def set_e_stop(self, active: bool) -> None:
        """Latch (True) or release (False) the e-stop; the frame goes out at once."""
        if active == self.e_stop_latched:
            return
        self.e_stop_latched = active
        if active:
            self.armed = False
            _LOG.error("e-stop latched: e-stop frame sent to every board")
        else:
            _LOG.warning("e-stop released")
        self._tx.next_estop_s = -math.inf
        self._release_until_s = self._clock() + RELEASE_WINDOW_S
        if self._started and not self._stopped:
            self._transmit(self._clock())

    def set_enabled(self, enabled: bool) -> None:
        """Request (True) or withdraw (False) enabling. True also clears every lost board's latch
        (boards in FAULT get ENABLE, which clears the firmware latch and resumes from the hold);
        boards are enabled once all are ready. False is the explicit release: every board gets
        SetState(IDLE) (also dropping a hold in ESTOP) and zero setpoints."""
        self.enable_requested = enabled
        self.released = not enabled
        for board in self.boards.values():
            board.next_request_s = -math.inf
            if enabled:
                board.lost, board.lost_reason = False, ""
            board.release_pending = not enabled
        if not enabled:
            self.armed = False

    def wait_ready(
        self,
        timeout_s: float,
        step_s: float = 0.005,
        elapse: Callable[[float], None] = time.sleep,
    ) -> None:
        """Service the bus every ``step_s`` until every board is ready (a bring-up check for
        scripts; the node itself never blocks on the boards). ``elapse(step_s)`` lets the time
        pass: real time by default, an emulator's step under emulation.

        Raises:
            CanTimeoutError: not all boards ready after ``timeout_s`` (names the missing ones).
        """
        deadline = self._clock() + timeout_s
        while not all(b.ready for b in self.boards.values()):
            if self._clock() >= deadline:
                missing = {
                    b.name: str(b.state or "silent") for b in self.boards.values() if not b.ready
                }
                raise CanTimeoutError(f"boards not ready after {timeout_s} s: {missing}")
            self.advance(step_s)
            elapse(step_s)
            self.poll()

    @property
    def clamps(self) -> dict[tuple[str, str], int]:
        """Command values clamped to their DBC range: ``(message, signal)`` -> times."""
        return self._tx.clamps

    @property
    def stale_boards(self) -> list[str]:
        return [b.name for b in self.boards.values() if b.stale]

    def board_active(self, board: str) -> bool:
        """True if ``board``'s actuators get the commanded values (else the hold, or zeros once
        explicitly disabled)."""
        link = self.boards[board]
        return (
            self.armed
            and not self.e_stop_latched
            and self.bus is not None
            and self.bus.health in _HEALTHY
            and not link.lost
            and not link.stale
            and not link.e2e_hold
            and link.state is BoardState.ENABLED
        )

    # --- supervise and transmit --------------------------------------------------------------

    def _supervise(self, now: float) -> None:
        healthy = self.bus.health in _HEALTHY
        for link in self.boards.values():
            self._supervisor.supervise(link, now, self.armed, healthy)
        if (
            self.enable_requested
            and not self.armed
            and not self.e_stop_latched
            and all(b.ready for b in self.boards.values())
        ):
            self.armed = True
            _LOG.warning("every board ready: enabling")

    def _transmit(self, now: float) -> None:
        if self.bus.health is BusHealth.BUS_OFF:
            return
        releasing = now < self._release_until_s and any(
            b.state is BoardState.ESTOP for b in self.boards.values()
        )
        if self.e_stop_latched or releasing:
            action = EStopAction.STOP if self.e_stop_latched else EStopAction.RELEASE
            self._tx.send_e_stop(action, now)
        self._tx.send_cyclic(now, self._setpoint_command)
        flags = self.safety_flags
        for link in self.boards.values():
            self._tx.request(link, now, flags)

    def _setpoint_command(self) -> RobotCommand:
        """The command while every board is active; else the hold, or zero once explicitly
        disabled."""
        if all(self.board_active(b) for b in self.boards):
            return self._command
        if self.released:
            return RobotCommand.zero()
        return self._command.hold()

    def diagnostics(self) -> list[Diagnostic]:
        now = self._clock()
        last_event_s = max(self._last_protocol_event_s, self._tx.last_clamp_s)
        recent = now - last_event_s <= PROTOCOL_WARN_HOLD_S
        e2e = self.feedback.e2e
        out = [
            bus_diagnostic(self.bus, self.config, now),
            protocol_diagnostic(self.codec.stats, e2e.totals(), self._tx.clamps, recent),
            safety_diagnostic(self.boards.values(), self.safety_flags),
        ]
        out += [
            board_diagnostic(link, now, self.safety_flags, e2e.stats[link.name])
            for link in self.boards.values()
        ]
        return out

    @property
    def safety_flags(self) -> SafetyFlags:
        """The host's e-stop, arming and release state."""
        return SafetyFlags(self.e_stop_latched, self.armed, self.enable_requested, self.released)
