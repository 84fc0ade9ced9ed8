"""End-to-end (E2E) protection of the safety-relevant frames, in the manner of the AUTOSAR E2E
profiles: a rolling counter and a CRC in every protected frame, checked by the receiver.

The DBC says which frames are protected and where: a message with a ``Crc`` signal (8 bits,
byte-aligned) and a ``Counter`` signal. The sender increments the counter by 1 mod 2^bits (16)
per frame of each id; the CRC is CRC-8/SAE-J1850 (polynomial 0x1D, init 0xFF, final xor 0xFF:
the CRC of AUTOSAR E2E profile 1) over the 11-bit id (2 bytes, little-endian) followed by the
payload without the CRC byte, so a frame under another id fails too (but for a 1-in-256
collision). The codec computes and verifies the CRC (a frame that fails is rejected there, like
a frame lost on the bus); this module checks the counter, per id (:class:`E2EStream`):

- d = (counter − reference) mod 2^bits, the reference being the last accepted counter:
  d = 0 is REPEATED, 1 ≤ d ≤ ``max_delta_counter`` is OK (d − 1 frames were lost), a larger d is
  WRONG_SEQUENCE (an old, replayed or reordered frame). Rejected frames leave the reference.
- A cyclic stream with no accepted frame for (``max_delta_counter`` + ½) cycle times has timed
  out: a genuine frame after that many losses is taken as the new reference (INIT) — a genuine
  frame can never be WRONG_SEQUENCE. Event frames are only checked for REPEATED, and time out
  like a frame sent with the sender's heartbeat (a sender that restarted, e.g. a new host
  session, starts its counters again; its first request must not be taken for a repeat).
- A receiver may add a plausibility check of the values of a frame that passed (IMPLAUSIBLE).
- A stream is *valid* once its last ``recovery_frames`` frames were accepted in a row and it has
  not timed out; any rejected frame, or a timeout, makes it invalid until then.

Both parameters are DBC attributes (``E2EMaxDeltaCounter``, ``E2ERecoveryFrames``). Pure: no
bus, no clock (time is an argument, s).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

from cantools.database.can import Message
from crccheck.crc import Crc8SaeJ1850

from crawler_hw_bridge.errors import CanInitError

COUNTER_SIGNAL = "Counter"
CRC_SIGNAL = "Crc"


def crc8(arbitration_id: int, payload: bytes) -> int:
    """CRC-8/SAE-J1850 of the id (2 bytes, little-endian) and ``payload`` (without the CRC)."""
    return Crc8SaeJ1850.calc(arbitration_id.to_bytes(2, "little") + payload)


@dataclass(frozen=True)
class E2ELayout:
    """Where a protected message carries its E2E fields: the counter's modulus (2^bits) and the
    index of the CRC byte in the payload."""

    modulus: int
    crc_byte: int

    @classmethod
    def of(cls, message: Message) -> E2ELayout | None:
        """The layout of a DBC message (None if it has no ``Crc`` signal: not protected).

        Raises:
            CanInitError: a ``Crc`` that is not one byte-aligned unsigned little-endian byte, or
                no unsigned 2..8-bit ``Counter`` beside it.
        """
        names = {s.name: s for s in message.signals}
        crc = names.get(CRC_SIGNAL)
        if crc is None:
            return None
        counter = names.get(COUNTER_SIGNAL)
        if (
            crc.length != 8
            or crc.start % 8
            or crc.is_signed
            or crc.byte_order != "little_endian"
            or counter is None
            or counter.is_signed
            or not 2 <= counter.length <= 8
            or (counter.scale, counter.offset) != (1, 0)
        ):
            raise CanInitError(
                f"{message.name}: E2E needs a byte-aligned unsigned 8-bit {CRC_SIGNAL} and an "
                f"unsigned 2..8-bit {COUNTER_SIGNAL}"
            )
        return cls(1 << counter.length, crc.start // 8)

    def crc(self, arbitration_id: int, data: bytes | bytearray) -> int:
        """The CRC a frame ``data`` with this layout must carry under ``arbitration_id``."""
        return crc8(arbitration_id, bytes(data[: self.crc_byte]) + bytes(data[self.crc_byte + 1 :]))


class E2EStatus(StrEnum):
    """The result of checking one frame's counter."""

    OK = "OK"
    INIT = "INIT"  # first frame, or the first after a timeout: the new reference
    REPEATED = "REPEATED"
    WRONG_SEQUENCE = "WRONG_SEQUENCE"
    IMPLAUSIBLE = "IMPLAUSIBLE"  # in sequence, but the receiver's plausibility check refused it


ACCEPTED = frozenset({E2EStatus.OK, E2EStatus.INIT})


@dataclass(frozen=True)
class E2EConfig:
    """The receivers' E2E parameters (DBC attributes).

    ``max_delta_counter``: largest accepted counter step (up to ``max_delta_counter`` − 1 frames
    lost in a row); ``recovery_frames``: frames accepted in a row that make a stream valid.
    """

    max_delta_counter: int
    recovery_frames: int

    def __post_init__(self) -> None:
        if self.max_delta_counter < 1 or self.recovery_frames < 1:
            raise ValueError(f"invalid E2E parameters {self}")

    @classmethod
    def from_dbc(cls, db: Any) -> E2EConfig:
        """From a cantools database's attributes ``E2EMaxDeltaCounter``, ``E2ERecoveryFrames``.

        Raises:
            CanInitError: an attribute is missing or invalid.
        """
        try:
            attributes = db.dbc.attributes
            return cls(
                int(attributes["E2EMaxDeltaCounter"].value),
                int(attributes["E2ERecoveryFrames"].value),
            )
        except (AttributeError, KeyError, ValueError) as exc:
            raise CanInitError(f"DBC lacks valid E2E attributes: {exc}") from exc


