"""The route follower through the pipe network (docs/control.md, docs/bringup.md "--route").

Each case is one ``omnicrawler run --scenario pipe_network --route config/routes/<route>.yaml
--json`` (the whole stack, lockstep, SEAs on, no operator input): the follower climbs, stops
before the bend, rolls the zig-zag plane into it, traverses, runs along the horizontal run,
stops before the junction, rolls for the chosen branch and ends on the route's end. Cases:
``pipe_network_left`` (into the side branch) and ``pipe_network_right`` (straight on), on each
backend of ``--backends`` (``sim``, ``can-emulated``).

Prints ONE JSON object: per case the command, the report's ``route`` (completed, segments done,
end error = |true distance along the pipe − route length|), the largest track slip, the faults
and the wall time; ``targets_met`` = every case completed, stopped within 5 cm of the end and
slipped less than 5 mm. ``--physics-hz`` / ``--rate`` are passed on (bridge defaults otherwise:
1 kHz). Roughly 3–6 min per case at 240 Hz on this 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time

from crawler_model.config import resolve_config

ROUTES = ("pipe_network_left", "pipe_network_right")
BACKENDS = ("sim", "can-emulated")
END_ERROR_M, SLIP_M = 0.05, 0.005


def run_case(route: str, backend: str, extra: list[str]) -> dict:
    """One ``omnicrawler run --json`` with a route; raises RuntimeError if it fails."""
    args = [
        *("--scenario", "pipe_network", "--backend", backend),
        *("--route", str(resolve_config(f"routes/{route}.yaml")), "--duration", "120"),
        *extra,
    ]
    command = [sys.executable, "-m", "crawler_bringup.cli", "run", *args, "--json"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=3600)
    if result.returncode != 0:
        raise RuntimeError(f"{shlex.join(command)}: exit {result.returncode}: {result.stderr}")
    report = json.loads(result.stdout)
    return {
        "command": shlex.join(["omnicrawler", "run", *args, "--json"]),
        "route": report["route"],
        "sim_time_s": report["sim_time_s"],
        "climbed_m": report["climbed_m"],
        "max_slip_m": report["max_slip_m"],
        "fell": report["fell"],
        "faults": report["faults"],
        "wall_s": report["wall_time_s"],
    }


def _met(case: dict) -> bool:
    r = case["route"]
    return bool(r["completed"] and r["end_error_m"] <= END_ERROR_M and case["max_slip_m"] < SLIP_M)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--physics-hz", help="passed to omnicrawler run")
    parser.add_argument("--rate", help="passed to omnicrawler run")
    parser.add_argument("--backends", default="sim", help="comma-separated: sim, can-emulated")
    parser.add_argument("--only", choices=ROUTES)
    args = parser.parse_args(argv)
    backends = [b for b in args.backends.split(",") if b]
    unknown = sorted(set(backends) - set(BACKENDS))
    if unknown:
        parser.error(f"--backends: unknown {unknown}; valid: {', '.join(BACKENDS)}")
    extra = [
        a
        for flag, v in (("--physics-hz", args.physics_hz), ("--rate", args.rate))
        if v
        for a in (flag, v)
    ]
    t0 = time.perf_counter()
    out: dict = {"end_error_target_m": END_ERROR_M, "slip_target_m": SLIP_M, "cases": {}}
    for backend in backends:
        for route in ROUTES:
            if args.only in (None, route):
                out["cases"][f"{route}@{backend}"] = run_case(route, backend, extra)
    out["targets_met"] = all(_met(c) for c in out["cases"].values())
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
