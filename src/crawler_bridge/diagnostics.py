"""The bridge's own health on ``/diagnostics``: the watchdog, safety (e-stop latch with who
latched and who cleared it, enabling, arming), inputs (malformed and clamped commands) and loop
statuses, the error counters behind them, and when a publication is due (pure: no rclpy)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from crawler_bridge.logic import STREAMS, CommandGate, Lockstep, Pacer, StreamStatus
from crawler_msgs_py.diagnostics import Diagnostic, Level


class BridgeDiagnostics:
    """Statuses of one bridge and its publication record.

    ``malformed`` (per command stream), the gate's clamped commands and ``backend_errors``
    count since the start; a status warns of those new since the last publication
    (`published`, of the entries last computed by `statuses`), and the loop's rates are
    measured over the same span. ``wall_s`` is monotonic wall time, ``backend_s`` backend time
    (s).
    """

    def __init__(self, wall_s: float, backend_s: float) -> None:
        self.malformed = dict.fromkeys(STREAMS, 0)
        self.backend_errors = 0
        self._seen_malformed = dict(self.malformed)
        self._seen_clamped = dict.fromkeys(STREAMS, 0)
        self._clamped_now = dict(self._seen_clamped)
        self._seen_backend_errors = 0
        self._levels: dict[str, Level] = {}
        self._published_wall_s = -1e9
        self._rate_mark = (wall_s, backend_s, 0)

    def statuses(
        self,
        prefix: str,
        gate: CommandGate,
        lockstep: Lockstep | None,
        pacer: Pacer,
        params: Mapping[str, Any],
        cycles: int,
        now_s: float,
        wall_s: float,
    ) -> list[Diagnostic]:
        """``<prefix>watchdog``, ``safety``, ``inputs`` and ``loop`` at backend time ``now_s``
        after ``cycles`` cycles; ``params``: the bridge's ``mode`` and ``real_time_factor``."""
        values: dict[str, str] = {}
        for stream in STREAMS:
            values[f"{stream}.status"] = gate.status(stream).value
            values[f"{stream}.age_s"] = f"{gate.age_s(stream, now_s):.3f}"
            values[f"{stream}.timeouts"] = str(gate.timeouts(stream))
        timed_out = [s for s in STREAMS if gate.status(s) is StreamStatus.TIMED_OUT]
        watchdog = Diagnostic(
            prefix + "watchdog",
            Level.WARN if timed_out else Level.OK,
            f"no commands on {timed_out}: holding" if timed_out else "commands fresh",
            values | {"command_timeout_s": str(gate.timeout_s)},
        )

        latch = gate.latch
        if gate.e_stop:
            safety = (Level.ERROR, f"e-stop latched: holding (by {latch.latched_by})")
        elif not gate.enabled:
            safety = (Level.WARN, "disarmed: released")
        elif not gate.armed:
            safety = (
                Level.WARN,
                f"waiting for the first commands on {list(gate.waiting_for)}: holding",
            )
        else:
            safety = (Level.OK, "armed")
        safety_values = latch.values() | {
            "enabled": str(gate.enabled),
            "armed": str(gate.armed),
            "arm_streams": ",".join(gate.arm_streams),
        }
        safety_status = Diagnostic(prefix + "safety", *safety, safety_values)

        new_bad = {s: self.malformed[s] - self._seen_malformed[s] for s in STREAMS}
        bad = {s: n for s, n in new_bad.items() if n}
        clamped = {s: gate.clamped(s) for s in STREAMS}
        new_clamped = {s: n - self._seen_clamped[s] for s, n in clamped.items()}
        clipped = {s: n for s, n in new_clamped.items() if n}
        problems = ([f"malformed messages ignored: {bad}"] if bad else []) + (
            [f"commands clamped to the limits: {clipped}"] if clipped else []
        )
        input_values = {f"{s}.malformed": str(self.malformed[s]) for s in STREAMS}
        input_values |= {f"{s}.clamped": str(clamped[s]) for s in STREAMS}
        if gate.limits is not None:
            input_values |= {f"limit.{k}": str(v) for k, v in vars(gate.limits).items()}
        inputs = Diagnostic(
            prefix + "inputs",
            Level.WARN if problems else Level.OK,
            "; ".join(problems) if problems else "no malformed or clamped commands",
            input_values,
        )
        self._clamped_now = clamped

        mark_wall, mark_sim, mark_cycles = self._rate_mark
        elapsed = max(wall_s - mark_wall, 1e-9)
        new_errors = self.backend_errors - self._seen_backend_errors
        loop_values = {
            "mode": params["mode"],
            "backend_time_s": f"{now_s:.4f}",
            "cycles": str(cycles),
            "cycle_rate_hz": f"{(cycles - mark_cycles) / elapsed:.1f}",
            "real_time_factor": f"{(now_s - mark_sim) / elapsed:.3f}",
            "target_real_time_factor": str(params["real_time_factor"]),
            "pacer_overruns": str(pacer.overruns),
            "backend_errors": str(self.backend_errors),
        }
        loop_level, loop_msg = Level.OK, "stepping"
        if new_errors:
            loop_level, loop_msg = Level.ERROR, f"{new_errors} backend error(s): see the log"
        if lockstep is not None:
            loop_values |= {
                "lockstep_stalls": str(lockstep.stalls),
                "lockstep_awaited": ",".join(lockstep.awaited),
                "lockstep_absent": ",".join(sorted(lockstep.absent)),
            }
            if lockstep.absent and loop_level is Level.OK:
                loop_level = Level.WARN
                loop_msg = f"lockstep: {sorted(lockstep.absent)} stopped answering; not awaited"
        loop = Diagnostic(prefix + "loop", loop_level, loop_msg, loop_values)
        return [watchdog, safety_status, inputs, loop]

    def due(self, entries: Sequence[Diagnostic], wall_s: float, rate_hz: float) -> bool:
        """Whether to publish ``entries`` now: a level changed since the last publication, or
        its period 1 / ``rate_hz`` (wall time) has passed."""
        levels = {e.name: e.level for e in entries}
        return levels != self._levels or wall_s - self._published_wall_s >= 1.0 / rate_hz

    def published(
        self, entries: Sequence[Diagnostic], wall_s: float, backend_s: float, cycles: int
    ) -> None:
        """Record the publication of ``entries``: new levels, period and rate span restart."""
        self._levels = {e.name: e.level for e in entries}
        self._published_wall_s = wall_s
        self._rate_mark = (wall_s, backend_s, cycles)
        self._seen_malformed = dict(self.malformed)
        self._seen_clamped = dict(self._clamped_now)
        self._seen_backend_errors = self.backend_errors
