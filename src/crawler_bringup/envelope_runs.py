"""How the cells of an ``omnicrawler envelope`` run: each one an ``omnicrawler run --json``
child process on a ROS domain of its own (`crawler_bringup.domain.lowest_free_domain`),
several at once on this machine (:func:`run_local`) or as the tasks of a Dask cluster
(:func:`run_dask`, dask.distributed: the ``[envelope]`` extra, imported only there). No rclpy
in this process: the children run ROS."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import yaml

from crawler_bringup.domain import PICK_RANGE, lowest_free_domain
from crawler_bringup.envelope import Cell, Outcome, RunSettings, classify

#: The highest domain id a cell runs on (`crawler_bringup.domain.PICK_RANGE`).
MAX_DOMAIN_ID = PICK_RANGE.stop - 1
_Tracker = Callable[[subprocess.Popen[str]], None]


class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be reached."""


def run_cell(
    cell: Cell, settings: RunSettings, domain_id: int, track: _Tracker | None = None
) -> Outcome:
    """Run ``cell`` as ``python -m crawler_bringup.cli run --json`` (this interpreter) on ROS
    domain ``domain_id`` (loopback discovery), its scenario in a temp dir; ``track`` gets the
    child process as soon as it started."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with tempfile.TemporaryDirectory(prefix="omnicrawler-envelope-") as tmp:
        scenario = Path(tmp) / f"{cell.stem}.yaml"
        scenario.write_text(yaml.safe_dump(cell.scenario_data(), sort_keys=False))
        argv = [
            sys.executable,
            "-m",
            "crawler_bringup.cli",
            *settings.run_args(cell, str(scenario)),
        ]
        child = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        if track is not None:
            track(child)
        try:
            out, err = child.communicate(timeout=settings.timeout_s)
        except subprocess.TimeoutExpired:
            child.kill()
            child.communicate()
            return Outcome("error", f"timed out after {settings.timeout_s:g} s wall")
    return classify(child.returncode, out, err, settings)


def leased_run_cell(cell: Cell, settings: RunSettings, domain_base: int) -> Outcome:
    """`run_cell` on a domain leased with `lowest_free_domain` (what a Dask worker runs)."""
    with lowest_free_domain(domain_base) as domain:
        return run_cell(cell, settings, domain)


def run_local(
    cells: Sequence[Cell], settings: RunSettings, workers: int, base: int
) -> Iterator[tuple[Cell, Outcome]]:
    """Run the cells on ``workers`` threads, each driving one child process at a time; on
    close (Ctrl-C) the pending cells are dropped and the running children terminated."""
    stop, lock = threading.Event(), threading.Lock()
    children: list[subprocess.Popen[str]] = []

    def track(child: subprocess.Popen[str]) -> None:
        with lock:
            children.append(child)
            if stop.is_set():
                child.terminate()

    def task(cell: Cell) -> Outcome:
        if stop.is_set():
            return Outcome("error", "interrupted")
        with lowest_free_domain(base) as domain:
            return run_cell(cell, settings, domain, track)

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="envelope")
    futures = {pool.submit(task, cell): cell for cell in cells}
    try:
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        stop.set()
        pool.shutdown(wait=False, cancel_futures=True)
        with lock:
            for child in children:
                if child.poll() is None:
                    child.terminate()
        pool.shutdown(wait=True)


def run_dask(
    address: str, cells: Sequence[Cell], settings: RunSettings, base: int
) -> Iterator[tuple[Cell, Outcome]]:
    """Run the cells as tasks of the Dask scheduler at ``address`` (`leased_run_cell` on the
    workers, which must have this package installed)."""
    from distributed import Client
    from distributed import as_completed as dask_completed

    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    futures = []
    try:
        futures = client.map(
            leased_run_cell, cells, settings=settings, domain_base=base, pure=False
        )
        by_key = {f.key: cell for f, cell in zip(futures, cells, strict=True)}
        for future in dask_completed(futures):
            yield by_key[future.key], future.result()
    finally:
        client.cancel(futures)
        client.close()
