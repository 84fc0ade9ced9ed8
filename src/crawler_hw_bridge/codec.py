"""The CAN protocol as data: encode/decode the frames of ``config/omnicrawler.dbc`` with cantools.

Pure (no bus, no clock). Every number of the protocol — ids, layouts, scaling, units, ranges,
enumerations and cycle times — comes from the DBC; this module only applies it (the choice
names the code relies on, `crawler_hw_bridge.enums`, are checked against it on load):

- 11-bit ids are ``node_id << 5 | cmd_id`` (ODrive CANSimple style). The DBC describes the
  default wiring; :class:`Codec` can re-base a board on another node id (``node_ids``), keeping
  the DBC's layout and command id.
- Encoding clamps each signal to its DBC range (non-finite values become the safe 0) and reports
  every clamp; values are quantised by the DBC scaling (encoder counts for positions).
- Decoding counts and ignores unknown ids, wrong DLCs, remote/error/extended frames, payloads
  whose values fall outside the DBC range or enumeration and E2E-protected frames whose CRC
  fails; it never raises on bus input.
- E2E (`crawler_hw_bridge.e2e`): a message with ``Counter`` and ``Crc`` signals is protected.
  Encoding fills both (the counter +1 per frame of the id, kept here; the CRC over the id and the
  payload); decoding verifies the CRC and hands the counter to the receiver's check
  (:attr:`Decoded.counter`); neither appears among the values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import cantools
from cantools.database.can import Message

from crawler_hw_bridge.e2e import COUNTER_SIGNAL, CRC_SIGNAL, E2EConfig, E2ELayout, E2EReceiver
from crawler_hw_bridge.enums import SIGNAL_ENUMS
from crawler_hw_bridge.errors import CanInitError
from crawler_model.config import resolve_config

DBC_FILE = "omnicrawler.dbc"
HOST = "Host"
CMD_BITS = 5
MAX_NODE_ID = (1 << (11 - CMD_BITS)) - 1


@dataclass(frozen=True)
class Clamp:
    """One signal value that did not fit the DBC range and was replaced (units of the DBC)."""

    message: str
    signal: str
    requested: float
    applied: float


@dataclass(frozen=True)
class Encoded:
    """A frame ready to send and the clamps applied while encoding it."""

    arbitration_id: int
    data: bytes
    clamps: tuple[Clamp, ...] = ()


@dataclass(frozen=True)
class Decoded:
    """A valid frame: sender/recipient board (``Host`` for broadcasts), kind and SI values.

    Enumerated signals decode to their DBC choice name (a ``str``), the others to ``float``.
    ``counter``: the E2E counter of a protected frame (its CRC has been verified), else None.
    """

    board: str
    kind: str
    values: dict[str, float | str]
    counter: int | None = None


@dataclass
class CodecStats:
    """Counters of what the codec saw (monotonic)."""

    encoded: int = 0
    decoded: int = 0
    clamped: int = 0
    unknown_id: int = 0
    bad_dlc: int = 0
    out_of_range: int = 0
    not_data: int = 0  # remote, error or extended-id frames
    bad_crc: int = 0  # E2E-protected frames whose CRC failed

    @property
    def rejected(self) -> int:
        return self.unknown_id + self.bad_dlc + self.out_of_range + self.not_data + self.bad_crc


@dataclass(frozen=True)
class _Entry:
    board: str
    kind: str
    message: Message
    arbitration_id: int
    enums: dict[str, dict[int, str]] = field(default_factory=dict)  # signal -> raw -> name
    enum_raw: dict[str, dict[str, int]] = field(default_factory=dict)  # signal -> name -> raw
    e2e: E2ELayout | None = None


def default_dbc_path() -> Path:
    """``omnicrawler.dbc`` in the installed/source configuration directory."""
    return resolve_config(DBC_FILE)


class Codec:
    """Encode/decode the DBC's frames by ``(board, kind)``.

    Args:
        db: the loaded DBC.
        node_ids: optional board -> node id override (1..63); missing boards keep the DBC id.

    Raises:
        CanInitError: the DBC is inconsistent (id scheme, duplicate ids, missing enumeration
            names) or ``node_ids`` names an unknown board or an invalid/duplicate id.
    """

    def __init__(self, db: cantools.database.Database, node_ids: Mapping[str, int] | None = None):
        self.db = db
        self.stats = CodecStats()
        self.bitrate = int(db.dbc.attributes["Baudrate"].value) if db.dbc else 1_000_000
        dbc_ids = {
            node.name: int(node.dbc.attributes["NodeId"].value)
            for node in db.nodes
            if node.name != HOST
        }
        overrides = dict(node_ids or {})
        unknown = sorted(set(overrides) - set(dbc_ids))
        if unknown:
            raise CanInitError(f"node_ids: unknown board(s) {unknown}; valid: {sorted(dbc_ids)}")
        self.node_ids = {b: int(overrides.get(b, n)) for b, n in dbc_ids.items()}
        bad = {b: n for b, n in self.node_ids.items() if not 1 <= n <= MAX_NODE_ID}
        if bad:
            raise CanInitError(f"node_ids: {bad} outside 1..{MAX_NODE_ID} (0 is the host)")
        if len(set(self.node_ids.values())) != len(self.node_ids):
            raise CanInitError(f"node_ids: duplicate node ids {self.node_ids}")
        self.boards: tuple[str, ...] = tuple(sorted(self.node_ids, key=self.node_ids.get))
        self.e2e_config = E2EConfig.from_dbc(db)
        self._tx_counter: dict[int, int] = {}  # arbitration id -> last E2E counter sent
        self._by_name: dict[tuple[str, str], _Entry] = {}
        self._by_id: dict[int, _Entry] = {}
        for message in db.messages:
            entry = self._entry(message, dbc_ids)
            if entry.arbitration_id in self._by_id:
                other = self._by_id[entry.arbitration_id].message.name
                raise CanInitError(
                    f"{message.name} and {other} share id 0x{entry.arbitration_id:03x}"
                )
            self._by_id[entry.arbitration_id] = entry
            self._by_name[(entry.board, entry.kind)] = entry

    def _entry(self, message: Message, dbc_ids: dict[str, int]) -> _Entry:
        board, _, kind = message.name.partition("_")
        for candidate in dbc_ids:
            if message.name.startswith(candidate + "_"):
                board, kind = candidate, message.name[len(candidate) + 1 :]
        if message.is_extended_frame or message.frame_id > 0x7FF:
            raise CanInitError(f"{message.name}: not an 11-bit id")
        cmd_id = message.frame_id & ((1 << CMD_BITS) - 1)
        if board == HOST:
            if message.frame_id >> CMD_BITS != 0:
                raise CanInitError(f"{message.name}: host broadcasts must use node id 0")
            arbitration_id = message.frame_id
        elif board in dbc_ids:
            if message.frame_id >> CMD_BITS != dbc_ids[board]:
                raise CanInitError(
                    f"{message.name}: id 0x{message.frame_id:03x} is not NodeId "
                    f"{dbc_ids[board]} << {CMD_BITS} | cmd"
                )
            arbitration_id = self.node_ids[board] << CMD_BITS | cmd_id
        else:
            raise CanInitError(f"{message.name}: name must start with a board or {HOST}")
        enums, enum_raw = {}, {}
        for sig in message.signals:
            if sig.choices:
                enums[sig.name] = {int(k): str(v) for k, v in sig.choices.items()}
                enum_raw[sig.name] = {v: k for k, v in enums[sig.name].items()}
                required = set(SIGNAL_ENUMS.get(sig.name, ()))
                missing = sorted(required - set(enum_raw[sig.name]))
                if missing:
                    raise CanInitError(f"{message.name}.{sig.name}: DBC lacks choices {missing}")
        e2e = E2ELayout.of(message)
        return _Entry(board, kind, message, arbitration_id, enums, enum_raw, e2e)

    @classmethod
    def from_file(
        cls, path: str | Path | None = None, node_ids: Mapping[str, int] | None = None
    ) -> Codec:
        """Load a DBC (default: the installed ``omnicrawler.dbc``).

        Raises:
            CanInitError: the file is missing, unparsable or inconsistent.
        """
        try:
            resolved = default_dbc_path() if path is None else Path(path)
            db = cantools.database.load_file(str(resolved), database_format="dbc")
        except (OSError, cantools.database.UnsupportedDatabaseFormatError) as exc:
            raise CanInitError(f"cannot load DBC {path or DBC_FILE}: {exc}") from exc
        return cls(db, node_ids)

    # --- lookup -------------------------------------------------------------------------------

    def has(self, board: str, kind: str) -> bool:
        return (board, kind) in self._by_name

    def message(self, board: str, kind: str) -> Message:
        """The DBC message of ``board``'s ``kind`` frame. Raises KeyError if there is none."""
        return self._by_name[(board, kind)].message

    def arbitration_id(self, board: str, kind: str) -> int:
        return self._by_name[(board, kind)].arbitration_id

    def kinds(self, board: str) -> tuple[str, ...]:
        return tuple(k for (b, k) in self._by_name if b == board)

    def cycle_time_s(self, board: str, kind: str) -> float | None:
        """The DBC's GenMsgCycleTime in s (None for event frames)."""
        ms = self._by_name[(board, kind)].message.cycle_time
        return ms / 1000.0 if ms else None

    def cyclic(self, sender: str) -> list[tuple[str, str, float]]:
        """``(board, kind, period_s)`` of every cyclic frame ``sender`` transmits (``Host`` or a
        board name), from the DBC's GenMsgSendType/GenMsgCycleTime."""
        return [
            (e.board, e.kind, e.message.cycle_time / 1000.0)
            for e in self._by_id.values()
            if sender in e.message.senders
            and e.message.send_type == "Cyclic"
            and e.message.cycle_time
        ]

    def signal_range(self, board: str, kind: str, signal: str) -> tuple[float, float]:
        sig = self.message(board, kind).get_signal_by_name(signal)
        return float(sig.minimum), float(sig.maximum)

    def protected(self, board: str, kind: str) -> bool:
        """True if ``board``'s ``kind`` frame carries the E2E counter and CRC."""
        return self._by_name[(board, kind)].e2e is not None

    def e2e_receiver(self, receiver: str) -> E2EReceiver:
        """The E2E check of every protected frame ``receiver`` (``Host`` or a board) receives
        (an event frame times out with the cycle time of its sender's heartbeat)."""
        streams = {}
        for e in self._by_id.values():
            if e.e2e is None or receiver not in e.message.receivers:
                continue
            cycle_s = self.cycle_time_s(e.board, e.kind)
            sender = e.message.senders[0]
            heartbeat_s = self.cycle_time_s(HOST if sender == HOST else e.board, "Heartbeat")
            streams[(e.board, e.kind)] = (e.e2e.modulus, cycle_s or heartbeat_s, bool(cycle_s))
        return E2EReceiver(self.e2e_config, streams)

    # --- encode / decode ----------------------------------------------------------------------

    def encode(
        self,
        board: str,
        kind: str,
        values: Mapping[str, float | str],
        counter: int | None = None,
    ) -> Encoded:
        """Encode one frame from SI values (enumerations by choice name). A protected frame gets
        its E2E counter (``counter``, default: +1 on the last one sent with this id) and CRC.

        Raises:
            KeyError: unknown ``(board, kind)`` or a missing/extra signal (a programming error).
        """
        entry = self._by_name[(board, kind)]
        message = entry.message
        e2e = entry.e2e
        names = {s.name for s in message.signals} - ({COUNTER_SIGNAL, CRC_SIGNAL} if e2e else set())
        if set(values) != names:
            raise KeyError(
                f"{message.name}: signals {sorted(values)} given, expected {sorted(names)}"
            )
        raw_values: dict[str, float] = {}
        clamps: list[Clamp] = []
        for sig in message.signals:
            if sig.name not in names:
                continue
            value = values[sig.name]
            if sig.name in entry.enum_raw:
                raw_values[sig.name] = entry.enum_raw[sig.name][str(value)]
                continue
            value = float(value)
            lo, hi = float(sig.minimum), float(sig.maximum)
            applied = min(max(value, lo), hi) if math.isfinite(value) else min(max(0.0, lo), hi)
            if applied != value:
                clamps.append(Clamp(message.name, sig.name, value, applied))
            raw_values[sig.name] = applied
        if e2e is not None:
            if counter is None:
                counter = (self._tx_counter.get(entry.arbitration_id, -1) + 1) % e2e.modulus
            self._tx_counter[entry.arbitration_id] = counter
            raw_values |= {COUNTER_SIGNAL: counter % e2e.modulus, CRC_SIGNAL: 0}
        data = bytearray(message.encode(raw_values, scaling=True, padding=False, strict=False))
        if e2e is not None:
            data[e2e.crc_byte] = e2e.crc(entry.arbitration_id, data)
        self.stats.encoded += 1
        self.stats.clamped += len(clamps)
        return Encoded(entry.arbitration_id, bytes(data), tuple(clamps))

    def decode(
        self,
        arbitration_id: int,
        data: bytes | bytearray,
        *,
        is_extended_id: bool = False,
        is_remote_frame: bool = False,
        is_error_frame: bool = False,
    ) -> Decoded | None:
        """The frame's values, or None (counted in :attr:`stats`) if it is not a valid frame."""
        if is_extended_id or is_remote_frame or is_error_frame:
            self.stats.not_data += 1
            return None
        entry = self._by_id.get(arbitration_id)
        if entry is None:
            self.stats.unknown_id += 1
            return None
        message = entry.message
        if len(data) != message.length:
            self.stats.bad_dlc += 1
            return None
        e2e = entry.e2e
        if e2e is not None and data[e2e.crc_byte] != e2e.crc(arbitration_id, data):
            self.stats.bad_crc += 1
            return None
        decoded = message.decode(bytes(data), decode_choices=False, scaling=True)
        counter = None
        if e2e is not None:
            counter = int(decoded.pop(COUNTER_SIGNAL))
            del decoded[CRC_SIGNAL]
        values: dict[str, float | str] = {}
        for sig in message.signals:
            if sig.name not in decoded:
                continue
            raw = decoded[sig.name]
            if sig.name in entry.enums:
                name = entry.enums[sig.name].get(int(raw))
                if name is None:
                    self.stats.out_of_range += 1
                    return None
                values[sig.name] = name
                continue
            value = float(raw)
            tol = 0.5 * abs(sig.scale)
            if not sig.minimum - tol <= value <= sig.maximum + tol:
                self.stats.out_of_range += 1
                return None
            values[sig.name] = value
        self.stats.decoded += 1
        return Decoded(entry.board, entry.kind, values, counter)
