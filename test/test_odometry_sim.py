"""The odometry in the simulated climb (the whole stack in one process, `omnicrawler run`):
within 2 % of the distance travelled, reported in the run's JSON and recorded in its bag."""

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_climb_odometry_within_two_percent_and_in_the_bag(tmp_path):
    from rosbags.highlevel import AnyReader

    from crawler_bringup.plan import RunOptions
    from crawler_bringup.run import execute

    bag = tmp_path / "bag"
    opts = RunOptions(
        "vertical_acrylic", 0.1, 2.5, rate_hz=240.0, physics_hz=240.0, log_dir=bag, settle_s=0.3
    )
    report = execute(opts).report
    assert report["fell"] is False
    assert report["odom_travelled_m"] == pytest.approx(0.22, abs=0.02)
    assert report["odom_distance_m"] == pytest.approx(report["climbed_m"], abs=0.005)
    assert report["odom_error_pct"] <= 2.0
    assert report["odom_position_error_m"] <= 0.02 * report["odom_travelled_m"]
    counts = report["log_messages"]
    assert counts["odom"] == counts["odom/distance"] >= 2.5 * 50  # 50 Hz
    with AnyReader([bag]) as reader:
        (connection,) = [c for c in reader.connections if c.topic == "odom"]
        assert connection.msgtype == "nav_msgs/msg/Odometry"
        *_, (conn, _t, raw) = reader.messages(connections=[connection])
        last = reader.deserialize(raw, conn.msgtype)
    assert (last.header.frame_id, last.child_frame_id) == ("odom", "base_link")
    assert last.pose.pose.position.z == pytest.approx(report["odom_distance_m"], abs=0.005)
