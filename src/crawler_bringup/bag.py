"""Bags that survive their writer: rosbag2 bags in MCAP storage written with `rosbags`, kept
readable while they are written, and ``omnicrawler bag recover`` for the rest.

rosbags' writer keeps a chunk (up to 1 MiB) in memory and writes the MCAP footer and index and
``metadata.yaml`` only when it is closed: a writer that is killed leaves a bag no reader opens.
`BagWriter` is that writer with two changes (on rosbags' MCAP storage class; pinned by
``test/test_bag.py``). Its MCAP file is *sealed* after every chunk — a
DataEnd record and a footer without a summary follow the last chunk (readers then scan the
data; the next chunk overwrites the seal) — and :meth:`BagWriter.checkpoint` writes the pending
messages as a chunk and replaces ``metadata.yaml`` atomically. A killed writer thus leaves a bag
that reads as it was at its last checkpoint (``omnicrawler run --log``: every 0.25 s of wall
time). Reading such a bag scans it, which needs the message stamps in time order (the node
clock's; a wall clock stepped backwards breaks that). :meth:`close` writes the index as usual.

:func:`recover` rebuilds a bag whose writer died — also one killed while writing a chunk or the
metadata — from what is on disk: every complete chunk, re-written as a closed bag with its
index and ``metadata.yaml``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import struct
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, ClassVar

import yaml
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, TypesysError, get_typestore

from crawler_bringup.errors import UsageError

EXIT_OK, EXIT_UNRECOVERABLE = 0, 1

_MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_CHUNK, _OP_DATA_END = 0x02, 0x06, 0x0F
_RECORD = struct.Struct("<BQ")  # opcode, length of the body
_FOOTER_SIZE = _RECORD.size + 20 + len(_MAGIC)
#: What ends an MCAP file whose writer has not finished: DataEnd (no CRC), a footer with no
#: summary (offsets 0, no CRC), the magic.
_SEAL = (
    _RECORD.pack(_OP_DATA_END, 4)
    + struct.pack("<I", 0)
    + _RECORD.pack(_OP_FOOTER, 20)
    + struct.pack("<QQI", 0, 0, 0)
    + _MAGIC
)


_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml: ~1 ms, not ~15


class BagError(RuntimeError):
    """A bag that cannot be read or recovered; the text says why (one line)."""


class _SealedMcap(McapWriter):
    """rosbags' MCAP storage, sealed after the header and after every chunk."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        self._seal()

    def _seal(self) -> None:
        bio: BinaryIO = self.bio
        end = bio.tell()
        bio.write(_SEAL)
        bio.flush()  # in the kernel: survives the process
        bio.seek(end)
        self.sealed_bytes = end

    def close_chunk(self) -> None:
        super().close_chunk()
        self._seal()

    @property
    def pending(self) -> bool:
        """Messages not written to the file yet."""
        return bool(self.chunk.msgs)


def metadata(writer: Writer) -> dict[str, Any]:
    """The ``metadata.yaml`` content rosbags' `Writer.close` writes (rosbag2 version 9, one
    uncompressed file) for what ``writer`` has written so far."""
    count = sum(writer.counts.values())
    name = writer.storage.path.name
    start_ns, duration_ns = (
        writer.min_timestamp,
        max(0, writer.max_timestamp - writer.min_timestamp),
    )
    topics = [
        {
            "topic_metadata": {
                "name": c.topic,
                "type": c.msgtype,
                "serialization_format": c.ext.serialization_format,
                "offered_qos_profiles": dump_qos_v9(c.ext.offered_qos_profiles),
                "type_description_hash": c.digest,
            },
            "message_count": writer.counts[c.id],
        }
        for c in writer.connections
    ]
    info = {
        "version": writer.version,
        "storage_identifier": writer.storage_plugin.name.lower(),
        "relative_file_paths": [name],
        "duration": {"nanoseconds": duration_ns},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": topics,
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": start_ns},
                "duration": {"nanoseconds": duration_ns},
                "message_count": count,
            }
        ],
        "custom_data": writer.custom_data or None,
        "ros_distro": "rosbags",
    }
    return {"rosbag2_bagfile_information": info}


