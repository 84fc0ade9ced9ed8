# bend_90 with the robot starting ACROSS the bend plane (roll 90°, modules 1/3 toward +y) and a
# 1.0 m horizontal run: the operator must roll the zig-zag plane into the bend plane before the
# bend (config/joy_scripts/bend_90_roll_through.yaml).
scenario:
  description: >-
    Vertical Ø75 mm pipe, 90° bend (r 0.2 m) into a 1.0 m horizontal run, μ 0.7; the robot starts
    across the bend plane.
  friction_mu: 0.7
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.0]
    direction: [0.0, 0.0, 1.0]
    segments:
      - straight: {length_m: 0.9}
      - bend: {angle_deg: 90.0, radius_m: 0.2, toward: [1.0, 0.0, 0.0]}
      - straight: {length_m: 1.0}
  robot:
    axial_position_m: 0.45          # in the vertical run, module 1's top 0.16 m below the bend
    roll_deg: 90.0                  # across the bend plane: the joints cannot follow it
  expect:
    holds: true
    stays_in_pipe_s: 5.0            # 1 s holding + 4 s crawling at 0.1 m/s, always inside
