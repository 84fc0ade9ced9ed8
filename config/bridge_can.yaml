# The robot profile of the bridge (on top of bridge.yaml): the real CAN bus, serviced at the
# boards' SEA loop rate (docs/can_protocol.md). Calibrate the torque estimates of your robot here.
/**/bridge:
  ros__parameters:
    backend: can
    publish_rate_hz: 200.0          # bus serviced, joint_states published, once per cycle