class BagWriter(Writer):
    """rosbags' `Writer` (MCAP storage, version 9, no compression) whose bag stays readable
    while it is written: see the module docstring. Raises as `Writer`."""

    STORAGE_PLUGINS: ClassVar[Mapping[StoragePlugin, Any]] = {
        **Writer.STORAGE_PLUGINS,
        StoragePlugin.MCAP: _SealedMcap,
    }

    def __init__(self, path: Path | str) -> None:
        super().__init__(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._described = 0  # sum of the counts in metadata.yaml, -1: out of date

    def open(self) -> None:
        super().open()
        self._write_metadata()

    def add_connection(self, *args: Any, **kwargs: Any) -> Any:
        self._described = -1
        return super().add_connection(*args, **kwargs)

    def write(self, connection: Any, timestamp: int, data: bytes | memoryview) -> None:
        """Write one message (stamp in ns); when this fills a chunk, the metadata follows."""
        sealed = self.storage.sealed_bytes
        super().write(connection, timestamp, data)
        if self.storage.sealed_bytes != sealed:
            self._write_metadata()

    def checkpoint(self) -> None:
        """Write the pending messages as a chunk and a current metadata.yaml (atomically)."""
        if self.storage is None:
            return
        if self.storage.pending:
            self.storage.close_chunk()
        if self._described != sum(self.counts.values()):
            self._write_metadata()

    def _write_metadata(self) -> None:
        tmp = self.metapath.with_suffix(".yaml.tmp")
        tmp.write_text(yaml.dump(metadata(self), Dumper=_Dumper, default_flow_style=False))
        tmp.replace(self.metapath)
        self._described = sum(self.counts.values())


# ------------------------------------------------------------------------------ recovery


@dataclass(frozen=True)
class Recovered:
    """What :func:`recover` kept: messages per topic, bytes of the file it dropped."""

    counts: dict[str, int]
    dropped_bytes: int


def _read_record(f: BinaryIO, size: int) -> tuple[int, int] | None:
    """(opcode, end offset) of the record at the file position, None if it is incomplete."""
    start = f.tell()
    head = f.read(_RECORD.size)
    if len(head) < _RECORD.size:
        return None
    op, length = _RECORD.unpack(head)
    end = start + _RECORD.size + length
    return None if end > size else (op, end)


def _chunk_is_whole(f: BinaryIO, end: int) -> bool:
    """Whether the chunk record whose body starts here says what its length says."""
    head = f.read(28 + 4)  # start, end, uncompressed size, CRC; compression name length
    if len(head) < 32:
        return False
    (name_length,) = struct.unpack_from("<I", head, 28)
    f.seek(name_length, os.SEEK_CUR)
    sized = f.read(8)
    if len(sized) < 8:
        return False
    (records_size,) = struct.unpack("<Q", sized)
    return f.tell() + records_size == end


def intact_end(path: Path) -> int:
    """End offset of the last complete record of the MCAP file's data section (where a writer
    that died stopped). Raises BagError if it is not an MCAP file."""
    size = path.stat().st_size
    with path.open("rb") as f:
        if f.read(len(_MAGIC)) != _MAGIC:
            raise BagError(f"{path}: not an MCAP file")
        good = f.tell()
        while (record := _read_record(f, size)) is not None:
            op, end = record
            if op in (_OP_DATA_END, _OP_FOOTER):
                break
            if op == _OP_CHUNK and not _chunk_is_whole(f, end):
                break
            good = end
            f.seek(end)
    if good == len(_MAGIC):
        raise BagError(f"{path}: no MCAP header")
    return good


def is_closed(path: Path) -> bool:
    """Whether the MCAP file ends in a footer that points to a summary (a closed writer's)."""
    size = path.stat().st_size
    if size < _FOOTER_SIZE + len(_MAGIC):
        return False
    with path.open("rb") as f:
        f.seek(size - _FOOTER_SIZE)
        tail = f.read()
    op, length = _RECORD.unpack_from(tail)
    (summary_start,) = struct.unpack_from("<Q", tail, _RECORD.size)
    return op == _OP_FOOTER and length == 20 and tail.endswith(_MAGIC) and summary_start > 0


def _mcap_of(bag: Path) -> Path:
    if not bag.is_dir():
        raise BagError(f"{bag}: not a bag directory")
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"{bag}: expected one .mcap file, found {len(files)}")
    return files[0]


