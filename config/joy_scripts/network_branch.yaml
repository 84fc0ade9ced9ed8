# Through `pipe_network` into the side branch (issue 13): `omnicrawler run --scenario
# pipe_network --duration 34 --joy-script config/joy_scripts/network_branch.yaml`.
# As network_straight.yaml up to the stop before the junction (base_link ~0.33 m before it, at
# roll ≈ -170°: the horizontal run's drift, 7-26° from run to run); then the choice:
#  15.3 s   press the branch release button (role `branch`: branch_release_button, A / cross):
#           the SEAs hold firmly through the roll and the approach, and let go once module 1
#           turns into the entry (j1 + j2 rising through 10°)
#  15.7 s   roll +70° by stick (0.6 rad/s for 2.036 s): short of -90° whatever the drift
#  17.9 s   press the roll snap button (role `snap`: roll_snap_button, X / square):
#           roll_alignment finishes the roll in closed loop at the nearest quarter turn, -90°
#           (modules 1/3 toward +y, the zig-zag plane in the branch's plane x-y), within 1°
#  20.8 s   drive 0.5 m at 0.05 m/s (no turbo) from the stop, as the route follower traverses
#           a junction, while module 1 turns in and the chain follows; then 0.25 m at 0.1 m/s
#  33.3 s   stop, everything released: the deadman's release ends the branch release
# Measured (docs/control.md "Through the pipe network" and "What does not work yet", default
# rates): before the bend rule in the branch in 13 of 16 runs on sim and 12 of 15 on
# can-emulated; since it (no slip in the bend: the stop is 7 mm further along) 3 of 4 on sim
# and 0 of 5 on can-emulated, the misses folded at J2 and jammed at the crotch, holding. Where
# the timed stop falls decides it within a few mm; the route follower stops by odometry.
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
    - t_s: 17.736
      buttons: [deadman, turbo]
    - t_s: 17.9
      buttons: [deadman, turbo, snap]    # roll_snap_button (X / square): roll_alignment finishes
    - t_s: 18.1                          # the roll at the nearest quarter turn, -90°
      buttons: [deadman, turbo]
    - t_s: 20.8
      buttons: [deadman]              # 0.05 m/s (no turbo) from the stop, as the route follower
      axes: {crawl: 1.0}              # traverses a junction, while module 1 turns in
    - t_s: 30.8
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 33.3
