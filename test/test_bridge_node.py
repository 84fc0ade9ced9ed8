"""The bridge node in-process over a FakeBackend: what it writes to the backend and publishes.

Every test drives the bridge through the contract topics (and its services) with a
probe node on the same executor and asserts on the RobotCommand the bridge WROTE to the backend
in each cycle (gated: the hold after a watchdog timeout, an e-stop or before arming, zero after a
disarm, clamped to the robot's limits), on the backend hooks
it called, and on what it published (states, /clock, /diagnostics). The decisions themselves are
unit-tested in test_bridge_logic.py; the robot really moving over the SimBackend is in
test_bridge_sim.py.
"""

import time

import numpy as np
import pytest
from rclpy.parameter import Parameter

from crawler_bridge.node import BridgeNode
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.ground_truth import ContactTruth, GroundTruthPose
from crawler_msgs_py.messages import ImuState, ModuleCommand, RobotCommand, SeaCommand, stamp_to_s
from crawler_msgs_py.names import DRIVE_JOINTS, MODULE_ACTUATORS, Services, Topics
from crawler_msgs_py.topics import TOPICS
from fake_backend import BridgeRig, FakeBackend, spin_until
from test_control_nodes import undocumented_parameters

pytestmark = pytest.mark.ros

CRAWL = ModuleCommand(velocity=[4.0 if n in DRIVE_JOINTS else 0.0 for n in MODULE_ACTUATORS])
#: What the fake actuates before any command: drives still, SEAs holding a preload (as the sim).
IDLE = RobotCommand(sea=SeaCommand(effort=[0.3, 0.25]))
BACKEND_DIAG = Diagnostic("omnicrawler/fake_backend: bus", Level.OK, "fine", {"frames": "7"})

# What a write actuates, "<module stream>+<SEA stream>" (see kind()):
IDLE_K = "zero+hold"  # nothing commanded, or the hold: drives still, SEAs clamping
CRAWL_K = "crawl+hold"  # the crawl command; the SEA stream, never commanded, keeps its hold
RELEASED_K = "zero+zero"  # disarmed: everything zero


def kind(command: RobotCommand) -> str:
    def label(part, named):
        return next((k for k, ref in named if np.array_equal(part, ref)), "other")

    module = label(
        np.concatenate([command.module.velocity, command.module.effort]),
        (("crawl", np.concatenate([CRAWL.velocity, CRAWL.effort])), ("zero", np.zeros(18))),
    )
    sea = label(command.sea.effort, (("hold", IDLE.sea.effort), ("zero", np.zeros(2))))
    return f"{module}+{sea}"


def kinds(writes) -> list[str]:
    return [kind(w.command) for w in writes]


def runs(labels: list[str]) -> list[str]:
    """Run-length collapse: ["a", "a", "b", "a"] -> ["a", "b", "a"]."""
    return [x for i, x in enumerate(labels) if i == 0 or labels[i - 1] != x]


@pytest.fixture
def rig(ros_context):
    """Factory: (bridge, probe, executor) over the given backend (default a FakeBackend with
    the IDLE initial command) and bridge parameters (default: armed by the module stream
    alone, the one the probe commands, and time running before that); torn down after."""
    rigs = BridgeRig(ros_context)

    def make(backend=None, **params):
        params.setdefault("arm_streams", [Topics.MODULE_COMMANDS])
        params.setdefault("wait_for_controllers", False)  # (time runs before any command)
        return rigs.make(backend or FakeBackend(initial_command=IDLE), **params)

    yield make
    rigs.close()


def run_to(bridge, executor, t_s: float, wall_s: float = 10.0) -> None:
    """Unpause and spin until backend time reaches ``t_s``."""
    bridge.end_time_s = t_s
    bridge.paused = False
    assert spin_until(executor, lambda: bridge.now_s() >= t_s - 1e-9, wall_s)


