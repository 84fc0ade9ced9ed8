"""Timing of the statics optimiser; prints one JSON object.

    PYTHONPATH=src .venv/bin/python bench/optimiser.py

solve_ms: one `solve` (median of repeats), sweep_1000_s: a 40 × 25 (D, μ) sweep, diagnose_ms:
one infeasible `solve` including the bisections behind its message. Targets: < 5 ms, < 3 s.
online_solve_ms / online_solve_p95_ms / online_new_pipe_ms: one re-solve of the online SEA
clamping (`crawler_model.statics.solve_sea`, J1/J4 given, no diagnosis) with the pipe's LP
cached (median, 95th percentile) and for a pipe not seen before (median). Target: ≤ 2 ms.
Every timed solve is cold (`clear_solve_cache` first), but online_repeat_ms: the same
measurements solved again, answered from the stored solution.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
import scipy

from crawler_model.config import RobotParams
from crawler_model.statics import PipeCase, clear_solve_cache, solve, solve_sea
from crawler_model.sweep import sweep


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        clear_solve_cache()  # a cold solve (the LP matrices stay cached)
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def _online(params: RobotParams) -> dict[str, float]:
    springs = (0.1245, 0.1236)
    cached, fresh, repeated = [], [], []
    for k in range(400):
        case = PipeCase(0.075, 0.458, 90.0 - 0.1 * (k % 3))
        clear_solve_cache()
        start = time.perf_counter()
        solve_sea(params, case, springs, 0.9, diagnose=False)
        cached.append(time.perf_counter() - start)
        start = time.perf_counter()
        solve_sea(params, case, springs, 0.9, diagnose=False)  # the same measurements again
        repeated.append(time.perf_counter() - start)
        case = PipeCase(0.07 + 1e-5 * k, 0.458, 89.0)
        start = time.perf_counter()
        solve_sea(params, case, springs, 0.9, diagnose=False)
        fresh.append(time.perf_counter() - start)
    return {
        "online_solve_ms": round(1e3 * statistics.median(cached), 3),
        "online_solve_p95_ms": round(1e3 * float(np.percentile(cached, 95)), 3),
        "online_new_pipe_ms": round(1e3 * statistics.median(fresh), 3),
        "online_repeat_ms": round(1e3 * statistics.median(repeated), 4),
    }


def main() -> None:
    params = RobotParams.from_yaml()
    design = PipeCase(0.075, 0.7)
    diameters = np.linspace(0.065, 0.100, 40)
    mus = np.linspace(0.3, 0.9, 25)
    out: dict[str, object] = {
        "python": platform.python_version(),
        "scipy": scipy.__version__,
        "cpus": os.cpu_count(),
    }
    for model in ("freebody", "paper"):
        suffix = "" if model == "freebody" else "_paper"
        solve_ms = _median_ms(lambda m=model: solve(params, design, m), 200)
        out["solve_ms" + suffix] = round(solve_ms, 3)
        start = time.perf_counter()
        sw = sweep(params, diameters, mus, model)
        out["sweep_1000_s" + suffix] = round(time.perf_counter() - start, 3)
        out["sweep_feasible" + suffix] = int(sw.feasible.sum())
    low_mu = PipeCase(0.075, 0.03)
    out["diagnose_ms"] = round(_median_ms(lambda: solve(params, low_mu), 10), 1)
    out["diagnose_message"] = solve(params, low_mu).message
    out.update(_online(params))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
