# Through the 90° bend of `bend_90` (the robot starts at roll 0: zig-zag plane in the bend plane):
# `omnicrawler run --scenario bend_90 --route config/routes/bend_90.yaml --duration 40`.
# Lengths along the pipe's centre line, from base_link's start (0.45 m up the vertical run).
route:
  description: up the vertical run, through the 90° bend, 0.25 m into the horizontal run
  segments:
    - straight: {length_m: 0.45}                          # to the bend (s = 0.9 m)
    - bend: {angle_deg: 90.0, radius_m: 0.2, roll_deg: 0.0}  # roll about the vertical axis, ref. world x
    - straight: {length_m: 0.25}                          # module 1's front stays 0.06 m off the end
