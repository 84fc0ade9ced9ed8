"""Route follower (pure, no rclpy): sequences the stack along a route
(`crawler_model.route.Route`) from what the robot measures.

Per measurement (:meth:`RouteFollower.update`: the odometry's distance along the pipe and speed,
the IMU orientation and the pipe's direction in ``base_link`` from the chain's joint angles,
`crawler_control.odometry.pipe_direction`) it returns a :class:`RouteCommand`: the crawl speed
for ``cmd_body`` and, when the robot has stopped before a segment that needs it, one roll
request for roll_alignment (the pipe axis to measure the roll about — the axis measured here,
as the robot's axis changes with every bend — and the target).

The route coordinate is the odometry distance since :meth:`start`. On a straight the robot
crawls at ``cruise_speed_mps``; before a segment that rolls (every bend, a junction with a roll)
it slows to ``approach_speed_mps`` within ``slow_down_m`` of a stop point
``stop_before_bend_m`` before that segment, stops (|speed| below ``stop_speed_mps`` for
``stop_settle_s``), asks for the roll and waits until roll_alignment reports ``done``
(:meth:`roll_state`), then traverses the segment at ``traverse_speed_mps`` (the SEAs comply on
their own: they are torque-controlled). A bend is done when the pipe axis has turned by its
angle within ``bend_done_tolerance_deg``; a junction when its length is covered (and its turn
made). At the route's end it stops and is done.

Branch release (``branch_release``): at the stop before a junction that turns (a left or right
branch) it asks sea_torque_controller to arm its branch release
(:mod:`crawler_control.sea_release`: hold a firm clamping, then 0 Nm once module 1 turns into
the entry) — so the roll before the junction and the approach run with it — and ends it
``release_after_m`` past the junction's planned end once the junction is done, or at any hold
(a resume into that junction arms it again).

Mismatch (FAILED, the hold: speed 0): on a straight the axis turns more than
``bend_detect_deg`` off its start (a bend where none was expected); a bend or junction not done
``length_tolerance_m`` + ``length_tolerance_ratio`` × its length past its planned end (the
straight before it far longer than planned, or no bend there); a turn beyond the planned one by
more than ``bend_overturn_deg``; roll_alignment aborting or not done within
``align_timeout_s``; no measurement for ``measurement_timeout_s`` (:meth:`tick`).

Services: :meth:`start` (a new route from where the robot is, or resume after a pause),
:meth:`pause` and :meth:`cancel` (both hold; a running roll alignment is cancelled). In the held
states (paused, cancelled, failed, done) one 0 goes out and then nothing: module_sync holds at
zero speed when ``cmd_body`` goes stale, and teleop may drive again. A stamp more than
``clock_reset_s`` older than the last (or :meth:`clock_reset`: a restarted simulation, the
odometry starting again at zero) fails a running or paused route: its position is lost.

Its configuration: :mod:`crawler_control.route_config`; its states, input and output:
:mod:`crawler_control.route_io`.
"""

from __future__ import annotations

import math

import numpy as np

from crawler_control.roll_alignment import wrap_angle
from crawler_control.route_config import RouteFollowerConfig
from crawler_control.route_io import (
    ACTIVE,
    RollRequest,
    RouteCommand,
    RouteMeasurement,
    State,
)
from crawler_model.route import Route
from crawler_msgs_py.messages import roll_about_axis


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(float(np.clip(a @ b, -1.0, 1.0)))