def answer_every_state(probe, command=CRAWL, until_s=float("inf")):
    """The probe answers each state stamped < until_s with ``command``; returns the stamps."""
    sent = []

    def answer(msg):
        t = stamp_to_s(msg.header.stamp)
        if probe.answering and t < until_s - 1e-9:
            probe.pubs[Topics.MODULE_COMMANDS].publish(command.to_msg(t))
            sent.append(t)

    probe.answering = True
    probe.on_state = answer
    return sent


# -- the loop and what it publishes -----------------------------------------------------------


def test_publishes_every_state_topic_with_the_contract_types(rig):
    backend = FakeBackend(
        initial_command=IDLE,
        ground_truth=True,
        description="<robot name='fake'/>",
        diagnostics=[BACKEND_DIAG],
    )
    bridge, probe, executor = rig(backend, real_time_factor=1.0)
    run_to(bridge, executor, 0.05)

    def last_stamp_s(topic):
        msgs = probe.msgs[topic]
        return stamp_to_s(msgs[-1].header.stamp) if msgs else -1.0

    sensors = (Topics.JOINT_STATES, Topics.IMU, Topics.GROUND_TRUTH_POSE)
    assert spin_until(executor, lambda: min(map(last_stamp_s, sensors)) >= 0.05 - 1e-9, 5.0)
    for topic in (
        Topics.CLOCK,
        Topics.JOINT_STATES,
        Topics.IMU,
        Topics.GROUND_TRUTH_POSE,
        Topics.GROUND_TRUTH_CONTACTS,
        Topics.DIAGNOSTICS,
        Topics.ROBOT_DESCRIPTION,
    ):
        assert probe.msgs[topic], f"nothing on {topic}"
        assert all(isinstance(m, TOPICS[topic].msg_type) for m in probe.msgs[topic])
    states = probe.states()  # from_msg accepts them: every joint, finite
    stamps = np.array([s.stamp_s for s in states])
    # Paced: one state per cycle of 1/publish_rate_hz, and a subscriber on the same executor
    # gets every one of them.
    assert np.allclose(stamps, np.arange(51) * 1e-3, atol=1e-6)
    # One write per cycle, at the backend time the cycle starts, advancing by 1/publish_rate_hz.
    assert bridge.cycles == 50 == len(backend.writes) == len(backend.advances)
    assert backend.advances == pytest.approx([1e-3] * 50)
    assert [w.t_s for w in backend.writes] == pytest.approx(stamps[:-1].tolist(), abs=1e-9)
    assert kinds(backend.writes) == [IDLE_K] * 50  # never commanded: the backend's idle command
    clocks = [stamp_to_s(m.clock) for m in probe.msgs[Topics.CLOCK]]
    assert clocks[-1] == pytest.approx(stamps[-1])
    # The backend's sample, unchanged, on each topic.
    imu = ImuState.from_msg(probe.msgs[Topics.IMU][-1])
    assert imu.stamp_s == pytest.approx(0.05)
    assert imu.angular_velocity == pytest.approx(FakeBackend.IMU[1])
    pose = GroundTruthPose.from_msg(probe.msgs[Topics.GROUND_TRUTH_POSE][-1])
    assert pose.position == pytest.approx(FakeBackend.POSE[0])
    contacts = ContactTruth.from_msg(probe.msgs[Topics.GROUND_TRUTH_CONTACTS][-1])
    assert contacts.normal_force_n == pytest.approx(FakeBackend.CONTACTS[1])
    assert [m.data for m in probe.msgs[Topics.ROBOT_DESCRIPTION]] == [backend.description]
    entries = [Diagnostic.from_msg(s) for s in probe.msgs[Topics.DIAGNOSTICS][0].status]
    parts = [e.name for e in entries]
    assert parts[:4] == [
        f"omnicrawler/sim_bridge: {p}" for p in ("watchdog", "safety", "inputs", "loop")
    ]
    assert entries[4:] == [BACKEND_DIAG]  # the backend's own statuses follow the bridge's


