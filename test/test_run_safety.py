"""``omnicrawler run`` safety: every number in a range and every output path checked before
the run (exit 2, one line); one run per ROS domain (a second run on the same domain is refused
or stopped, never silently wrong; without a given domain each run picks its own); a bag that
survives a SIGKILL of the run."""

import json
import os
import subprocess
import time

import pytest

from commands import executable
from crawler_bringup.cli import main
from crawler_bringup.domain import PICK_RANGE, discovery_port, given_domain, run_domain

RUN_240 = ["--physics-hz", "240", "--rate", "240"]
CONFLICT = "another robot or run publishes on ROS_DOMAIN_ID"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--speed", "0.5"], "--speed: must be in [-0.3, 0.3] m/s (the drives' no-load speed)"),
        (["--duration", "inf"], "--duration: must be in [0, 86400] s"),
        (["--settle", "-0.1"], "--settle: must be in [0, 86400] s"),
        (["--rate", "0"], "--rate: must be in [1, 5000] Hz"),
        (["--rate", "1e6"], "--rate: must be in [1, 5000] Hz"),
        (["--physics-hz", "10"], "--physics-hz: must be in [50, 10000] Hz"),
        (["--rtf", "-1"], "--rtf: must be in [0, 1000] (or max)"),
        (["--rtf", "fast"], "--rtf: not a number: 'fast'"),
        (["--mu", "0"], "--mu: must be in (0, 2]"),
        (["--mu", "2.5"], "--mu: must be in (0, 2]"),
        (["--design-mu", "0.01"], "--design-mu: must be in [0.05, 2]"),
        (["--roll-target-deg", "270"], "--roll-target-deg: must be in [-180, 180] deg"),
        (["--plot", "/proc/x.png"], "--plot: /proc/x.png: /proc is on a proc filesystem"),
        (["--plot", "."], "--plot: .: is a directory"),
        (["--plot", "climb.txt"], "--plot: climb.txt: must end in .png, .pdf, .svg"),
        (["--plot", "/dev/null"], "--plot: /dev/null: not a regular file"),
        (["--log", "/proc/bag"], "--log: /proc/bag: /proc is on a proc filesystem"),
        (["--log", "/sys/kernel/bag"], "on a sysfs filesystem"),
        (["--can-log", "frames.asc"], "--can-log: needs --backend can or can-emulated"),
        (["--backend", "can-emulated", "--can-log", "/proc/f.asc"], "on a proc filesystem"),
        (["--backend", "can", "--mu", "0.5"], "--mu: simulated backends only"),
        (["--namespace", "robot-1"], "--namespace: Invalid namespace: namespace must not contain"),
    ],
)
def test_out_of_range_numbers_and_bad_output_paths_exit_2_with_one_line(argv, needle, capsys):
    assert main(["run", *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and needle in err, err


@pytest.mark.parametrize(
    ("option", "make", "needle"),
    [
        ("--plot", lambda tmp: tmp / "notes.txt" / "climb.png", "is not a directory"),
        ("--log", lambda tmp: tmp / "notes.txt" / "bag", "is not a directory"),
        ("--log", lambda tmp: tmp / "notes.txt", "exists; a bag is never overwritten"),
        ("--can-log", lambda tmp: tmp, "is a directory"),
    ],
)
def test_output_paths_under_a_file_or_onto_a_directory_are_refused(
    option, make, needle, tmp_path, capsys
):
    (tmp_path / "notes.txt").write_text("")
    argv = ["run", "--backend", "can-emulated", option, str(make(tmp_path))]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


@pytest.mark.parametrize(
    ("value", "expected"), [("", None), ("7", 7), (" 232 ", 232), ("233", "233"), ("x", "x")]
)
def test_ros_domain_id_is_given_or_refused_with_the_range(value, expected):
    if isinstance(expected, str):
        with pytest.raises(ValueError, match=rf"ROS_DOMAIN_ID='{expected}': .* 0\.\.232"):
            given_domain({"ROS_DOMAIN_ID": value})
    else:
        assert given_domain({"ROS_DOMAIN_ID": value}) == expected


def test_a_bad_ros_domain_id_exits_2(monkeypatch, capsys):
    monkeypatch.setenv("ROS_DOMAIN_ID", "999")
    assert main(["run", "--duration", "0"]) == 2
    assert "ROS_DOMAIN_ID='999': must be an integer in 0..232" in capsys.readouterr().err


def test_a_picked_domain_is_free_and_held_until_the_run_ends():
    with run_domain({}) as (first, picked):
        assert picked and first in PICK_RANGE
        with run_domain({}) as (second, _):  # the first one's port is held
            assert second != first
    with run_domain({"ROS_DOMAIN_ID": "42"}) as (given, picked):
        assert (given, picked) == (42, False)


def test_a_domain_with_a_participant_on_it_is_not_picked():
    """A participant's discovery port taken (index 3, as DDS would bind it): never picked."""
    import socket

    taken = []
    for domain in PICK_RANGE:  # occupy every domain but one
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(("0.0.0.0", discovery_port(domain, 3)))
        except OSError:  # someone else's run is there already
            sock.close()
            continue
        taken.append((domain, sock))
    free_domain, free_sock = taken.pop()
    free_sock.close()
    try:
        with run_domain({}) as (picked, _):
            assert picked == free_domain
    finally:
        for _domain, sock in taken:
            sock.close()


def test_a_domain_leased_by_an_envelope_run_is_not_picked():
    """omnicrawler envelope's lease (an flock on the domain's file in the temp dir)."""
    import fcntl
    import tempfile
    from pathlib import Path

    leases = []
    for domain in PICK_RANGE:  # lease every domain but one
        path = Path(tempfile.gettempdir()) / f"omnicrawler-ros-domain-{domain}.lock"
        fd = os.open(path, os.O_RDONLY | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # an envelope holds it already
            os.close(fd)
            continue
        leases.append((domain, fd))
    free_domain, free_fd = leases.pop()
    os.close(free_fd)
    try:
        with run_domain({}) as (picked, _):
            assert picked == free_domain
    finally:
        for _domain, fd in leases:
            os.close(fd)


def _run(args, env=None):
    return subprocess.Popen(
        [*executable("omnicrawler", "crawler_bringup.cli"), "run", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env if env is not None else dict(os.environ),  # conftest: this session's domain
    )


def _finish(child, timeout_s=120.0):
    try:
        out, err = child.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        child.kill()
        out, err = child.communicate()
    return child.returncode, out, err


@pytest.mark.ros
@pytest.mark.multiprocess
@pytest.mark.parametrize("head_start_s", [2.5, 0.0])  # one run stepping, or both starting
def test_two_runs_on_one_domain_never_both_succeed_silently(head_start_s):
    duration_s = 10.0  # long enough to be stepping when the second starts
    args = ["--duration", str(duration_s), "--json", *RUN_240]
    first = _run(args)
    time.sleep(head_start_s)
    second = _run(args)
    results = [_finish(first), _finish(second)]
    refused = [err for code, _out, err in results if code == 1 and CONFLICT in err]
    assert refused, [err[-300:] for _code, _out, err in results]
    for err in refused:
        line = next(x for x in err.splitlines() if CONFLICT in x)
        assert line.startswith("omnicrawler run: error: ") and "Traceback" not in err
    for code, out, _err in results:
        assert code in (0, 1)
        if code == 0:  # the run that went on alone is right: the whole run at 0.1 m/s
            report = json.loads(out)
            assert report["climbed_m"] == pytest.approx(0.1 * duration_s, abs=0.02)


@pytest.mark.ros
@pytest.mark.multiprocess
def test_two_runs_without_a_given_domain_pick_their_own_and_both_succeed():
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    args = ["--duration", "2", "--json", *RUN_240]
    children = [_run(args, env), _run(args, env)]
    results = [_finish(c) for c in children]
    for code, _out, err in results:
        assert code == 0, err[-500:]
    reports = [json.loads(out) for _code, out, _err in results]
    domains = {r["ros_domain_id"] for r in reports}
    assert len(domains) == 2 and domains <= set(PICK_RANGE)
    for report in reports:
        assert report["climbed_m"] == pytest.approx(0.2, abs=0.02)


@pytest.mark.ros
@pytest.mark.multiprocess
def test_a_bag_survives_a_sigkill_of_the_run_losing_at_most_a_second(tmp_path, ros_context):
    """SIGKILL a real ``omnicrawler run --log`` (at most real time: --rtf 1) while it climbs;
    the bag opens with rosbags as it is, holding the joint states up to within 1 s of the
    newest one this test saw before the kill; ``omnicrawler bag recover`` then closes it."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosbags.rosbag2 import Reader

    from crawler_msgs_py.messages import stamp_to_s
    from crawler_msgs_py.names import Topics
    from crawler_msgs_py.topics import TOPICS

    spec = TOPICS[Topics.JOINT_STATES]
    seen = [0.0]
    watcher = rclpy.create_node("watcher", context=ros_context)
    watcher.create_subscription(
        spec.msg_type, spec.name, lambda m: seen.append(stamp_to_s(m.header.stamp)), spec.qos
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(watcher)
    bag = tmp_path / "bag"
    child = _run(["--duration", "60", "--rtf", "1", "--log", str(bag), *RUN_240])
    try:
        deadline = time.monotonic() + 60.0
        while seen[-1] < 3.0 and time.monotonic() < deadline and child.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        child.kill()  # SIGKILL: no handler, no flush, no close
        child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
        executor.shutdown()
        watcher.destroy_node()
    newest_s = max(seen)
    assert newest_s >= 3.0
    with Reader(bag) as reader:  # as the kill left it: no recovery
        stamps = [t for c, t, _ in reader.messages() if c.topic == Topics.JOINT_STATES]
        described = {c.topic: c.msgcount for c in reader.connections}
    assert max(stamps) / 1e9 >= newest_s - 1.0
    assert described[Topics.JOINT_STATES] <= len(stamps)  # metadata.yaml of a checkpoint
    assert main(["bag", "recover", str(bag)]) == 0
    with Reader(bag) as reader:  # closed now: index and counts
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert sum(1 for _ in reader.messages()) == sum(counts.values())
    assert counts[Topics.JOINT_STATES] == len(stamps)


@pytest.mark.ros
def test_a_plot_that_cannot_be_written_after_the_run_is_a_fault_not_a_traceback(
    tmp_path, monkeypatch, capfd
):
    from crawler_bringup import run

    def full_disk(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(run, "plot_climb", full_disk)
    argv = ["run", "--duration", "0.05", "--json", "--plot", str(tmp_path / "climb.png")]
    code = main([*argv, *RUN_240])
    out, err = capfd.readouterr()
    assert code == 0, err
    report = json.loads(out)  # (fd capture: the sim backend writes to fd 1 itself)
    assert "plot" not in report
    assert "plot not written: [Errno 28] No space left on device" in report["faults"]


@pytest.mark.ros
@pytest.mark.multiprocess
def test_two_robots_under_two_namespaces_share_one_domain():
    """Each run's nodes, topics, clock and diagnostics under its namespace: one robot falls
    (glossy pipe, springs only), the other climbs as if alone and reports none of its faults."""
    falls = ["--namespace", "robot1", "--scenario", "vertical_glossy", "--sea", "off"]
    climbs = ["--namespace", "/robot2", "--scenario", "vertical_acrylic"]
    args = ["--duration", "2", "--json", *RUN_240]
    results = [_finish(c) for c in [_run([*falls, *args]), _run([*climbs, *args])]]
    for code, _out, err in results:
        assert code == 0, err[-500:]
    fell, climbed = (json.loads(out) for _code, out, _err in results)
    assert fell["ros_domain_id"] == climbed["ros_domain_id"]
    assert (fell["namespace"], climbed["namespace"]) == ("/robot1", "/robot2")
    assert fell["fell"] and fell["faults"]
    assert not climbed["fell"] and climbed["faults"] == []
    assert climbed["climbed_m"] == pytest.approx(0.2, abs=0.02)
