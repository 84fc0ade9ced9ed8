"""route_follower node: a route file + ``odom`` / ``odom/distance`` + ``imu`` + ``joint_states``
+ ``roll_alignment/state`` → ``cmd_body`` and ``roll_target``.

Thin shell around :class:`crawler_control.route_follower.RouteFollower`. Each ``odom/distance``
sample (with the ``odom`` speed of the same cycle, the newest IMU orientation and the pipe's
direction from the newest joint angles, `crawler_control.odometry.pipe_direction`) is one
update; its crawl speed goes out on ``cmd_body``. A roll request first sets roll_alignment's
``pipe_axis`` to the axis measured there (``<roll_alignment_node>/set_parameters``: the axis
turns with every bend), then publishes the latched ``roll_target``; roll_alignment's latched
``roll_alignment/state`` says when it is done. The branch release (armed at the stop before a
junction that turns, ended past it or at any hold) is asked of
``<sea_controller_node>/branch_release`` (std_srvs/SetBool). Services
``route_follower/start``, ``pause`` and ``cancel`` (std_srvs/Trigger); the progress on the
latched ``route_follower/progress`` (diagnostic_msgs/DiagnosticStatus) at ``progress_rate_hz``
and on every change of state, and on ``/diagnostics``. An e-stop (the bridge's
``e_stop_state``) pauses a running route; start refuses while it is latched. The parameters
are :data:`crawler_control.route_config.ROUTE_FOLLOWER_SPECS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from crawler_control.asking_client import BranchReleaseClient
from crawler_control.controller_node import ControllerNode
from crawler_control.node_runtime import spin_node
from crawler_control.odometry import pipe_direction
from crawler_control.route_config import ROUTE_FOLLOWER_SPECS, RouteFollowerConfig
from crawler_control.route_follower import RouteFollower
from crawler_control.route_io import ACTIVE, RollRequest, RouteCommand, RouteMeasurement, State
from crawler_model.params import ParamSpec
from crawler_model.route import Route, load_route
from crawler_msgs_py.diagnostics import Diagnostic, Level
from crawler_msgs_py.messages import BodyCommand, RobotState
from crawler_msgs_py.names import Services, Topics
from crawler_msgs_py.odometry import OdometryState

_WATCHDOG_S = 0.1


def _load(route_file: str) -> Route | None:
    """The route of ``route_file`` (None for ""). Raises RouteError (a ValueError)."""
    return load_route(route_file) if route_file else None


class RouteFollowerNode(ControllerNode):
    """The route_follower node. Keyword arguments go to :class:`ControllerNode`."""

    def __init__(self, *, node_name: str = "route_follower", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        self.route = _load(self.config.route_file)
        self.core = RouteFollower(self.config)
        self.e_stop = False
        #: Called when the route is done or has failed (the bringup ends its run there).
        self.on_finished: Callable[[], None] | None = None
        self._odom: OdometryState | None = None
        self._orientation: tuple[float, float, float, float] | None = None
        self._joints: Any = None
        self._reported = self.core.state
        self._next_progress_s = -math.inf
        self._cmd_pub = self.publisher(Topics.BODY_COMMAND)
        self._target_pub = self.publisher(Topics.ROLL_TARGET)
        self._progress_pub = self.publisher(Topics.ROUTE_PROGRESS)
        roll_node = self.config.roll_alignment_node
        self._set_params = self.create_client(SetParameters, f"{roll_node}/set_parameters")
        self._roll_cancel = self.create_client(Trigger, Services.ROLL_CANCEL)
        self._release = BranchReleaseClient(self, self.config.sea_controller_node)
        self.subscribe(
            {
                Topics.ODOM: self._on_odom,
                Topics.ODOM_DISTANCE: self._on_distance,
                Topics.IMU: self._on_imu,
                Topics.JOINT_STATES: self._on_joints,
                Topics.ROLL_STATE: self._on_roll_state,
                Topics.E_STOP_STATE: self._on_e_stop,
            }
        )
        for name, call in (
            (Services.ROUTE_START, self.start),
            (Services.ROUTE_PAUSE, self.core.pause),
            (Services.ROUTE_CANCEL, self.core.cancel),
        ):
            self.create_service(Trigger, name, self._trigger(call))
        self.start_watchdog(_WATCHDOG_S, self._emit)
        self._publish_progress()

    def parameter_specs(self) -> Sequence[ParamSpec]:
        return ROUTE_FOLLOWER_SPECS

    def make_config(self, values: dict[str, Any]) -> RouteFollowerConfig:
        config = RouteFollowerConfig.from_params(values)
        _load(config.route_file)  # a bad file refuses the parameter
        return config

    def clock_reset(self) -> None:
        """A restarted simulation: the route's position is lost (the core fails and holds)."""
        self.core.clock_reset()
        self._odom, self._next_progress_s = None, -math.inf
        self._emit(self.core.tick(self.now_s()))

    def apply_config(self, config: RouteFollowerConfig) -> None:
        self.core.config = config
        self.route = _load(config.route_file)  # taken at the next start

    def start(self) -> tuple[bool, str]:
        """Start the route (or resume a paused one): what the start service does."""
        if self.e_stop:
            return False, "e-stop latched"
        paused = self.core.state is State.PAUSED
        ok, message = self.core.start(self.now_s(), None if paused else self.route)
        self._emit(None)
        return ok, message

    def diagnostics(self) -> list[Diagnostic]:
        core = self.core
        values = self._progress_values()
        values["malformed"] = str(self.malformed_count)
        if core.state is State.FAILED:
            return [self.status("route", Level.ERROR, f"failed: {core.error}", **values)]
        if core.state in (State.PAUSED, State.CANCELLED):
            return [self.status("route", Level.WARN, core.state.value, **values)]
        return [self.status("route", Level.OK, core.state.value, **values)]

    def publish_safe_state(self) -> None:
        if self.core.state in ACTIVE:
            self._cmd_pub.publish(BodyCommand(0.0).to_msg())

    # -- callbacks ----------------------------------------------------------------------------
    def _trigger(self, call: Any) -> Any:
        def serve(_request: Trigger.Request, response: Trigger.Response) -> Any:
            response.success, response.message = call()
            self.get_logger().info(f"{response.message}")
            self._emit(self.core.tick(self.now_s()))
            return response

        return serve

    def _on_e_stop(self, msg: Any) -> None:
        self.e_stop = bool(msg.data)
        if self.e_stop and self.core.state in ACTIVE:
            self.core.pause()
            self.get_logger().warning("route paused: e-stop latched (start resumes)")
            self._emit(self.core.tick(self.now_s()))

    def _on_odom(self, msg: Any) -> None:
        self._odom = self.accept(Topics.ODOM, lambda: OdometryState.from_msg(msg))

    def _on_imu(self, msg: Any) -> None:
        o = msg.orientation
        self._orientation = (o.x, o.y, o.z, o.w)

    def _on_joints(self, msg: Any) -> None:
        self._joints = msg  # parsed only when used (at the odometry's rate)

    def _on_roll_state(self, msg: Any) -> None:
        phase, _, reason = str(msg.data).partition(":")
        self.core.roll_state(phase.strip(), reason.strip())
        self._emit(None)

    def _on_distance(self, msg: Any) -> None:
        odom, orientation = self._odom, self._orientation
        if odom is None or orientation is None or not math.isfinite(msg.data):
            return
        direction = (1.0, 0.0, 0.0)
        if self._joints is not None:
            state = self.accept(Topics.JOINT_STATES, lambda: RobotState.from_msg(self._joints))
            if state is not None:
                direction = tuple(pipe_direction(self.robot, state).tolist())
        v = odom.linear_velocity
        speed = math.copysign(float(np.linalg.norm(v)), float(v[0]))
        measurement = RouteMeasurement(odom.stamp_s, float(msg.data), speed, orientation, direction)
        self._emit(self.core.update(measurement, self.now_s()))

    # -- outputs ------------------------------------------------------------------------------
    def _emit(self, out: RouteCommand | None) -> None:
        if out is not None:
            if out.crawl_speed_mps is not None:
                self._cmd_pub.publish(BodyCommand(out.crawl_speed_mps).to_msg())
            if out.cancel_roll and self._roll_cancel.service_is_ready():
                self._roll_cancel.call_async(Trigger.Request())
            if out.roll is not None:
                self._request_roll(out.roll)
            if out.sea_release is not None:
                self._release.request(out.sea_release)
        core = self.core
        changed = core.state is not self._reported
        if changed:
            self._reported = core.state
            self.publish_diagnostics()  # at once: an ERROR must not wait for the periodic check
            if core.state is State.FAILED:
                self.get_logger().error(f"route failed, holding: {core.error}")
            elif core.state is State.DONE:
                self.get_logger().info(f"route done at {core.route_m:.3f} m")
            if core.finished and self.on_finished is not None:
                self.on_finished()
        stamp = self._odom.stamp_s if self._odom is not None else 0.0
        if changed or stamp >= self._next_progress_s:
            self._next_progress_s = stamp + 1.0 / self.config.progress_rate_hz
            self._publish_progress()

    def _request_roll(self, roll: RollRequest) -> None:
        """pipe_axis first (roll_alignment measures the roll about it), then the target."""
        if not self._set_params.service_is_ready():
            self.core.fail(f"{self._set_params.srv_name} is not available")
            self._emit(self.core.tick(self.now_s()))
            return
        axis = Parameter("pipe_axis", Parameter.Type.DOUBLE_ARRAY, list(roll.axis))
        request = SetParameters.Request(parameters=[axis.to_parameter_msg()])

        def done(future: Any) -> None:
            result = future.result()
            ok = result is not None and result.results and result.results[0].successful
            if not ok:
                reason = result.results[0].reason if result is not None and result.results else ""
                self.core.fail(f"roll_alignment refused pipe_axis {list(roll.axis)}: {reason}")
                self._emit(self.core.tick(self.now_s()))
                return
            if self.core.state is State.ALIGNING:
                self._target_pub.publish(Float64(data=float(roll.target_rad)))
                self.get_logger().info(
                    f"rolling to {math.degrees(roll.target_rad):.1f}° about "
                    f"[{', '.join(f'{a:.3f}' for a in roll.axis)}] for "
                    f"{self._progress_values()['segment_label']}"
                )

        self._set_params.call_async(request).add_done_callback(done)

    def _progress_values(self) -> dict[str, str]:
        core = self.core
        route = core.route if core.route is not None else self.route
        segments = 0 if route is None else len(route.segments)
        label = "" if route is None else route.segments[min(core.index, segments - 1)].label
        return {
            "state": core.state.value,
            "segment": str(core.index),
            "segment_label": label,
            "segments": str(segments),
            "segments_done": str(core.segments_done),
            "route_m": f"{core.route_m:.4f}",
            "route_length_m": "0" if route is None else f"{route.length_m:.4f}",
            "turn_deg": f"{math.degrees(core.turn_rad):.1f}",
            "error": core.error,
        }

    def _publish_progress(self) -> None:
        entry = self.diagnostics()[0]
        self._progress_pub.publish(entry.to_msg())


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ros2 run omnicrawler route_follower``."""
    return spin_node(lambda: RouteFollowerNode(), argv)