def test_a_backend_without_time_or_ground_truth_gets_no_clock_and_no_truth_topics(rig):
    backend = FakeBackend(simulated=False)
    bridge, probe, executor = rig(backend, real_time_factor=0.0)
    run_to(bridge, executor, 0.01)
    assert spin_until(executor, lambda: len(probe.msgs[Topics.JOINT_STATES]) >= 2, 5.0)
    topics = {name for name, _ in bridge.get_publisher_names_and_types_by_node("sim_bridge", "/")}
    assert {"/joint_states", "/diagnostics"} <= topics
    for absent in (
        Topics.CLOCK,
        Topics.IMU,
        Topics.GROUND_TRUTH_POSE,
        Topics.GROUND_TRUTH_CONTACTS,
        Topics.ROBOT_DESCRIPTION,
    ):
        assert "/" + absent.lstrip("/") not in topics, absent
    assert kinds(backend.writes) == [RELEASED_K] * len(backend.writes)  # no idle command: zero


def test_shutdown_stops_the_backend_and_the_loop(rig):
    backend = FakeBackend()
    bridge, _probe, executor = rig(backend, real_time_factor=0.0)
    run_to(bridge, executor, 0.01)
    bridge.shutdown()
    bridge.shutdown()  # idempotent
    assert backend.stopped
    n = len(backend.writes)
    bridge.end_time_s = None  # would run on, were it not shut down
    executor.spin_once(timeout_sec=0.05)
    assert len(backend.writes) == n and bridge.now_s() == pytest.approx(0.01)


def test_a_backend_that_fails_to_start_is_stopped(ros_context):
    backend = FakeBackend()
    backend.fail("start", OSError("no bus"))
    with pytest.raises(OSError, match="no bus"):
        BridgeNode(backend, context=ros_context)
    assert backend.stopped


@pytest.mark.parametrize(
    ("method", "writes", "advances", "cycles"),
    [("write", 50, 50, 50), ("advance", 51, 50, 50), ("read", 50, 50, 49)],
)
def test_a_failing_backend_call_is_counted_and_the_loop_runs_on(
    rig, method, writes, advances, cycles
):
    backend = FakeBackend()
    bridge, probe, executor = rig(backend, real_time_factor=1.0)
    bridge.end_time_s = 0.05
    bridge.paused = False
    backend.fail(method, RuntimeError("bus gone"), times=1)  # the next call: in a cycle
    assert spin_until(executor, lambda: bridge.now_s() >= 0.05 - 1e-9, 10.0)
    assert spin_until(executor, lambda: len(probe.msgs[Topics.JOINT_STATES]) >= cycles + 1, 5.0)
    assert backend.raised == [method]
    # The failed cycle is neither counted nor published (a failed write or advance is retried
    # at the same backend time); every other cycle is.
    assert (len(backend.writes), len(backend.advances), bridge.cycles) == (writes, advances, cycles)
    stamps = [s.stamp_s for s in probe.states()]
    assert len(stamps) == cycles + 1 and stamps == sorted(set(stamps))
    assert spin_until(executor, lambda: probe.last_level("loop") is Level.OK, 5.0)
    loop = probe.statuses("loop")
    error = next(d for d in loop if d.level is Level.ERROR)
    assert error.message == "1 backend error(s): see the log"
    assert loop[-1].values["backend_errors"] == "1"  # ... and back to OK at the next report


# -- the command watchdog, e-stop and arming --------------------------------------------------


def module_age_s(bridge) -> float:
    """Backend time since the bridge last received a module command (from its diagnostics)."""
    watchdog = bridge.diagnostics()[0]
    return float(watchdog.values["module_commands.age_s"])


