# A teleop session for `omnicrawler run --joy-script` (format: docs/bringup.md, "Joy scripts"):
# deadman and turbo held, stick forward for 9 s (up at 0.1 m/s with teleop.yaml's turbo scale),
# 1 s at rest, stick back for 9 s (down at 0.1 m/s), then everything released. In
# diameter_step (run with --duration 21) all three modules pass the Ø100 → Ø65 mm cone going up
# and come back down through it.
joy_script:
  rate_hz: 50
  steps:
    - t_s: 0.0
      buttons: [deadman, turbo]
    - t_s: 0.5
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 9.5
      buttons: [deadman, turbo]
    - t_s: 10.5
      buttons: [deadman, turbo]
      axes: {crawl: -1.0}
    - t_s: 19.5
