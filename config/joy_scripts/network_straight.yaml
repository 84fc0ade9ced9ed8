# Through `pipe_network` straight on past the junction (issue 13): `omnicrawler run --scenario
# pipe_network --duration 26.5 --joy-script config/joy_scripts/network_straight.yaml`.
# The robot starts across the bend's plane (roll 90°). Deadman and turbo held throughout
# (0.1 m/s crawl, 0.6 rad/s roll: teleop.yaml's turbo scales).
#   0.5 s   climb 0.1 m: module 1's top stops ~0.06 m below the bend
#   1.5 s   stop
#   2.0 s   roll -90° (0.6 rad/s for 2.62 s, open loop): the zig-zag plane into the bend's plane
#   5.2 s   drive 1.0 m through the bend into the horizontal run; module 1's front stops ~0.1 m
#           before the junction
#  15.2 s   stop. The choice: no roll. The robot is at roll ≈ 180° (modules 1/3 on the bottom
#           wall), its zig-zag plane vertical, across the branch's plane (x-y)
#  15.7 s   drive 1.0 m straight on across the opening (base_link ends 0.64 m past the junction,
#           module 1's front ~0.1 m before the pipe's end)
#  25.7 s   stop, everything released
joy_script:
  rate_hz: 50
  steps:
    - t_s: 0.0
      buttons: [deadman, turbo]
    - t_s: 0.5
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 1.5
      buttons: [deadman, turbo]
    - t_s: 2.0
      buttons: [deadman, turbo]
      axes: {roll: -1.0}
    - t_s: 4.618
      buttons: [deadman, turbo]
    - t_s: 5.2
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 15.2
      buttons: [deadman, turbo]
    - t_s: 15.7
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 25.7