def _unwritten_bytes(mcap: Path, end: int) -> int:
    """Bytes after the intact data that are not the seal (an unfinished write)."""
    tail = mcap.stat().st_size - end
    with mcap.open("rb") as f:
        f.seek(end)
        return 0 if tail == len(_SEAL) and f.read() == _SEAL else tail


def recover(bag: Path) -> Recovered | None:
    """Rebuild the bag directory ``bag`` (one MCAP file) from what is on disk: every complete
    chunk, re-written as a closed bag (index, metadata.yaml) in its place. None if the bag was
    closed properly (nothing to do). Raises BagError for a directory that holds no such bag or
    a file that cannot be read."""
    mcap = _mcap_of(bag)
    if is_closed(mcap) and (bag / "metadata.yaml").is_file():
        return None
    end = intact_end(mcap)
    dropped = _unwritten_bytes(mcap, end)
    work = bag / ".recover"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    try:
        sealed = work / mcap.name
        with mcap.open("rb") as src, sealed.open("wb") as dst:
            shutil.copyfileobj(_Limited(src, end), dst)
            dst.write(_SEAL)
        counts = _rewrite(sealed, work / mcap.stem)
        os.replace(work / mcap.stem / mcap.name, mcap)
        os.replace(work / mcap.stem / "metadata.yaml", bag / "metadata.yaml")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return Recovered(counts, dropped)


def _rewrite(mcap: Path, bag: Path) -> dict[str, int]:
    """Copy every message of the MCAP file into a new bag; the message count per topic."""
    store = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    try:
        with (
            Reader(mcap) as reader,
            Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer,
        ):
            out = {
                c.id: writer.add_connection(
                    c.topic,
                    c.msgtype,
                    typestore=store,
                    offered_qos_profiles=c.ext.offered_qos_profiles,
                )
                for c in reader.connections
            }
            for connection, stamp, data in reader.messages():
                writer.write(out[connection.id], stamp, data)
                counts[connection.topic] = counts.get(connection.topic, 0) + 1
    except (ReaderError, WriterError, TypesysError) as exc:
        raise BagError(f"{mcap.name}: {exc}") from None
    return counts


class _Limited:
    """The first ``size`` bytes of a binary file, for `shutil.copyfileobj`."""

    def __init__(self, f: BinaryIO, size: int) -> None:
        self.f, self.left = f, size

    def read(self, n: int = -1) -> bytes:
        n = self.left if n < 0 else min(n, self.left)
        data = self.f.read(n)
        self.left -= len(data)
        return data


# ------------------------------------------------------------------------------ the command


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``omnicrawler bag``."""
    parser.add_argument(
        "action",
        choices=("recover",),
        help="recover: rebuild a bag whose writer died (index, metadata.yaml) from its "
        "complete chunks",
    )
    parser.add_argument("bag", type=Path, metavar="DIR", help="the bag directory")


def handler(args: argparse.Namespace) -> int:
    """``omnicrawler bag recover DIR``: 0 recovered or nothing to do, 1 not recoverable (one
    line on stderr); a missing DIR raises UsageError (exit 2)."""
    if not args.bag.exists():
        raise UsageError(f"omnicrawler bag: error: {args.bag}: no such directory")
    try:
        result = recover(args.bag)
    except (BagError, OSError) as exc:
        print(f"omnicrawler bag: cannot recover: {exc}", file=sys.stderr)
        return EXIT_UNRECOVERABLE
    if result is None:
        print(f"{args.bag}: closed properly, nothing to recover")
        return EXIT_OK
    dropped = result.dropped_bytes
    print(
        f"recovered {args.bag}: {sum(result.counts.values())} messages on "
        f"{len(result.counts)} topics"
        + (f"; dropped {dropped} bytes of an unfinished write" if dropped else "")
    )
    return EXIT_OK
