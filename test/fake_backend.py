"""Bridge test support: a fake `Backend` for tests where the physics is beside the point, and
the probe node and rig that drive a bridge over the contract topics.

The fake records what the bridge writes (with the backend time of each write) and the hooks it
calls, keeps time, and fails on request; its samples are all-zero states (plus, if asked,
constant ground truth), so a test asserts on what the bridge wrote and published, not on what a
robot did.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

import numpy as np

from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.diagnostics import Diagnostic
from crawler_msgs_py.ground_truth import ContactTruth, GroundTruthPose
from crawler_msgs_py.messages import ImuState, RobotCommand, RobotState
from crawler_msgs_py.names import Services, Topics
from crawler_msgs_py.topics import TOPICS


class Write(NamedTuple):
    t_s: float  # backend time of the write (the start of the cycle it actuates)
    command: RobotCommand


class FakeBackend(Backend):
    """Time advances by what the bridge asks; every write and hook call is recorded.

    ``initial_command`` is what :meth:`initial_command` returns (None: zero, the Backend
    default); ``diagnostics`` the entries :meth:`diagnostics` reports; ``ground_truth`` adds a
    constant IMU sample, pose and contacts to every read; ``description`` is the robot
    description (None: the backend has none). :meth:`fail` makes a method raise.
    """

    #: What every read with ``ground_truth`` carries besides the state.
    IMU = (np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 9.81]))
    POSE = (np.array([0.01, -0.02, 0.5]), np.array([0.0, 0.0, 0.0, 1.0]))
    CONTACTS = (0.25, np.array([3.0, 4.0, 5.0]), np.array([1.0, 2.0, 1.5]), np.zeros(3))

    def __init__(
        self,
        *,
        simulated: bool = True,
        initial_command: RobotCommand | None = None,
        diagnostics: Iterable[Diagnostic] = (),
        ground_truth: bool = False,
        description: str | None = None,
    ) -> None:
        self.simulated = simulated
        self._initial = initial_command
        self.backend_diagnostics = list(diagnostics)
        self.ground_truth = ground_truth
        self.description = description
        self.t_s = 0.0
        self.started = self.stopped = False
        self.writes: list[Write] = []
        self.advances: list[float] = []
        self.reads = 0
        #: Hook calls in call order: ("e_stop", latched) and ("enabled", enabled).
        self.calls: list[tuple[str, bool]] = []
        #: Names of the methods that raised on request, in call order.
        self.raised: list[str] = []
        self._failing: dict[str, list[Any]] = {}

    def fail(self, method: str, error: BaseException, times: int | None = None) -> None:
        """Make the next ``times`` calls of ``method`` (None: every call) raise ``error``."""
        self._failing[method] = [error, times]

    def _maybe_fail(self, method: str) -> None:
        failing = self._failing.get(method)
        if failing is None:
            return
        error, times = failing
        if times is not None:
            failing[1] = times - 1
            if failing[1] <= 0:
                del self._failing[method]
        self.raised.append(method)
        raise error

    # -- Backend ------------------------------------------------------------------------------

    def start(self) -> None:
        self._maybe_fail("start")
        self.started = True

    def stop(self) -> None:
        self.stopped = True

    def now_s(self) -> float:
        return self.t_s

    def advance(self, dt_s: float) -> None:
        self._maybe_fail("advance")
        self.advances.append(dt_s)
        self.t_s = round(self.t_s + dt_s, 9)  # whole nanoseconds: no drift over many cycles

    def read(self) -> BackendSample:
        self._maybe_fail("read")
        self.reads += 1
        state = RobotState.zeros(self.t_s)
        if not self.ground_truth:
            return BackendSample(state)
        return BackendSample(
            state,
            imu=ImuState(self.t_s, *self.IMU),
            pose=GroundTruthPose(self.t_s, *self.POSE),
            contacts=ContactTruth(*self.CONTACTS),
        )

    def write(self, command: RobotCommand) -> None:
        self._maybe_fail("write")
        self.writes.append(Write(self.t_s, command))

    def diagnostics(self) -> list[Diagnostic]:
        return list(self.backend_diagnostics)

    def initial_command(self) -> RobotCommand | None:
        return self._initial

    def set_e_stop(self, latched: bool) -> None:
        self.calls.append(("e_stop", latched))
        self._maybe_fail("set_e_stop")

    def set_enabled(self, enabled: bool) -> None:
        self.calls.append(("enabled", enabled))
        self._maybe_fail("set_enabled")

    def robot_description(self) -> str | None:
        return self.description

    # -- for assertions -----------------------------------------------------------------------

    @property
    def e_stops(self) -> list[bool]:
        return [v for name, v in self.calls if name == "e_stop"]

    @property
    def enables(self) -> list[bool]:
        return [v for name, v in self.calls if name == "enabled"]


# -- driving a bridge over the contract topics ----------------------------------------------------


def spin_until(executor: Any, condition: Callable[[], Any], wall_s: float) -> bool:
    """Spin ``executor`` until ``condition()`` holds or ``wall_s`` of wall time has passed."""
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.01)
    return bool(condition())


class Probe:
    """A node on the bridge's executor: records every contract topic, publishes commands."""

    def __init__(self, context: Any, executor: Any) -> None:
        import rclpy

        self.node = rclpy.create_node("probe", context=context)
        executor.add_node(self.node)
        self.msgs: dict[str, list] = {name: [] for name in TOPICS}
        self.on_state: Callable[[Any], None] | None = None
        for name, spec in TOPICS.items():
            self.node.create_subscription(
                spec.msg_type, spec.name, lambda m, n=name: self._got(n, m), spec.qos
            )
        self.pubs = {
            name: self.node.create_publisher(TOPICS[name].msg_type, name, TOPICS[name].qos)
            for name in (Topics.MODULE_COMMANDS, Topics.SEA_COMMANDS, Topics.E_STOP)
        }

    def _got(self, name: str, msg: Any) -> None:
        self.msgs[name].append(msg)
        if name == Topics.JOINT_STATES and self.on_state is not None:
            self.on_state(msg)

    def states(self) -> list[RobotState]:
        return [RobotState.from_msg(m) for m in self.msgs[Topics.JOINT_STATES]]

    def reset_e_stop(self, executor: Any, who: str) -> Any:
        """Call the bridge's ``reset_e_stop`` service naming ``who``; its response."""
        from diagnostic_msgs.srv import AddDiagnostics

        client = self.node.create_client(AddDiagnostics, Services.RESET_E_STOP)
        future = client.call_async(AddDiagnostics.Request(load_namespace=who))
        assert spin_until(executor, future.done, 5.0), "reset_e_stop did not answer"
        return future.result()

    def statuses(self, part: str, node: str = "sim_bridge") -> list[Diagnostic]:
        """Every published status of the bridge's ``part`` (watchdog, safety, inputs, loop)."""
        return [
            Diagnostic.from_msg(s)
            for arr in self.msgs[Topics.DIAGNOSTICS]
            for s in arr.status
            if s.name == f"omnicrawler/{node}: {part}"
        ]

    def last_level(self, part: str) -> Any:
        statuses = self.statuses(part)
        return statuses[-1].level if statuses else None


