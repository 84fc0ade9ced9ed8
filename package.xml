<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>omnicrawler</name>
  <version>0.1.0</version>
  <description>Control stack for the modular OmniCrawler in-pipe climbing robot: teleop, module
    synchronisation, roll alignment, SEA torque control, the spring-stiffness optimiser, and two
    interchangeable backends (pybullet simulation, python-can hardware driver).</description>
  <maintainer email="maintainers@omnicrawler.invalid">omnicrawler maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <!-- cantools (with its crccheck, also used for the CAN frames' CRC) and rosbags have no apt
       packages: see README (pip). Optional, for simulation
       and figures only (a robot's install runs without them): pybullet (pip extra [sim]) and
       matplotlib (python3-matplotlib, pip extra [plots]). -->

  <!-- Optional, started by launch/crawler.launch.py only where installed (else one line):
       robot_state_publisher, joy (joy:=true), rviz2 (rviz:=true). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
