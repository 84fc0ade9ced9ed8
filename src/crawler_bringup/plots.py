"""Figures of runs and designs (matplotlib, the ``[plots]`` extra, imported when a figure is
drawn so that a hardware install without it still runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from crawler_bringup.monitor import ClimbMonitor, TorqueTracking
from crawler_msgs_py.names import MODULES, PASSIVE_JOINTS, SEA_JOINTS


def plot_climb(
    monitor: ClimbMonitor,
    path: Path,
    title: str,
    tracking: TorqueTracking | None = None,
    commanded: bool = True,
) -> None:
    """Axial displacement (with the commanded line), per-module normal force and joint torques
    (with the SEA setpoints, dashed) vs time (Agg backend)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax_x, ax_n, ax_t = fig.subplots(3, 1, sharex=True)
    t = np.asarray(monitor.t_s)
    if t.size:
        ax_x.plot(t, monitor.axial_m, label="ground truth")
        if commanded:
            t0 = max(t[0], monitor.speed_from_s)
            x0 = float(np.interp(t0, t, monitor.axial_m))
            line = x0 + monitor.speed_mps * np.maximum(t - t0, 0.0)
            ax_x.plot(t, line, "--", label="commanded")
        normal = np.asarray(monitor.normal_n)
        for i, name in enumerate(MODULES):
            ax_n.plot(t, normal[:, i], label=name)
    if monitor.state_t_s:
        torques = np.asarray(monitor.joint_torque_nm)
        for j, name in enumerate(PASSIVE_JOINTS):
            ax_t.plot(monitor.state_t_s, torques[:, j], label=name)
        if tracking is not None and tracking.setpoints:
            end = monitor.state_t_s[-1]
            times = [max(ts, monitor.state_t_s[0]) for ts, _ in tracking.setpoints] + [end]
            values = np.array([sp for _, sp in tracking.setpoints])
            for k in range(len(SEA_JOINTS)):
                ys = [*values[:, k], values[-1, k]]
                ax_t.step(
                    times,
                    ys,
                    "--",
                    where="post",
                    color="k",
                    lw=0.8,
                    label="J2/J3 setpoints" if k == 0 else None,
                )
    ax_x.set_ylabel("axial displacement [m]")
    ax_n.set_ylabel("wall normal force [N]")
    ax_t.set_ylabel("joint torque [Nm]")
    ax_t.set_xlabel("sim time [s]")
    for ax in (ax_x, ax_n, ax_t):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
