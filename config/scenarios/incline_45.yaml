# Straight Ø75 mm pipe rising at 45° along world x, μ 0.7: the sloped case between horizontal
# and vertical (gravity both along the pipe and across it).
scenario:
  description: Straight Ø75 mm pipe inclined 45° (module 1 up the slope), μ 0.7.
  friction_mu: 0.7
  pipe:
    diameter_m: 0.075
    start_m: [0.0, 0.0, 0.3]
    direction: [0.70710678, 0.0, 0.70710678]
    segments:
      - straight: {length_m: 2.0}
  robot:
    axial_position_m: 0.8
    roll_deg: 0.0                   # module 2 at the bottom, modules 1/3 at the top
  expect:
    holds: true
    crawl_speed_mps: 0.1
    stays_in_pipe_s: 5.0            # 1 s holding + 4 s crawling at 0.1 m/s, always inside
