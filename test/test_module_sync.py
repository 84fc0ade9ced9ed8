"""Pure tests of the module synchronisation (crawler_control.module_sync) on a kinematic plant."""

import math
from dataclasses import replace

import numpy as np
import pytest

from crawler_control.drive_sync import CrossCoupledSync, SyncGains, TractionMonitor
from crawler_control.module_sync import ModuleSync
from crawler_control.module_sync_config import ModuleSyncConfig, roll_joint_per_body_rate
from crawler_model.config import RobotParams
from crawler_msgs_py.messages import BodyCommand, ModuleCommand, RobotState
from crawler_msgs_py.names import ALL_JOINTS, DRIVE_JOINTS, ROLL_JOINTS

DT = 0.002
R = 0.025
DRIVE = [ALL_JOINTS.index(j) for j in DRIVE_JOINTS]
ROLL = [ALL_JOINTS.index(j) for j in ROLL_JOINTS]


#: The node's defaults for the robot of robot.yaml, without the weight feed-forward and with
#: equal load shares unless a test sets them.
BASE = ModuleSyncConfig.from_params(
    {"load.feedforward_fraction": 0.0, "load.share": [1.0, 1.0, 1.0]}, RobotParams.from_yaml()
)


def config(**kw):
    return replace(BASE, sprocket_radius_m=R, module_diameter_m=0.05, **kw)


class Plant:
    """Ideal velocity loops with per-actuator speed losses (rad/s) and given drive efforts."""

    def __init__(self):
        self.t = 0.0
        self.pos = np.zeros(len(ALL_JOINTS))
        self.vel = np.zeros(len(ALL_JOINTS))
        self.effort = np.zeros(len(ALL_JOINTS))
        self.loss = np.zeros(len(ALL_JOINTS))

    def state(self):
        return RobotState(self.t, self.pos.copy(), self.vel.copy(), self.effort.copy())

    def apply(self, cmd: ModuleCommand):
        self.vel[DRIVE + ROLL] = cmd.velocity - self.loss[DRIVE + ROLL]
        self.pos += self.vel * DT
        self.t += DT


def run(sync, plant, seconds, cmd=None, each=None):
    out = None
    for _ in range(round(seconds / DT)):
        if cmd is not None:
            sync.set_body_command(cmd, plant.t)
        if each is not None:
            each(plant)
        out = sync.update(plant.state(), plant.t)
        plant.apply(out)
    return out


def module_progress(plant):
    p = plant.pos[DRIVE]
    return 0.5 * (p[0::2] + p[1::2])


@pytest.mark.parametrize(
    ("pipe_d", "module_d", "ratio"),
    [(0.075, 0.05, -1.5), (0.1, 0.05, -2.0), (0.065, 0.05, -1.3)],
)
def test_roll_ratio(pipe_d, module_d, ratio):
    assert roll_joint_per_body_rate(pipe_d, module_d) == pytest.approx(ratio)


@pytest.mark.parametrize(("pipe_d", "module_d"), [(0.05, 0.05), (0.04, 0.05), (0.075, 0.0)])
def test_roll_ratio_rejects_impossible_geometry(pipe_d, module_d):
    with pytest.raises(ValueError, match="pipe diameter > module diameter"):
        roll_joint_per_body_rate(pipe_d, module_d)


def test_roll_ratio_matches_rolling_without_slip():
    """Integrate the kinematics: shell contact point has zero velocity on the wall."""
    big_d, small_d, omega = 0.075, 0.05, 0.3
    joint_rate = roll_joint_per_body_rate(big_d, small_d) * omega
    spin = omega + joint_rate  # absolute spin of the shell
    centre_speed = omega * (big_d - small_d) / 2  # carried round by the links
    contact_speed = centre_speed + spin * small_d / 2  # contact point is outward of the centre
    assert contact_speed == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(("speed", "roll"), [(0.1, 0.0), (-0.05, 0.0), (0.0, 0.2), (0.08, -0.3)])
