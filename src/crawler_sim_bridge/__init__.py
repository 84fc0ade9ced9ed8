"""pybullet simulation backend of the OmniCrawler: pipe worlds, the robot model, actuators.

``crawler_sim_bridge.backend.SimBackend`` implements `crawler_msgs_py.backend.Backend`
(registered as ``"sim"``); see docs/simulation.md.
"""