def test_watchdog_zeroes_the_silent_stream_command_timeout_after_its_last_command(rig):
    # Lockstep until the commands stop, then switched to free-running: the bridge receives
    # each command at the backend time of the state it answers.
    backend = FakeBackend(initial_command=IDLE)
    bridge, probe, executor = rig(
        backend,
        mode="lockstep",
        lockstep_timeout_s=30.0,  # never: however slow the probe, every state is answered
        real_time_factor=0.0,
        command_timeout_s=0.2,
    )
    last_command_s, end_s = 0.05, 0.35
    sent = answer_every_state(probe, until_s=last_command_s)

    def trips():
        return [
            stamp_to_s(arr.header.stamp)
            for arr in probe.msgs[Topics.DIAGNOSTICS]
            for st in arr.status
            if st.name.endswith("watchdog") and Diagnostic.from_msg(st).level is Level.WARN
        ]

    run_to(bridge, executor, last_command_s)  # the last state answered is 0.049 s
    assert bridge.lockstep_stalls == 0
    assert bridge.set_parameters([Parameter("mode", value="free_run")])[0].successful
    run_to(bridge, executor, end_s)
    assert spin_until(executor, trips, 5.0)
    assert sent[-1] == pytest.approx(last_command_s - 1e-3)
    # The crawl from the first answer on (one write per answer), then the module stream zeroed;
    # the SEA stream, never commanded, keeps the backend's idle command throughout.
    labels = kinds(backend.writes)
    assert runs(labels) == [CRAWL_K, IDLE_K]
    assert labels.count(CRAWL_K) >= len(sent)
    zeroed_s = backend.writes[labels.index(IDLE_K)].t_s
    # The watchdog trips command_timeout_s after the last command: the first cycle starting
    # later than that actuates zero, and the WARN goes out at its end (two 1 ms cycles).
    assert sent[-1] + 0.2 - 1e-9 <= zeroed_s <= sent[-1] + 0.2 + 1e-3 + 1e-9
    assert sent[-1] + 0.2 < trips()[0] <= sent[-1] + 0.2 + 2e-3 + 1e-9
    assert trips()[0] == pytest.approx(zeroed_s + 1e-3)
    assert backend.writes[-1].t_s == pytest.approx(end_s - 1e-3)  # ... and it stays zero
    watchdog = probe.statuses("watchdog")
    assert watchdog[0].level is Level.OK
    assert "module_commands" in next(d for d in watchdog if d.level is Level.WARN).message
    final = bridge.diagnostics()[0].values
    assert final["module_commands.timeouts"] == "1"
    assert final["module_commands.status"] == "timed out"
    assert final["sea_commands.status"] == "idle"


def test_e_stop_holds_until_a_named_reset_then_waits_for_fresh_commands(rig):
    """The attack of issue 10: after an e-stop another process publishes false on e_stop while
    commands keep coming. The bridge owns the latch: the false is counted and ignored, the
    robot stays held until the reset_e_stop service names who clears it, and even then only
    fresh commands move it."""
    from std_msgs.msg import Bool

    backend = FakeBackend(initial_command=IDLE)
    # (a watchdog that never trips, however slow the probe: it is not the point here)
    bridge, probe, executor = rig(backend, real_time_factor=1.0, command_timeout_s=60.0)
    state = probe.msgs[Topics.E_STOP_STATE]
    assert spin_until(executor, lambda: state, 5.0) and state[-1].data is False  # latched topic
    sent = answer_every_state(probe)
    bridge.paused = False
    assert spin_until(executor, lambda: CRAWL_K in kinds(backend.writes), 5.0)
    assert runs(kinds(backend.writes)) in ([CRAWL_K], [IDLE_K, CRAWL_K])

    probe.pubs[Topics.E_STOP].publish(Bool(data=True))
    assert spin_until(executor, lambda: probe.last_level("safety") is Level.ERROR, 5.0)
    safety = probe.statuses("safety")[-1]
    assert safety.message.startswith("e-stop latched: holding (by e_stop topic (publishers: ")
    assert "/probe" in safety.message
    assert spin_until(executor, lambda: state[-1].data is True, 5.0)
    n, n_sent = len(backend.writes), len(sent)
    # Commands keep coming: the e-stop must win. The hold: drives at zero speed, the SEAs
    # keep clamping (here the idle preload: their stream was never commanded).
    assert spin_until(
        executor, lambda: len(backend.writes) >= n + 30 and len(sent) >= n_sent + 30, 5.0
    )
    assert runs(kinds(backend.writes))[-2:] == [CRAWL_K, IDLE_K]
    assert set(kinds(backend.writes[n:])) == {IDLE_K}

    probe.pubs[Topics.E_STOP].publish(Bool(data=False))  # the rogue false: no clear
    assert spin_until(
        executor, lambda: bridge.diagnostics()[1].values["refused_clears"] == "1", 5.0
    )
    assert not probe.reset_e_stop(executor, "").success  # unnamed: refused
    m = len(backend.writes)
    assert spin_until(executor, lambda: len(backend.writes) >= m + 30, 5.0)
    assert set(kinds(backend.writes[n:])) == {IDLE_K}  # held all along
    assert bridge.diagnostics()[1].level is Level.ERROR and state[-1].data is True
    assert backend.e_stops == [True]

    # Cleared while no command comes: the robot stays held (no stale crawl) until a fresh
    # command arrives.
    probe.answering = False
    assert spin_until(executor, lambda: module_age_s(bridge) >= 0.05, 5.0)  # none in flight
    response = probe.reset_e_stop(executor, "jane (checked the pipe)")
    assert response.success and response.message == "e-stop cleared by jane (checked the pipe)"
    assert spin_until(executor, lambda: probe.last_level("safety") is Level.OK, 5.0)
    assert spin_until(executor, lambda: state[-1].data is False, 5.0)
    values = bridge.diagnostics()[1].values
    assert (values["cleared_by"], values["resets"], values["refused_clears"]) == (
        "jane (checked the pipe)",
        "1",
        "2",
    )
    m = len(backend.writes)
    assert spin_until(executor, lambda: len(backend.writes) >= m + 20, 5.0)
    assert set(kinds(backend.writes[m:])) == {IDLE_K}
    probe.answering = True
    assert spin_until(executor, lambda: kinds(backend.writes)[-1] == CRAWL_K, 5.0)
    assert runs(kinds(backend.writes[m:])) == [IDLE_K, CRAWL_K]  # fresh commands move it
    assert backend.e_stops == [True, False]
    assert [m.data for m in state] == [False, True, False]


