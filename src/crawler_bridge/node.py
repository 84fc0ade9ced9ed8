"""The bridge node: exposes any :class:`~crawler_msgs_py.backend.Backend` on the contract topics.

Thin by design: the decisions live in :mod:`crawler_bridge.logic` and :mod:`crawler_bridge.safety`,
when to step (pace, lockstep, timers) in :mod:`crawler_bridge.schedule`, the publishers in
:mod:`crawler_bridge.publishers`, the e-stop and enable interfaces in
:mod:`crawler_bridge.safety_interfaces`, its own statuses in :mod:`crawler_bridge.diagnostics`,
its parameters in :mod:`crawler_bridge.params`; this node converts messages and parameters,
owns the backend's start/stop, and runs each cycle of the step loop:

    write(gated command) → advance(1 / publish_rate_hz) → read() → publish

Publishes ``/clock`` (simulated backends only), ``joint_states``, ``imu``, ``ground_truth/pose``
and ``ground_truth/contacts`` (when the backend gives them), ``robot_description`` (latched, when
the backend has one), ``e_stop_state`` (latched) and ``/diagnostics``; subscribes
``module_commands``, ``sea_commands`` and ``e_stop``; serves ``enable``, ``e_stop`` and
``reset_e_stop``. Every command is clamped to the limits of ``robot.yaml``; the robot holds
until every stream of ``arm_streams`` has commanded (a simulated robot's time stands still
until then, ``wait_for_controllers``). Its timers run on the steady clock: the
bridge is the time source and never waits on ``/clock`` itself.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import String

from crawler_bridge.diagnostics import BridgeDiagnostics
from crawler_bridge.logic import CommandGate
from crawler_bridge.params import BACKEND_SPEC, bridge_specs
from crawler_bridge.publishers import BridgePublishers
from crawler_bridge.registry import BackendFactory, load_plugin, registered_backends
from crawler_bridge.safety import CommandLimits, measured_hold
from crawler_bridge.safety_interfaces import SafetyInterfaces
from crawler_bridge.schedule import LoopSchedule
from crawler_control.params import declare
from crawler_model.config import load_robot_file
from crawler_model.params import ParamSpec
from crawler_msgs_py.backend import Backend, BackendSample
from crawler_msgs_py.diagnostics import Diagnostic, diagnostic_array
from crawler_msgs_py.errors import MalformedMessageError
from crawler_msgs_py.messages import ModuleCommand, SeaCommand, stamp_to_s
from crawler_msgs_py.names import Topics
from crawler_msgs_py.topics import TOPICS

_COMMAND_TYPES = {Topics.MODULE_COMMANDS: ModuleCommand, Topics.SEA_COMMANDS: SeaCommand}
_DIAG_CHECK_S = 0.1  # how often levels are checked for a change (wall time) ...
# ... and in backend time, so that a lockstep run sees the same transients on every run
_DIAG_CHECK_BACKEND_S = 0.01
_WAIT_REPUBLISH_S = 0.1  # while waiting for the controllers: the state again (wall time)


class BridgeNode(Node):
    """A rclpy node around a backend: ``backend`` is an instance, a factory given the parameter
    values, or None: then the ``backend`` parameter names a registered plugin, whose
    parameters are declared and whose extra interfaces are attached.

    ``backend_specs`` are extra parameters a factory needs (declared on this node too, so
    they appear in its YAML and ``ros2 param``). The node starts the backend and publishes its
    initial state (again when un-``paused``); :meth:`shutdown` commands the safe state and
    stops it; a constructor that fails after the backend was made stops it too. Remaining
    keyword arguments go to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Raises ValueError for invalid parameter values, ImportError for a backend whose
    dependencies are not installed, and whatever the factory or ``backend.start()`` raises.
    """

    def __init__(
        self,
        backend: Backend | BackendFactory | None = None,
        *,
        node_name: str = "bridge",
        backend_specs: Sequence[ParamSpec] = (),
        paused: bool = False,
        **node_kwargs: Any,
    ) -> None:
        super().__init__(node_name, **node_kwargs)
        self._detach: Callable[[], None] | None = None
        self._stopped = False
        self.backend: Backend | None = None
        self._schedule: LoopSchedule | None = None
        try:
            self._build(backend, tuple(backend_specs), paused)
        except BaseException:  # incl. SIGINT while starting: the actuators still get safe
            self.shutdown()
            raise

    def _build(
        self, backend: Backend | BackendFactory | None, specs: tuple[ParamSpec, ...], paused: bool
    ) -> None:
        if backend is None:
            name = declare(self, (BACKEND_SPEC,))["backend"]
            if name not in registered_backends():
                raise ValueError(f"backend {name!r} is not installed")
            plugin = load_plugin(name)
            backend, specs = plugin.make, specs + plugin.specs
            self._detach = plugin.attach(self)
        robot = load_robot_file().robot
        self.params: dict[str, Any] = declare(self, bridge_specs(robot) + specs, self._on_params)
        self.backend = backend if isinstance(backend, Backend) else backend(self.params)
        self._dt_s = 1.0 / self.params["publish_rate_hz"]
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._schedule = LoopSchedule(
            self,
            self.params,
            self._dt_s,
            self._steady,
            self.backend.now_s,
            self._runnable,
            self._cycle,
            self._check_diagnostics,
        )
        self.cycles = 0
        self._end_time_s: float | None = None
        self._paused = paused
        #: Called (and ended_wall_s set, monotonic s) when a cycle reaches end_time_s.
        self.on_end: Callable[[], None] | None = None
        self.ended_wall_s: float | None = None

        self._outputs = BridgePublishers(self)
        for stream, cls in _COMMAND_TYPES.items():
            spec = TOPICS[stream]
            self.create_subscription(
                spec.msg_type,
                spec.name,
                lambda msg, stream=stream, cls=cls: self._on_command(msg, stream, cls),
                spec.qos,
            )

        self.backend.start()
        self._next_diag_backend_s = self.backend.now_s() + _DIAG_CHECK_BACKEND_S
        self._health = BridgeDiagnostics(time.monotonic(), self.backend.now_s())
        self._publish_description()
        sample = self.backend.read()
        limits = CommandLimits.from_robot(robot)
        idle = self.backend.initial_command() or measured_hold(sample.state, limits)
        self._gate = CommandGate(
            self.params["command_timeout_s"],
            idle,
            arm_streams=self.params["arm_streams"],
            limits=limits,
        )
        self.safety = SafetyInterfaces(
            self, self._gate, self.backend.now_s, self._hook, self._changed
        )
        self._outputs.create(sample, self.backend.simulated)
        if not paused:
            self._publish_sample(sample)
        self._schedule.make_timers()
        self.create_timer(_DIAG_CHECK_S, self._check_diagnostics, clock=self._steady)
        self.create_timer(_WAIT_REPUBLISH_S, self._republish_while_waiting, clock=self._steady)
        self._check_diagnostics()

    # -- parameters ---------------------------------------------------------------------------

    def _on_params(self, changes: dict[str, Any]) -> None:
        self.params.update(changes)
        if "command_timeout_s" in changes:
            self._gate.timeout_s = changes["command_timeout_s"]
        self._schedule.update(changes)

    # -- inputs -------------------------------------------------------------------------------

    def _on_command(self, msg: Any, stream: str, cls: type) -> None:
        try:
            command = cls.from_msg(msg)
        except MalformedMessageError as exc:
            self._health.malformed[stream] += 1
            self.get_logger().warning(f"ignored malformed {stream}: {exc}", throttle_duration_sec=5)
            self._check_diagnostics()
            return
        waiting = self._waiting()
        clipped = self._gate.accept(command, self.backend.now_s())
        if waiting and not self._waiting():  # armed: backend time starts
            self._schedule.pacer.reset()
            self._schedule.sync()
        if clipped:
            self.get_logger().warning(
                f"{stream} clamped to the robot's limits: {', '.join(clipped)}",
                throttle_duration_sec=5,
            )
        if self._gate.has_events:
            self._changed()
        lockstep = self._schedule.lockstep
        if lockstep is not None and lockstep.answer(stream, stamp_to_s(msg.header.stamp)):
            self._schedule.tick()

    def _changed(self) -> None:
        self._log_events()
        self._check_diagnostics()

    def _hook(self, name: str, value: bool) -> None:
        self._call_backend(getattr(self.backend, name), value)

    def _call_backend(self, hook: Callable[[bool], None], value: bool) -> None:
        """A backend safety hook; its failure is a backend error, not the node's end."""
        try:
            hook(value)
        except Exception as exc:
            self._health.backend_errors += 1
            self.get_logger().error(
                f"backend {hook.__name__}({value}) failed: {exc!r}", throttle_duration_sec=5
            )
            self._check_diagnostics()

    # -- the loop -----------------------------------------------------------------------------

    def now_s(self) -> float:
        """Backend time, s."""
        return self.backend.now_s()

    @property
    def paused(self) -> bool:
        """While True the loop does not step (commands are still received)."""
        return self._paused

    @paused.setter
    def paused(self, value: bool) -> None:
        """Resuming publishes the current state again, for the controllers to answer."""
        resumed = self._paused and not value
        self._paused = bool(value)
        self._schedule.pacer.reset()
        if resumed and not self._stopped:
            self._publish_sample(self.backend.read())
        self._schedule.sync()

    @property
    def lockstep_stalls(self) -> int:
        """How often the lockstep fallback stepped without all answers (0 when free-running)."""
        lockstep = self._schedule.lockstep
        return 0 if lockstep is None else lockstep.stalls

    @property
    def end_time_s(self) -> float | None:
        """The loop stops stepping once backend time reaches this, s (None = run forever)."""
        return self._end_time_s

    @end_time_s.setter
    def end_time_s(self, value: float | None) -> None:
        self._end_time_s = value
        self._schedule.sync()

    def _ended(self) -> bool:
        end = self._end_time_s
        return end is not None and self.backend.now_s() >= end - 1e-9

    def _runnable(self) -> bool:
        """Stepping is possible: not paused, stopped, ended or waiting for the controllers."""
        return not (self._paused or self._stopped or self._ended() or self._waiting())

    def _waiting(self) -> bool:
        """A simulated backend's time stands still until the gate has first armed."""
        return (
            self.backend.simulated
            and self.params["wait_for_controllers"]
            and not self._gate.ever_armed
        )

    def _republish_while_waiting(self) -> None:
        """The current state again, for controllers started after the bridge to answer."""
        if self._waiting() and not (self._paused or self._stopped):
            self._publish_sample(self.backend.read())

    def _cycle(self) -> None:
        try:
            self.backend.write(self._gate.command(self.backend.now_s()))
            self.backend.advance(self._dt_s)
            sample = self.backend.read()
        except Exception as exc:  # a failing backend must not take the node down
            self._health.backend_errors += 1
            self.get_logger().error(
                f"backend error: {exc!r}\n{traceback.format_exc()}", throttle_duration_sec=5
            )
            self._check_diagnostics()
            return
        self.cycles += 1
        self._publish_sample(sample)
        if self._end_time_s is not None and self._ended():
            self.ended_wall_s = time.monotonic()
            if self.on_end is not None:
                self.on_end()
        if self._gate.has_events:
            self._log_events()
            self._check_diagnostics()
        elif sample.state.stamp_s >= self._next_diag_backend_s - 1e-9:
            self._check_diagnostics()
        if sample.state.stamp_s >= self._next_diag_backend_s - 1e-9:
            self._next_diag_backend_s = sample.state.stamp_s + _DIAG_CHECK_BACKEND_S

    def _publish_sample(self, sample: BackendSample) -> None:
        clock_s = self.backend.now_s() if self.backend.simulated else None
        self._outputs.publish_sample(sample, clock_s)
        lockstep = self._schedule.lockstep
        if lockstep is not None:
            lockstep.published(sample.state.stamp_s, time.monotonic())

    def _publish_description(self) -> None:
        describe = getattr(self.backend, "robot_description", None)
        urdf = describe() if callable(describe) else None
        if urdf:
            self._outputs.publish(Topics.ROBOT_DESCRIPTION, String(data=urdf))

    def _log_events(self) -> None:
        for event in self._gate.drain_events():
            self.get_logger().warning(event)

    # -- diagnostics --------------------------------------------------------------------------

    def diagnostics(self) -> list[Diagnostic]:
        """This bridge's own statuses followed by the backend's."""
        own = self._health.statuses(
            f"omnicrawler/{self.get_name()}: ",
            self._gate,
            self._schedule.lockstep,
            self._schedule.pacer,
            self.params,
            self.cycles,
            self.backend.now_s(),
            time.monotonic(),
        )
        return [*own, *self.backend.diagnostics()]

    def _check_diagnostics(self) -> None:
        """Publish /diagnostics when a level changed or the period has passed."""
        if self._stopped:
            return
        entries = self.diagnostics()
        wall = time.monotonic()
        if not self._health.due(entries, wall, self.params["diagnostics_rate_hz"]):
            return
        self._outputs.publish(
            Topics.DIAGNOSTICS,
            diagnostic_array(self.backend.now_s(), entries, self.get_namespace()),
        )
        self._health.published(entries, wall, self.backend.now_s(), self.cycles)

    # -- teardown -----------------------------------------------------------------------------

    def shutdown(self) -> None:
        """Command the safe state and stop the backend (idempotent)."""
        if self._stopped:
            return
        self._stopped = True
        if self._schedule is not None:
            self._schedule.sync()
        try:
            if self.backend is not None:
                self.backend.stop()
        except Exception as exc:
            self.get_logger().error(f"backend stop failed: {exc!r}")
        finally:
            if self._detach is not None:
                self._detach()
                self._detach = None
