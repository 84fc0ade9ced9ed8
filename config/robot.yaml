# OmniCrawler robot description: Table I of the design paper plus actuator data.
# Every number of the statics model, the URDF and the actuator models lives here (SI units).
robot:
  gravity_mps2: 9.81
  module:
    count: 3
    mass_kg: 0.150          # m_m, Table I
    length_m: 0.140         # l_1 = l_2 = l_3, Table I
    diameter_m: 0.050       # d, Table I
  link:
    count: 2
    mass_kg: 0.020          # m_l, Table I
    length_m: 0.060         # L_1 = L_2, Table I (joint axis to joint axis)
  pipe_diameter_range_m: [0.065, 0.100]   # Table I
  design_pipe_diameter_m: 0.075           # the paper's design case
  drive:
    # Two synchronous Pololu micro metal gearmotors per module drive the crawler chains.
    motors_per_module: 2
    saturation_torque_nm: 1.0             # tau_max, Table I (per motor, at the sprocket)
    sprocket_radius_m: 0.025              # d/2: the paper's traction limit 2*tau_max/(d/2)
  springs:
    # Preload convention of the paper (tau = k (theta - theta_initial)): the spring wind-up
    # in the pipe is theta_link - free_angle, with theta_link the link angle from the
    # horizontal (theta1 at J1/J4, theta2 at J2/J3).
    free_angle_deg: [90.0, 0.0, 0.0, 90.0]
    joint_torque_limit_nm: 1.0            # largest torque any of J1..J4 may be asked for
