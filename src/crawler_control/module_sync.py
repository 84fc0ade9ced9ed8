"""Body command → synchronised per-module drive and roll commands (pure, no rclpy).

Drive: the three modules are tied together by the links, so they must advance the same
distance. Each module's progress is the mean sprocket angle of its two chains. A cross-coupled
loop (`crawler_control.drive_sync.CrossCoupledSync`) makes every module track a common
reference — the integral of the commanded sprocket rate — and, with a second gain, the mean
progress of the other modules: a module that falls behind slows the others down instead of
being dragged through the links. Inside a module the left/right chains are held together the
same way. Not while the chain is bent (`crawler_control.chain_bend`: a bend or a branch entry):
there the walls the modules run on differ in length, so their track progress must differ, and
holding it equal made the module with the least grip slip the difference (61 mm through
``bend_90``). The modules then share one correction, of their mean progress against the
reference, the load balancing splits the load, and the progress differences are accepted
(re-anchored at every sample) — as long as the SEAs clamp (J2 and J3 efforts both at least
``bend_min_sea_nm``). Released (the branch release puts them at 0 Nm while module 1 turns into
a side branch) nothing but the drives holds the chain's shape: left free there, modules 2 and 3
overran module 1 and folded the chain at J2 (90°) in the entry of ``pipe_network``'s branch.

Tilt: the loop holds the modules' *axial* progress together. A module tilted by α to the pipe
axis (module 2 sat 10° off it after ``bend_90``: only one end on the wall) moves its track over
the wall at cos α of the chain's axial speed, so its track travel counts 1 / cos α axially and its
rate command is cos α of the axial one; at equal track speeds it slipped 1.5 % of the travel
(18 mm over the 1 m after ``pipe_network``'s bend). The angles come from the J1..J4 encoders in
a straight pipe (`crawler_control.odometry.axial_cos`: the axis through modules 1 and 3);
in a bent chain there is no such axis and the progress is free anyway (above).

Traction: `crawler_control.drive_sync.TractionMonitor` flags a module whose drive effort is far
below the others' (no wall force to push against: lifted off at a junction, or on the singular
line) or whose sprockets spin clearly faster than the others' (slipping). A flagged module
leaves the synchronisation (its encoders no longer measure the robot's progress), runs
open-loop at the reference rate so that it grips again without a jerk, and its share of the
load feed-forward moves to the others. When it grips again, its encoder offset is re-anchored
to the others.

Roll: all three roll actuators turn in sync (a second `CrossCoupledSync` on the roll
encoders) at ``roll_joint_per_body_rate(D, d)`` times the body roll rate. While the roll
aligner is engaged (:meth:`ModuleSync.set_roll_override` fresh within
``roll_override_timeout_s``) its rate replaces the roll part of the body command.

Sign convention: a positive sprocket rate of every drive crawls toward module 1, a positive
roll joint rate turns the module counter-clockwise about base_link +x relative to its link.

The configuration, :class:`crawler_control.module_sync_config.ModuleSyncConfig`, and the node's
parameter table are in `crawler_control.module_sync_config`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from crawler_control.chain_bend import BendDetector
from crawler_control.drive_sync import CrossCoupledSync, TractionMonitor
from crawler_control.floats import ordered_sum
from crawler_control.module_sync_config import ModuleSyncConfig, roll_joint_per_body_rate
from crawler_control.odometry import axial_cos
from crawler_msgs_py.messages import BodyCommand, ModuleCommand, RobotState
from crawler_msgs_py.names import ALL_JOINTS, MODULE_ACTUATORS, MODULES, ROLL_JOINTS, SEA_JOINTS

_N = len(MODULES)
# per module m1..m3: index into ModuleCommand arrays, and into RobotState arrays
_LEFT = [MODULE_ACTUATORS.index(f"{m}_drive_left") for m in MODULES]
_RIGHT = [MODULE_ACTUATORS.index(f"{m}_drive_right") for m in MODULES]
#: per module, the (left, right) drive into RobotState arrays
_STATE_SIDES = tuple(
    (ALL_JOINTS.index(f"{m}_drive_left"), ALL_JOINTS.index(f"{m}_drive_right")) for m in MODULES
)
_STATE_ROLL = [ALL_JOINTS.index(j) for j in ROLL_JOINTS]
_STATE_SEA = [ALL_JOINTS.index(j) for j in SEA_JOINTS]
_ROLL = [MODULE_ACTUATORS.index(j) for j in ROLL_JOINTS]  # into ModuleCommand arrays
_ALL_ACTIVE = (True,) * _N


@dataclass(frozen=True)
class SyncStatus:
    """For diagnostics: why the output is the hold (None = running), which modules grip,
    who owns the roll channel, the drive (axial) / roll progress spreads (rad), whether the
    chain is bent (the drives' progress free while the SEAs clamp) and the angle between
    modules 1 and 3 (rad)."""

    safe_reason: str | None
    traction: tuple[bool, ...]
    roll_owner: str
    drive_spread_rad: float
    roll_spread_rad: float
    bent: bool
    chain_bend_rad: float


class ModuleSync:
    """Synchronised module controller: ``update(state, now_s) -> ModuleCommand``."""

    def __init__(self, config: ModuleSyncConfig) -> None:
        self.config = config
        self._drive = CrossCoupledSync(_N, config.drive)
        self._roll = CrossCoupledSync(_N, config.roll)
        self._traction = TractionMonitor(config.slip)
        self._bend = BendDetector(config.bend)
        self._side_offset = [0.0] * _N
        self._track = [0.0] * _N  # each module's last track progress, rad
        self._axial = [0.0] * _N  # ... and its axial progress (track / cos α summed), rad
        self._cmd = BodyCommand()
        self._cmd_time: float | None = None
        self._override: float | None = None
        self._override_time = -math.inf
        self._e_stop = False
        self._last_stamp: float | None = None
        self._last_out = ModuleCommand.zero()
        self._safe_reason: str | None = "no joint_states yet"
        self._spreads = (0.0, 0.0)
        self._roll_owner = "teleop"

    def clock_reset(self) -> None:
        """The clock went back (a restarted simulation): forget the old clock's stamps and the
        commands stamped with it (the robot stands until a new cmd_body); the loops, the load
        and the e-stop stay."""
        self._cmd, self._cmd_time = BodyCommand(), None
        self._override, self._override_time = None, -math.inf
        self._last_stamp = None
        self._traction.reset()

    # -- inputs -----------------------------------------------------------------------------
    def reconfigure(self, config: ModuleSyncConfig) -> None:
        """New gains/limits; the loops keep their state."""
        self.config = config
        self._drive.gains = config.drive
        self._roll.gains = config.roll
        self._traction.config = config.slip
        self._bend.config = config.bend

    def set_load(self, load_n: float, share: tuple[float, float, float]) -> None:
        """New weight feed-forward (N) and load shares (e.g. from the online clamping). Raises
        ValueError for bad shares (the previous ones stay)."""
        self.config = replace(self.config, load_n=load_n, load_share=share)

    def set_body_command(self, cmd: BodyCommand, now_s: float) -> None:
        """Latest body command (crawl m/s, roll rad/s) received at ``now_s``."""
        self._cmd, self._cmd_time = cmd, now_s

    def set_roll_override(self, roll_rate_radps: float, now_s: float) -> None:
        """Body roll rate from the roll aligner; owns the roll channel while fresh.

        Raises ValueError for a non-finite rate.
        """
        if not math.isfinite(roll_rate_radps):
            raise ValueError(f"roll override must be finite, got {roll_rate_radps}")
        self._override, self._override_time = roll_rate_radps, now_s

    def set_e_stop(self, latched: bool) -> None:
        """While latched the output is the hold (zero speed, feed-forward kept)."""
        self._e_stop = latched

    def command_lost(self, now_s: float) -> bool:
        """True while the last ``cmd_body`` asked for motion and is older than
        ``cmd_timeout_s``: the operator went silent mid-motion (the reference is zero: the robot
        stopped and holds). A silence after a zero command is no fault."""
        if self._cmd_time is None or now_s - self._cmd_time <= self.config.cmd_timeout_s:
            return False
        return self._cmd.crawl_speed_mps != 0.0 or self._cmd.roll_rate_radps != 0.0

    @property
    def status(self) -> SyncStatus:
        return SyncStatus(
            self._safe_reason,
            tuple(bool(a) for a in self._traction.active),
            self._roll_owner,
            *self._spreads,
            self._bend.bent,
            self._bend.bend_rad,
        )

    # -- steps ------------------------------------------------------------------------------
    def references(self, now_s: float) -> tuple[float, float]:
        """(crawl m/s, body roll rad/s) in force at ``now_s`` after timeouts and arbitration."""
        c = self.config
        fresh = self._cmd_time is not None and now_s - self._cmd_time <= c.cmd_timeout_s
        crawl, roll = (self._cmd.crawl_speed_mps, self._cmd.roll_rate_radps) if fresh else (0, 0)
        if self._override is not None and now_s - self._override_time <= c.roll_override_timeout_s:
            self._roll_owner = "roll_alignment"
            return crawl, self._override
        self._roll_owner = "teleop"
        return crawl, roll

    def update(self, state: RobotState, now_s: float) -> ModuleCommand:
        """One control step on a joint-state sample; ``now_s`` is the node clock (s)."""
        c = self.config
        if self._e_stop:
            return self.hold("e-stop latched")
        if now_s - state.stamp_s > c.state_timeout_s:
            return self.hold(f"joint_states stale ({now_s - state.stamp_s:.3f} s old)")
        if self._last_stamp is not None and state.stamp_s <= self._last_stamp:
            return self._last_out  # repeated sample: nothing new to act on
        # plain floats: on a dozen values numpy's per-call cost is most of the work
        pos, vel, eff = state.position.tolist(), state.velocity.tolist(), state.effort.tolist()
        roll_pos = [pos[i] for i in _STATE_ROLL]
        module_pos = [0.5 * (pos[left] + pos[right]) for left, right in _STATE_SIDES]
        side = [pos[left] - pos[right] for left, right in _STATE_SIDES]
        gap = self._safe_reason is not None or (
            self._last_stamp is not None and state.stamp_s - self._last_stamp > c.state_timeout_s
        )
        dt = 0.0 if gap or self._last_stamp is None else state.stamp_s - self._last_stamp
        self._last_stamp = state.stamp_s
        if gap:
            self._track, self._axial = list(module_pos), list(module_pos)
            self._drive.reset(module_pos)
            self._roll.reset(roll_pos)
            self._traction.reset()
            self._side_offset = list(side)
            self._safe_reason = None

        crawl, body_roll = self.references(now_s)
        before = list(self._traction.active)
        effort = [0.5 * (abs(eff[left]) + abs(eff[right])) for left, right in _STATE_SIDES]
        speed = [0.5 * (vel[left] + vel[right]) for left, right in _STATE_SIDES]
        active = self._traction.update(effort, speed, dt, c.load_share)
        for i in range(_N):
            if active[i] and not before[i]:
                self._side_offset[i] = side[i]

        rate = crawl / c.sprocket_radius_m
        clamped = min(abs(eff[i]) for i in _STATE_SEA) >= c.bend_min_sea_nm
        bent = self._bend.update(state)
        cos = [1.0] * _N if bent else axial_cos(c, state)
        for i in range(_N):
            self._axial[i] += (module_pos[i] - self._track[i]) / cos[i]
        self._track = module_pos
        axial_rate = self._drive.update(
            rate, self._axial, active, dt, together=not (bent and clamped)
        )
        module_rate = [w * k for w, k in zip(axial_rate, cos, strict=True)]
        weights = [float(w) for w in c.load_share]
        gripping = ordered_sum([w for w, a in zip(weights, active, strict=True) if a])
        if gripping <= 0.0:
            weights, gripping = [1.0] * _N, float(sum(active))
        # Load balancing: the chain is rigid, so equal rate commands leave the split of the load
        # to the history of the boards' velocity integrators (modules can even push against
        # each other). A module carrying less than its share is asked a little faster, which
        # winds its board's integrator up, and vice versa. A flagged module is asked for the
        # share it would carry: lifted, its chain just runs a little faster (no effort); gripping
        # again, it takes up load and the traction monitor clears it.
        signed = [0.5 * (eff[left] + eff[right]) for left, right in _STATE_SIDES]
        carried = ordered_sum([x for x, a in zip(signed, active, strict=True) if a])
        cap, vmax = c.drive.max_correction_radps, c.max_drive_speed_radps
        ff_scale = c.load_n * c.sprocket_radius_m
        velocity = [0.0] * len(MODULE_ACTUATORS)
        effort_ff = [0.0] * len(MODULE_ACTUATORS)
        for i in range(_N):
            balance = c.k_load * (weights[i] / gripping * carried - signed[i])
            module_rate_i = module_rate[i] + min(max(balance, -cap), cap)
            side_fb = 0.5 * c.k_side * (side[i] - self._side_offset[i])
            velocity[_LEFT[i]] = min(max(module_rate_i - side_fb, -vmax), vmax)
            velocity[_RIGHT[i]] = min(max(module_rate_i + side_fb, -vmax), vmax)
            share = weights[i] / gripping if active[i] else 0.0
            effort_ff[_LEFT[i]] = effort_ff[_RIGHT[i]] = ff_scale * share / c.motors_per_module

        roll_rate = roll_joint_per_body_rate(c.pipe_diameter_m, c.module_diameter_m) * body_roll
        rmax = c.max_roll_speed_radps
        roll_vel = self._roll.update(roll_rate, roll_pos, _ALL_ACTIVE, dt)
        for i, v in zip(_ROLL, roll_vel, strict=True):
            velocity[i] = min(max(v, -rmax), rmax)

        self._spreads = (self._drive.spread(self._axial), self._roll.spread(roll_pos))
        self._last_out = ModuleCommand(velocity=velocity, effort=effort_ff)
        return self._last_out

    def tick(self, now_s: float) -> ModuleCommand | None:
        """Watchdog: the hold once when joint_states went silent, else None."""
        last = self._last_stamp
        if (
            self._safe_reason is None
            and last is not None
            and now_s - last > self.config.state_timeout_s
        ):
            return self.hold("joint_states silent")
        return None

    def hold(self, reason: str) -> ModuleCommand:
        """The safe state: drives and roll at zero speed, the drives' weight feed-forward kept."""
        self._safe_reason = reason
        self._last_out = self._last_out.hold()
        return self._last_out
