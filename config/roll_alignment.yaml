# roll_alignment: roll_target + imu -> roll_alignment/cmd_roll (body roll rate while engaged).
/**/roll_alignment:
  ros__parameters:
    pipe_axis: [0.0, 0.0, 0.0]    # world direction of the pipe, toward the front; 0: measured (base_link x at each start)
    k_p: 1.5                      # 1/s
    k_i: 0.3                      # 1/s^2, only within integral_zone_rad
    integral_zone_rad: 0.0873     # 5 deg
    max_rate_radps: 0.4
    max_accel_radps2: 1.0
    tolerance_rad: 0.01745        # 1 deg
    settle_rate_radps: 0.01745    # 1 deg/s
    settle_time_s: 0.3
    imu_timeout_s: 0.1
    timeout_s: 30.0
    snap_step_rad: 1.5707963267948966  # 90 deg (pi/2): the snap service (teleop's roll_snap_button) aligns to the nearest multiple
