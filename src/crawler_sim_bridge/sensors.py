"""Readouts of the robot's pybullet body: the IMU of base_link with the base's ground-truth
pose, and the chassis' centres and axes (world frame)."""

from __future__ import annotations

import numpy as np
import pybullet
from scipy.spatial.transform import Rotation

from crawler_msgs_py.ground_truth import GroundTruthPose
from crawler_msgs_py.messages import ImuState
from crawler_sim_bridge.world import RobotBody


class BaseImu:
    """The IMU of base_link: true orientation, body rates and the specific force, from the base's
    linear velocity differenced since the previous `read` (the first starts from rest at t = 0
    s); ``gravity_mps2`` acts along world −z."""

    def __init__(self, gravity_mps2: float) -> None:
        self._gravity = np.array([0.0, 0.0, gravity_mps2])
        self._last_t = 0.0
        self._last_v = np.zeros(3)

    def read(self, cid: int, body_id: int, t: float) -> tuple[ImuState, GroundTruthPose]:
        """IMU and base pose of body ``body_id`` on client ``cid`` at sim time ``t`` (s)."""
        pos, orn = pybullet.getBasePositionAndOrientation(body_id, physicsClientId=cid)
        lin, ang = pybullet.getBaseVelocity(body_id, physicsClientId=cid)
        rot = Rotation.from_quat(orn).as_matrix()
        lin = np.asarray(lin)
        span = t - self._last_t
        accel = (lin - self._last_v) / span if span > 0 else np.zeros(3)
        self._last_t, self._last_v = t, lin
        specific = accel + self._gravity
        imu = ImuState(t, np.asarray(orn), rot.T @ np.asarray(ang), rot.T @ specific)
        return imu, GroundTruthPose(t, np.asarray(pos), np.asarray(orn))


def chassis_positions(cid: int, body: RobotBody) -> np.ndarray:
    """World positions of the three chassis centres (m), rows m1..m3."""
    links = pybullet.getLinkStates(body.body_id, body.chassis_ids, physicsClientId=cid)
    return np.array([ls[0] for ls in links])


def chassis_axes(cid: int, body: RobotBody) -> np.ndarray:
    """Unit axis (forward) of each chassis in world, rows m1..m3."""
    links = pybullet.getLinkStates(body.body_id, body.chassis_ids, physicsClientId=cid)
    return np.array([Rotation.from_quat(ls[1]).as_matrix()[:, 2] for ls in links])
