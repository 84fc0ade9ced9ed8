# Straight on past the T of `t_junction` (a sharp T cannot be turned into: a 140 mm module does
# not fit round its corner): `omnicrawler run --scenario t_junction --route
# config/routes/t_junction.yaml --duration 30`. The roll is kept (no stop at the junction).
route:
  description: along the horizontal pipe, straight on past the upward T branch at 0.95 m
  segments:
    - straight: {length_m: 0.35}                          # to 0.15 m before the branch axis
    - junction: {branch: straight, length_m: 0.3}         # across the opening
    - straight: {length_m: 0.1}                           # module 1's front 0.29 m off the end
