# omnicrawler run (the one-process bringup, docs/bringup.md "How a run is set up"): how the
# simulated robot is built and how the controllers are scheduled for the scenario's pipe. The
# nodes' own parameters come from their YAMLs; the pipe-dependent ones are set from the scenario.
run:
  # Torsion springs J1/J4 (and J2/J3 with --sea off): the statics optimum of this case in a
  # vertical pipe of robot.design_pipe_diameter_m, stiffness k = tau / wind-up as in the paper;
  # other pipe diameters wind them up differently. A scenario's robot.preload_from replaces it.
  springs:
    model: paper
    mu: 0.7
    margin: 1.1
  # The per-pipe schedule of the pure closed-loop experiments (crawler_bringup.closed_loop,
  # sea_torque_controller setpoint_source: schedule): the statics optimum's tau2, tau3 (x margin)
  # for a given pipe; fallback_model where model does not apply (the paper model is
  # vertical-only). At margin 1.0 (the bare slip limit) the tracks slipped while climbing in
  # vertical_acrylic (measured: -0.03 m instead of +0.17 m in 2 s, 0.2 m of slip).
  sea_schedule:
    model: paper
    margin: 1.1
    fallback_model: freebody
  # --sea on: sea_torque_controller setpoint_source: online (docs/control.md "Online clamping"):
  # tau2, tau3 re-solved from the robot's J1/J4 spring torques, joint angles and IMU for an
  # ASSUMED friction design_mu / margin (the pipe's true mu is never used; --design-mu overrides
  # design_mu). 0.55: the glossy lining, the least friction the robot is specified to climb on,
  # so one setting holds in every specified pipe (a higher mu only adds margin). module_sync's
  # load.share = the design case's normal forces. The run is refused (exit 1, "infeasible: ...")
  # where no J2/J3 torque within the SEA limit holds the design case.
  # margin 1.2 (sized for mu 0.458): at 1.1 the tracks slipped 11.8 mm climbing vertical_glossy
  # (5.7 s, 240 Hz), at 1.2 7 mm.
  sea_online:
    design_mu: 0.55
    margin: 1.2
