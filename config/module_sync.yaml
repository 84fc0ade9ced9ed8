# module_sync: cmd_body (+ roll_alignment/cmd_roll) and joint_states -> module_commands.
# Speed limits are the motors' no-load speeds and the geometry is the robot's, from robot.yaml.
/**/module_sync:
  ros__parameters:
    pipe_diameter_m: 0.075        # D: roll joint rate = -(D/d) x body roll rate
    drive:
      k_track: 4.0                # 1/s, on the common-reference error
      k_couple: 8.0               # 1/s, on the lead over the other modules
      k_side: 8.0                 # 1/s, left/right chains of one module
      k_load: 50.0                # rad/s per Nm, measured efforts toward the load shares
      bend_min_sea_nm: 0.05       # bent chain: progress left free only while J2 and J3 clamp this much
      max_correction_radps: 4.0
      max_lag_rad: 0.5
    roll:
      k_track: 4.0
      k_couple: 8.0
      max_correction_radps: 4.0
      max_lag_rad: 0.5
    slip:
      effort_ratio: 0.25          # lost traction below 1/4 of the others' effort ...
      recover_ratio: 0.5          # ... grips again above 1/2 (hysteresis)
      min_total_effort_nm: 0.02
      min_share: 0.2              # no effort verdict for a module meant to carry < 0.2 x the most
      overspeed_radps: 2.0
      detect_time_s: 0.1
      recover_time_s: 0.3
    load:
      incline_deg: 90.0           # vertical pipe, module 1 up
      feedforward_fraction: 1.0   # weight component along the pipe as drive effort feed-forward
      share: [1.0, 2.0, 1.0]      # m2 is pressed by both links: N2 ≈ N1 + N3 (sim 2.5/4.9/2.4 N)
      source: online              # incline and shares from the online clamping; "params": the two above
    # online clamping (crawler_control/clamping.py, as sea_torque_controller's; load.source online)
    design_mu: 0.55
    margin: 1.2
    online:
      period_s: 0.04
      rate_nm_per_s: 0.5
    # chain bent (crawler_control/chain_bend.py: modules 1 and 3 off parallel, in a bend or a
    # branch entry): no progress sync (the walls differ in length), re-anchored once straight;
    # its online clamping's setpoints only rise, as sea_torque_controller's
    bend:
      threshold_deg: 15.0
      straight_s: 0.5
    cmd_timeout_s: 0.25
    state_timeout_s: 0.1
    roll_override_timeout_s: 0.2
