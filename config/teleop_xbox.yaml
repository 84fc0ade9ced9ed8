# Xbox-style pad as the Linux xpad driver reports it through joy_node (ROS sign convention:
# stick forward / left = +1). Axes: 0 LX, 1 LY, 2 LT, 3 RX, 4 RY, 5 RT, 6-7 d-pad.
# Buttons: 0 A, 1 B, 2 X, 3 Y, 4 LB, 5 RB, 6 Back, 7 Start, 8 Guide, 9 LS, 10 RS.
/**/teleop:
  ros__parameters:
    enable_button: 4             # LB: deadman
    enable_turbo_button: 5       # RB
    axis_linear:
      x: 1                       # left stick up/down: crawl
    axis_angular:
      roll: 3                    # right stick left/right: roll about the pipe axis
    e_stop_button: 1             # B latches the e-stop
    reset_e_stop_buttons: [6, 7] # Back + Start pressed together clear it
    branch_release_button: 0     # A (deadman held): arm the SEAs' branch release (junction)
    roll_snap_button: 2          # X (deadman held): finish the roll at the nearest 90° (roll_alignment)
