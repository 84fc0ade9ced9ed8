"""``omnicrawler envelope``: a design study over a grid of straight pipes
(:mod:`crawler_bringup.envelope`) — one ``omnicrawler run --json`` per cell, in parallel worker
processes (``--workers``) or on a Dask cluster (``--scheduler``, the ``[envelope]`` extra),
each run on a ROS domain of its own; JSON and a heat map (``--plot``) beside the free-body
model's prediction.

Exit codes: 0 every cell ran (whatever the robot did), 1 a cell could not be run (its outcome
is ``error``; the JSON is still written) or the scheduler cannot be reached, 2 bad arguments
(one line), 130 interrupted by SIGINT (one line, nothing written).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from crawler_bringup.envelope import (
    DIAMETERS_MM,
    INCLINES_DEG,
    MIN_SPEED_FRACTION,
    MUS,
    ROBOTS,
    ROLLS_DEG,
    SLIP_RATIO_LIMIT,
    Cell,
    FreeBodyModel,
    Outcome,
    Robot,
    RunSettings,
    grid,
    record,
    summarise,
    summary_table,
)
from crawler_bringup.envelope_plot import plot_envelope
from crawler_bringup.envelope_runs import MAX_DOMAIN_ID, SchedulerError, run_dask, run_local
from crawler_bringup.errors import UsageError
from crawler_bringup.progress import ProgressBar
from crawler_model.config import RobotParams

EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130


def _usage(message: str) -> UsageError:
    return UsageError(f"omnicrawler envelope: error: {message}")


def _list(kind: Callable[[str], Any]) -> Callable[[str], tuple[Any, ...]]:
    def parse(text: str) -> tuple[Any, ...]:
        try:
            values = tuple(kind(v.strip()) for v in text.split(","))
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc) or f"bad list {text!r}") from None
        return tuple(dict.fromkeys(values))  # duplicates dropped, order kept

    return parse


def _number(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"not finite: {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``omnicrawler envelope``."""
    numbers = _list(_number)
    parser.add_argument(
        "--diameters-mm",
        type=numbers,
        metavar="LIST",
        default=DIAMETERS_MM,
        help="pipe diameters, mm",
    )
    parser.add_argument(
        "--mus", type=numbers, metavar="LIST", default=MUS, help="true friction coefficients"
    )
    parser.add_argument(
        "--inclines-deg",
        type=numbers,
        metavar="LIST",
        default=INCLINES_DEG,
        help="0 level .. 90 vertical",
    )
    parser.add_argument(
        "--rolls-deg", type=numbers, metavar="LIST", default=ROLLS_DEG, help="robot roll, deg"
    )
    parser.add_argument(
        "--robots",
        type=_list(Robot.parse),
        metavar="LIST",
        default=tuple(Robot.parse(r) for r in ROBOTS),
        help="'sea@MU' (SEAs clamping online for design μ MU) or 'springs' (spring-only), "
        f"comma-separated (default {','.join(ROBOTS)})",
    )
    defaults = RunSettings()
    parser.add_argument(
        "--settle", type=float, default=defaults.settle_s, help="hold first, s (%(default)s)"
    )
    parser.add_argument(
        "--duration", type=float, default=defaults.duration_s, help="sim time, s (%(default)s)"
    )
    parser.add_argument(
        "--speed", type=float, default=defaults.speed_mps, help="crawl speed, m/s (%(default)s)"
    )
    parser.add_argument(
        "--physics-hz",
        type=float,
        default=defaults.physics_hz,
        help="physics and control rate, Hz (%(default)s)",
    )
    parser.add_argument(
        "--workers",
        type=_positive_int,
        help="parallel runs on this machine (default: the CPU count)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the cells on this Dask scheduler (dask.distributed, the [envelope] extra)",
    )
    parser.add_argument(
        "--domain-base",
        type=int,
        help="a running cell takes the lowest free ROS_DOMAIN_ID from this up to "
        f"{MAX_DOMAIN_ID} (default: $ROS_DOMAIN_ID or 0)",
    )
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the JSON here")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="write the heat map here")


# ------------------------------------------------------------------------------ the command


def _check_output(path: Path | None, option: str, suffix: str | None = None) -> None:
    if path is None:
        return
    if path.is_dir():
        raise _usage(f"{option} {path}: is a directory")
    if not path.parent.is_dir():
        raise _usage(f"{option} {path}: directory {path.parent} does not exist")
    if not os.access(path.parent, os.W_OK):
        raise _usage(f"{option} {path}: directory {path.parent} is not writable")
    if suffix is not None and path.suffix.lower() != suffix:
        raise _usage(f"{option} {path}: must end in {suffix}")


