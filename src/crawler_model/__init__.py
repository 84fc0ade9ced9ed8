"""The pure model: the robot description (``robot.yaml``), scenarios and ``run.yaml``, the
chain geometry, the statics (the paper's rows and the free-body model), the spring design and
the per-node parameter schemas. numpy/scipy/pydantic only: no rclpy, no pybullet, no CAN."""