def test_open_road_tracks_command(speed, roll):
    sync, plant = ModuleSync(config()), Plant()
    out = run(sync, plant, 1.0, BodyCommand(speed, roll))
    assert out.velocity[:6] == pytest.approx([speed / R] * 6)
    assert out.velocity[6:] == pytest.approx([-1.5 * roll] * 3)
    assert module_progress(plant) == pytest.approx([speed / R * 1.0] * 3, abs=1e-2)
    assert plant.pos[ROLL] == pytest.approx([-1.5 * roll] * 3, abs=1e-2)


def spread_with_lagging_module(k_couple):
    gains = SyncGains(k_track=4.0, k_couple=k_couple, max_correction_radps=10.0, max_lag_rad=5.0)
    sync, plant = ModuleSync(config(drive=gains)), Plant()
    plant.loss[DRIVE[2:4]] = 1.0  # module 2 loses 1 rad/s (e.g. heavier load on its chains)
    run(sync, plant, 3.0, BodyCommand(0.1, 0.0))
    q = module_progress(plant)
    return q.max() - q.min(), q


def test_cross_coupling_keeps_modules_together():
    uncoupled, _ = spread_with_lagging_module(0.0)
    coupled, q = spread_with_lagging_module(8.0)
    # steady-state spread: loss / k_track without coupling, loss / (k_track + 1.5 k_couple) with
    assert uncoupled == pytest.approx(1.0 / 4.0, rel=0.05)
    assert coupled == pytest.approx(1.0 / (4.0 + 1.5 * 8.0), rel=0.05)
    assert q[1] < q[0] and q[1] < q[2]  # the laggard is module 2, the others wait for it


def test_left_right_chains_held_together():
    sync, plant = ModuleSync(config(k_side=8.0)), Plant()
    plant.loss[DRIVE[0]] = 0.8  # m1 left chain slower
    run(sync, plant, 2.0, BodyCommand(0.1, 0.0))
    side = plant.pos[DRIVE[0]] - plant.pos[DRIVE[1]]
    assert side == pytest.approx(-0.8 / 8.0, rel=0.05)


def test_reference_does_not_wind_up_when_stalled():
    gains = SyncGains(k_track=4.0, k_couple=8.0, max_correction_radps=100.0, max_lag_rad=0.5)
    sync, plant = ModuleSync(config(drive=gains)), Plant()
    plant.loss[DRIVE] = 4.0  # the whole robot cannot move at all
    out = run(sync, plant, 5.0, BodyCommand(0.1, 0.0))
    # reference leash 0.5 rad: the correction is capped at k_track * max_lag
    assert out.velocity[:6] == pytest.approx([4.0 + 4.0 * 0.5] * 6, rel=0.02)


def test_correction_is_capped():
    gains = SyncGains(k_track=4.0, k_couple=8.0, max_correction_radps=0.5, max_lag_rad=5.0)
    sync, plant = ModuleSync(config(drive=gains)), Plant()
    plant.loss[DRIVE[2:4]] = 3.0
    out = run(sync, plant, 2.0, BodyCommand(0.1, 0.0))
    assert np.all(np.abs(out.velocity[:6] - 4.0) <= 0.5 + 1e-9)


def test_max_speed_clamps_output():
    sync, plant = ModuleSync(config(max_drive_speed_radps=2.0, max_roll_speed_radps=0.1)), Plant()
    out = run(sync, plant, 0.1, BodyCommand(0.1, 0.5))
    assert np.all(np.abs(out.velocity[:6]) <= 2.0)
    assert np.all(np.abs(out.velocity[6:]) <= 0.1)


def test_roll_joints_synchronised():
    gains = SyncGains(k_track=4.0, k_couple=8.0, max_correction_radps=10.0, max_lag_rad=5.0)
    sync, plant = ModuleSync(config(roll=gains)), Plant()
    plant.loss[ROLL[2]] = 0.2  # module 3 roll motor slower
    run(sync, plant, 3.0, BodyCommand(0.0, 0.2))
    q = plant.pos[ROLL]
    assert q.max() - q.min() == pytest.approx(0.2 / (4.0 + 1.5 * 8.0), rel=0.05)


