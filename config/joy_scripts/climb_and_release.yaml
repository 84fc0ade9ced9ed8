# A teleop session for `omnicrawler run --joy-script` (format: docs/bringup.md, "Joy scripts"):
# deadman and turbo held, stick forward for 2 s (0.1 m/s with teleop.yaml's turbo scale), then
# everything released; the joystick stays connected (messages at 50 Hz) until the run ends.
joy_script:
  rate_hz: 50
  steps:
    - t_s: 0.0
      buttons: [deadman, turbo]
    - t_s: 0.5
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 2.5
