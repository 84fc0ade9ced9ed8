"""The SEA setpoint scheduler (pure, no rclpy): τ2, τ3 from the statics optimiser for a given
pipe (diameter, μ, incline, roll, margin), the sea_torque_controller's ``setpoint_source:
schedule``; the online source (`crawler_control.clamping`) solves them from the robot's own
state.
"""

from __future__ import annotations

import numpy as np

from crawler_model.config import RobotParams
from crawler_model.statics import PipeCase, solve
from crawler_msgs_py.messages import SeaSetpoint


def scheduled_setpoints(
    params: RobotParams,
    diameter_m: float,
    mu: float,
    incline_deg: float = 90.0,
    roll_deg: float = 0.0,
    margin: float = 1.0,
    model: str = "freebody",
) -> SeaSetpoint:
    """J2/J3 torque setpoints (τ2, τ3 of the statics optimum × margin) for a pipe.

    Raises ValueError if the case is infeasible (with the optimiser's "needs μ ≥ ..."
    message) or invalid (GeometryError is a ValueError).
    """
    result = solve(params, PipeCase(diameter_m, mu, incline_deg, roll_deg), model, margin)
    if not result.feasible or result.torque_nm is None:
        raise ValueError(f"no SEA setpoints for D={diameter_m} m, μ={mu}: {result.message}")
    return SeaSetpoint(effort=np.array([result.torque_nm[1], result.torque_nm[2]]))
