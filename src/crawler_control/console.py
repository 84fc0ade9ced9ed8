"""The controllers' console scripts (:func:`crawler_msgs_py.console.run_main`): Ctrl-C while one
is still importing exits 0, as a Ctrl-C while its node starts up."""

from crawler_msgs_py.console import run_main


def teleop() -> int:
    return run_main("crawler_control.teleop_node", 0)


def module_sync() -> int:
    return run_main("crawler_control.module_sync_node", 0)


def roll_alignment() -> int:
    return run_main("crawler_control.roll_alignment_node", 0)


def sea_torque_controller() -> int:
    return run_main("crawler_control.sea_torque_controller_node", 0)


def odometry() -> int:
    return run_main("crawler_control.odometry_node", 0)


def route_follower() -> int:
    return run_main("crawler_control.route_follower_node", 0)
