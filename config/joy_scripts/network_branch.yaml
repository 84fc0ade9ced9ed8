# Through `pipe_network`, trying the side branch (issue 13): `omnicrawler run --scenario
# pipe_network --duration 30 --joy-script config/joy_scripts/network_branch.yaml`.
# As network_straight.yaml up to the stop before the junction; then the choice:
#  15.7 s   roll +90° (0.6 rad/s for 2.62 s): from roll ≈ 180° to 270° = -90°, modules 1/3
#           toward +y, the zig-zag plane in the branch's plane (x-y)
#  18.8 s   drive 1.1 m toward the branch: module 1's front dives into the swept entry ...
#  29.8 s   stop, everything released
# Measured (docs/control.md "Through the pipe network"): the chain does NOT get through: module 1
# enters the branch, module 2 stays pressed on the main pipe's far wall and the chain wedges at
# the crotch where the branch's outer wall leaves the main pipe.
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
      axes: {roll: 1.0}
    - t_s: 18.318
      buttons: [deadman, turbo]
    - t_s: 18.8
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 29.8