# -- traction -------------------------------------------------------------------------------


def monitor_run(efforts, speeds, seconds, monitor=None):
    monitor = monitor or TractionMonitor(BASE.slip)
    mask = None
    for _ in range(round(seconds / DT)):
        mask = monitor.update(np.array(efforts), np.array(speeds), DT)
    return monitor, mask


@pytest.mark.parametrize(
    ("efforts", "speeds", "seconds", "expected"),
    [
        ([0.3, 0.3, 0.3], [4, 4, 4], 1.0, [True, True, True]),  # all share the load
        ([0.3, 0.0, 0.3], [4, 4, 4], 0.09, [True, True, True]),  # not yet (detect_time 0.1)
        ([0.3, 0.0, 0.3], [4, 4, 4], 0.11, [True, False, True]),  # module 2 lifted off
        ([0.3, 0.07, 0.3], [4, 4, 4], 0.2, [True, False, True]),  # below 0.25 of the others
        ([0.3, 0.08, 0.3], [4, 4, 4], 0.2, [True, True, True]),  # above 0.25 of the others
        ([0.005, 0.0, 0.005], [4, 4, 4], 1.0, [True, True, True]),  # unloaded: no verdict
        ([0.3, 0.3, 0.3], [4, 7, 4], 0.2, [True, False, True]),  # module 2 sprockets spin
        ([0.6, 0.0, 0.0], [4, 4, 4], 1.0, [True, False, False]),  # one module carries all
    ],
)
def test_traction_monitor_table(efforts, speeds, seconds, expected):
    _, mask = monitor_run(efforts, speeds, seconds)
    assert mask == expected


def test_traction_recovers_with_hysteresis():
    monitor, mask = monitor_run([0.3, 0.0, 0.3], [4, 4, 4], 0.2)
    assert not mask[1]
    _, mask = monitor_run([0.3, 0.1, 0.3], [4, 4, 4], 1.0, monitor)  # between 0.25 and 0.5
    assert not mask[1]
    _, mask = monitor_run([0.3, 0.2, 0.3], [4, 4, 4], 0.29, monitor)
    assert not mask[1]  # recover_time 0.3 s
    _, mask = monitor_run([0.3, 0.2, 0.3], [4, 4, 4], 0.02, monitor)
    assert mask[1]


@pytest.mark.parametrize(
    ("share", "efforts", "expected"),
    [
        ((0.5, 4.0, 2.0), [0.005, 0.04, 0.02], [True, True, True]),  # each carries its share
        ((0.5, 4.0, 2.0), [0.005, 0.0, 0.02], [True, False, True]),  # module 2 lifted off
        ((0.0, 2.0, 1.0), [0.0, 0.04, 0.02], [True, True, True]),  # share 0: no effort verdict
        ((1.0, 2.0, 1.0), [0.0, 0.04, 0.02], [False, True, True]),  # module 1 lost
        # 45° pipe, online clamping: module 1 at the grip minimum (share 0.09 < min_share 0.2)
        ((0.09, 1.0, 0.28), [0.0, 0.04, 0.012], [True, True, True]),
        ((0.25, 1.0, 0.28), [0.0, 0.04, 0.012], [False, True, True]),  # judged above min_share
    ],
)
def test_traction_verdict_relative_to_load_share(share, efforts, expected):
    monitor = TractionMonitor(BASE.slip)
    for _ in range(round(0.2 / DT)):
        mask = monitor.update(np.array(efforts), np.array([4.0, 4.0, 4.0]), DT, np.array(share))
    assert mask == expected


