# Into the swept side branch of `t_junction_swept` (issue 13): `omnicrawler run --scenario
# t_junction_swept --duration 15 --joy-script config/joy_scripts/t_junction_branch.yaml`.
# Deadman and turbo held throughout (0.1 m/s crawl, 0.6 rad/s roll: teleop.yaml's turbo scales).
#   0.2 s   at rest, base_link 0.5 m before the junction: press the branch release button
#           (role `branch`: branch_release_button, A / cross): the SEAs hold firmly through
#           the roll and the approach, and let go once module 1 turns into the entry (j1 + j2
#           through 10°)
#   0.5 s   roll -90° before the junction (0.6 rad/s for 2.62 s, open loop): modules 1/3 toward
#           +y, the zig-zag plane into the branch's plane
#   3.6 s   drive 1.1 m into the branch
#  14.6 s   stop, everything released: the deadman's release ends the branch release
# Measured (docs/control.md "Through the pipe network", default rates): in the branch in 3 of 3
# runs (sim 2, can-emulated 1): released at base_link x 0.824 m, base_link ends 0.62-0.64 m
# along the branch, 14-29 mm of slip. Without the press it wedges at the crotch (1.45 m of slip).
joy_script:
  rate_hz: 50
  steps:
    - t_s: 0.0
      buttons: [deadman, turbo]
    - t_s: 0.2
      buttons: [deadman, turbo, branch]   # branch_release_button (A / cross)
    - t_s: 0.4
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
