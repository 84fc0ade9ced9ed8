"""The bringup (`omnicrawler run`): the plan it derives from the scenario and config/run.yaml
(pure), and the paper's headline through the whole ROS stack in one process — bridge, teleop,
module_sync, roll_alignment, sea_torque_controller — lockstep at 240 Hz, plus the telemetry bag
read back with rosbags.
"""

import math

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from crawler_bringup.plan import RunOptions, plan_run
from crawler_bringup.run import execute
from crawler_model.config import RobotParams
from crawler_model.design import load_run, plant_joints, spring_joints
from crawler_model.geometry import windup_deg
from crawler_model.scenario import load_scenario
from crawler_model.statics import SEA_HEADROOM, PipeCase, solve_sea
from crawler_msgs_py.names import ALL_JOINTS, PASSIVE_JOINTS, Topics

RATE = {"physics_hz": 240.0, "rate_hz": 240.0}
PARAMS = RobotParams.from_yaml()
RUN = load_run()


def test_plan_for_the_headline_pipe():
    on = plan_run(RunOptions("vertical_glossy", sea="on"))
    off = plan_run(RunOptions("vertical_glossy", sea="off"))
    online = RUN.sea_online
    # the design case: the robot's own J1/J4 springs given, J2/J3 for design_mu / margin
    springs = spring_joints(PARAMS, RUN.springs, 0.075)
    design = solve_sea(
        PARAMS,
        PipeCase(0.075, online.design_mu / online.margin),
        (springs["j1"]["preload_nm"], springs["j4"]["preload_nm"]),
        SEA_HEADROOM * PARAMS.joint_torque_limit_nm,
    )
    assert on.sea_model == "freebody"
    assert np.allclose(on.sea_setpoints_nm, design.torque_nm[1:3])
    sea = on.params["sea_torque_controller"]
    assert sea == {"setpoint_source": "online", "design_mu": 0.55, "margin": online.margin}
    # --design-mu sets the assumed friction only; --mu the pipe's true one only
    other = plan_run(RunOptions("vertical_glossy", sea="on", design_mu=0.7, mu=0.9))
    assert other.params["sea_torque_controller"]["design_mu"] == 0.7 and other.pipe.mu == 0.9
    assert max(other.sea_setpoints_nm) < max(on.sea_setpoints_nm)
    assert on.params["roll_alignment"]["pipe_axis"] == pytest.approx([0.0, 0.0, 1.0])
    assert off.sea_model is None and "sea_torque_controller" not in off.params
    scenario = load_scenario("vertical_glossy")
    sea_off = plant_joints(PARAMS, RUN, scenario, "off")
    assert {sea_off[j]["mode"] for j in ("j2", "j3")} == {"spring"}
    assert "mode" not in plant_joints(PARAMS, RUN, scenario, "on")["j2"]
    # module_sync shares the load by the clamping case's normal forces (m2 carries most)
    assert np.argmax(on.load_share) == 1 and on.params["module_sync"]["load.share"] == list(
        on.load_share
    )


def test_spring_design_equals_the_sims_own_preload_in_the_design_pipe():
    from crawler_sim_bridge.backend import SimBackend

    springs = RUN.springs
    joints = spring_joints(PARAMS, springs, 0.075)
    design = (springs.model, springs.mu, springs.margin)
    reference = SimBackend("vertical_glossy", preload_from=design)
    ours = SimBackend("vertical_glossy", joints=joints)
    assert np.allclose(ours.preload_nm, reference.preload_nm)
    for a, b in zip(ours.joint_setup, reference.joint_setup, strict=True):
        assert a.stiffness_nm_per_rad == pytest.approx(b.stiffness_nm_per_rad)
    # the same springs in a wider pipe: J1/J4 wound up further, J2/J3 less (k × wind-up)
    wide = spring_joints(PARAMS, springs, 0.09)
    ratio = np.array(windup_deg(PARAMS, 0.09)) / np.array(windup_deg(PARAMS, 0.075))
    for j, r in zip(PASSIVE_JOINTS, ratio, strict=True):
        assert wide[j]["preload_nm"] == pytest.approx(joints[j]["preload_nm"] * r)
    assert ratio[0] > 1.0 > ratio[1]


def test_plan_in_a_level_pipe_falls_back_to_the_free_body_model():
    plan = plan_run(RunOptions("horizontal"))
    assert plan.pipe.incline_deg == pytest.approx(0.0)
    assert plan.sea_model == RUN.sea_schedule.fallback_model


