# Vertical straight Ø100 mm pipe, μ 0.7: the widest pipe of Table I's range.
scenario:
  description: Vertical straight Ø100 mm pipe, μ 0.7 (the largest diameter of Table I).
  friction_mu: 0.7
  pipe:
    diameter_m: 0.100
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
