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
  # --sea on: sea_torque_controller setpoints = the statics optimum's tau2, tau3 (x margin) for
  # the scenario's pipe (D, mu, incline, roll); fallback_model where model does not apply (the
  # paper model is vertical-only). module_sync's load.share = that case's normal forces. The
  # margin is the springs' 1.1: at 1.0 (the bare slip limit) the tracks slip while climbing
  # in vertical_acrylic (measured: -0.03 m instead of +0.17 m in 2 s, 0.2 m of slip).
  sea_schedule:
    model: paper
    margin: 1.1
    fallback_model: freebody
