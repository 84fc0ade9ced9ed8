# A pipe network (issue 13): vertical rise -> smooth 90° bend -> horizontal run -> junction where
# a swept side branch leaves the main pipe -> branch or straight on. Ø75 mm throughout, μ 0.7.
#
#   z ^   main pipe: (0, 0, 0) up 0.9 m, bend r 0.2 m toward +x (its plane x-z), horizontal
#     |   along +x 1.7 m; the junction at s = 1.914 m (x = 0.9 m, z = 1.1 m), 0.7 m after the
#     |   bend; the branch leaves toward +y through a swept entry (bend r 0.2 m in the
#     |   horizontal x-y plane, then 0.7 m straight), so the main pipe's +y wall is open over
#     |   about 0.17 m (a sharp T cannot be turned: a 140 mm module does not fit round the corner
#     |   of a Ø75 mm T, docs/control.md "Through the pipe network").
#
# The robot starts ACROSS the bend's plane (roll 90°: modules 1/3 toward +y): the operator stops
# before the bend and rolls the zig-zag plane into the bend's plane (roll 0°, modules 1/3
# toward +x, the bend's inner wall), drives through and along the horizontal run. There the
# robot's roll (about +x, reference world z) is about 180° (modules 1/3 on the bottom wall;
# measured 154-173° after the bend). The way at the junction is chosen by the roll before it —
# measured in the simulation (docs/control.md "Through the pipe network";
# config/joy_scripts/network_*.yaml, bench/pipe_network_joy.py, bench/swept_branch.py):
#   * straight on: keep roll ≈ 180° (or 0°: the zig-zag plane vertical, across the branch's
#     plane x-y): no module presses the +y wall where the opening is, the robot crosses it
#     (full stack, sim and can-emulated);
#   * into the branch: roll the zig-zag plane into the branch's plane, modules 1/3 toward +y
#     (roll -90°): module 1's front, pressed toward wall A by J1, dives into the swept entry.
#     With the SEAs clamping as in a straight pipe module 2 stays on the main pipe's straight
#     -y wall and the chain WEDGES at the crotch (0.17 m after the junction), holding; with
#     sea_torque_controller's branch release (armed before the roll: a firm hold, then 0 Nm as
#     module 1 turns in) module 2 follows module 1 into the branch. The route follower arms it
#     (config/routes/pipe_network_left.yaml completes); rolled +90° (module 2 toward +y) the
#     chain wedges either way.
scenario:
  description: >-
    Pipe network, Ø75 mm, μ 0.7: 0.9 m vertical rise, 90° bend (r 0.2 m) into a horizontal run,
    a swept side branch toward +y 0.7 m after the bend (bend r 0.2 m + 0.7 m), main pipe on 1.0 m.
  friction_mu: 0.7
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.0]
    direction: [0.0, 0.0, 1.0]
    segments:
      - straight: {length_m: 0.9}
      - bend: {angle_deg: 90.0, radius_m: 0.2, toward: [1.0, 0.0, 0.0]}
      - straight: {length_m: 1.7}
  branches:
    - at_m: 1.914                   # 0.9 + 0.314 (bend) + 0.7 m: x = 0.9 m, z = 1.1 m
      direction: [1.0, 0.0, 0.0]    # leaves along the main pipe ...
      diameter_m: 0.075
      segments:
        - bend: {angle_deg: 90.0, radius_m: 0.2, toward: [0.0, 1.0, 0.0]}   # ... sweeping to +y
        - straight: {length_m: 0.7}
  robot:
    axial_position_m: 0.45          # in the vertical rise, module 1's top 0.16 m below the bend
    roll_deg: 90.0                  # across the bend's plane: modules 1/3 toward +y
  expect:
    holds: true
    stays_in_pipe_s: 5.0
