# Vertical pipe narrowing from Ø100 mm to Ø65 mm (the ends of Table I's range) over a cone. The
# robot is config/run.yaml's (no preload of its own): with the SEAs on, all three modules pass
# the cone going up and come back down through it (test/test_diameter_step.py:
# `omnicrawler run --scenario diameter_step --joy-script config/joy_scripts/up_and_down.yaml
# --duration 21`). The spring-only robot slides down in Ø100 mm (free-body holding μ 0.71).
scenario:
  description: Vertical Ø100 mm pipe narrowing to Ø65 mm over a 40 mm cone, μ 0.7.
  friction_mu: 0.7
  pipe:
    diameter_m: 0.100
    start_m: [0.0, 0.0, 0.0]
    direction: [0.0, 0.0, 1.0]
    segments:
      - straight: {length_m: 0.9}
      - taper: {length_m: 0.04, to_diameter_m: 0.065}
      - straight: {length_m: 0.8}
  robot:
    axial_position_m: 0.45          # in the Ø100 part, module 1's top 0.16 m below the cone
    roll_deg: 0.0
