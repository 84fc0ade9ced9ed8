# Toward the swept side branch of `t_junction_swept` (issue 13): `omnicrawler run --scenario
# t_junction_swept --duration 15 --joy-script config/joy_scripts/t_junction_branch.yaml`.
# Deadman and turbo held throughout (0.1 m/s crawl, 0.6 rad/s roll: teleop.yaml's turbo scales).
#   0.5 s   roll -90° before the junction (0.6 rad/s for 2.62 s, open loop): modules 1/3 toward
#           +y, the zig-zag plane into the branch's plane
#   3.6 s   drive 1.1 m toward the branch: module 1's front dives into the swept entry ...
#  14.6 s   stop, everything released
# Measured (docs/control.md "Through the pipe network"): the chain does NOT get through: module 2
# stays pressed on the main pipe's straight far wall and the chain wedges at the crotch after
# 0.38 m, holding (tracks spinning); kept as the reproducer.
joy_script:
  rate_hz: 50
  steps:
    - t_s: 0.0
      buttons: [deadman, turbo]
    - t_s: 0.5
      buttons: [deadman, turbo]
      axes: {roll: -1.0}
    - t_s: 3.118
      buttons: [deadman, turbo]
    - t_s: 3.6
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 14.6
