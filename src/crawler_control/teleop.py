"""Joystick → body command mapping with deadman, turbo, silence timeout and a latching e-stop.

Pure (no rclpy). :class:`JoyTeleop` takes validated joystick samples and the current time and
returns what to publish. Rules:

* the deadman (``enable_button``) must be held for any motion; turbo
  (``enable_turbo_button``) only changes the scales while the deadman is held;
* releasing the deadman publishes exactly one zero command, then nothing (so another source
  may command the robot);
* joystick silence longer than ``joy_timeout_s`` while moving publishes one zero command;
* samples that are malformed (too few axes/buttons for the configured indices, NaN/inf, an
  axis outside [-1, 1] by more than :data:`AXIS_TOLERANCE`, a button other than 0 or 1),
  repeated or out of order (stamp not newer than the last accepted one) or stale (stamp more
  than ``joy_timeout_s`` away from the clock) are rejected with a reason and never refresh the
  silence timer;
* the e-stop is the bridge's latch (the one authority); teleop follows its state
  (:meth:`JoyTeleop.bridge_state`, from ``e_stop_state``). The e-stop button's press latches it
  at once here (no motion from this sample on) and asks the bridge to latch
  (:attr:`EStopRequest.LATCH`: ``true`` on ``e_stop``); until the bridge reports it latched the
  request stands, whatever older state arrives. A fresh press of the whole reset-button
  combination (not while the e-stop button is held) asks the bridge to clear it
  (:attr:`EStopRequest.RESET`: its ``reset_e_stop`` service); once the bridge has answered
  that reset, teleop withdraws its own request (:attr:`EStopRequest.WITHDRAW`: ``false`` on
  ``e_stop``, which clears nothing; until then a restarted bridge latches again from the
  request). When the bridge reports the e-stop cleared (by anyone's reset) the deadman must be
  released once before motion resumes. Teleop never asks for anything at start: a restarted
  teleop learns a latched e-stop from the bridge;
* branch release (``branch_release_button``, for a swept side branch): its press (a rising
  edge between two accepted samples) while driving is allowed (the deadman held, no e-stop)
  asks sea_torque_controller to arm its branch release (:attr:`TeleopOutput.branch_release`
  ``True``; :mod:`crawler_control.sea_release`: a firm clamping, then 0 Nm as module 1 turns
  in), so the operator presses it at the stop before the junction, before the roll into the
  branch's plane. The end of driving — the deadman released, the e-stop, joystick silence, a
  reconfiguration — ends it (``False``), as the route follower ends it at any hold; only a
  release teleop asked for and that was not refused (:meth:`JoyTeleop.release_answered`) is
  ended, so teleop never ends another node's;
* roll snap (``roll_snap_button``): its press while driving is allowed asks roll_alignment to
  finish the roll in closed loop at the nearest multiple of its ``snap_step_rad`` (90°)
  (:attr:`TeleopOutput.roll_snap` ``True``: its ``snap`` service), so an operator's rough roll
  by stick ends exactly in the plane of a bend or a branch. While it aligns, roll_alignment's
  rate replaces the roll stick. It ends when roll_alignment reports the alignment over
  (:meth:`JoyTeleop.roll_state`); the end of driving cancels it (``False``: its ``cancel``
  service), so the roll holds with the rest of the robot; like the branch release, only a snap
  teleop asked for and that was not refused (:meth:`JoyTeleop.snap_answered`) is cancelled.

Index ``-1`` means "unused" for every axis and button except the deadman, which is mandatory.
The mapping and its parameter table (:data:`TELEOP_SPECS`, the only defaults) are
:mod:`crawler_control.teleop_config`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from crawler_control.roll_alignment import Phase
from crawler_control.teleop_config import UNUSED, TeleopConfig
from crawler_msgs_py.messages import BodyCommand

#: Joy axes may exceed [-1, 1] by this much (rounding in drivers); used clipped to [-1, 1].
AXIS_TOLERANCE = 1e-3


@dataclass(frozen=True)
class JoySample:
    """One sensor_msgs/Joy: header stamp (s), axes (-1..1) and buttons (1 = pressed, 0 not)."""

    stamp_s: float
    axes: tuple[float, ...]
    buttons: tuple[int, ...]


class EStopRequest(StrEnum):
    """What teleop asks of the bridge's e-stop latch."""

    LATCH = "latch"  # publish true on e_stop
    WITHDRAW = "withdraw"  # publish false on e_stop: teleop's own request is over (clears nothing)
    RESET = "reset"  # call the bridge's reset_e_stop service


