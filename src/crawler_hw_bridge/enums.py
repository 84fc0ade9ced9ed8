"""The protocol's enumerations: the choice names of the DBC's enumerated signals that the host
and the firmware act on (the codec checks the DBC has each of them when it loads it)."""

from __future__ import annotations

from enum import StrEnum


class BoardState(StrEnum):
    """Board state machine (signal ``State`` of ``*_Heartbeat``)."""

    BOOT = "BOOT"
    READY = "READY"
    ENABLED = "ENABLED"
    FAULT = "FAULT"
    ESTOP = "ESTOP"
    HOLD = "HOLD"  # ENABLED, but its command frames stopped or failed the E2E check: holding


#: Enabled: applying setpoints, or holding.
ENABLED_STATES = (BoardState.ENABLED, BoardState.HOLD)


class Fault(StrEnum):
    """Fault codes (``Heartbeat.Fault``, ``FaultReport.Code``)."""

    NONE = "NONE"
    HEARTBEAT_TIMEOUT = "HEARTBEAT_TIMEOUT"
    SETPOINT_TIMEOUT = "SETPOINT_TIMEOUT"
    OVERCURRENT = "OVERCURRENT"
    ENCODER = "ENCODER"
    OVERTEMPERATURE = "OVERTEMPERATURE"
    INTERNAL = "INTERNAL"


#: Faults a board holds through (it lost the host; its actuators are fine): zero speed, last
#: torques. Any other code leaves it unable to hold: it releases (docs/can_protocol.md).
HOLDING_FAULTS = frozenset({Fault.HEARTBEAT_TIMEOUT, Fault.SETPOINT_TIMEOUT})


class Request(StrEnum):
    """``SetState.Request``: IDLE releases (actuators off, a latched FAULT cleared, a hold
    dropped); ENABLE enables from READY or clears a latched FAULT, starting from the hold."""

    IDLE = "IDLE"
    ENABLE = "ENABLE"


class EStopAction(StrEnum):
    """``Host_EStop.Active``."""

    RELEASE = "RELEASE"
    STOP = "STOP"


class ConfigKey(StrEnum):
    """``ConfigSet.Key`` / ``ConfigAck.Key``: board parameters the host sets at start-up (s)."""

    HEARTBEAT_TIMEOUT = "HEARTBEAT_TIMEOUT"
    SETPOINT_TIMEOUT = "SETPOINT_TIMEOUT"


#: Enumerated signals and the names the code relies on (checked against the DBC on load).
SIGNAL_ENUMS: dict[str, type[StrEnum]] = {
    "State": BoardState,
    "Fault": Fault,
    "Code": Fault,
    "Request": Request,
    "Active": EStopAction,
    "Key": ConfigKey,
}
