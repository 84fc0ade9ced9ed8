# A teleop session for `omnicrawler run --joy-script` (format: docs/bringup.md, "Joy scripts"):
# climb at 0.1 m/s (deadman + turbo, stick forward) from 0.5 s, press the e-stop at 2.0 s while
# still climbing, then let go of everything. The robot must stay where it was stopped: the safe
# state holds it (drives at zero speed, the SEAs clamping), it never unclamps.
joy_script:
  rate_hz: 50
  steps:
    - t_s: 0.0
      buttons: [deadman, turbo]
    - t_s: 0.5
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 2.0
      buttons: [deadman, turbo, e_stop]
      axes: {crawl: 1.0}
    - t_s: 2.1
