"""The bus load of the DBC's cyclic schedule: bits per classic 11-bit frame (with and without
worst-case bit stuffing) and the share of the bit rate the repeating frames take. Pure."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from crawler_hw_bridge.codec import Codec

#: Bits of a classic CAN 2.0A frame outside the data field: SOF 1, id 11, RTR 1, IDE 1, r0 1,
#: DLC 4, CRC 15, CRC delimiter 1, ACK slot 1, ACK delimiter 1, EOF 7, intermission 3.
FRAME_OVERHEAD_BITS = 47
#: Bits exposed to stuffing (SOF .. CRC) beyond the data field.
STUFFED_REGION_BITS = 34


def frame_bits(dlc: int, worst_case_stuffing: bool = True) -> int:
    """Bits on the wire of an 11-bit data frame with ``dlc`` bytes.

    Worst case: one stuff bit after every 4 bits following the first 5 equal bits of the
    stuffed region, floor((34 + 8·dlc − 1) / 4) (Davis et al., 2007).
    """
    if not 0 <= dlc <= 8:
        raise ValueError(f"dlc {dlc} not in 0..8")
    bits = FRAME_OVERHEAD_BITS + 8 * dlc
    if worst_case_stuffing:
        bits += (STUFFED_REGION_BITS + 8 * dlc - 1) // 4
    return bits


@dataclass(frozen=True)
class LoadLine:
    """One periodic frame's share of the bus."""

    message: str
    dlc: int
    rate_hz: float
    bits_per_frame: int

    @property
    def bits_per_s(self) -> float:
        return self.rate_hz * self.bits_per_frame


def schedule(codec: Codec, worst_case_stuffing: bool = True) -> list[LoadLine]:
    """Every frame that repeats on the bus (send type Cyclic or IfActive) at its DBC rate."""
    lines = []
    for msg in codec.db.messages:
        if msg.send_type in ("Cyclic", "IfActive") and msg.cycle_time:
            lines.append(
                LoadLine(
                    msg.name,
                    msg.length,
                    1000.0 / msg.cycle_time,
                    frame_bits(msg.length, worst_case_stuffing),
                )
            )
    return sorted(lines, key=lambda line: line.message)


def bus_load(lines: Iterable[LoadLine], bitrate: float) -> float:
    """Fraction of the bus the lines occupy (0..1+) at ``bitrate`` bit/s."""
    return sum(line.bits_per_s for line in lines) / bitrate
