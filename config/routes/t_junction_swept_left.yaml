# Into the swept side branch of `t_junction_swept` (the short reproducer of pipe_network_left's
# junction, ~70 s wall): `omnicrawler run --scenario t_junction_swept --route
# config/routes/t_junction_swept_left.yaml --duration 40`. The robot starts at roll 0° with
# base_link 0.5 m before the junction; the follower stops it 0.35 m before, arms the SEAs'
# branch release, rolls and traverses (docs/control.md "Taking the swept branch").
route:
  description: along the horizontal pipe and into the swept side branch at 0.95 m
  segments:
    - straight: {length_m: 0.5}                           # to the junction (0.95 m)
    # modules 1/3 toward +y: module 1 is pressed into the opening and dives into the entry
    - junction: {branch: left, roll_deg: -90.0, angle_deg: 90.0, length_m: 0.314}
    - straight: {length_m: 0.35}                          # into the branch's straight (0.7 m)
