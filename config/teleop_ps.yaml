# PlayStation-style pad (DualShock 4 / DualSense) as the Linux hid-playstation driver reports
# it through joy_node (stick forward / left = +1). Axes: 0 LX, 1 LY, 2 L2, 3 RX, 4 RY, 5 R2,
# 6-7 d-pad. Buttons: 0 cross, 1 circle, 2 triangle, 3 square, 4 L1, 5 R1, 6 L2, 7 R2,
# 8 share/create, 9 options, 10 PS, 11 L3, 12 R3.
/**/teleop:
  ros__parameters:
    enable_button: 4             # L1: deadman
    enable_turbo_button: 5       # R1
    axis_linear:
      x: 1                       # left stick up/down: crawl
    axis_angular:
      roll: 3                    # right stick left/right: roll about the pipe axis
    e_stop_button: 1             # circle latches the e-stop
    reset_e_stop_buttons: [8, 9] # share + options pressed together clear it
    branch_release_button: 0     # cross (deadman held): arm the SEAs' branch release (junction)
    roll_snap_button: 3          # square (deadman held): finish the roll at the nearest 90° (roll_alignment)
