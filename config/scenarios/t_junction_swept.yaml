# Horizontal Ø75 mm pipe with a side branch leaving through a swept entry (issue 13): the
# branch's axis leaves the main axis at 0.95 m along +x and sweeps to +y (bend r 0.2 m in the
# horizontal x-y plane, then 0.7 m straight), so the main pipe's +y wall is open over about
# 0.17 m; the main pipe runs on to 2.0 m. (t_junction's sharp upward T cannot be turned by a
# 140 mm module in a Ø75 mm pipe; docs/control.md "Through the pipe network".)
#
# The robot starts with roll 0° (modules 1/3 on the top wall, zig-zag plane vertical, across the
# branch's plane). The operator's roll before the junction (measured, config/joy_scripts/
# t_junction_*.yaml; docs/control.md "Through the pipe network"):
#   * straight on: keep roll 0°: no module presses the +y wall, the robot crosses the opening;
#   * toward the branch: roll -90° (modules 1/3 toward +y, the zig-zag plane in the branch's
#     plane): module 1's front, pressed toward wall A by J1, dives into the entry; with the SEAs
#     clamping as in a straight pipe module 2 stays on the main pipe's straight -y wall and the
#     chain wedges at the crotch, holding; with sea_torque_controller's branch release (armed
#     before the roll) it follows module 1 in (config/routes/t_junction_swept_left.yaml).
scenario:
  description: >-
    Horizontal Ø75 mm pipe, μ 0.7, with a swept side branch toward +y at 0.95 m (bend r 0.2 m
    + 0.7 m straight); main pipe 2.0 m.
  friction_mu: 0.7
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.3]
    direction: [1.0, 0.0, 0.0]
    segments:
      - straight: {length_m: 2.0}
  branches:
    - at_m: 0.95
      direction: [1.0, 0.0, 0.0]
      diameter_m: 0.075
      segments:
        - bend: {angle_deg: 90.0, radius_m: 0.2, toward: [0.0, 1.0, 0.0]}
        - straight: {length_m: 0.7}
  robot:
    axial_position_m: 0.45          # module 1's front 0.2 m before the junction
    roll_deg: 0.0
  expect:
    holds: true
    stays_in_pipe_s: 5.0
