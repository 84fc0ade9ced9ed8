# Vertical straight acrylic pipe, Ø75 mm, μ 0.7: the paper's design case (its Fig. 9a).
scenario:
  description: Vertical straight Ø75 mm acrylic pipe, μ 0.7 (the paper's design case).
  friction_mu: 0.7
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.0]
    direction: [0.0, 0.0, 1.0]     # module 1 (forward) points up
    segments:
      - straight: {length_m: 2.0}
  robot:
    axial_position_m: 0.8           # base_link (module 2's centre) from the pipe's lower end
    roll_deg: 0.0
  expect:
    holds: true                     # drives at zero speed: drift < 1 mm over 1 s after 0.5 s
    crawl_speed_mps: 0.1            # commanded crawl speed it reaches (± 10 %)
    stays_in_pipe_s: 5.0            # 1 s holding + 4 s crawling at 0.1 m/s, always inside
