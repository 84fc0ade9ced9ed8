# teleop: joystick -> cmd_body. Pad layout (axis/button indices) in teleop_xbox.yaml or
# teleop_ps.yaml; load one of them after this file. The defaults of the node are the Xbox layout.
/**/teleop:
  ros__parameters:
    scale_linear:
      x: 0.05                # crawl speed at full stick, m/s
    scale_linear_turbo:
      x: 0.1                 # with the turbo button held (deadman too), m/s
    scale_angular:
      roll: 0.3              # roll rate about the pipe axis at full stick, rad/s
    scale_angular_turbo:
      roll: 0.6              # rad/s
    joy_timeout_s: 0.5       # joystick silence that stops the robot; largest |clock - Joy stamp|, s
    sea_controller_node: sea_torque_controller  # read-only; its branch_release service is called
