"""A run's bus log in python-can formats (.asc, .blf), read back by can.LogReader into the codec."""

from collections import Counter

import pytest

from can_rig import Rig
from crawler_hw_bridge.canlog import replay
from crawler_hw_bridge.codec import Codec
from crawler_msgs_py.names import ALL_JOINTS


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_log_round_trip_through_can_logreader(tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    rig = Rig({"log_file": str(path)})
    try:
        rig.run(0.5)
        position = rig.backend.read().state.position[ALL_JOINTS.index("m1_drive_left")]
        stats = rig.backend.bus.stats
        sent, received = stats.tx, stats.rx
    finally:
        rig.close()  # closes the log; stop() adds the final e-stop frame
    codec = Codec.from_file()
    frames = list(replay(path, codec))
    assert codec.stats.rejected == 0
    assert len(frames) == sent + received + 1
    kinds = Counter((f.decoded.board, f.decoded.kind) for f in frames)
    assert kinds[("Host", "Heartbeat")] == 5  # 10 Hz for 0.5 s
    assert kinds[("SEA_J2", "SeaCmd")] == 100  # 200 Hz
    assert kinds[("M1", "DriveEncoder")] in (50, 51)  # 100 Hz, from t = 0 to 0.5 s inclusive
    assert frames[-1].decoded.kind == "EStop" and frames[-1].decoded.values["Active"] == "STOP"
    assert sum(not f.message.is_rx for f in frames) == sent + 1
    stamps = [f.message.timestamp for f in frames]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] == pytest.approx(0.5, abs=0.01)
    encoders = [f for f in frames if f.decoded.board == "M1" and f.decoded.kind == "DriveEncoder"]
    assert encoders[-1].decoded.values["PosLeft"] == pytest.approx(position)


def test_replay_refuses_other_formats(tmp_path):
    with pytest.raises(ValueError, match=r"\.asc"):
        list(replay(tmp_path / "run.csv"))


def test_an_unwritable_log_is_an_init_error(tmp_path):
    from crawler_hw_bridge.errors import CanInitError

    with pytest.raises(CanInitError, match="cannot log"):
        Rig({"log_file": str(tmp_path / "no" / "such" / "dir" / "run.asc")})