@dataclass(frozen=True)
class TeleopOutput:
    """What the node publishes after one step.

    command: a body command to publish now, or None (publish nothing);
    e_stop: the e-stop as teleop sees it (the bridge's latch, or its own request pending);
    rejected: why the input sample was rejected, or None;
    request: what to ask of the bridge's latch now, or None;
    branch_release: arm (True) or end (False) the SEAs' branch release now, or None;
    roll_snap: ask for (True) or cancel (False) roll_alignment's snap now, or None.
    """

    command: BodyCommand | None
    e_stop: bool
    rejected: str | None = None
    request: EStopRequest | None = None
    branch_release: bool | None = None
    roll_snap: bool | None = None


@dataclass
class _Asked:
    """Something teleop asked another node for at a button press (the branch release, a roll
    snap) that the end of driving ends: only if teleop asked for it and was not refused."""

    standing: bool = False  # asked for; not refused, not ended
    pending: int = 0  # requests not answered yet

    def ask(self) -> bool:
        self.standing, self.pending = True, self.pending + 1
        return True

    def answered(self, accepted: bool) -> None:
        """Refused: nothing to end — unless a newer request is still unanswered."""
        self.pending = max(0, self.pending - 1)
        if not accepted and self.pending == 0:
            self.standing = False

    def end(self) -> bool | None:
        """False (end it) if it stands, else None; it no longer stands."""
        ended = False if self.standing else None
        self.standing = False
        return ended


@dataclass
class _State:
    last_stamp_s: float = -math.inf
    last_accept_s: float | None = None
    moving: bool = False
    requested: bool = False  # teleop latched, the bridge has not reported it latched yet
    bridge_latched: bool = False  # the bridge's latch, as last reported
    announced: bool = False  # teleop's request (true) stands on e_stop
    e_stop_reason: str = ""
    rearm_needed: bool = False
    e_stop_pressed: bool = False
    combo_pressed: bool = False
    timed_out: bool = False
    rejected_count: int = 0
    branch_pressed: bool = False
    snap_pressed: bool = False
    release: _Asked = field(default_factory=_Asked)
    snap: _Asked = field(default_factory=_Asked)


