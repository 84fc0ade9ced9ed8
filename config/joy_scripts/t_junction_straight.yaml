# Straight on past the swept side branch of `t_junction_swept` (issue 13): `omnicrawler run
# --scenario t_junction_swept --duration 12 --joy-script config/joy_scripts/t_junction_straight.yaml`.
# The robot keeps roll 0° (modules 1/3 on the top wall, module 2 on the bottom: the zig-zag plane
# across the branch's plane), so no module presses the +y wall where the opening is.
# Deadman and turbo held throughout (0.1 m/s crawl).
#   0.5 s   drive 1.1 m across the opening (base_link ends 0.6 m past the junction)
#  11.5 s   stop, everything released
joy_script:
  rate_hz: 50
  steps:
    - t_s: 0.0
      buttons: [deadman, turbo]
    - t_s: 0.5
      buttons: [deadman, turbo]
      axes: {crawl: 1.0}
    - t_s: 11.5