def _check(args: argparse.Namespace) -> RunSettings:
    lo, hi = (1000.0 * v for v in RobotParams.from_yaml().pipe_diameter_range_m)
    for d in args.diameters_mm:
        if not lo <= d <= hi:
            raise _usage(f"--diameters-mm {d:g}: outside the robot's range {lo:g}..{hi:g} mm")
    for mu in args.mus:
        if not 0.0 < mu <= 2.0:
            raise _usage(f"--mus {mu:g}: must be in (0, 2]")
    for inc in args.inclines_deg:
        if not -90.0 <= inc <= 90.0:
            raise _usage(f"--inclines-deg {inc:g}: must be in [-90, 90]")
    for roll in args.rolls_deg:
        if not -180.0 <= roll <= 180.0:
            raise _usage(f"--rolls-deg {roll:g}: must be in [-180, 180]")
    settings = RunSettings(args.settle, args.duration, args.speed, args.physics_hz)
    if not (math.isfinite(settings.settle_s) and settings.settle_s >= 0.0):
        raise _usage(f"--settle {settings.settle_s:g}: must be >= 0")
    if not (math.isfinite(settings.duration_s) and settings.duration_s > settings.settle_s):
        raise _usage(f"--duration {settings.duration_s:g}: must exceed --settle")
    if not (math.isfinite(settings.speed_mps) and settings.speed_mps > 0.0):
        raise _usage(f"--speed {settings.speed_mps:g}: must be > 0 (a climb)")
    if not (math.isfinite(settings.physics_hz) and settings.physics_hz >= 100.0):
        raise _usage(f"--physics-hz {settings.physics_hz:g}: must be >= 100")
    if args.domain_base is None:
        env = os.environ.get("ROS_DOMAIN_ID") or "0"
        try:
            args.domain_base = int(env)
        except ValueError:
            raise _usage(f"ROS_DOMAIN_ID={env!r} is no integer: give --domain-base") from None
    if not 0 <= args.domain_base <= MAX_DOMAIN_ID:
        raise _usage(f"--domain-base {args.domain_base}: must be in 0..{MAX_DOMAIN_ID}")
    workers = args.workers or os.cpu_count() or 1
    if args.scheduler is None and workers > MAX_DOMAIN_ID + 1 - args.domain_base:
        raise _usage(
            f"--workers {workers}: more than the {MAX_DOMAIN_ID + 1 - args.domain_base} "
            f"domain ids from --domain-base {args.domain_base} to {MAX_DOMAIN_ID}"
        )
    if args.scheduler is not None:
        if args.workers is not None:
            raise _usage("--workers and --scheduler exclude each other (the cluster decides)")
        if importlib.util.find_spec("distributed") is None:
            raise _usage("--scheduler needs dask.distributed: pip install 'omnicrawler[envelope]'")
    _check_output(args.json, "--json")
    _check_output(args.plot, "--plot", ".png")
    if args.plot is not None and importlib.util.find_spec("matplotlib") is None:
        raise _usage("--plot needs matplotlib: pip install 'omnicrawler[plots]'")
    return settings


def _note(done: int, total: int, counts: dict[str, int]) -> str:
    shown = ", ".join(f"{n} {o}" for o, n in counts.items() if n)
    return f"{done}/{total} cells" + (f": {shown}" if shown else "")


def _collect(
    runs: Iterator[tuple[Cell, Outcome]], total: int, results: dict[Cell, dict[str, Any]]
) -> None:
    """Record each finished cell with the model's prediction into ``results``, with a progress
    bar on a terminal."""
    model = FreeBodyModel()
    progress = ProgressBar(total)
    counts: dict[str, int] = {}
    try:
        with contextlib.closing(runs):
            progress.update(0, _note(0, total, counts))
            for cell, outcome in runs:
                results[cell] = record(cell, outcome, model.predict(cell))
                counts[outcome.outcome] = counts.get(outcome.outcome, 0) + 1
                progress.update(len(results), _note(len(results), total, counts))
    finally:
        progress.finish()


def handler(args: argparse.Namespace) -> int:
    """``omnicrawler envelope``: returns 0 (every cell ran), 1 (a cell or the scheduler
    failed), 130 (interrupted); bad arguments raise UsageError (exit 2)."""
    settings = _check(args)
    cells = grid(args.diameters_mm, args.mus, args.inclines_deg, args.rolls_deg, args.robots)
    workers = args.workers or os.cpu_count() or 1
    results: dict[Cell, dict[str, Any]] = {}
    wall0 = time.monotonic()
    try:
        runs = (
            run_local(cells, settings, workers, args.domain_base)
            if args.scheduler is None
            else run_dask(args.scheduler, cells, settings, args.domain_base)
        )
        _collect(runs, len(cells), results)
    except KeyboardInterrupt:
        print(
            f"omnicrawler envelope: interrupted after {len(results)} of {len(cells)} cells",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except SchedulerError as exc:
        print(f"omnicrawler envelope: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    records = [results[cell] for cell in cells]
    robots = [r.name for r in args.robots]
    summary = summarise(records, robots)
    out = {
        "grid": {
            "diameters_mm": list(args.diameters_mm),
            "mus": list(args.mus),
            "inclines_deg": list(args.inclines_deg),
            "rolls_deg": list(args.rolls_deg),
            "robots": robots,
        },
        "run": {
            "settle_s": settings.settle_s,
            "duration_s": settings.duration_s,
            "speed_mps": settings.speed_mps,
            "physics_hz": settings.physics_hz,
        },
        "criteria": {
            "slip_ratio_limit": SLIP_RATIO_LIMIT,
            "min_speed_fraction": MIN_SPEED_FRACTION,
        },
        "workers": None if args.scheduler else workers,
        "scheduler": args.scheduler,
        "wall_time_s": round(time.monotonic() - wall0, 1),
        # a stall: the controllers missed a lockstep answer for 0.5 s wall (a loaded machine)
        "cells_with_lockstep_stalls": sum(
            1 for r in records if r["run"] is not None and r["run"]["lockstep_stalls"]
        ),
        "summary": summary,
        "cells": records,
    }
    if args.plot is not None:
        plot_envelope(out, args.plot)
    text = json.dumps(out)
    if args.json is None:
        print(text)
    else:
        args.json.write_text(text + "\n")
        print(
            f"omnicrawler envelope: {len(cells)} cells in {out['wall_time_s']:.0f} s wall, "
            f"wrote {args.json}" + (f" and {args.plot}" if args.plot else "")
        )
        print(summary_table(summary))
    return EXIT_FAILED if any(r["outcome"] == "error" for r in records) else EXIT_OK
