# route_follower: a route (config/routes/) + odom, imu, joint_states, roll_alignment/state
# -> cmd_body (crawl speed) and roll_target. Services route_follower/start, pause, cancel.
/**/route_follower:
  ros__parameters:
    route_file: ""                # a path or a name from config/routes/ ("" = none)
    cruise_speed_mps: 0.1         # on straights
    approach_speed_mps: 0.03      # within slow_down_m of a stop
    traverse_speed_mps: 0.05      # through bends and junctions
    slow_down_m: 0.08
    stop_before_bend_m: 0.35      # base_link this far before a bend: module 1 still in the straight
    stop_speed_mps: 0.005         # stopped: |speed| below this ...
    stop_settle_s: 0.3            # ... for this long
    bend_detect_deg: 25.0         # a straight turning this far = a bend where none was expected
    bend_done_tolerance_deg: 15.0 # a bend is done at its angle minus this
    bend_overturn_deg: 25.0       # turning more than planned + this fails
    axis_settle_m: 0.15           # after a turn, the next straight's axis is taken over this
    length_tolerance_m: 0.1       # a bend not done this far past its planned end fails ...
    length_tolerance_ratio: 0.3   # ... plus this fraction of its length
    align_timeout_s: 40.0
    measurement_timeout_s: 0.5    # no odometry this long while running fails (the hold)
    clock_reset_s: 1.0
    progress_rate_hz: 10.0
    branch_release: true          # arm the SEAs' branch release before a junction that turns
    release_after_m: 0.3          # ... and end it this far past the junction's planned end
    roll_alignment_node: roll_alignment
    sea_controller_node: sea_torque_controller
