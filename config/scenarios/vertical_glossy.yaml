# The same vertical Ø75 mm pipe lined with glossy paper, μ 0.55 (the paper's Fig. 9b).
scenario:
  description: Vertical straight Ø75 mm pipe with a glossy lining, μ 0.55.
  friction_mu: 0.55
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.0]
    direction: [0.0, 0.0, 1.0]
    segments:
      - straight: {length_m: 2.0}
  robot:
    axial_position_m: 0.8
    roll_deg: 0.0
  expect:
    holds: true
    crawl_speed_mps: 0.1
    stays_in_pipe_s: 5.0            # 1 s holding + 4 s crawling at 0.1 m/s, always inside
