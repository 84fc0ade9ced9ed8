# Vertical pipe narrowing from Ø100 mm to Ø65 mm (the ends of Table I's range) over a cone.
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
    # The paper's springs wound for Ø100 do not hold here (the free-body model's holding μ of
    # those torques is 0.71); preload with the paper model's torques for Ø100 instead.
    preload_from: {model: paper, mu: 0.7, margin: 1.2}
  expect:
    holds: true
    min_advance_m: 0.35             # module 1 gets through the cone into Ø65 mm (module 2 then stalls)
    stays_in_pipe_s: 5.0            # 1 s holding + 4 s crawling at 0.1 m/s, always inside
