"""The bridge and controller nodes started on their own, as separate processes would start them
(each controller on its shipped YAML alone), in one executor of a test's context; the robot's
axial position from ground truth."""

import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from crawler_bridge.node import BridgeNode
from crawler_control.module_sync_node import ModuleSyncNode
from crawler_control.sea_torque_controller_node import SeaTorqueControllerNode
from crawler_model.config import config_dir
from crawler_msgs_py.ground_truth import ContactTruth
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

#: The controllers a bridge needs to clamp and hold: (node class, its YAMLs).
CLAMPING = (
    (ModuleSyncNode, ("module_sync.yaml",)),
    (SeaTorqueControllerNode, ("sea_torque_controller.yaml",)),
)


class Stack:
    """``start_bridge`` (sim, vertical_glossy at 240 Hz, free-running at real time, unless
    overridden) and ``start_controllers``; ``run_to`` steps the bridge to a backend time."""

    def __init__(self, context):
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.nodes = []
        self.bridge = None
        self.axial = []  # (backend time s, axial m)
        self.probe = self.add(rclpy.create_node("probe", context=context))
        spec = TOPICS[Topics.GROUND_TRUTH_CONTACTS]
        self.probe.create_subscription(spec.msg_type, spec.name, self._on_contacts, spec.qos)

    def _on_contacts(self, msg):
        self.axial.append((self.bridge.now_s(), ContactTruth.from_msg(msg).axial_position_m))

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def start_bridge(self, **extra):
        params = {
            "scenario": "vertical_glossy",
            "physics_hz": 240.0,
            "publish_rate_hz": 240.0,
            "real_time_factor": 1.0,  # free-running, as the bridge runs on its own
            **extra,
        }
        self.bridge = self.add(
            BridgeNode(
                context=self.context,
                parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
                paused=True,
            )
        )

    def start_controllers(self, controllers=CLAMPING):
        """Each of ``controllers`` ((node class, YAML names)) on its YAMLs and sim time only;
        returns the nodes."""
        started = []
        for cls, files in controllers:
            args = ["--ros-args"]
            for f in files:
                args += ["--params-file", str(config_dir() / f)]
            sim_time = [Parameter("use_sim_time", value=True)]
            started.append(
                self.add(cls(context=self.context, cli_args=args, parameter_overrides=sim_time))
            )
        return started

    def discover(self, wall_s=10.0):
        """Spin until the bridge and the controllers see each other: both command topics
        published to it and ``joint_states`` subscribed by every controller (discovery under
        load takes longer than any fixed wait)."""
        bridge = self.bridge
        controllers = len(self.nodes) - 2  # all but the probe and the bridge
        end = time.monotonic() + wall_s
        while not (
            bridge.count_publishers("/module_commands") >= 1
            and bridge.count_publishers("/sea_commands") >= 1
            and bridge.count_subscribers("/joint_states") >= controllers
        ):
            assert time.monotonic() < end, "the bridge and the controllers did not discover"
            self.executor.spin_once(timeout_sec=0.01)
        self.spin(0.1)

    def spin(self, wall_s):
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def run_to(self, t_s):
        self.bridge.end_time_s = t_s
        self.bridge.paused = False
        deadline = time.monotonic() + 60.0 + 10.0 * t_s
        while self.bridge.now_s() < t_s - 1e-9:
            assert time.monotonic() < deadline, "the bridge did not reach the end"
            self.executor.spin_once(timeout_sec=0.01)
        self.spin(0.05)

    def x(self):
        return np.array([p[0] for p in self.axial]), np.array([p[1] for p in self.axial])

    def safety(self):
        return next(d for d in self.bridge.diagnostics() if d.name.endswith("safety"))

    def close(self):
        if self.bridge is not None:
            self.bridge.shutdown()
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
