# Horizontal Ø75 mm pipe with an equal T branch going up (the paper's Fig. 13).
scenario:
  description: Horizontal Ø75 mm pipe with an equal Ø75 mm T branch upward at 0.95 m, μ 0.7.
  friction_mu: 0.7
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.3]
    direction: [1.0, 0.0, 0.0]
    segments:
      - straight: {length_m: 1.6}
  branches:
    - at_m: 0.95                    # branch axis meets the main axis here
      direction: [0.0, 0.0, 1.0]
      diameter_m: 0.075
      length_m: 0.4
  robot:
    axial_position_m: 0.45          # module 1's front 0.2 m before the branch opening
    roll_deg: 0.0
  expect:
    holds: true
    crawl_speed_mps: 0.1            # crawls past the branch opening
    front_contact_dip: 0.5          # module 1's normal force falls below half its peak over the opening
    stays_in_pipe_s: 5.0            # 1 s holding + 4 s crawling at 0.1 m/s, always inside
