"""The loops inside module_sync (pure, no rclpy): :class:`CrossCoupledSync`, n axes following
one integrated reference rate while held to each other, and :class:`TractionMonitor`, per-module
traction flags from the drive efforts and speeds (docs/control.md "Module synchronisation")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
    """n axes following one integrated reference rate, each also held to the others' mean."""

    def __init__(self, n: int, gains: SyncGains) -> None:
        self.n = n
        self.gains = gains
        self._ref = 0.0
        self._offset = np.zeros(n)
        self._active = np.ones(n, dtype=bool)

    def reset(self, positions: np.ndarray) -> None:
        """Anchor the reference at the current positions (all axes in sync, all active)."""
        p = np.asarray(positions, dtype=float)
        self._offset = p - p.mean()
        self._ref = float(p.mean())
        self._active = np.ones(self.n, dtype=bool)

    def progress(self, positions: np.ndarray) -> np.ndarray:
        """Per-axis progress (positions minus the anchored offsets), rad."""
        return np.asarray(positions, dtype=float) - self._offset

    def spread(self, positions: np.ndarray) -> float:
        """Largest progress difference between active axes, rad."""
        q = self.progress(positions)[self._active]
        return float(q.max() - q.min()) if q.size else 0.0

    def update(
        self, rate_ref: float, positions: np.ndarray, active: np.ndarray, dt: float
    ) -> np.ndarray:
        """Rate commands (rad/s) for ``positions`` (rad); inactive axes get ``rate_ref``."""
        g = self.gains
        act = np.asarray(active, dtype=bool).copy()
        if not act.any():
            act[:] = True
        q = self.progress(positions)
        kept = act & self._active
        if kept.any():  # an axis that grips again restarts level with the ones that kept grip
            for i in np.flatnonzero(act & ~self._active):
                self._offset[i] += q[i] - q[kept].mean()
        self._active = act
        q = self.progress(positions)
        n_act = int(act.sum())
        total = float(q[act].sum())
        mean = total / n_act
        self._ref = min(max(self._ref + rate_ref * dt, mean - g.max_lag_rad), mean + g.max_lag_rad)
        lead = q - (total - q) / (n_act - 1) if n_act > 1 else np.zeros(self.n)
        fb = g.k_track * (self._ref - q) - g.k_couple * lead
        fb = np.minimum(np.maximum(fb, -g.max_correction_radps), g.max_correction_radps)
        rates = np.where(act, rate_ref + fb, float(rate_ref))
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
        self.active = np.ones(n, dtype=bool)
        self._timer = np.zeros(n)

    def reset(self) -> None:
        """All modules gripping again."""
        self.active[:] = True
        self._timer[:] = 0.0

    def update(
        self,
        effort_nm: np.ndarray,
        speed_radps: np.ndarray,
        dt: float,
        share: np.ndarray | None = None,
    ) -> np.ndarray:
        """Per-module traction mask after one step (effort Nm, speed rad/s, dt s).

        ``share`` (relative load share per module, default equal) scales the effort
        comparison: a module is compared with the others as effort / share, so one that
        carries its (smaller) share is not taken for one losing traction. A module with a share
        below ``min_share`` × the largest (0 always) gets no effort verdict and is left out of
        the others' mean.
        """
        c = self.config
        raw = np.abs(np.asarray(effort_nm, dtype=float))
        s = np.ones(self.n) if share is None else np.asarray(share, dtype=float)
        judged = s > max(c.min_share * s.max(), 0.0)
        eff = np.where(judged, raw * s[judged].mean() / np.where(judged, s, 1.0), 0.0)
        count = np.maximum(judged.sum() - judged, 1)
        spd = np.asarray(speed_radps, dtype=float)
        others_eff = (eff.sum() - eff) / count
        others_spd = (spd.sum() - spd) / (self.n - 1)
        ratio = np.where(self.active, c.effort_ratio, c.recover_ratio)
        loaded = raw.sum() >= c.min_total_effort_nm
        low = judged & (eff < ratio * others_eff)
        bad = (spd - others_spd > c.overspeed_radps) | (loaded & low)
        # bad while active, or good while flagged, counts toward a change of state
        self._timer = np.where(bad == self.active, self._timer + dt, 0.0)
        limit = np.where(self.active, c.detect_time_s, c.recover_time_s)
        flip = self._timer >= limit
        self.active = self.active ^ flip
        self._timer[flip] = 0.0
        if not self.active.any():
            self.active[int(np.argmax(raw))] = True
        return self.active.copy()