def test_sea_off_needs_a_simulated_robot():
    with pytest.raises(ValueError, match="simulated backends only"):
        plan_run(RunOptions("vertical_glossy", backend="can", sea="off"))


@pytest.mark.ros
@pytest.mark.parametrize(("mu", "holds"), [(0.7, True), (0.55, False)])
def test_spring_only_robot_holds_at_07_and_slips_at_055(mu, holds):
    """The springs are preloaded for μ 0.7 with margin 1.1 (config/run.yaml), J2/J3 included."""
    result = execute(
        RunOptions("vertical_glossy", speed_mps=0.0, duration_s=1.5, mu=mu, sea="off", **RATE)
    )
    r = result.report
    assert r["sea"] == "off" and r["torque_rms_error_nm"] is None
    assert r["lockstep_stalls"] == 0
    t, x = np.array(result.monitor.t_s), np.array(result.monitor.axial_m)
    drift = x[-1] - x[np.searchsorted(t, 0.5)]
    if holds:
        assert not r["fell"] and abs(drift) < 1e-3, r
        assert r["verdict"].startswith("HOLDS")
    else:
        assert r["fell"] and r["climbed_m"] < -0.1, r  # slides down and out
        assert r["verdict"].startswith("SLIPS")


@pytest.mark.ros
def test_seas_clamping_online_for_055_hold_and_climb_half_a_metre_and_the_bag_reads_back(tmp_path):
    bag = tmp_path / "bag"
    result = execute(
        RunOptions("vertical_glossy", duration_s=5.7, settle_s=0.5, sea="on", log_dir=bag, **RATE)
    )
    r = result.report
    t, x = np.array(result.monitor.t_s), np.array(result.monitor.axial_m)
    settle = np.searchsorted(t, 0.5)
    assert abs(x[settle]) < 5e-3  # holds at μ 0.55 while settling
    assert x[-1] - x[settle] >= 0.5 and not r["fell"]
    assert r["mean_speed_mps"] == pytest.approx(0.1, abs=0.01)
    assert r["max_slip_m"] < 0.01
    assert max(r["torque_rms_error_nm"]) < 0.01  # the SEAs track the schedule while climbing
    assert r["lockstep_stalls"] == 0 and r["loop_rate_hz"] > 0
    assert not [f for f in r["faults"] if f.startswith("ERROR")]

    counts = r["log_messages"]
    cycles = round(5.7 * 240)
    assert counts[Topics.JOINT_STATES] == cycles + 1  # the start state and one per cycle
    assert counts[Topics.MODULE_COMMANDS] == counts[Topics.SEA_COMMANDS] == cycles + 1
    # the online setpoints: one per re-solve (20 Hz) and the first with the first joint state
    assert counts[Topics.SEA_SETPOINTS] >= 5.7 * 20
    assert counts.get(Topics.E_STOP, 0) == 0  # teleop asks for nothing at start (issue 10)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    read: dict[str, int] = {}
    setpoint = None
    with Reader(bag) as reader:
        for conn, stamp_ns, raw in reader.messages():
            read[conn.topic] = read.get(conn.topic, 0) + 1
            if conn.topic == Topics.SEA_SETPOINTS:
                setpoint = list(typestore.deserialize_cdr(raw, conn.msgtype).effort)
            if conn.topic == Topics.JOINT_STATES and read[conn.topic] == 1:
                msg = typestore.deserialize_cdr(raw, conn.msgtype)
                assert list(msg.name) == list(ALL_JOINTS)
            assert stamp_ns <= math.ceil(5.7e9)  # stamped with sim time
    assert read == counts
    # estimated from the robot's own state, they agree with the plan's design case in this pipe
    assert setpoint == pytest.approx(r["sea_setpoints_nm"], abs=0.01)


@pytest.mark.ros
def test_roll_alignment_through_the_bringup_reports_its_error():
    r = execute(
        RunOptions("vertical_acrylic", speed_mps=0.0, duration_s=7.0, roll_target_deg=90.0, **RATE)
    ).report
    assert abs(r["roll_error_deg"]) <= 2.0, r  # the spec: final error within 2°
    assert not r["fell"] and abs(r["climbed_m"]) < 2e-3  # clamped while rolling
    assert not [f for f in r["faults"] if "roll_alignment" in f]  # done, not aborted
