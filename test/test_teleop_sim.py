"""Teleop through the whole stack: joy scripts replayed by `omnicrawler run` (lockstep, sim time)
go joy → teleop → cmd_body → module_sync → bridge → pybullet, and the assertions are on the
robot's ground-truth motion. The e-stop runs over the CAN path (emulated boards) and checks the
e-stop frame on the bus log.
"""

import re
from pathlib import Path

import numpy as np
import pytest

from crawler_bringup.joy_script import JoyScript, JoyScriptError
from crawler_bringup.plan import RunOptions
from crawler_bringup.run import execute
from crawler_hw_bridge.canlog import replay

ROOT = Path(__file__).parents[1]
RATE = {"physics_hz": 240.0, "rate_hz": 240.0}


def script(*steps):
    return JoyScript.from_dict({"joy_script": {"rate_hz": 50, "steps": list(steps)}}, "test")


def run(joy, duration_s, scenario="vertical_glossy", **kwargs):
    result = execute(RunOptions(scenario, duration_s=duration_s, joy_script=joy, **kwargs))
    t, x = np.array(result.monitor.t_s), np.array(result.monitor.axial_m)
    return result.report, t, x


def at(t, x, when):
    return float(np.interp(when, t, x))


def speed(t, x, t0, t1):
    return (at(t, x, t1) - at(t, x, t0)) / (t1 - t0)


DRIVE = {"buttons": ["deadman", "turbo"], "axes": {"crawl": 1.0}}


# -- the joy script format (pure) -----------------------------------------------------------


@pytest.mark.parametrize(
    ("steps", "needle"),
    [
        ([{"t_s": 0.0, "buttons": ["jump"]}], "neither a role"),
        ([{"t_s": 0.0, "axes": {"crawl": 1.5}}], "in [-1, 1]"),
        ([{"t_s": 1.0}, {"t_s": 0.5}], "must increase"),
        ([{"t_s": 0.0, "silent": True, "buttons": ["deadman"]}], "silent step"),
        ([{"t_s": -1.0}], "time >= 0"),
        ([{"t_s": 0.0, "hold": []}], "unknown keys"),
        ([], "non-empty list"),
    ],
)
def test_bad_joy_scripts_are_refused_with_the_field(steps, needle):
    with pytest.raises(JoyScriptError, match=re.escape(needle)):
        script(*steps)


def test_joy_script_binds_roles_to_the_pad_and_plays_at_its_rate():
    from crawler_bringup.joy_script import JoyPlayer, load_joy_script
    from crawler_control.teleop_config import TeleopConfig

    pad = TeleopConfig.from_params({"axis_angular.roll": -1, "reset_e_stop_buttons": []})
    steps = load_joy_script(ROOT / "config" / "joy_scripts" / "climb_and_release.yaml").bind(pad)
    assert steps[1].buttons[4] == steps[1].buttons[5] == 1 and steps[1].axes[1] == 1.0
    assert sum(steps[2].buttons) == 0 and len(steps[2].buttons) == pad.buttons_needed
    player = JoyPlayer(script({"t_s": 0.0}, {"t_s": 0.1, "silent": True}).bind(pad), 50.0)
    sent = [t for t in np.arange(0.0, 0.2, 1 / 240) if player.due(t) is not None]
    assert len(sent) == 5 and sent[0] == 0.0  # every 20 ms until the silence at 0.1 s
    no_turbo = TeleopConfig.from_params({"enable_turbo_button": -1})
    with pytest.raises(JoyScriptError, match="'turbo' is unused"):
        script({"t_s": 0.0, "buttons": ["turbo"]}).bind(no_turbo)
    (branch,) = script({"t_s": 0.0, "buttons": ["deadman", "branch"]}).bind(pad)
    assert branch.buttons[pad.branch_release_button] == branch.buttons[pad.enable_button] == 1
    assert sum(branch.buttons) == 2
    (snap,) = script({"t_s": 0.0, "buttons": ["deadman", "snap"]}).bind(pad)
    assert snap.buttons[pad.roll_snap_button] == snap.buttons[pad.enable_button] == 1
    assert sum(snap.buttons) == 2


# -- through the stack -----------------------------------------------------------------------


