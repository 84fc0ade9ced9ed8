# sea_torque_controller: joint_states -> sea_commands (J2/J3 torque loops).
# Hardware-derived defaults are not repeated here; they come from robot.yaml: stiffness_nm_per_rad
# (sea.spring_stiffness_nm_per_rad), max_motor_torque_nm (sea.saturation_torque_nm),
# setpoint_rate_nm_per_s (k_s x sea.no_load_speed_radps), torque_limit_nm
# (springs.joint_torque_limit_nm), deflection_limit_rad (0.9 x sea.deflection_limit_rad).
/**/sea_torque_controller:
  ros__parameters:
    deflection_offset_rad: [0.0, 0.0]
    k_p: 60.0                     # Nm/Nm
    k_i: 50.0                     # 1/s
    k_d: 1.1                      # s, on the torque-rate error
    k_ff: 1.0
    i_limit_nm: 0.3
    max_output_rate_nm_per_s: 200.0
    state_timeout_s: 0.05
    setpoint_source: online       # or "topic" (sea_setpoints) or "schedule" (the optimiser below)
    # online (crawler_control/clamping.py): tau2, tau3 re-solved from the J1/J4 spring torques,
    # joint angles (pipe diameter) and the IMU (incline, roll), sized for design_mu / margin.
    design_mu: 0.55               # the glossy lining: the least friction the robot must climb on
    margin: 1.2
    online:
      period_s: 0.04              # 25 Hz
      rate_nm_per_s: 0.5
    # chain bent (crawler_control/chain_bend.py: modules 1 and 3 off parallel, in a bend or a
    # branch entry): the online setpoints only rise until it is straight again
    bend:
      threshold_deg: 15.0
      straight_s: 0.5
    # slip-adaptive clamping (crawler_control/slip_clamping.py, online only): IMU body speed vs
    # encoder track speed; while they disagree the online setpoints are boosted (<= 0.9 x limit).
    slip:
      enabled: true
      speed_threshold_mps: 0.03
      detect_time_s: 0.03
      start_delay_s: 0.1
      distance_m: 0.003
      leak_time_s: 0.5            # s, complementary filter IMU -> encoders
      max_boost: 2.0
      boost_rate_per_s: 10.0
      hold_s: 2.0
      relax_rate_per_s: 0.1
    # branch release (crawler_control/sea_release.py, online only; ~/branch_release, armed by
    # route_follower for a swept side branch): hold hold_nm, then 0 Nm from j1 + j2 >= trigger_deg
    # (module 1 turning into the entry) until j1 + j2, past end_after_deg, falls below end_deg
    # (modules 1 and 2 in the branch); refused and ended beyond max_incline_deg of incline.
    release:
      hold_nm: [0.366, 0.275]
      trigger_deg: 10.0
      end_deg: 10.0
      end_after_deg: 30.0
      max_incline_deg: 20.0
    schedule:
      diameter_m: 0.075
      mu: 0.7
      incline_deg: 90.0
      roll_deg: 0.0
      margin: 1.0
      model: freebody
