# Through `pipe_network` into the side branch (issue 13): `omnicrawler run --scenario
# pipe_network --duration 30 --joy-script config/joy_scripts/network_branch.yaml`.
# As network_straight.yaml up to the stop before the junction (base_link ~0.33 m before it, at
# roll ≈ -170°: the horizontal run's drift); then the choice:
#  15.3 s   press the branch release button (role `branch`: branch_release_button, A / cross):
#           the SEAs hold firmly through the roll and the approach, and let go once module 1 turns into the entry (j1 + j2 through 10°)
#  15.7 s   roll +81.5° (0.6 rad/s for 2.371 s): to ≈ -90°, modules 1/3 toward +y, the zig-zag
#           plane in the branch's plane (x-y)
#  18.8 s   drive 0.15 m at 0.1 m/s, then 0.35 m at 0.05 m/s (no turbo) while module 1 turns in
#           and the chain follows (at 0.1 m/s it folds at J2), then 0.25 m at 0.1 m/s
#  29.8 s   stop, everything released: the deadman's release ends the branch release
# Measured (docs/control.md "Through the pipe network", default rates): in the branch in 3 of 4
# runs on sim and 1 of 4 on can-emulated (released at base_link x 0.773-0.776 m, the junction
# at 0.9 m; base_link ends 0.43-0.47 m along the branch, 31-64 mm of slip); the others wedge
# (holding): the open-loop roll must end within ~2° of -90°, and the drift before it varies
# from run to run.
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
    - t_s: 15.3
      buttons: [deadman, turbo, branch]   # branch_release_button (A / cross)
    - t_s: 15.5
      buttons: [deadman, turbo]
    - t_s: 15.7
      buttons: [deadman, turbo]
      axes: {roll: 1.0}
    - t_s: 18.071
      buttons: [deadman, turbo]
    - t_s: 18.8
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 20.3
      buttons: [deadman]              # 0.05 m/s while module 1 turns in and the chain follows
      axes: {crawl: 1.0}
    - t_s: 27.3
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 29.8
