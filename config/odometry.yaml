# odometry: joint_states + imu -> odom (nav_msgs/Odometry, odom -> base_link), odom/distance.
# The sprocket radius and the geometry are the robot's, from robot.yaml.
/**/odometry:
  ros__parameters:
    publish_rate_hz: 50.0         # odom, odom/distance, /tf; every joint-state sample is integrated
    slip:
      speed_tolerance_mps: 0.02   # a module this far from the modules' median speed is left out
    sigma:
      distance_fraction: 0.02     # 1 sigma per metre travelled while all modules grip
      slip_fraction: 0.1          # ... while a module is left out
      orientation_rad: 0.01       # IMU orientation, and the heading across the path
      speed_mps: 0.005
      angular_velocity_radps: 0.01
    imu_timeout_s: 0.1