class RigidChain:
    """Three modules on an axially rigid chain, each driven by its board's PI velocity loop (the
    two motors of a module as one), lifting a load torque at the sprocket. A lifted module's
    chain runs free at its command and carries nothing. The split of the load between the
    gripping modules is set only by the boards' integrators."""

    KP, KI = 0.012, 0.12  # per module (two motors of robot.yaml): Nm per rad/s, Nm per rad
    INERTIA = 0.49 * R**2  # the chain's mass at the sprocket, kg m^2

    def __init__(self, load_nm, integrators):
        self.plant = Plant()
        self.load = load_nm
        self.integ = np.array(integrators, dtype=float)
        self.omega = 0.0
        self.grip = np.ones(3, dtype=bool)

    def step(self, cmd: ModuleCommand):
        p = self.plant
        w_cmd = 0.5 * (cmd.velocity[0:6:2] + cmd.velocity[1:6:2])
        ff = cmd.effort[0:6:2] + cmd.effort[1:6:2]
        err = w_cmd - self.omega
        self.integ += np.where(self.grip, err, 0.0) * DT
        tau = np.where(self.grip, ff + self.KP * err + self.KI * self.integ, 0.0)
        self.omega += DT * (tau.sum() - self.load) / self.INERTIA
        speed = np.where(self.grip, self.omega, w_cmd)
        p.vel[DRIVE] = np.repeat(speed, 2)
        p.pos[DRIVE] += p.vel[DRIVE] * DT
        p.effort[DRIVE] = np.repeat(tau / 2, 2)
        p.t += DT
        return tau


def test_load_balancing_steers_the_split_to_the_shares():
    """Integrators left unbalanced (module 1 pushing against the others): module_sync brings
    the efforts to the load shares within a second or two, without a speed error."""
    load = 4.8 * R
    chain = RigidChain(load, [-0.3, 0.3, 0.3])
    sync = ModuleSync(config(load_n=4.8, load_share=(1.0, 2.0, 1.0)))
    for _ in range(round(3.0 / DT)):
        sync.set_body_command(BodyCommand(0.1, 0.0), chain.plant.t)
        tau = chain.step(sync.update(chain.plant.state(), chain.plant.t))
    assert tau == pytest.approx(load * np.array([0.25, 0.5, 0.25]), abs=0.02 * load)
    assert chain.omega == pytest.approx(0.1 / R, abs=0.01)
    assert sync.status.traction == (True, True, True)


def test_regripping_module_is_cleared():
    """A lifted module is flagged; when it grips again it takes up its share and is cleared
    (a module with no feed-forward and a converged integrator would otherwise carry nothing
    and stay flagged for ever)."""
    load = 4.8 * R
    chain = RigidChain(load, [0.0, 0.0, 0.0])
    sync = ModuleSync(config(load_n=4.8, load_share=(1.0, 2.0, 1.0)))

    def run_for(seconds):
        for _ in range(round(seconds / DT)):
            sync.set_body_command(BodyCommand(0.1, 0.0), chain.plant.t)
            tau = chain.step(sync.update(chain.plant.state(), chain.plant.t))
        return tau

    run_for(1.0)
    chain.grip[1] = False
    tau = run_for(1.0)
    assert sync.status.traction == (True, False, True)
    assert tau[[0, 2]] == pytest.approx([load / 2] * 2, abs=0.02 * load)
    chain.grip[1] = True
    tau = run_for(2.0)
    assert sync.status.traction == (True, True, True)
    assert tau == pytest.approx(load * np.array([0.25, 0.5, 0.25]), abs=0.03 * load)


