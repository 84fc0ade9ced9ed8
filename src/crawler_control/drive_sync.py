"""The loops inside module_sync (pure, no rclpy): :class:`CrossCoupledSync`, n axes following
one integrated reference rate while held to each other, and :class:`TractionMonitor`, per-module
traction flags from the drive efforts and speeds (docs/control.md "Module synchronisation")."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from crawler_control.floats import ordered_mean, ordered_sum
from crawler_msgs_py.names import MODULES

_N = len(MODULES)


@dataclass(frozen=True)
class SyncGains:
    """Cross-coupled loop: k_track on the reference error, k_couple on the lead over the others
    (1/s, i.e. rad/s per rad); the feedback is capped at ±max_correction_radps and the
    reference is kept within ±max_lag_rad of the mean progress (no wind-up when stalled)."""

    k_track: float
    k_couple: float
    max_correction_radps: float
    max_lag_rad: float


class CrossCoupledSync:
    """n axes following one integrated reference rate, each also held to the others' mean.

    Per-sample arithmetic is on plain floats (a few axes: numpy's per-call cost dominates)."""

    def __init__(self, n: int, gains: SyncGains) -> None:
        self.n = n
        self.gains = gains
        self._ref = 0.0
        self._offset = [0.0] * n
        self._active = [True] * n

    def reset(self, positions: Sequence[float]) -> None:
        """Anchor the reference at the current positions (all axes in sync, all active)."""
        p = [float(x) for x in positions]
        mean = ordered_mean(p)
        self._offset = [x - mean for x in p]
        self._ref = mean
        self._active = [True] * self.n

    def progress(self, positions: Sequence[float]) -> list[float]:
        """Per-axis progress (positions minus the anchored offsets), rad."""
        return [float(x) - o for x, o in zip(positions, self._offset, strict=True)]

    def spread(self, positions: Sequence[float]) -> float:
        """Largest progress difference between active axes, rad."""
        q = [x for x, a in zip(self.progress(positions), self._active, strict=True) if a]
        return max(q) - min(q) if q else 0.0

    def update(
        self,
        rate_ref: float,
        positions: Sequence[float],
        active: Sequence[bool],
        dt: float,
        together: bool = True,
    ) -> list[float]:
        """Rate commands (rad/s) for ``positions`` (rad); inactive axes get ``rate_ref``.

        ``together`` False: the axes are not held to each other — every active axis gets the
        correction of the mean progress's reference error (the reference still kept within
        ``max_lag_rad`` of it), and their differences are accepted (re-anchored level at every
        call)."""
        g = self.gains
        act = [bool(a) for a in active]
        if not any(act):
            act = [True] * self.n
        q = self.progress(positions)
        kept = [x for x, a, was in zip(q, act, self._active, strict=True) if a and was]
        if kept:  # an axis that grips again restarts level with the ones that kept grip
            level = ordered_mean(kept)
            for i, (a, was) in enumerate(zip(act, self._active, strict=True)):
                if a and not was:
                    self._offset[i] += q[i] - level
        self._active = act
        q = self.progress(positions)
        n_act = sum(act)
        total = ordered_sum([x for x, a in zip(q, act, strict=True) if a])
        mean = total / n_act
        self._ref = min(max(self._ref + rate_ref * dt, mean - g.max_lag_rad), mean + g.max_lag_rad)
        cap = g.max_correction_radps
        if not together:
            for i, (x, a) in enumerate(zip(q, act, strict=True)):
                if a:
                    self._offset[i] += x - mean
            common = rate_ref + min(max(g.k_track * (self._ref - mean), -cap), cap)
            return [common if a else float(rate_ref) for a in act]
        rates = []
        for x, a in zip(q, act, strict=True):
            if not a:
                rates.append(float(rate_ref))
                continue
            lead = x - (total - x) / (n_act - 1) if n_act > 1 else 0.0
            fb = g.k_track * (self._ref - x) - g.k_couple * lead
            rates.append(rate_ref + min(max(fb, -cap), cap))
        return rates


@dataclass(frozen=True)
class SlipConfig:
    """Traction-loss detection thresholds.

    A module is flagged when, for ``detect_time_s``, its mean |drive effort| is below
    ``effort_ratio`` × the mean of the other modules' (while all modules together carry at least
    ``min_total_effort_nm``) or its sprocket speed exceeds the others' mean by more than
    ``overspeed_radps``. It is cleared after ``recover_time_s`` above ``recover_ratio`` and
    without over-speed. A module whose load share is below ``min_share`` × the largest gets no
    effort verdict: it is meant to carry too little for its effort to tell lost traction from
    noise (the online clamping gives module 1 the grip minimum 0.5 N in a 45° pipe, share 0.09),
    so only its over-speed counts. Raises ValueError if ``recover_ratio`` < ``effort_ratio`` (no
    hysteresis).
    """

    effort_ratio: float
    recover_ratio: float
    min_total_effort_nm: float
    min_share: float
    overspeed_radps: float
    detect_time_s: float
    recover_time_s: float

    def __post_init__(self) -> None:
        if self.recover_ratio < self.effort_ratio:
            raise ValueError("slip.recover_ratio must be >= slip.effort_ratio (hysteresis)")


class TractionMonitor:
    """Per-module traction flags from drive effort and speed (see :class:`SlipConfig`)."""

    def __init__(self, config: SlipConfig, n: int = _N) -> None:
        self.config = config
        self.n = n
        self.active = [True] * n
        self._timer = [0.0] * n

    def reset(self) -> None:
        """All modules gripping again."""
        self.active = [True] * self.n
        self._timer = [0.0] * self.n

    def update(
        self,
        effort_nm: Sequence[float],
        speed_radps: Sequence[float],
        dt: float,
        share: Sequence[float] | None = None,
    ) -> list[bool]:
        """Per-module traction mask after one step (effort Nm, speed rad/s, dt s).

        ``share`` (relative load share per module, default equal) scales the effort
        comparison: a module is compared with the others as effort / share, so one that
        carries its (smaller) share is not taken for one losing traction. A module with a share
        below ``min_share`` × the largest (0 always) gets no effort verdict and is left out of
        the others' mean.
        """
        c, n = self.config, self.n
        raw = [abs(float(e)) for e in effort_nm]
        s = [1.0] * n if share is None else [float(x) for x in share]
        threshold = max(c.min_share * max(s), 0.0)
        judged = [x > threshold for x in s]
        judged_s = [x for x, j in zip(s, judged, strict=True) if j]
        scale = ordered_mean(judged_s) if judged_s else 0.0
        eff = [r * scale / x if j else 0.0 for r, x, j in zip(raw, s, judged, strict=True)]
        n_judged = len(judged_s)
        spd = [float(v) for v in speed_radps]
        eff_sum, spd_sum = ordered_sum(eff), ordered_sum(spd)
        loaded = ordered_sum(raw) >= c.min_total_effort_nm
        active, timer = self.active, self._timer
        for i in range(n):
            was = active[i]
            others_eff = (eff_sum - eff[i]) / max(n_judged - judged[i], 1)
            others_spd = (spd_sum - spd[i]) / (n - 1)
            ratio = c.effort_ratio if was else c.recover_ratio
            low = judged[i] and eff[i] < ratio * others_eff
            bad = spd[i] - others_spd > c.overspeed_radps or (loaded and low)
            # bad while active, or good while flagged, counts toward a change of state
            timer[i] = timer[i] + dt if bad == was else 0.0
            if timer[i] >= (c.detect_time_s if was else c.recover_time_s):
                active[i], timer[i] = not was, 0.0
        if not any(active):
            active[raw.index(max(raw))] = True
        return list(active)
