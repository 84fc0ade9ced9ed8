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
    # Gearmotor (Pololu micro metal gearmotor, 298:1, HPCB 12 V class). The torque-speed line runs
    # from saturation_torque_nm at stall to no_load_speed_radps at zero torque (at the sprocket).
    gear_ratio: 297.92
    no_load_speed_radps: 12.0             # ~115 rpm: the catalog's 450 rpm at 75.81:1 scaled by the ratio
    track_mass_kg: 0.02                   # chain + lugs of one module (estimate): the track's inertia
    encoder_counts_per_motor_rev: 12      # Pololu magnetic encoder, 12 CPR on the motor shaft
    torque_constant_nm_per_a: 1.33        # at the sprocket: stall torque / stall current, 1 Nm / 0.75 A (CAN current)
    # Board velocity loop on the sprocket speed, per motor (PI, anti-windup, torque-speed limited).
    velocity_kp_nm_per_radps: 0.006
    velocity_ki_nm_per_rad: 0.06
  springs:
    # Preload convention of the paper (tau = k (theta - theta_initial)): the spring wind-up
    # in the pipe is theta_link - free_angle, with theta_link the link angle from the
    # horizontal (theta1 at J1/J4, theta2 at J2/J3).
    free_angle_deg: [90.0, 0.0, 0.0, 90.0]
    joint_torque_limit_nm: 1.0            # largest torque any of J1..J4 may be asked for
    # Paper's stiffness of J1..J4 (Nm/deg); with free_angle_deg it gives the paper's torques in
    # Ø75 mm. J2/J3 use these only when simulated as plain springs instead of SEAs.
    stiffness_nm_per_deg: [0.0096, 0.0056, 0.0042, 0.0053]
    damping_nms_per_rad: 0.001            # joint damping of the torsion springs (estimate)
    joint_encoder_counts_per_rev: 4096    # 12-bit magnetic joint encoders on J1..J4
  roll:
    # Roll actuator of each module (spins the module about its own axis): Pololu micro metal
    # gearmotor 1000:1 class, torque limited to Pololu's recommended instantaneous gearbox load.
    gear_ratio: 986.41
    no_load_speed_radps: 3.62             # ~35 rpm: 450 rpm at 75.81:1 scaled by the ratio
    saturation_torque_nm: 0.245           # 2.5 kg*cm, Pololu's upper limit for this gearbox
    encoder_counts_per_motor_rev: 12
    torque_constant_nm_per_a: 4.41        # at the output: the drive's 1.33 Nm/A x 986.41/297.92
    velocity_kp_nm_per_radps: 0.004
    velocity_ki_nm_per_rad: 0.04
  sea:
    # Series elastic actuators at J2/J3: gearmotor (output angle = motor encoder / gear_ratio) in
    # series with a torsion spring k_s. Torques and speeds at the gearbox output.
    gear_ratio: 986.41
    no_load_speed_radps: 3.62             # ~35 rpm (see roll)
    saturation_torque_nm: 1.0             # Table I motor saturation torque
    rotor_inertia_kgm2: 1.0e-8            # estimate; reflected x N^2 = 9.7e-3 kg m^2 at the output
    viscous_friction_nms_per_rad: 0.05    # gearbox, at the output (estimate)
    coulomb_friction_nm: 0.05             # gearbox, at the output (estimate)
    spring_stiffness_nm_per_rad: 1.0      # k_s
    spring_damping_nms_per_rad: 0.002
    deflection_limit_rad: 1.0             # spring travel; beyond it the sim reports a fault
    encoder_counts_per_motor_rev: 12
    torque_constant_nm_per_a: 4.41        # at the output: the drive's 1.33 Nm/A x 986.41/297.92
  control_rates:
    # The control schedule of the CAN boards (docs/can_protocol.md) and of the host on every
    # backend, the one place of these rates: the DBC's cycle times must match them (the CAN
    # backend refuses to start otherwise) and the bridge publishes the state at sea_hz (its
    # publish_rate_hz default), so the controllers run at sea_hz in sim as on the robot. The
    # sim's physics steps at its own physics_hz underneath.
    sea_hz: 200.0                         # SEA torque loop: SeaCmd, SEA motor and J2/J3 encoders (5 ms)
    drive_hz: 100.0                       # drives, roll, J1/J4 encoders, IMU (10 ms, ODrive's encoder rate)
    heartbeat_hz: 10.0                    # heartbeats and the e-stop frame (100 ms)
simulation:
  # Physics settings of the pybullet backend (crawler_sim_bridge).
  yoke_mass_kg: 0.005          # non-rolling carrier of each module (roll coupler), out of module.mass_kg
  link_radius_m: 0.005         # links drawn and given inertia as rods of this radius (no collision)
  joint_limit_deg: 90.0        # travel of J1..J4 each way from the straight chain
  collision_margin_m: 0.001    # Bullet collides convex shapes this much fat: module radii are reduced by it
  # Module collision: spheres of radius d/2 (less the margin) on the module axis, evenly from one
  # end to the other: the paper's "cascade of Omniballs". Contacts are compliant (latex-rubber
  # lugs); stiffness and damping are estimates (0.25 mm sink under a 5 N normal force).
  collision_spheres: 3
  contact_stiffness_npm: 2.0e4
  contact_damping_nspm: 110.0
  pipe_friction: 1.0           # Bullet multiplies the two bodies' coefficients: scenario mu x this
  solver_iterations: 50
  contact_erp: 0.4
  contact_breaking_threshold_m: 0.001   # Bullet keeps contact points up to this gap (default 0.02)
  encoder_velocity_window_s: 0.01   # encoder velocities = count difference over this window
  pipe:
    facets: 32                 # convex pieces around the circumference
    wall_thickness_m: 0.005
    bend_segment_deg: 5.0      # arc length of one ring of pieces in a bend
