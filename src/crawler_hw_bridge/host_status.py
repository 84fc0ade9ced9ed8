"""The host's view of the boards and the bus: what it knows about each board (:class:`BoardLink`)
and how it reports the bus, the protocol, the safety state and each board on ``/diagnostics``."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields

from crawler_hw_bridge.bus import BusHealth, CanBus
from crawler_hw_bridge.codec import HOLDING_FAULTS, BoardState, CodecStats, ConfigKey, Fault
from crawler_hw_bridge.config import CanConfig
from crawler_msgs_py.messages import Diagnostic, Level

DIAG_PREFIX = "omnicrawler/can: "
_READY = (BoardState.READY, BoardState.ENABLED)


@dataclass
class BoardLink:
    """What the host knows about one board."""

    name: str
    node_id: int
    state: BoardState | None = None  # None: never heard, or stale since
    fault: Fault = Fault.NONE
    last_rx_s: float = -math.inf
    stale: bool = True
    stale_events: int = 0
    lost: bool = False
    lost_reason: str = ""
    config_acked: set[ConfigKey] = field(default_factory=set)
    next_request_s: float = -math.inf
    fault_reports: int = 0
    last_fault_report: str = ""
    rx_errors_reported: int = 0
    release_pending: bool = False  # owes it a SetState(IDLE) after an explicit disable

    @property
    def ready(self) -> bool:
        """Fresh, configured and enable-able: READY, ENABLED, or FAULT once re-enabled (not
        lost: SetState(ENABLE) clears its latch)."""
        re_enabled = self.state is BoardState.FAULT and not self.lost
        return (
            not self.stale
            and (self.state in _READY or re_enabled)
            and self.config_acked == set(ConfigKey)
        )


@dataclass(frozen=True)
class SafetyFlags:
    """The host's safety state: e-stop latched, boards armed, enable requested, released (an
    explicit disable: the boards let go)."""

    e_stop_latched: bool
    armed: bool
    enable_requested: bool
    released: bool


def bus_diagnostic(bus: CanBus | None, cfg: CanConfig) -> Diagnostic:
    """``can: bus``: the bus health (ERROR bus-off, WARN error-passive), counters, back-off."""
    if bus is None:
        return Diagnostic(DIAG_PREFIX + "bus", Level.STALE, "not started")
    s = bus.stats
    level = {
        BusHealth.ACTIVE: Level.OK,
        BusHealth.ERROR_PASSIVE: Level.WARN,
        BusHealth.BUS_OFF: Level.ERROR,
        BusHealth.CLOSED: Level.STALE,
    }[bus.health]
    message = str(bus.health)
    if bus.health is BusHealth.BUS_OFF:
        message += f": re-opening at t = {bus.next_reopen_s:.3f} s"
    if level is not Level.OK and bus.last_error:
        message += f" ({bus.last_error})"
    values = {k.name: str(getattr(s, k.name)) for k in fields(s)}
    values |= {"backoff_s": f"{bus.backoff_s:.3f}", "last_error": bus.last_error}
    return Diagnostic(
        DIAG_PREFIX + "bus",
        level,
        message,
        values,
        f"{cfg.interface}:{cfg.channel}@{cfg.bitrate}",
    )


def protocol_diagnostic(
    st: CodecStats, clamps: Mapping[tuple[str, str], int], recent: bool
) -> Diagnostic:
    """``can: protocol``: rejected frames and clamped commands (WARN while ``recent``)."""
    clamped = sum(clamps.values())
    values = {k.name: str(getattr(st, k.name)) for k in fields(st)}
    values |= {f"clamped.{m}.{s}": str(n) for (m, s), n in clamps.items()}
    message = (
        f"rejected {st.rejected} frame(s) (unknown id {st.unknown_id}, bad DLC {st.bad_dlc}, "
        f"out of range {st.out_of_range}); clamped {clamped} command value(s)"
    )
    return Diagnostic(DIAG_PREFIX + "protocol", Level.WARN if recent else Level.OK, message, values)


def safety_diagnostic(boards: Iterable[BoardLink], flags: SafetyFlags) -> Diagnostic:
    """``can: safety``: e-stop (holding), disabled (released), lost boards, waiting, enabled."""
    boards = list(boards)
    not_ready = [b.name for b in boards if not b.ready and not b.lost]
    lost = {b.name: b.lost_reason for b in boards if b.lost}
    if flags.e_stop_latched:
        level, message = Level.ERROR, "e-stop latched" + ("" if flags.released else ": holding")
    elif flags.released:
        level, message = Level.WARN, "disabled: released (enable to arm)"
    elif lost:
        level, message = Level.ERROR, f"lost board(s) {lost}: holding until re-enabled"
    elif flags.armed:
        level, message = Level.OK, "enabled"
    elif not flags.enable_requested:
        level, message = Level.WARN, "disabled (enable to arm)"
    else:
        level, message = Level.WARN, f"waiting for board(s) {not_ready} to be ready"
    return Diagnostic(
        DIAG_PREFIX + "safety",
        level,
        message,
        {
            "e_stop": str(flags.e_stop_latched),
            "armed": str(flags.armed),
            "enable_requested": str(flags.enable_requested),
            "released": str(flags.released),
        },
    )


def board_diagnostic(link: BoardLink, now: float, flags: SafetyFlags) -> Diagnostic:
    """``can: board <name>``: STALE, ERROR fault/lost (holding or released), its state."""
    age = now - link.last_rx_s
    values = {
        "state": str(link.state or "silent"),
        "fault": str(link.fault),
        "age_s": f"{age:.3f}" if math.isfinite(age) else "inf",
        "stale_events": str(link.stale_events),
        "lost": str(link.lost),
        "fault_reports": str(link.fault_reports),
        "last_fault_report": link.last_fault_report,
        "board_rx_errors": str(link.rx_errors_reported),
    }
    if link.stale:
        level, message = (
            Level.STALE,
            (f"stale: silent for {age:.3f} s" if math.isfinite(age) else "never heard"),
        )
    elif link.lost:
        now_in = f"{link.state} {link.fault}" if link.fault is not Fault.NONE else link.state
        faulted = link.state is BoardState.FAULT and link.fault not in HOLDING_FAULTS
        outputs = "released" if flags.released or faulted else "holding"
        message = f"{now_in}; lost ({link.lost_reason}): {outputs} until re-enabled"
        level = Level.ERROR
    elif link.state is BoardState.FAULT:
        level, message = Level.ERROR, f"FAULT {link.fault}"
    elif link.state is BoardState.ENABLED or (link.ready and not flags.armed):
        level, message = Level.OK, str(link.state)
    else:
        level, message = Level.WARN, str(link.state)
    return Diagnostic(
        DIAG_PREFIX + f"board {link.name}", level, message, values, f"can node {link.node_id}"
    )
