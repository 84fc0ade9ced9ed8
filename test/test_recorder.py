"""The one time-series recorder (pure) and the climb plot drawn from it."""

import math

import numpy as np
import pytest

from crawler_bringup.climb_plot import plot_climb
from crawler_bringup.monitor import ClimbMonitor
from crawler_bringup.recorder import Recorder
from crawler_msgs_py.backend import BackendSample
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_msgs_py.messages import ImuState, RobotState
from crawler_msgs_py.names import ALL_JOINTS, PASSIVE_JOINTS, SEA_JOINTS


def _contacts(x: float, normal: float = 2.0) -> ContactTruth:
    return ContactTruth(x, np.full(3, normal), np.full(3, 0.5), np.zeros(3))


def _state(t: float, effort: float) -> RobotState:
    n = len(ALL_JOINTS)
    return RobotState(t, np.zeros(n), np.zeros(n), np.full(n, effort))


def test_a_row_per_time_the_rest_nan_and_unknown_columns_refused():
    rec = Recorder()
    rec.add_contacts(0.0, _contacts(0.1))
    rec.add_state(0.0, _state(0.0, 0.3))  # the same time: completes the row
    rec.add_contacts(0.01, _contacts(0.2))
    assert len(rec) == 2 and rec.t_s == [0.0, 0.01]
    assert rec.array("traction_n")[1] == pytest.approx([0.5] * 3)
    assert rec.has("axial_m").tolist() == [True, True]
    assert rec.has("joint_effort_nm").tolist() == [True, False]
    assert rec.sea_torque_nm()[0] == pytest.approx([0.3] * len(SEA_JOINTS))
    assert np.isnan(rec.array("joint_effort_nm")[1]).all()
    assert rec.array("joint_effort_nm").shape == (2, len(PASSIVE_JOINTS))
    assert np.isnan(rec.roll_rad).all() and not rec.has("in_pipe").any()
    with pytest.raises(ValueError, match="no such column: height"):
        rec.add(0.02, height=1.0)


def test_window_and_mean_speed():
    rec = Recorder()
    for k in range(11):
        rec.add(0.1 * k, axial_m=0.01 * k**2)
    assert rec.window(0.2, 0.5) == slice(2, 5)
    assert rec.speed_mps(0.5) == pytest.approx((1.0 - 0.25) / 0.5)
    assert rec.speed_mps(0.0, 0.5) == pytest.approx(0.16 / 0.4)


def test_backend_samples_record_the_roll_unwrapped():
    rec = Recorder()
    for k, roll in enumerate((0.0, 1.5, 3.0, 4.5, 6.0)):  # about +x, past ±π
        q = np.array([math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2)])
        imu = ImuState(0.0, q, np.zeros(3), np.zeros(3))
        sample = BackendSample(_state(0.0, 0.1), imu, contacts=_contacts(0.0))
        rec.add_sample(0.01 * k, sample, (1.0, 0.0, 0.0), in_pipe=True)
    assert rec.roll_rad == pytest.approx([0.0, 1.5, 3.0, 4.5, 6.0])
    assert rec.in_pipe == [True] * 5 and rec.has("normal_n").all()


def test_a_run_record_with_sampled_states_plots(tmp_path):
    monitor = ClimbMonitor(0.1)
    for k in range(100):  # ground truth every cycle, joint states every 10th
        t = 0.001 * k
        if k % 10 == 0:
            monitor.add_state(_state(t, 0.2))
        else:
            monitor.set_time(t)
        monitor.add_contacts(_contacts(0.1 * t))
    rec = monitor.recorder
    assert len(monitor.t_s) == len(rec) == 100 and int(rec.has("joint_effort_nm").sum()) == 10
    png = plot_climb(
        rec, tmp_path / "run.png", "run", commanded=(0.1, 0.0), setpoints=[(0.0, np.ones(2))]
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