class BridgeRig:
    """Builds (bridge, probe, executor) triples named ``sim_bridge``, paused; reaps them all."""

    def __init__(self, context: Any) -> None:
        self.context = context
        self._made: list[tuple[Any, Probe, Any]] = []

    def make(self, backend: Any, **params: Any) -> tuple[Any, Probe, Any]:
        """The tests' figures are in cycles of 1 ms: ``publish_rate_hz`` 1 kHz unless given
        (None: the bridge's own default)."""
        params.setdefault("publish_rate_hz", 1000.0)
        params = {k: v for k, v in params.items() if v is not None}
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from crawler_bridge.node import BridgeNode

        executor = SingleThreadedExecutor(context=self.context)
        probe = Probe(self.context, executor)
        try:
            bridge = BridgeNode(
                backend,
                node_name="sim_bridge",
                context=self.context,
                parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
                paused=True,
            )
        except BaseException:
            executor.shutdown()
            probe.node.destroy_node()
            raise
        executor.add_node(bridge)
        self._made.append((bridge, probe, executor))
        assert spin_until(
            executor, lambda: bridge.count_subscribers(Topics.JOINT_STATES) >= 1, 5.0
        ), "the probe did not match the bridge"
        return bridge, probe, executor

    def close(self) -> None:
        for bridge, probe, executor in self._made:
            bridge.shutdown()
            executor.shutdown()
            bridge.destroy_node()
            probe.node.destroy_node()
        self._made.clear()
