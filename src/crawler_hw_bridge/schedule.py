"""The DBC's cycle times against the robot's control schedule (``robot.yaml``
``control_rates``), so that the bus runs at the rates the host's controllers are tuned for."""

from __future__ import annotations

from crawler_hw_bridge.codec import HOST, Codec
from crawler_hw_bridge.errors import CanInitError
from crawler_model.config import ControlRatesSpec

#: Frames at the heartbeat rate; of the others, a SEA board's run at the SEA loop rate and the
#: modules' at the drive rate.
_HEARTBEAT_KINDS = frozenset({"Heartbeat", "EStop"})


def scheduled_rate_hz(board: str, kind: str, rates: ControlRatesSpec) -> float:
    """The rate ``rates`` sets for ``board``'s cyclic ``kind`` frame, Hz."""
    if kind in _HEARTBEAT_KINDS:
        return rates.heartbeat_hz
    return rates.sea_hz if board.startswith("SEA_") else rates.drive_hz


def check_schedule(codec: Codec, rates: ControlRatesSpec) -> None:
    """Every cyclic frame of ``codec``'s DBC at the rate of ``rates``.

    Raises:
        CanInitError: a frame's GenMsgCycleTime differs (the message names each one, with its
            DBC cycle time and the robot.yaml rate).
    """
    wrong = []
    for board in (HOST, *codec.boards):
        for kind in codec.kinds(board):
            cycle_s = codec.cycle_time_s(board, kind)
            if cycle_s is None:
                continue
            rate_hz = scheduled_rate_hz(board, kind, rates)
            if abs(cycle_s * rate_hz - 1.0) > 1e-6:
                wrong.append(f"{board} {kind} every {cycle_s * 1e3:g} ms, not {rate_hz:g} Hz")
    if wrong:
        raise CanInitError(
            "the DBC's cycle times do not match robot.yaml control_rates: " + "; ".join(wrong)
        )