def test_a_node_started_after_the_latch_learns_it_from_e_stop_state(rig, ros_context):
    """e_stop_state is latched (transient local): a node that (re)starts while the e-stop is
    latched gets the state at once, without anybody publishing again."""
    import rclpy
    from diagnostic_msgs.srv import AddDiagnostics

    bridge, probe, executor = rig()
    client = probe.node.create_client(AddDiagnostics, Services.E_STOP)
    future = client.call_async(AddDiagnostics.Request(load_namespace="line manager"))
    assert spin_until(executor, future.done, 5.0) and future.result().success
    assert bridge.diagnostics()[1].message == (
        "e-stop latched: holding (by e_stop service (line manager))"
    )
    late = rclpy.create_node("late", context=ros_context)
    got = []
    spec = TOPICS[Topics.E_STOP_STATE]
    late.create_subscription(spec.msg_type, spec.name, lambda m: got.append(m.data), spec.qos)
    executor.add_node(late)
    try:
        assert spin_until(executor, lambda: got, 5.0) and got == [True]
    finally:
        executor.remove_node(late)
        late.destroy_node()


def test_a_restarted_bridge_latches_again_from_a_standing_request(rig):
    """The latch lives in the bridge process; a request that still stands on the latched
    e_stop topic (teleop's, until its own reset is answered) latches a restarted bridge."""
    from std_msgs.msg import Bool

    first, probe, executor = rig()
    probe.pubs[Topics.E_STOP].publish(Bool(data=True))
    assert spin_until(executor, lambda: first.diagnostics()[1].level is Level.ERROR, 5.0)
    first.shutdown()
    executor.remove_node(first)
    first.destroy_node()  # (the probe, and its request, stay)
    second, _probe, executor2 = rig()
    assert spin_until(executor2, lambda: second.diagnostics()[1].level is Level.ERROR, 5.0)