@pytest.mark.ros
def test_deadman_and_stick_climb_then_release_stops_within_02_s():
    release = 2.5
    r, t, x = run(
        script({"t_s": 0.0, "buttons": ["deadman", "turbo"]}, {"t_s": 0.5, **DRIVE}, {"t_s": 2.5}),
        3.5,
        **RATE,
    )
    assert r["joy_messages"] == 176 and r["speed_cmd_mps"] is None  # 50 Hz for 3.5 s
    assert speed(t, x, 1.0, release) == pytest.approx(0.1, abs=0.01)  # turbo: 0.1 m/s
    assert at(t, x, release) - at(t, x, 0.5) > 0.18
    after = t >= release + 0.2
    assert np.ptp(x[after]) < 1e-3  # stopped within 0.2 s of the release and stays
    assert not r["fell"]


@pytest.mark.ros
def test_stick_without_deadman_moves_nothing():
    r, t, x = run(script({"t_s": 0.0, "axes": {"crawl": 1.0}, "buttons": ["turbo"]}), 1.5, **RATE)
    assert r["joy_messages"] > 70
    assert np.ptp(x[t >= 0.2]) < 1e-3  # held still after the start (SEAs taking up the load)
    assert abs(r["climbed_m"]) < 5e-3


@pytest.mark.ros
def test_joystick_silence_stops_the_robot():
    silent = 1.0
    r, t, x = run(
        script({"t_s": 0.0, **DRIVE}, {"t_s": silent, "silent": True}),
        2.5,
        **RATE,
    )
    assert speed(t, x, 0.4, silent) == pytest.approx(0.1, abs=0.01)
    timeout = 0.5  # teleop.yaml joy_timeout_s
    after = t >= silent + timeout + 0.2
    assert np.ptp(x[after]) < 1e-3  # stopped after joy_timeout_s (+ 0.2 s)
    assert any("teleop: joystick" in f and "silent" in f for f in r["faults"]), r["faults"]


@pytest.mark.ros
def test_e_stop_through_the_contract_holds_the_robot_and_reaches_the_can_bus(tmp_path):
    """Glossy vertical pipe, over the emulated CAN boards: the e-stop button latches teleop's
    e_stop, the bridge holds (drives at zero speed, the SEAs keep clamping), the CAN backend
    broadcasts the e-stop frame and the boards hold too: the robot stays where it stopped."""
    press, duration = 1.0, 3.0
    log, bag = tmp_path / "bus.asc", tmp_path / "bag"
    r, t, x = run(
        script(
            {"t_s": 0.0, **DRIVE},
            {"t_s": press, "buttons": ["deadman", "turbo", "e_stop"], "axes": {"crawl": 1.0}},
        ),
        duration,
        scenario="vertical_glossy",
        backend="can-emulated",
        can_log=log,
        log_dir=bag,
        **RATE,
    )
    assert speed(t, x, 0.4, press) == pytest.approx(0.1, abs=0.015)
    assert any("e-stop latched" in f for f in r["faults"]), r["faults"]
    stamp, drive_radps, sea_nm = _joint_states(bag)
    assert np.abs(drive_radps[stamp < press - 0.1][-10:] - 4.0).max() < 0.2  # 0.1 m/s before
    assert np.abs(drive_radps[stamp >= press + 0.2]).max() < 0.2  # stopped ...
    assert sea_nm[stamp >= press + 0.02].min() > 0.1  # ... and still clamped by the SEAs
    assert np.ptp(x[t >= press + 0.2]) < 1e-3  # held: no slide for the rest of the run
    assert not r["fell"]

    frames = list(replay(log))
    start = frames[0].message.timestamp
    stops = [
        f.message.timestamp - start
        for f in frames
        if f.decoded is not None
        and (f.decoded.board, f.decoded.kind) == ("Host", "EStop")
        and f.decoded.values["Active"] == "STOP"
        and not f.message.is_rx
    ]
    bench = 0.5  # EmulatedCanBackend.bench_time_s: the log starts at power-up
    assert stops and stops[0] == pytest.approx(bench + press, abs=0.05)  # sent at the press ...
    assert len(stops) >= 8  # ... and repeated every 100 ms while latched (not only at shutdown)


def _joint_states(bag):
    """(stamp s, mean drive velocity rad/s, SEA motor torques Nm) of every joint_states."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from crawler_msgs_py.names import DRIVE_JOINTS, SEA_MOTORS

    typestore = get_typestore(Stores.ROS2_JAZZY)
    rows = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "joint_states"]
        for conn, _, raw in reader.messages(connections=conns):
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            names = list(msg.name)
            drive = np.mean([msg.velocity[names.index(j)] for j in DRIVE_JOINTS])
            sea = [msg.effort[names.index(j)] for j in SEA_MOTORS]
            rows.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, drive, *sea))
    a = np.array(rows)
    return a[:, 0], a[:, 1], a[:, 2:]