@dataclass
class E2EStats:
    """Monotonic counters of the frames one receiver checked (of one board)."""

    accepted: int = 0
    lost: int = 0  # frames missing between two accepted ones
    resyncs: int = 0  # INIT after a timeout
    repeated: int = 0
    wrong_sequence: int = 0
    implausible: int = 0

    @property
    def rejected(self) -> int:
        return self.repeated + self.wrong_sequence + self.implausible

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


_REJECT_COUNTERS = {
    E2EStatus.REPEATED: "repeated",
    E2EStatus.WRONG_SEQUENCE: "wrong_sequence",
    E2EStatus.IMPLAUSIBLE: "implausible",
}


class E2EStream:
    """The counter check of one protected id (see the module docstring).

    Args:
        config: the E2E parameters.
        modulus: the counter's modulus (2^bits).
        cycle_s: the frame's cycle time (an event frame: its sender's heartbeat's), s.
        cyclic: False for an event frame (no sequence window; never part of validity).
        stats: where to count (shared by the streams of one board).
    """

    def __init__(
        self, config: E2EConfig, modulus: int, cycle_s: float, cyclic: bool, stats: E2EStats
    ) -> None:
        self.config = config
        self.modulus = modulus
        self.cyclic = cyclic
        self.timeout_s = (config.max_delta_counter + 0.5) * cycle_s
        self.stats = stats
        self.reference: int | None = None
        self.good = 0  # frames accepted in a row
        self.last_ok_s = -math.inf
        self.last_status: E2EStatus | None = None

    def timed_out(self, now_s: float) -> bool:
        """True if the stream has had no accepted frame for its timeout."""
        return now_s - self.last_ok_s > self.timeout_s

    def valid(self, now_s: float) -> bool:
        """The last ``recovery_frames`` frames were accepted in a row, and not timed out."""
        return self.good >= self.config.recovery_frames and not self.timed_out(now_s)

    def check(
        self, counter: int, now_s: float, plausible: Callable[[int], bool] | None = None
    ) -> E2EStatus:
        """Check (and count) one frame's ``counter`` received at ``now_s``. ``plausible(d)``, if
        given, judges the values of a frame that is d counts ahead of the reference."""
        if self.reference is None or self.timed_out(now_s):
            if self.reference is not None:
                self.stats.resyncs += 1
            status = E2EStatus.INIT
        else:
            delta = (counter - self.reference) % self.modulus
            if delta == 0:
                status = E2EStatus.REPEATED
            elif self.cyclic and delta > self.config.max_delta_counter:
                status = E2EStatus.WRONG_SEQUENCE
            elif plausible is not None and not plausible(delta):
                status = E2EStatus.IMPLAUSIBLE
            else:
                status = E2EStatus.OK
                if self.cyclic:
                    self.stats.lost += delta - 1
        self.last_status = status
        if status in ACCEPTED:
            self.reference, self.last_ok_s = counter, now_s
            self.good = 1 if status is E2EStatus.INIT else self.good + 1
            self.stats.accepted += 1
        else:
            self.good = 0
            counter_name = _REJECT_COUNTERS[status]
            setattr(self.stats, counter_name, getattr(self.stats, counter_name) + 1)
        return status


class E2EReceiver:
    """The E2E checks of every protected frame kind one side receives, per board.

    Args:
        config: the E2E parameters.
        streams: ``(board, kind) -> (counter modulus, cycle time s, cyclic)`` of the protected
            frames this side receives (see `crawler_hw_bridge.codec.Codec.e2e_receiver`).
    """

    def __init__(
        self, config: E2EConfig, streams: Mapping[tuple[str, str], tuple[int, float, bool]]
    ) -> None:
        self.config = config
        self.stats = {board: E2EStats() for board, _ in streams}
        self.streams = {
            key: E2EStream(config, modulus, cycle_s, cyclic, self.stats[key[0]])
            for key, (modulus, cycle_s, cyclic) in streams.items()
        }

    def check(
        self,
        board: str,
        kind: str,
        counter: int,
        now_s: float,
        plausible: Callable[[int], bool] | None = None,
    ) -> E2EStatus:
        """Check one frame of ``board``'s ``kind``. Raises KeyError if that is not protected."""
        return self.streams[(board, kind)].check(counter, now_s, plausible)

    def invalid(self, board: str, now_s: float) -> list[str]:
        """The cyclic streams of ``board`` that are not valid at ``now_s`` (kinds)."""
        return [
            kind
            for (b, kind), stream in self.streams.items()
            if b == board and stream.cyclic and not stream.valid(now_s)
        ]

    def reasons(self, board: str, now_s: float) -> dict[str, str]:
        """kind -> why each invalid cyclic stream of ``board`` is invalid (for diagnostics)."""
        out = {}
        for kind in self.invalid(board, now_s):
            stream = self.streams[(board, kind)]
            if stream.timed_out(now_s):
                out[kind] = "silent" if stream.reference is None else "timed out"
            elif stream.last_status in ACCEPTED:
                out[kind] = f"recovering ({stream.good}/{self.config.recovery_frames})"
            else:
                out[kind] = str(stream.last_status)
        return out

    def totals(self) -> E2EStats:
        """The counters summed over all boards."""
        total = E2EStats()
        for stats in self.stats.values():
            for f in fields(total):
                setattr(total, f.name, getattr(total, f.name) + getattr(stats, f.name))
        return total
