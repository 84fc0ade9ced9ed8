# Straight on past the side branch of `pipe_network` (the fork's right-hand way: the branch
# leaves to the left, toward +y): `omnicrawler run --scenario pipe_network --route
# config/routes/pipe_network_right.yaml --duration 90`. Roll targets as in
# pipe_network_left.yaml.
route:
  description: up, through the 90° bend, along the horizontal run and straight on past the branch
  segments:
    - straight: {length_m: 0.45}                          # to the bend (s = 0.9 m)
    - bend: {angle_deg: 90.0, radius_m: 0.2, roll_deg: 0.0}  # zig-zag plane into the bend plane
    - straight: {length_m: 0.7}                           # to the junction (s = 1.914 m)
    # zig-zag plane vertical (modules 1/3 on the bottom wall): nothing presses the open +y wall
    - junction: {branch: straight, roll_deg: 180.0, length_m: 0.2}
    - straight: {length_m: 0.3}                           # module 1's front 0.21 m off the end