def test_the_robot_holds_until_every_controller_has_commanded(rig):
    """Started before the controllers (or with one of them missing), the bridge holds: the
    module stream's commands do not move the robot until the SEA stream has commanded too."""
    backend = FakeBackend(initial_command=IDLE)
    bridge, probe, executor = rig(
        backend,
        arm_streams=[Topics.MODULE_COMMANDS, Topics.SEA_COMMANDS],
        real_time_factor=1.0,
        command_timeout_s=60.0,
        diagnostics_rate_hz=10.0,
    )
    answer_every_state(probe)
    bridge.paused = False

    def safety():
        statuses = probe.statuses("safety")
        return statuses[-1].message if statuses else None

    assert spin_until(
        executor,
        lambda: safety() == "waiting for the first commands on ['sea_commands']: holding",
        5.0,
    )
    assert spin_until(executor, lambda: len(backend.writes) >= 30, 5.0)
    assert set(kinds(backend.writes)) == {IDLE_K}  # commanded, not armed: the hold
    assert probe.last_level("safety") is Level.WARN
    probe.pubs[Topics.SEA_COMMANDS].publish(IDLE.sea.to_msg())
    assert spin_until(executor, lambda: kinds(backend.writes)[-1] == CRAWL_K, 5.0)
    assert spin_until(executor, lambda: probe.last_level("safety") is Level.OK, 5.0)
    assert probe.statuses("safety")[-1].message == "armed"


def test_a_simulated_robot_waits_for_its_controllers(rig):
    """wait_for_controllers (the default): backend time stands still until every arm stream
    has commanded; the bridge publishes the state again meanwhile, so that controllers
    started after it can answer, and then starts stepping."""
    backend = FakeBackend(initial_command=IDLE)
    bridge, probe, executor = rig(
        backend,
        arm_streams=[Topics.MODULE_COMMANDS, Topics.SEA_COMMANDS],
        wait_for_controllers=True,
        real_time_factor=1.0,
    )
    bridge.paused = False
    states = probe.msgs[Topics.JOINT_STATES]
    assert spin_until(executor, lambda: len(states) >= 3, 5.0)  # published again ...
    assert {stamp_to_s(m.header.stamp) for m in states} == {0.0}  # ... and time stood still
    assert backend.writes == [] and bridge.now_s() == 0.0
    probe.pubs[Topics.MODULE_COMMANDS].publish(CRAWL.to_msg())
    spin_until(executor, lambda: False, 0.3)
    assert backend.writes == []  # one controller is not enough
    probe.pubs[Topics.SEA_COMMANDS].publish(IDLE.sea.to_msg())
    assert spin_until(executor, lambda: bridge.now_s() >= 0.05, 5.0)
    assert kinds(backend.writes)[0] == CRAWL_K  # armed: the first step moves


def test_commands_beyond_the_robots_limits_are_clamped_and_reported(rig):
    backend = FakeBackend(initial_command=IDLE)
    bridge, probe, executor = rig(backend, real_time_factor=1.0, diagnostics_rate_hz=10.0)
    wild = ModuleCommand(velocity=[1e6 if n in DRIVE_JOINTS else 0.0 for n in MODULE_ACTUATORS])
    answer_every_state(probe, wild)
    bridge.paused = False
    assert spin_until(executor, lambda: probe.last_level("inputs") is Level.WARN, 5.0)
    inputs = probe.statuses("inputs")[-1]
    assert inputs.message.startswith("commands clamped to the limits: {'module_commands': ")
    assert int(inputs.values["module_commands.clamped"]) >= 1
    assert inputs.values["limit.drive_speed_radps"] == "12.0"

    def driven():
        return [
            w.command.module.velocity[:6] for w in backend.writes if w.command.module.velocity[0]
        ]

    assert spin_until(executor, driven, 5.0)
    assert np.all(np.concatenate(driven()) == 12.0)  # never more than the no-load speed


