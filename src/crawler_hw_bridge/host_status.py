"""The host's view of the boards and the bus: what it knows about each board (:class:`BoardLink`)
and how it reports the bus, the protocol, the safety state and each board on ``/diagnostics``."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields

from crawler_hw_bridge.bus import BusHealth, CanBus
from crawler_hw_bridge.codec import CodecStats
from crawler_hw_bridge.config import CanConfig
from crawler_hw_bridge.e2e import E2EStats
from crawler_hw_bridge.enums import HOLDING_FAULTS, BoardState, ConfigKey, Fault
from crawler_msgs_py.diagnostics import Diagnostic, Level

DIAG_PREFIX = "omnicrawler/can: "
_READY = (BoardState.READY, BoardState.ENABLED, BoardState.HOLD)
#: How long a refuted bus-off report keeps the bus diagnostic at WARN, s.
REFUTED_WARN_HOLD_S = 1.0
#: How long a clamp or a rejected frame keeps the protocol diagnostic at WARN, s.
PROTOCOL_WARN_HOLD_S = 1.0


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
    e2e_hold: bool = True  # a protected stream of it is invalid: it is sent the hold
    e2e_reasons: dict[str, str] = field(default_factory=dict)  # kind -> why invalid
    e2e_holds: int = 0  # times its valid streams turned invalid
    last_e2e_log_s: float = -math.inf

    @property
    def ready(self) -> bool:
        """Fresh, configured and enable-able: READY, ENABLED or HOLD, or FAULT once re-enabled
        (not lost: SetState(ENABLE) clears its latch)."""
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


def bus_diagnostic(bus: CanBus | None, cfg: CanConfig, now: float) -> Diagnostic:
    """``can: bus``: the bus health (ERROR bus-off or reported bus-off, WARN error-passive or a
    bus-off report refuted less than REFUTED_WARN_HOLD_S ago), counters, back-off."""
    if bus is None:
        return Diagnostic(DIAG_PREFIX + "bus", Level.STALE, "not started")
    s = bus.stats
    level = {
        BusHealth.ACTIVE: Level.OK,
        BusHealth.ERROR_PASSIVE: Level.WARN,
        BusHealth.BUS_OFF_REPORTED: Level.ERROR,
        BusHealth.BUS_OFF: Level.ERROR,
        BusHealth.CLOSED: Level.STALE,
    }[bus.health]
    if level is Level.OK and now - bus.last_refuted_s <= REFUTED_WARN_HOLD_S:
        level = Level.WARN
    message = str(bus.health)
    if bus.health is BusHealth.BUS_OFF:
        message += f": re-opening at t = {bus.next_reopen_s:.3f} s"
    elif bus.health is BusHealth.BUS_OFF_REPORTED:
        message += ": holding until confirmed or refuted"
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
    st: CodecStats, e2e: E2EStats, clamps: Mapping[tuple[str, str], int], recent: bool
) -> Diagnostic:
    """``can: protocol``: rejected frames (undecodable, bad CRC, failing the E2E counter or
    plausibility check of every board) and clamped commands (WARN while ``recent``)."""
    clamped = sum(clamps.values())
    values = {k.name: str(getattr(st, k.name)) for k in fields(st)}
    values |= {f"e2e.{k}": str(v) for k, v in e2e.as_dict().items()}
    values |= {f"clamped.{m}.{s}": str(n) for (m, s), n in clamps.items()}
    message = (
        f"rejected {st.rejected + e2e.rejected} frame(s) (unknown id {st.unknown_id}, bad DLC "
        f"{st.bad_dlc}, out of range {st.out_of_range}, bad CRC {st.bad_crc}, repeated "
        f"{e2e.repeated}, out of sequence {e2e.wrong_sequence}, implausible {e2e.implausible}); "
        f"clamped {clamped} command value(s)"
    )
    return Diagnostic(DIAG_PREFIX + "protocol", Level.WARN if recent else Level.OK, message, values)


def safety_diagnostic(boards: Iterable[BoardLink], flags: SafetyFlags) -> Diagnostic:
    """``can: safety``: e-stop (holding), disabled (released), lost boards, boards held for
    invalid frames (HOLD, E2E), waiting, enabled."""
    boards = list(boards)
    not_ready = [b.name for b in boards if not b.ready and not b.lost]
    lost = {b.name: b.lost_reason for b in boards if b.lost}
    held = [b.name for b in boards if b.state is BoardState.HOLD or (b.e2e_hold and not b.stale)]
    if flags.e_stop_latched:
        level, message = Level.ERROR, "e-stop latched" + ("" if flags.released else ": holding")
    elif flags.released:
        level, message = Level.WARN, "disabled: released (enable to arm)"
    elif lost:
        level, message = Level.ERROR, f"lost board(s) {lost}: holding until re-enabled"
    elif flags.armed and held:
        level, message = Level.WARN, f"enabled; holding board(s) {held} until their frames pass"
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


def board_diagnostic(link: BoardLink, now: float, flags: SafetyFlags, e2e: E2EStats) -> Diagnostic:
    """``can: board <name>``: STALE, ERROR fault/lost (holding or released), WARN holding in
    HOLD or for its own invalid frames (E2E), its state; E2E counters of its frames."""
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
        "e2e_holds": str(link.e2e_holds),
        "e2e_invalid": ", ".join(f"{k} {r}" for k, r in link.e2e_reasons.items()),
    }
    values |= {f"e2e.{k}": str(v) for k, v in e2e.as_dict().items()}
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
    elif link.state is BoardState.HOLD:
        level = Level.WARN
        message = "HOLD: its command frames stopped or failed the E2E check; holding until valid"
    elif link.e2e_hold and link.state is BoardState.ENABLED:
        level = Level.WARN
        message = f"ENABLED; its frames are invalid ({values['e2e_invalid']}): sent the hold"
    elif link.state is BoardState.ENABLED or (link.ready and not flags.armed):
        level, message = Level.OK, str(link.state)
    else:
        level, message = Level.WARN, str(link.state)
    return Diagnostic(
        DIAG_PREFIX + f"board {link.name}", level, message, values, f"can node {link.node_id}"
    )