class RouteFollower:
    """The route state machine: :meth:`start` / :meth:`pause` / :meth:`cancel`, then
    :meth:`update` per measurement, :meth:`roll_state` on each roll_alignment state and
    :meth:`tick` as the watchdog."""

    def __init__(self, config: RouteFollowerConfig, route: Route | None = None) -> None:
        self.config = config
        self.route = route
        self.state = State.IDLE
        self.error = ""
        self.index = 0  # the segment being crawled, aligned for or traversed
        self.segments_done = 0
        self.route_m = 0.0  # distance along the route
        self.turn_rad = 0.0  # the axis' turn off the reference of the current segment
        self._resume: State | None = None
        self._origin_m: float | None = None
        self._last: RouteMeasurement | None = None
        self._last_wall_s: float | None = None
        self._ref_axis: np.ndarray | None = None
        self._ref_until_m = -math.inf
        self._timer_s: float | None = None  # stop settle / alignment start
        self._roll_pending = False
        self._roll_seen_aligning = False
        self._zero_pending = False
        self._cancel_roll = False
        self._ends: list[float] = []
        self._release_index: int | None = None  # the junction whose branch release is armed
        self._release_out: bool | None = None

    # -- services ---------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """DONE or FAILED."""
        return self.state in (State.DONE, State.FAILED)

    def start(self, now_s: float, route: Route | None = None) -> tuple[bool, str]:
        """Resume after a pause, else (re)start ``route`` (default: the current one) from
        where the robot stands. Returns (accepted, message)."""
        if self.state in ACTIVE:
            return False, f"already {self.state.value}"
        if self.state is State.PAUSED and route is None:
            assert self._resume is not None
            self.state, self._resume = self._resume, None
            self._timer_s = None
            self._roll_pending = self.state is State.ALIGNING
            self._last_wall_s = now_s
            if self.state in (State.ALIGNING, State.TRAVERSING):
                self._arm_release()  # the pause ended it
            return True, f"resumed ({self.state.value}, {self._segment_label()})"
        route = route if route is not None else self.route
        if route is None:
            return False, "no route (set route_file)"
        self.route = route
        ends = np.cumsum([s.length_m for s in route.segments])
        self._ends = [float(e) for e in ends]
        self.index = self.segments_done = 0
        self.route_m, self.turn_rad, self.error = 0.0, 0.0, ""
        self._origin_m = None
        self._ref_axis, self._ref_until_m = None, -math.inf
        self._timer_s = None
        self._roll_pending = self._roll_seen_aligning = False
        self._resume = None
        self._last_wall_s = now_s
        self.state = State.CRAWLING if route.segments[0].kind == "straight" else State.STOPPING
        return True, f"started: {len(route.segments)} segments, {route.length_m:.3f} m"

    def pause(self) -> tuple[bool, str]:
        """Hold where the robot is; :meth:`start` resumes."""
        if self.state not in ACTIVE:
            return False, f"not running ({self.state.value})"
        self._resume = self.state
        self._hold(State.PAUSED)
        return True, "paused"

    def cancel(self) -> tuple[bool, str]:
        """Give the route up and hold; :meth:`start` begins it again."""
        if self.state not in (*ACTIVE, State.PAUSED):
            return False, f"not running ({self.state.value})"
        self._hold(State.CANCELLED)
        return True, "cancelled"

    def fail(self, reason: str) -> bool:
        """Stop and hold with ``reason`` (e.g. roll_alignment refused the axis). True if the
        route was running."""
        if self.state not in (*ACTIVE, State.PAUSED):
            return False
        self.error = reason
        self._hold(State.FAILED)
        return True

    def roll_state(self, phase: str, reason: str = "") -> None:
        """roll_alignment's phase (idle / aligning / done / cancelled / aborted)."""
        if self.state is not State.ALIGNING or self._roll_pending:
            return
        if phase == "aligning":
            self._roll_seen_aligning = True
        elif not self._roll_seen_aligning:
            return  # the state of an earlier alignment
        elif phase == "done":
            self.state = State.TRAVERSING
        elif phase in ("aborted", "cancelled"):
            self.fail(f"roll alignment for {self._segment_label()} {phase}: {reason}".rstrip(": "))

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation: the odometry starts again at zero, the
        robot is not where the route left it): a running or paused route fails and holds; the
        timers restart."""
        self._last, self._last_wall_s, self._timer_s = None, None, None
        self.fail(
            "the clock went back (a restarted simulation?): the position along the route is lost"
        )

    # -- the loop ---------------------------------------------------------------------------
    def tick(self, now_s: float) -> RouteCommand | None:
        """Watchdog: fails (the hold) when no measurement came for ``measurement_timeout_s``
        while the route runs; delivers a pending zero."""
        last = self._last_wall_s
        if self.state in ACTIVE and last is not None:
            if now_s < last - self.config.clock_reset_s:
                self.clock_reset()
            elif now_s - last > self.config.measurement_timeout_s:
                self.fail(f"no odometry for {now_s - last:.2f} s")
        if self._zero_pending:
            self._zero_pending = False
            return RouteCommand(
                0.0, cancel_roll=self._take_cancel(), sea_release=self._take_release()
            )
        return None

    def update(self, m: RouteMeasurement, now_s: float | None = None) -> RouteCommand:
        """One step on a measurement (``now_s``: the node clock for the watchdog, default the
        stamp)."""
        c = self.config
        last = self._last
        if last is not None and m.stamp_s < last.stamp_s - c.clock_reset_s:
            self.clock_reset()
        elif last is not None and m.stamp_s <= last.stamp_s:
            return self._output(None)
        self._last = m
        self._last_wall_s = m.stamp_s if now_s is None else now_s
        if self.state not in ACTIVE:
            return self._output(None)
        assert self.route is not None
        if self._origin_m is None:
            self._origin_m = m.distance_m
        self.route_m = m.distance_m - self._origin_m
        axis = m.axis()
        if self._ref_axis is None or self.route_m <= self._ref_until_m:
            self._ref_axis = axis
        self.turn_rad = _angle(self._ref_axis, axis)
        handler = {
            State.CRAWLING: self._crawl,
            State.STOPPING: self._stop,
            State.ALIGNING: self._align,
            State.TRAVERSING: self._traverse,
        }[self.state]
        speed = handler(m, axis)
        j = self._release_index
        if j is not None and self.index > j and self.route_m >= self._ends[j] + c.release_after_m:
            self._release_index, self._release_out = None, False
        return self._output(speed if self.state in ACTIVE else None)

    # -- states -----------------------------------------------------------------------------
    def _crawl(self, m: RouteMeasurement, _axis: np.ndarray) -> float:
        c, segs, i = self.config, self.route.segments, self.index
        if self.turn_rad > math.radians(c.bend_detect_deg):
            self.fail(
                "a bend where none was expected: the pipe turned "
                f"{math.degrees(self.turn_rad):.0f}° at {self.route_m:.3f} m on "
                f"{self._segment_label()} (planned {segs[i].length_m:.3f} m straight)"
            )
            return 0.0
        end = self._ends[i]
        last = i == len(segs) - 1
        nxt = None if last else segs[i + 1]
        if last or nxt.aligns:
            stop = end if last else max(end - c.stop_before_bend_m, self._start_m(i))
            remaining = stop - self.route_m
            if remaining <= 0.0:
                self.state, self._timer_s = State.STOPPING, None
                return 0.0
            return c.approach_speed_mps if remaining < c.slow_down_m else c.cruise_speed_mps
        if self.route_m >= end:
            self._next_segment()
            return self._speed_for(self.index)
        near = end - self.route_m < c.slow_down_m and nxt.kind != "straight"
        return min(c.traverse_speed_mps, c.cruise_speed_mps) if near else c.cruise_speed_mps

    def _stop(self, m: RouteMeasurement, _axis: np.ndarray) -> float:
        c = self.config
        if abs(m.speed_mps) > c.stop_speed_mps:
            self._timer_s = None
            return 0.0
        if self._timer_s is None:
            self._timer_s = m.stamp_s
        if m.stamp_s - self._timer_s < c.stop_settle_s:
            return 0.0
        segs, i = self.route.segments, self.index
        if segs[i].kind == "straight" and i == len(segs) - 1:
            self.segments_done = len(segs)
            self._hold(State.DONE)
            return 0.0
        if segs[i].kind == "straight":
            self._next_segment()
        self._arm_release()
        if segs[self.index].aligns:
            self.state, self._timer_s, self._roll_pending = State.ALIGNING, None, True
        else:
            self.state = State.TRAVERSING
        return 0.0

    def _align(self, m: RouteMeasurement, _axis: np.ndarray) -> float:
        c = self.config
        if self._timer_s is None:
            self._timer_s = m.stamp_s
        elif m.stamp_s - self._timer_s > c.align_timeout_s:
            label = self._segment_label()
            self.fail(f"roll alignment for {label} not done in {c.align_timeout_s} s")
        return 0.0

    def _traverse(self, m: RouteMeasurement, axis: np.ndarray) -> float:
        c, segs, i = self.config, self.route.segments, self.index
        seg = segs[i]
        entry = self._start_m(i)
        before = c.stop_before_bend_m if seg.aligns else 0.0
        budget = c.length_tolerance_m + c.length_tolerance_ratio * (seg.length_m + before)
        turned = self.turn_rad
        slack = c.bend_overturn_deg if seg.turn_rad > 0.0 else c.bend_detect_deg
        if turned > seg.turn_rad + math.radians(slack):
            self.fail(
                f"{self._segment_label()}: the pipe turned {math.degrees(turned):.0f}°, planned "
                f"{math.degrees(seg.turn_rad):.0f}°"
            )
            return 0.0
        if seg.turn_rad > 0.0:
            done = turned >= seg.turn_rad - math.radians(c.bend_done_tolerance_deg)
        else:
            done = self.route_m >= self._ends[i]
        if done:
            if i == len(segs) - 1:
                self.segments_done = len(segs)
                self._hold(State.DONE)
                return 0.0
            self._next_segment()
            if seg.turn_rad > 0.0:
                self._ref_axis, self._ref_until_m = axis, self.route_m + c.axis_settle_m
            return self._speed_for(self.index)
        if self.route_m > self._ends[i] + budget:
            self.fail(
                f"{self._segment_label()} not where planned: turned {math.degrees(turned):.0f}° of "
                f"{math.degrees(seg.turn_rad):.0f}° over {self.route_m - entry:+.3f} m past its "
                f"planned start (planned {seg.length_m:.3f} m)"
            )
            return 0.0
        return c.traverse_speed_mps

    # -- helpers ----------------------------------------------------------------------------
    def _start_m(self, i: int) -> float:
        return self._ends[i] - self.route.segments[i].length_m

    def _segment_label(self) -> str:
        if self.route is None:
            return "no segment"
        return self.route.segments[min(self.index, len(self.route.segments) - 1)].label

    def _speed_for(self, i: int) -> float:
        kind = self.route.segments[i].kind
        if kind == "straight":
            self.state = State.CRAWLING
            return self.config.cruise_speed_mps
        if self.route.segments[i].aligns:
            self.state, self._timer_s = State.STOPPING, None
            return 0.0
        self.state = State.TRAVERSING
        return self.config.traverse_speed_mps

    def _next_segment(self) -> None:
        self.index += 1
        self.segments_done = self.index

    def _hold(self, state: State) -> None:
        self._cancel_roll = self.state is State.ALIGNING and not self._roll_pending
        self._roll_pending = False
        self.state = state
        self._zero_pending = True
        if self._release_index is not None:
            self._release_index, self._release_out = None, False

    def _take_cancel(self) -> bool:
        cancel, self._cancel_roll = self._cancel_roll, False
        return cancel

    def _arm_release(self) -> None:
        """Ask for the branch release if the current segment is a junction that turns."""
        seg = self.route.segments[self.index]
        if self.config.branch_release and seg.kind == "junction" and seg.turn_rad > 0.0:
            self._release_index, self._release_out = self.index, True

    def _take_release(self) -> bool | None:
        release, self._release_out = self._release_out, None
        return release

    def _roll_request(self, m: RouteMeasurement) -> RollRequest:
        seg = self.route.segments[self.index]
        axis = m.axis()
        target = seg.roll_rad
        if target is None:
            target = roll_about_axis(m.orientation, axis) + seg.roll_offset_rad
        return RollRequest((float(axis[0]), float(axis[1]), float(axis[2])), wrap_angle(target))

    def _output(self, speed: float | None) -> RouteCommand:
        if self._zero_pending:
            self._zero_pending = False
            return RouteCommand(
                0.0, cancel_roll=self._take_cancel(), sea_release=self._take_release()
            )
        roll = None
        if self.state is State.ALIGNING and self._roll_pending and self._last is not None:
            self._roll_pending = self._roll_seen_aligning = False
            roll = self._roll_request(self._last)
        return RouteCommand(speed, roll, sea_release=self._take_release())
