# Into the swept side branch (toward +y, on the left looking along the horizontal run) of
# `pipe_network`: `omnicrawler run --scenario pipe_network --route
# config/routes/pipe_network_left.yaml --duration 90`. The robot starts across the bend plane
# (roll 90°); roll targets are about the axis the robot measures at each stop
# (crawler_msgs_py.messages.roll_about_axis: vertical axis -> reference world x, horizontal
# -> world z).
route:
  description: up, through the 90° bend, along the horizontal run and into the side branch
  segments:
    - straight: {length_m: 0.45}                          # to the bend (s = 0.9 m)
    - bend: {angle_deg: 90.0, radius_m: 0.2, roll_deg: 0.0}  # zig-zag plane into the bend plane
    - straight: {length_m: 0.7}                           # to the junction (s = 1.914 m)
    # modules 1/3 toward +y: module 1 is pressed into the opening and dives into the entry
    - junction: {branch: left, roll_deg: -90.0, angle_deg: 90.0, length_m: 0.314}
    - straight: {length_m: 0.35}                          # into the branch's straight (0.7 m)
