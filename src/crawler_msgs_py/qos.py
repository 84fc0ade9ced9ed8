"""QoS profiles of the contract.

- sensor data (joint states, IMU, ground truth): best effort, keep last 5 — a late sample is
  worth less than the next one;
- commands: reliable, keep last 10 — the newest command matters and it must arrive; a queue
  rather than one slot, so that a malformed message from elsewhere (rejected) cannot overwrite a
  controller's valid command before the bridge takes it (bench/faults.py, malformed rows);
- latched (e-stop state, SEA setpoints, robot description): reliable, keep last 1, transient
  local — a node that starts late gets the last value;
- diagnostics: reliable, keep last 10;
- clock: best effort, keep last 1 (what rclpy's time source subscribes with).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

SENSOR = qos_profile_sensor_data
COMMAND = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
DIAGNOSTICS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
