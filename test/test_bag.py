"""Bags that survive their writer (`crawler_bringup.bag`): what a killed writer leaves reads
with rosbags as of its last checkpoint; a write torn anywhere is recovered to its last complete
chunk by ``omnicrawler bag recover``; the metadata written meanwhile is rosbags' own."""

import random
import shutil

import pytest
import yaml
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore

from crawler_bringup.bag import BagWriter, is_closed, metadata, recover
from crawler_bringup.cli import main

STORE = get_typestore(Stores.ROS2_JAZZY)
FLOAT = "std_msgs/msg/Float64"


def _cdr(value: float) -> bytes:
    return bytes(STORE.serialize_cdr(STORE.types[FLOAT](data=value), FLOAT))


def _open(path):
    writer = BagWriter(path)
    writer.open()
    return writer, writer.add_connection("x", FLOAT, typestore=STORE)


def _write(writer, connection, first: int, n: int) -> None:
    for k in range(first, first + n):
        writer.write(connection, k * 1_000_000, _cdr(float(k)))


def _read(path) -> tuple[list[float], dict[str, int]]:
    with Reader(path) as reader:
        values = [STORE.deserialize_cdr(data, FLOAT).data for _c, _t, data in reader.messages()]
        return values, {c.topic: c.msgcount for c in reader.connections}


def _as_killed(bag, tmp_path, name):
    """The bag directory as a SIGKILL would leave it now (what the writer gave the kernel)."""
    return shutil.copytree(bag, tmp_path / name)


def test_a_killed_writer_leaves_a_bag_that_reads_as_of_its_last_checkpoint(tmp_path):
    bag = tmp_path / "bag"
    writer, x = _open(bag)
    assert _read(_as_killed(bag, tmp_path, "empty")) == ([], {})
    writer.checkpoint()  # the topic is in metadata.yaml before any message
    assert _read(_as_killed(bag, tmp_path, "declared")) == ([], {"x": 0})
    _write(writer, x, 0, 100)
    writer.checkpoint()
    _write(writer, x, 100, 50)  # pending: in memory only
    values, counts = _read(_as_killed(bag, tmp_path, "killed"))
    assert values == [float(k) for k in range(100)] and counts == {"x": 100}
    writer.close()
    values, counts = _read(bag)
    assert values == [float(k) for k in range(150)] and counts == {"x": 150}
    assert is_closed(bag / "bag.mcap")


def test_a_chunk_filled_between_checkpoints_brings_its_metadata(tmp_path):
    bag = tmp_path / "bag"
    writer, x = _open(bag)
    big = bytes(STORE.serialize_cdr(STORE.types[FLOAT](data=1.0), FLOAT)) + bytes(4096)
    for k in range(300):  # > 1 MiB: rosbags closes a chunk by itself
        writer.write(x, k, big)
    with Reader(_as_killed(bag, tmp_path, "killed")) as reader:
        n = sum(1 for _ in reader.messages())
        assert 0 < n < 300 and reader.connections[0].msgcount == n
    writer.close()


def test_the_metadata_of_a_checkpoint_is_what_rosbags_writes_on_close(tmp_path):
    bag = tmp_path / "bag"
    writer, x = _open(bag)
    writer.add_connection("y", "sensor_msgs/msg/JointState", typestore=STORE)
    _write(writer, x, 5, 20)
    writer.checkpoint()
    ours = metadata(writer)
    assert yaml.safe_load((bag / "metadata.yaml").read_text()) == ours
    writer.close()  # rosbags' own Writer.close writes metadata.yaml
    assert yaml.safe_load((bag / "metadata.yaml").read_text()) == ours


def test_a_write_torn_anywhere_is_recovered_to_its_last_complete_chunk(tmp_path, capsys):
    bag = tmp_path / "bag"
    writer, x = _open(bag)
    writer.checkpoint()
    sealed = [writer.storage.sealed_bytes]  # file offset where each checkpoint's data ends
    for chunk in range(4):
        _write(writer, x, 100 * chunk, 100)
        writer.checkpoint()
        sealed.append(writer.storage.sealed_bytes)
    final = _as_killed(bag, tmp_path, "final")
    data = (final / "bag.mcap").read_bytes()
    cuts = random.Random(7).sample(range(sealed[0], len(data)), 40) + sealed
    for i, cut in enumerate(sorted(cuts)):
        torn = _as_killed(final, tmp_path, f"torn{i}")
        (torn / "bag.mcap").write_bytes(data[:cut])
        done = sum(1 for end in sealed[1:] if end <= cut)  # chunks wholly before the cut
        assert recover(torn) is not None
        values, counts = _read(torn)
        assert len(values) in (100 * done, 100 * done + 100), cut  # + a chunk without index
        assert values == [float(k) for k in range(len(values))]
        assert counts.get("x", 0) == len(values) and is_closed(torn / "bag.mcap")
    torn = _as_killed(final, tmp_path, "cli")
    (torn / "bag.mcap").write_bytes(data[: sealed[2] + 100])
    with pytest.raises(ReaderError):
        _read(torn)
    assert main(["bag", "recover", str(torn)]) == 0
    out = capsys.readouterr().out
    assert (
        out
        == f"recovered {torn}: 200 messages on 1 topics; dropped 100 bytes of an unfinished write\n"
    )
    writer.close()


def test_recover_leaves_a_closed_bag_alone_and_refuses_what_is_no_bag(tmp_path, capsys):
    bag = tmp_path / "bag"
    writer, x = _open(bag)
    _write(writer, x, 0, 10)
    writer.close()
    before = (bag / "bag.mcap").read_bytes()
    assert main(["bag", "recover", str(bag)]) == 0
    assert capsys.readouterr().out == f"{bag}: closed properly, nothing to recover\n"
    assert (bag / "bag.mcap").read_bytes() == before
    assert main(["bag", "recover", str(tmp_path / "none")]) == 2
    assert "no such directory" in capsys.readouterr().err
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk.mcap").write_bytes(b"not an mcap file")
    assert main(["bag", "recover", str(tmp_path / "junk")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not an MCAP file" in err