def test_lost_module_leaves_sync_and_others_carry_load():
    weight = 4.8
    sync, plant = ModuleSync(config(load_n=weight)), Plant()
    plant.effort[DRIVE] = 0.04
    run(sync, plant, 0.5, BodyCommand(0.1, 0.0))
    out = sync.update(plant.state(), plant.t)
    per_motor = weight * R / 3 / 2
    assert out.effort[:6] == pytest.approx([per_motor] * 6)

    def lifted(p):  # module 2 lifted off: no effort, its sprockets spin freely and faster
        p.effort[DRIVE[2:4]] = 0.0
        p.loss[DRIVE[2:4]] = -1.5

    out = run(sync, plant, 1.0, BodyCommand(0.1, 0.0), each=lifted)
    assert sync.status.traction == (True, False, True)
    # the lifted module runs open loop at the reference rate plus the load-balancing probe
    # (asked for the share it would carry, capped); the others are not slowed by it
    probe = 50.0 * 0.04  # k_load x the share it would carry: half of the two others' 0.08 Nm
    assert out.velocity[2:4] == pytest.approx([4.0 + probe] * 2)
    assert out.velocity[[0, 1, 4, 5]] == pytest.approx([4.0] * 4, abs=1e-2)
    assert out.effort[2:4] == pytest.approx([0.0, 0.0])
    assert out.effort[[0, 1, 4, 5]] == pytest.approx([weight * R / 2 / 2] * 4)
    ahead = module_progress(plant)[1] - module_progress(plant)[0]
    assert ahead > 1.0  # module 2's encoders ran away from the robot's progress

    def gripping(p):
        p.effort[DRIVE] = 0.04
        p.loss[DRIVE] = 0.0

    out = run(sync, plant, 1.0, BodyCommand(0.1, 0.0), each=gripping)
    assert sync.status.traction == (True, True, True)
    # re-anchored: no attempt to take back the slip (which would stall module 2 for seconds)
    assert out.velocity[:6] == pytest.approx([4.0] * 6, abs=1e-3)
    assert sync.status.drive_spread_rad < 1e-3


def test_load_share_weights_feedforward():
    sync, plant = ModuleSync(config(load_n=6.0, load_share=(1.0, 2.0, 1.0))), Plant()
    out = run(sync, plant, 0.01, BodyCommand(0.0, 0.0))
    assert out.effort[:6] == pytest.approx(np.repeat([1.5, 3.0, 1.5], 2) * R / 2)
    assert out.effort[6:] == pytest.approx([0.0] * 3)


# -- arbitration, timeouts, safe state -------------------------------------------------------


def test_roll_override_owns_roll_channel_while_fresh():
    sync, plant = ModuleSync(config(roll_override_timeout_s=0.2)), Plant()
    sync.set_body_command(BodyCommand(0.1, 0.3), 0.0)
    sync.set_roll_override(-0.2, 0.0)
    assert sync.references(0.1) == (0.1, -0.2)
    assert sync.status.roll_owner == "roll_alignment"
    assert sync.references(0.21) == (0.1, 0.3)  # stale override: teleop roll again
    assert sync.status.roll_owner == "teleop"
    out = sync.update(plant.state(), 0.0)
    assert out is not None
    with pytest.raises(ValueError, match="finite"):
        sync.set_roll_override(math.nan, 0.0)


def test_override_roll_drives_roll_joints():
    sync, plant = ModuleSync(config()), Plant()

    def override(p):
        sync.set_roll_override(0.2, p.t)

    out = run(sync, plant, 0.5, BodyCommand(0.0, 0.5), each=override)
    assert out.velocity[6:] == pytest.approx([-1.5 * 0.2] * 3, abs=1e-3)


def test_command_timeout_stops():
    sync, plant = ModuleSync(config(cmd_timeout_s=0.5)), Plant()
    sync.set_body_command(BodyCommand(0.1, 0.2), 0.0)
    run(sync, plant, 0.4)
    assert sync.references(plant.t) == (0.1, 0.2)
    out = run(sync, plant, 1.5)
    assert sync.references(plant.t) == (0, 0)
    assert np.abs(out.velocity).max() < 1e-3  # holding position