def test_disarming_writes_the_safe_state_until_armed(rig):
    from std_srvs.srv import SetBool

    backend = FakeBackend(initial_command=IDLE)
    # (a watchdog that never trips, however slow the probe: it is not the point here)
    bridge, probe, executor = rig(backend, real_time_factor=1.0, command_timeout_s=60.0)
    sent = answer_every_state(probe)
    client = probe.node.create_client(SetBool, Services.ENABLE)

    def enable(value: bool) -> SetBool.Response:
        future = client.call_async(SetBool.Request(data=value))
        assert spin_until(executor, future.done, 5.0)
        return future.result()

    bridge.paused = False
    assert spin_until(executor, lambda: CRAWL_K in kinds(backend.writes), 5.0)
    response = enable(False)
    assert response.success and response.message == "disarmed"
    n, n_sent = len(backend.writes), len(sent)
    assert spin_until(
        executor, lambda: len(backend.writes) >= n + 30 and len(sent) >= n_sent + 30, 5.0
    )
    assert set(kinds(backend.writes[n:])) == {RELEASED_K}
    assert spin_until(executor, lambda: probe.last_level("safety") is Level.WARN, 5.0)
    assert probe.statuses("safety")[-1].message == "disarmed: released"
    response = enable(True)
    assert response.success and response.message == "armed"
    assert spin_until(executor, lambda: kinds(backend.writes)[-1] == CRAWL_K, 5.0)
    assert spin_until(executor, lambda: probe.last_level("safety") is Level.OK, 5.0)
    assert backend.calls == [("enabled", False), ("enabled", True)]


@pytest.mark.parametrize("fail", [False, True])
def test_e_stop_and_enable_reach_the_backend_hooks(rig, fail):
    from std_msgs.msg import Bool
    from std_srvs.srv import SetBool

    backend = FakeBackend()
    if fail:
        backend.fail("set_e_stop", RuntimeError("bus gone"))
    bridge, probe, executor = rig(backend)
    probe.pubs[Topics.E_STOP].publish(Bool(data=True))
    assert spin_until(executor, lambda: backend.calls, 5.0)
    client = probe.node.create_client(SetBool, Services.ENABLE)
    future = client.call_async(SetBool.Request(data=False))
    assert spin_until(executor, future.done, 5.0) and future.result().success
    assert backend.calls == [("e_stop", True), ("enabled", False)]
    assert backend.raised == (["set_e_stop"] if fail else [])
    assert bridge.diagnostics()[1].level is Level.ERROR  # the gate latched it either way
    loop = next(d for d in bridge.diagnostics() if d.name.endswith("loop"))
    assert loop.values["backend_errors"] == ("1" if fail else "0")


# -- inputs and parameters --------------------------------------------------------------------


@pytest.mark.parametrize(
    "bad",
    [
        {"name": ["m1_drive_left"], "velocity": [1.0]},  # missing joints
        {"name": list(MODULE_ACTUATORS), "velocity": [float("nan")] * 9},
        {"name": list(MODULE_ACTUATORS), "velocity": [1.0] * 8},  # wrong length
    ],
)
def test_malformed_commands_are_ignored_and_counted(rig, bad):
    from sensor_msgs.msg import JointState

    backend = FakeBackend(initial_command=IDLE)
    bridge, probe, executor = rig(backend, real_time_factor=1.0, diagnostics_rate_hz=10.0)
    bridge.paused = False
    probe.pubs[Topics.MODULE_COMMANDS].publish(JointState(**bad))
    assert spin_until(
        executor,
        lambda: any(d.level is Level.WARN for d in probe.statuses("inputs")),
        5.0,
    )
    # A one-off: back to OK at the next report.
    assert spin_until(executor, lambda: probe.last_level("inputs") is Level.OK, 5.0)
    inputs = probe.statuses("inputs")
    assert inputs[-1].values["module_commands.malformed"] == "1"
    assert probe.statuses("watchdog")[-1].values["module_commands.status"] == "idle"
    assert backend.writes and set(kinds(backend.writes)) == {IDLE_K}  # it never reached it


