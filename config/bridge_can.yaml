# The robot profile of the bridge (on top of bridge.yaml): the real CAN bus, serviced at the
# boards' SEA loop rate (publish_rate_hz's default, robot.yaml control_rates). Calibrate the
# torque estimates of your robot here.
/**/bridge:
  ros__parameters:
    backend: can
