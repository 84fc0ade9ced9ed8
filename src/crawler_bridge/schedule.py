"""When the bridge loop steps (rclpy timers): the pace (:class:`~crawler_bridge.logic.Pacer`),
the lockstep handshake (:class:`~crawler_bridge.logic.Lockstep`) and the steady-clock timers
whose ticks run the cycles, rebuilt when their parameters change."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from rclpy.clock import Clock
from rclpy.node import Node
from rclpy.timer import Timer

from crawler_bridge.logic import Decision, Lockstep, Pacer

# At real_time_factor 0 one tick steps for up to this much wall time before the executor
# serves other callbacks; paced ticks step one cycle, so that subscribers on the same executor
# (rclpy takes one message per subscription per executor turn) see every state.
_BURST_S = 0.01


def make_lockstep(params: Mapping[str, Any]) -> Lockstep | None:
    """The lockstep of the bridge parameters ``params`` (None unless ``mode`` is lockstep)."""
    if params["mode"] != "lockstep":
        return None
    return Lockstep(list(params["lockstep_topics"]), params["lockstep_timeout_s"])


class LoopSchedule:
    """The stepping of ``node``'s loop: `pacer`, `lockstep` (None when free-running) and the
    timers on ``clock`` (steady), which `make_timers` creates.

    A tick calls ``cycle()`` (one step of ``dt_s`` s of backend time) while ``runnable()``
    (not paused, stopped, ended or waiting for the controllers), as the pace and the lockstep
    allow; ``on_stall()`` runs when lockstep steps without all answers. ``params`` are the
    node's live parameter values; ``now_s()`` is backend time (s).
    """

    def __init__(
        self,
        node: Node,
        params: Mapping[str, Any],
        dt_s: float,
        clock: Clock,
        now_s: Callable[[], float],
        runnable: Callable[[], bool],
        cycle: Callable[[], None],
        on_stall: Callable[[], None],
    ) -> None:
        self._node, self._params, self._dt_s, self._clock = node, params, dt_s, clock
        self._now_s, self._runnable, self._cycle, self._on_stall = now_s, runnable, cycle, on_stall
        self.pacer = Pacer(params["real_time_factor"])
        self.lockstep = make_lockstep(params)
        self._step_timer: Timer | None = None
        self._fallback_timer: Timer | None = None

    def update(self, changes: Mapping[str, Any]) -> None:
        """Follow the accepted parameter ``changes`` (already in ``params``): a new pace, a new
        lockstep (its stall count kept) and new timers."""
        if "real_time_factor" in changes:
            self.pacer = Pacer(changes["real_time_factor"])
        if {"mode", "lockstep_topics", "lockstep_timeout_s"} & changes.keys():
            old = self.lockstep
            self.lockstep = make_lockstep(self._params)
            if self.lockstep is not None and old is not None:
                self.lockstep.stalls = old.stalls
            if self.lockstep is not None:
                self.lockstep.published(self._now_s(), time.monotonic())
            self.pacer.reset()
        if {"mode", "real_time_factor", "lockstep_topics", "lockstep_timeout_s"} & changes.keys():
            self.make_timers()

    def make_timers(self) -> None:
        """(Re)create the step timer (free-running pace) and, in lockstep, the fallback timer.

        The step timer fires back to back at real_time_factor 0 (bursts of _BURST_S), else once
        per cycle's wall time (an overdue timer fires at once, so the loop catches up); in
        lockstep it runs only while no stream is awaited. The fallback timer checks the lockstep
        timeout (and the pace when rtf > 0).
        """
        for timer in (self._step_timer, self._fallback_timer):
            if timer is not None:
                timer.destroy()
        rtf = self._params["real_time_factor"]
        step_s = 0.0 if rtf == 0.0 else min(max(self._dt_s / rtf, 0.0005), 0.01)
        self._step_timer = self._node.create_timer(step_s, self.tick, clock=self._clock)
        self._fallback_timer = None
        if self.lockstep is not None:
            fallback_s = min(max(self.lockstep.timeout_s / 10.0, 0.001), 0.05)
            if rtf > 0.0:
                fallback_s = min(fallback_s, step_s)
            self._fallback_timer = self._node.create_timer(fallback_s, self.tick, clock=self._clock)
        self.sync()

    def sync(self) -> None:
        """Step timer on while stepping is possible (not while waiting for the controllers); in
        lockstep only while no stream is awaited. Nothing before `make_timers`."""
        timer = self._step_timer
        if timer is None:
            return
        free = self._runnable() and (self.lockstep is None or not self.lockstep.awaited)
        if free == timer.is_canceled():
            if free:
                timer.reset()
            else:
                timer.cancel()

    def tick(self) -> None:
        """Step as far as allowed now, then `sync`."""
        try:
            self._burst()
        finally:
            self.sync()

    def _burst(self) -> None:
        start = time.monotonic()
        wall = start
        while self._runnable() and self._node.context.ok():
            now = self._now_s()
            if not self.pacer.allowed(wall, now):
                return
            if self.lockstep is not None:
                decision = self.lockstep.decide(wall)
                if decision is Decision.WAIT:
                    return
                if decision is Decision.STALL:
                    self._node.get_logger().warning(
                        f"lockstep: no answer on {sorted(self.lockstep.absent)} within "
                        f"{self.lockstep.timeout_s} s; stepping without them until they answer",
                        throttle_duration_sec=5,
                    )
                    self._on_stall()
            self._cycle()
            wall = time.monotonic()
            if self.pacer.rtf > 0.0 or wall - start > _BURST_S:
                return
