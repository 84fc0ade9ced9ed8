# The operator's pass of a 90° bend (issue 13) in `pipe_bend_across` (the robot starts across the
# bend plane): `omnicrawler run --scenario pipe_bend_across --duration 16 --joy-script
# config/joy_scripts/bend_90_roll_through.yaml`. Deadman and turbo held throughout (0.1 m/s
# crawl, 0.6 rad/s roll with teleop.yaml's turbo scales).
#   0.5 s   climb 0.1 m: module 1's top stops ~0.06 m below the bend
#   1.5 s   stop
#   2.0 s   roll -90° (0.6 rad/s for 2.62 s, open loop as an operator on the stick): the zig-zag
#           plane into the bend plane, modules 1/3 toward the bend's inner wall
#   5.2 s   drive through the bend and on along the horizontal run (1.0 m in 10 s)
#  15.2 s   stop before the pipe's end, everything released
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
