# Vertical Ø75 mm pipe turning smoothly through 90° into a horizontal run (the paper's Fig. 11).
scenario:
  description: Vertical Ø75 mm pipe with a smooth 90° bend (radius 0.2 m) into a horizontal run, μ 0.7.
  friction_mu: 0.7
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.0]
    direction: [0.0, 0.0, 1.0]
    segments:
      - straight: {length_m: 0.9}
      - bend: {angle_deg: 90.0, radius_m: 0.2, toward: [1.0, 0.0, 0.0]}
      - straight: {length_m: 0.6}
  robot:
    axial_position_m: 0.45          # in the vertical run, module 1's top 0.16 m below the bend
    roll_deg: 0.0                   # zig-zag plane in the bend plane: the joints can follow it
  expect:
    holds: true
    min_advance_m: 0.35
    front_tilt_deg: 20.0            # module 1 has turned into the bend by then
    passes_bend_s: 10.0             # crawling at 0.1 m/s, base_link reaches the horizontal run
    stays_in_pipe_s: 5.0            # 1 s holding + 4 s crawling at 0.1 m/s, always inside