class JoyTeleop:
    """Joystick teleoperation core (see the module docstring for the rules)."""

    def __init__(self, config: TeleopConfig) -> None:
        self.config = config
        self._s = _State()

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation): forget the old clock's stamps, so the
        new clock's Joy messages are accepted; the e-stop state stays. The branch release is
        forgotten (sea_torque_controller ends it at a clock reset); a roll snap stands until
        roll_alignment reports it over."""
        self._s.last_stamp_s = -math.inf
        self._s.last_accept_s = None
        self._s.release.standing = False

    # -- inspection -------------------------------------------------------------------------
    @property
    def e_stop(self) -> bool:
        """True while the bridge reports the e-stop latched or teleop's own latch request is
        pending."""
        return self._s.requested or self._s.bridge_latched

    @property
    def e_stop_reason(self) -> str:
        """Why the e-stop was latched ("" when clear)."""
        return self._s.e_stop_reason

    @property
    def moving(self) -> bool:
        """True while non-zero commands are being sent (deadman held, fresh joystick)."""
        return self._s.moving

    @property
    def branch_release(self) -> bool:
        """True while teleop's branch release stands (asked for, not refused, not ended)."""
        return self._s.release.standing

    @property
    def roll_snap(self) -> bool:
        """True while teleop's roll snap stands (asked for, not refused, not over)."""
        return self._s.snap.standing

    @property
    def timed_out(self) -> bool:
        """True after joystick silence stopped the robot, until the next accepted sample."""
        return self._s.timed_out

    @property
    def rejected_count(self) -> int:
        """Number of rejected samples since start."""
        return self._s.rejected_count

    def joy_age_s(self, now_s: float) -> float | None:
        """Seconds since the last accepted sample (None if none yet)."""
        last = self._s.last_accept_s
        return None if last is None else now_s - last

    # -- configuration ----------------------------------------------------------------------
    def reconfigure(self, config: TeleopConfig) -> TeleopOutput:
        """Swap the mapping; stops any motion (one zero command if moving) and ends teleop's
        branch release and roll snap."""
        self.config = config
        return self.stop()

    def stop(self) -> TeleopOutput:
        """Stop driving: one zero command if moving, and the end of teleop's branch release and
        roll snap; else nothing."""
        return self._stopped()

    def release_answered(self, accepted: bool) -> None:
        """sea_torque_controller answered an arm request (False also when it could not be
        asked). Refused: there is nothing of teleop's to end — unless a newer arm request is
        still unanswered."""
        self._s.release.answered(accepted)

    def snap_answered(self, accepted: bool) -> None:
        """roll_alignment answered a snap request (False also when it could not be asked), as
        :meth:`release_answered`."""
        self._s.snap.answered(accepted)

    def roll_state(self, phase: str) -> None:
        """roll_alignment's phase (``roll_alignment/state``): anything but ``aligning`` means
        an alignment is over, so teleop's snap no longer stands."""
        if phase != Phase.ALIGNING.value and self._s.snap.pending == 0:
            self._s.snap.standing = False

    # -- steps ------------------------------------------------------------------------------
    def validate(self, joy: JoySample, now_s: float) -> str | None:
        """None if ``joy`` is acceptable now, else the reason."""
        cfg = self.config
        if len(joy.axes) < cfg.axes_needed:
            return f"joy.axes: {len(joy.axes)} axes, the mapping needs {cfg.axes_needed}"
        if len(joy.buttons) < cfg.buttons_needed:
            return (
                f"joy.buttons: {len(joy.buttons)} buttons, the mapping needs {cfg.buttons_needed}"
            )
        bad = [i for i, a in enumerate(joy.axes) if not math.isfinite(a)]
        if bad:
            return f"joy.axes: non-finite value(s) at index {bad}"
        bad = [i for i, a in enumerate(joy.axes) if abs(a) > 1.0 + AXIS_TOLERANCE]
        if bad:
            return f"joy.axes: value(s) outside [-1, 1] at index {bad}"
        bad = [i for i, b in enumerate(joy.buttons) if b not in (0, 1)]
        if bad:
            return f"joy.buttons: value(s) other than 0 or 1 at index {bad}"
        if not math.isfinite(joy.stamp_s):
            return "joy.header.stamp: not finite"
        if joy.stamp_s <= self._s.last_stamp_s:
            return (
                f"joy.header.stamp: {joy.stamp_s:.3f} s is not newer than the last accepted "
                f"{self._s.last_stamp_s:.3f} s (repeated or out of order)"
            )
        if abs(now_s - joy.stamp_s) > cfg.joy_timeout_s:
            return (
                f"joy.header.stamp: {joy.stamp_s:.3f} s is {now_s - joy.stamp_s:+.3f} s from the "
                f"clock (stale; limit joy_timeout_s = {cfg.joy_timeout_s} s)"
            )
        return None

    def update(self, joy: JoySample, now_s: float) -> TeleopOutput:
        """Process one joystick sample received at ``now_s`` (s, node clock)."""
        reason = self.validate(joy, now_s)
        s, cfg = self._s, self.config
        if reason is not None:
            s.rejected_count += 1
            return TeleopOutput(None, self.e_stop, reason)
        s.last_stamp_s = joy.stamp_s
        s.last_accept_s = now_s
        s.timed_out = False

        def pressed(i: int) -> bool:
            return i != UNUSED and joy.buttons[i] == 1

        request = None
        e_stop_pressed = pressed(cfg.e_stop_button)
        combo = cfg.reset_combo
        combo_pressed = bool(combo) and all(pressed(b) for b in combo)
        if e_stop_pressed and not s.e_stop_pressed:
            request = self._latch("e-stop button")
        combo_edge = combo_pressed and not s.combo_pressed
        s.e_stop_pressed, s.combo_pressed = e_stop_pressed, combo_pressed
        branch_pressed = pressed(cfg.branch_release_button)
        branch_edge = branch_pressed and not s.branch_pressed
        snap_pressed = pressed(cfg.roll_snap_button)
        snap_edge = snap_pressed and not s.snap_pressed
        s.branch_pressed, s.snap_pressed = branch_pressed, snap_pressed
        if combo_edge and self.e_stop and not e_stop_pressed:
            request = EStopRequest.RESET

        deadman = pressed(cfg.enable_button)
        if s.rearm_needed and not deadman:
            s.rearm_needed = False
        if self.e_stop or s.rearm_needed or not deadman:
            return self._stopped(request)
        turbo = pressed(cfg.enable_turbo_button)
        lin = cfg.scale_linear_turbo_x if turbo else cfg.scale_linear_x
        rot = cfg.scale_angular_turbo_roll if turbo else cfg.scale_angular_roll

        def axis(i: int) -> float:
            return 0.0 if i == UNUSED else min(max(float(joy.axes[i]), -1.0), 1.0)

        s.moving = True
        return TeleopOutput(
            BodyCommand(lin * axis(cfg.axis_linear_x), rot * axis(cfg.axis_angular_roll)),
            self.e_stop,
            request=request,
            branch_release=s.release.ask() if branch_edge else None,
            roll_snap=s.snap.ask() if snap_edge else None,
        )

    def tick(self, now_s: float) -> TeleopOutput:
        """Periodic check: joystick silence longer than ``joy_timeout_s`` stops the robot."""
        s = self._s
        last = s.last_accept_s
        if s.moving and last is not None and now_s - last > self.config.joy_timeout_s:
            s.timed_out = True
            return self._stopped()
        return TeleopOutput(None, self.e_stop)

    def bridge_state(self, latched: bool) -> TeleopOutput:
        """The bridge reported its latch (``e_stop_state``). Latched: teleop follows it (its own
        request is answered; one zero command if moving, its branch release ended). Cleared:
        the deadman must be released once before motion resumes; a clear reported while
        teleop's request is pending is older than the request and changes nothing."""
        s, was = self._s, self.e_stop
        s.bridge_latched = latched
        if latched:
            s.requested = False
            s.e_stop_reason = s.e_stop_reason or "latched at the bridge"
        self._cleared(was)
        return self._stopped() if self.e_stop else TeleopOutput(None, self.e_stop)

    def reset_answered(self, success: bool) -> TeleopOutput:
        """The bridge answered teleop's reset request. On success teleop's own request is over:
        withdrawn (``false`` on ``e_stop``; until then a bridge restarted meanwhile latches
        again from it), and the bridge's state decides from now on."""
        s, was = self._s, self.e_stop
        request = None
        if success:
            s.requested = False
            if s.announced:
                s.announced, request = False, EStopRequest.WITHDRAW
        self._cleared(was)
        return TeleopOutput(None, self.e_stop, request=request)

    def _cleared(self, was: bool) -> None:
        """After a change from latched (``was``) to clear: the deadman must be released once."""
        if was and not self.e_stop:
            self._s.e_stop_reason, self._s.rearm_needed = "", True

    def _latch(self, reason: str) -> EStopRequest:
        s = self._s
        if not self.e_stop:
            s.e_stop_reason = reason
        s.requested = not s.bridge_latched
        s.announced = True
        return EStopRequest.LATCH

    def _stopped(self, request: EStopRequest | None = None) -> TeleopOutput:
        """The end of driving: one zero command if moving, the end of teleop's branch release
        and roll snap if they stand, and ``request``."""
        s = self._s
        command = BodyCommand() if s.moving else None
        s.moving = False
        return TeleopOutput(
            command,
            self.e_stop,
            request=request,
            branch_release=s.release.end(),
            roll_snap=s.snap.end(),
        )