@pytest.mark.parametrize(
    ("command", "age_s", "lost"),
    [
        (BodyCommand(0.1, 0.0), 0.2, False),  # fresh
        (BodyCommand(0.1, 0.0), 0.3, True),  # silent while crawling: a fault
        (BodyCommand(0.0, 0.2), 0.3, True),  # silent while rolling
        (BodyCommand(0.0, 0.0), 5.0, False),  # silent after a stop: no fault
    ],
)
def test_command_lost_only_when_silent_mid_motion(command, age_s, lost):
    sync = ModuleSync(config(cmd_timeout_s=0.25))
    assert not sync.command_lost(10.0)  # nothing received yet: no fault either
    sync.set_body_command(command, 10.0)
    assert sync.command_lost(10.0 + age_s) is lost


@pytest.mark.parametrize("age", [0.11, 1.0])
def test_stale_state_gives_zero(age):
    sync, plant = ModuleSync(config(state_timeout_s=0.1)), Plant()
    run(sync, plant, 0.1, BodyCommand(0.1, 0.0))
    out = sync.update(plant.state(), plant.t + age)
    assert np.all(out.velocity == 0.0) and np.all(out.effort == 0.0)
    assert "stale" in sync.status.safe_reason


def test_watchdog_zero_once_then_resume_without_jump():
    sync, plant = ModuleSync(config(state_timeout_s=0.1)), Plant()
    run(sync, plant, 0.2, BodyCommand(0.1, 0.0))
    assert sync.tick(plant.t + 0.05) is None
    out = sync.tick(plant.t + 0.2)
    assert np.all(out.velocity == 0.0) and np.all(out.effort == 0.0)
    assert sync.status.safe_reason == "joint_states silent"
    assert sync.tick(plant.t + 0.3) is None  # once
    plant.t += 0.5
    plant.pos[DRIVE[0]] += 2.0  # robot moved meanwhile: no correction kick on resumption
    out = run(sync, plant, DT, BodyCommand(0.1, 0.0))
    assert out.velocity[:6] == pytest.approx([4.0] * 6)
    assert sync.status.safe_reason is None


def test_e_stop_gives_zero_until_cleared():
    sync, plant = ModuleSync(config(load_n=4.8)), Plant()
    sync.set_e_stop(True)
    out = run(sync, plant, 0.1, BodyCommand(0.1, 0.3))
    assert np.all(out.velocity == 0.0) and np.all(out.effort == 0.0)
    assert sync.status.safe_reason == "e-stop latched"
    sync.set_e_stop(False)
    out = run(sync, plant, 0.01, BodyCommand(0.1, 0.0))
    assert out.velocity[:6] == pytest.approx([4.0] * 6)


def test_repeated_sample_repeats_last_command():
    sync, plant = ModuleSync(config()), Plant()
    run(sync, plant, 0.1, BodyCommand(0.1, 0.0))
    s = plant.state()
    first = sync.update(s, s.stamp_s)
    assert sync.update(s, s.stamp_s) is first


def test_cross_coupled_sync_single_active_axis():
    sync = CrossCoupledSync(3, BASE.drive)
    sync.reset(np.zeros(3))
    rates = sync.update(1.0, np.zeros(3), np.array([False, True, False]), 0.01)
    assert len(rates) == 3
    assert rates[0] == rates[2] == 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pipe_diameter_m": 0.04}, "pipe diameter"),
        ({"load_share": (1.0, 1.0)}, "load_share"),
        ({"load_share": (0.0, 0.0, 0.0)}, "load_share"),
    ],
)
def test_bad_config_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        config(**kwargs)


def test_from_params_takes_the_robot_and_refuses_bad_values():
    robot = RobotParams.from_yaml()
    cfg = ModuleSyncConfig.from_params({"load.incline_deg": 30.0}, robot)
    assert cfg.load_n == pytest.approx(0.5 * robot.total_weight_n)
    assert cfg.load_share == (1.0, 2.0, 1.0)  # module_sync.yaml: m2 pressed by both links
    assert cfg.max_roll_speed_radps == robot.roll_no_load_speed_radps
    with pytest.raises(ValueError, match="hysteresis"):
        ModuleSyncConfig.from_params({"slip.recover_ratio": 0.1}, robot)
    with pytest.raises(ValueError, match=r"drive\.k_track: -1\.0 is below"):
        ModuleSyncConfig.from_params({"drive.k_track": -1.0}, robot)