def test_lockstep_steps_only_on_answers_and_falls_back_after_the_timeout(rig):
    """(The timeout is 2 s so that the 0.2 s windows without answers stay shorter than it on a
    loaded machine.)"""
    timeout_s = 2.0
    backend = FakeBackend(initial_command=IDLE)
    bridge, probe, executor = rig(
        backend, mode="lockstep", real_time_factor=0.0, lockstep_timeout_s=timeout_s
    )
    answers = answer_every_state(probe, until_s=0.05)
    probe.answering = False
    bridge.paused = False
    spin_until(executor, lambda: False, 0.2)  # no answers yet: no step
    assert bridge.now_s() == 0.0 and bridge.cycles == 0 and backend.writes == []
    assert probe.msgs[Topics.JOINT_STATES]
    probe.answering = True
    probe.on_state(probe.msgs[Topics.JOINT_STATES][-1])  # answer the state that is waiting
    assert spin_until(executor, lambda: bridge.now_s() >= 0.05 - 1e-9, 10.0)
    wall = time.monotonic()
    # One step per answer, none without: the answers stop at t = 0.049 s.
    spin_until(executor, lambda: False, 0.2)
    assert bridge.now_s() == pytest.approx(0.05) and bridge.cycles == 50 == len(answers)
    assert [w.t_s for w in backend.writes] == pytest.approx(answers)  # each answer, written
    assert set(kinds(backend.writes)) == {CRAWL_K}
    assert bridge.lockstep_stalls == 0
    # The fallback fires after lockstep_timeout_s of wall time and the bridge runs on.
    assert spin_until(executor, lambda: bridge.lockstep_stalls == 1, 10.0)
    assert time.monotonic() - wall >= timeout_s - 0.05
    assert spin_until(executor, lambda: bridge.now_s() > 0.1, 10.0)
    assert bridge.lockstep_stalls == 1  # the silent stream is not awaited again
    assert spin_until(
        executor,
        lambda: any(
            d.level is Level.WARN and "module_commands" in d.message for d in probe.statuses("loop")
        ),
        5.0,
    )


def test_runtime_parameters_are_validated(rig):
    bridge, _probe, _executor = rig()
    rejected = [
        Parameter("command_timeout_s", value=-1.0),
        Parameter("mode", value="fast"),
        Parameter("lockstep_topics", value=["joint_states"]),
        Parameter("publish_rate_hz", value=500.0),  # read-only
    ]
    for param in rejected:
        assert not bridge.set_parameters([param])[0].successful, param.name
    assert bridge.get_parameter("command_timeout_s").value == 0.2
    assert bridge.set_parameters([Parameter("command_timeout_s", value=0.5)])[0].successful
    assert bridge.params["command_timeout_s"] == 0.5
    assert bridge.diagnostics()[0].values["command_timeout_s"] == "0.5"  # the watchdog's


def _bridge_specs():
    from crawler_bridge.params import BACKEND_SPEC, bridge_specs
    from crawler_hw_bridge.config import CAN_SPECS
    from crawler_model.config import load_robot_file
    from crawler_sim_bridge.plugin import SIM_SPECS

    return (BACKEND_SPEC, *bridge_specs(load_robot_file().robot), *SIM_SPECS, *CAN_SPECS)


def test_yaml_holds_every_parameter_at_its_default_but_the_rate_of_robot_yaml():
    from crawler_model.config import node_parameters

    values = node_parameters("bridge.yaml", "bridge")
    defaults = {s.name: s.default for s in _bridge_specs()}
    assert defaults.pop("publish_rate_hz") == 200.0  # robot.yaml control_rates.sea_hz
    assert values == defaults


def test_the_state_rate_defaults_to_the_sea_loop_rate_of_robot_yaml(rig):
    from crawler_model.config import load_robot_file

    backend = FakeBackend()
    bridge, _probe, executor = rig(backend, real_time_factor=0.0, publish_rate_hz=None)
    sea_hz = load_robot_file().robot.control_rates.sea_hz
    assert bridge.params["publish_rate_hz"] == sea_hz == 200.0
    run_to(bridge, executor, 0.05)
    assert backend.advances == [pytest.approx(0.005)] * 10  # cycles of 5 ms


def test_interfaces_doc_lists_every_parameter():
    assert undocumented_parameters("bridge", _bridge_specs(), in_table=False) == []