@pytest.mark.parametrize("sea_nm", [0.2, 0.0])
def test_a_bent_chain_is_not_held_to_equal_progress_and_is_reanchored_when_straight(sea_nm):
    """In a bend the walls differ in length: while the SEAs clamp, module_sync lets the
    modules' progress differ (one common correction for all) and, once the chain is straight
    again, holds them together from where they are instead of making up the bend's difference
    (by slipping). With the SEAs released (0 Nm, a branch entry) the chain keeps its shape only
    through the drives: the modules are held together."""
    gains = SyncGains(k_track=4.0, k_couple=8.0, max_correction_radps=10.0, max_lag_rad=5.0)
    sync, plant = ModuleSync(config(drive=gains)), Plant()
    joints = [ALL_JOINTS.index(j) for j in ("j1", "j2", "j3", "j4")]
    plant.pos[joints] = np.radians([-24.6, 54.6, 24.6, -24.6])  # module 1 30° into a curve
    plant.effort[[ALL_JOINTS.index("j2"), ALL_JOINTS.index("j3")]] = sea_nm
    plant.loss[DRIVE[2:4]] = 1.0  # module 2's wall is the shorter one
    out = run(sync, plant, 2.0, BodyCommand(0.1, 0.0))
    assert sync.status.bent and math.degrees(sync.status.chain_bend_rad) == pytest.approx(30.0)
    bend_spread = np.ptp(module_progress(plant))
    if sea_nm == 0.0:
        assert bend_spread == pytest.approx(1.0 / (4.0 + 1.5 * 8.0), rel=0.05)
        return
    assert np.ptp(out.velocity[:6]) == pytest.approx(0.0, abs=1e-9)  # one correction for all
    assert bend_spread == pytest.approx(2.0, rel=0.02)  # 1 rad/s for 2 s
    plant.pos[joints] = np.radians([-24.6, 24.6, 24.6, -24.6])  # straight again
    plant.loss[:] = 0.0
    run(sync, plant, 0.52, BodyCommand(0.1, 0.0))  # bend.straight_s (0.5 s)
    assert not sync.status.bent
    out = run(sync, plant, 1.0, BodyCommand(0.1, 0.0))
    assert out.velocity[:6] == pytest.approx([0.1 / R] * 6, abs=0.02)  # nothing to make up
    assert np.ptp(module_progress(plant)) == pytest.approx(bend_spread, abs=0.01)


def test_a_tilted_module_runs_its_track_at_cos_of_the_axial_speed():
    """After bend_90 the chain sits with modules 1 and 3 parallel and module 2 10.4° off the
    axis (J1..J4 −24.7 / 35.1 / −10.3 / −0.1°): its track runs over the wall at cos 10.4° of the
    chain's axial speed, and is commanded so (at equal track speeds it slipped 1.5 %)."""
    sync, plant = ModuleSync(config()), Plant()
    plant.pos[[ALL_JOINTS.index(j) for j in ("j1", "j2", "j3", "j4")]] = np.radians(
        [-24.7, 35.1, -10.3, -0.1]
    )
    plant.loss[DRIVE[2:4]] = 0.0
    out = run(sync, plant, 1.0, BodyCommand(0.1, 0.0))
    rate = 0.1 / R
    m1, m2, m3 = out.velocity[0:2], out.velocity[2:4], out.velocity[4:6]
    assert m1 == pytest.approx([rate] * 2, abs=1e-3) and m3 == pytest.approx([rate] * 2, abs=1e-3)
    assert m2 == pytest.approx([rate * math.cos(math.radians(10.36))] * 2, abs=2e-3)
    # and the loop holds that split: no correction builds up against it
    assert sync.status.drive_spread_rad == pytest.approx(0.0, abs=1e-6)
