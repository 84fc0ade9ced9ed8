"""Every benchmark in bench/, one after another (``make bench``): each script's JSON goes to
``OUT/<name>.json``, and one table of their scalar figures is printed (and written to
``OUT/summary.json``).

    python bench/all.py [--out out/bench] [--skip envelope ...] [--only hold ...]

A benchmark is a ``bench/<name>.py`` that prints one JSON object on stdout (its last line that
parses). Each runs in its own process on its own ROS domain (loopback only); one that fails is
a row with its exit code, the others still run. Takes long (the envelope alone is the largest
part): skip what you do not need.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

BENCH = Path(__file__).resolve().parent
SELF = Path(__file__).stem
MAX_FIGURES = 8  # scalar figures per row of the printed table


def benchmarks() -> list[str]:
    """The names of the benchmark scripts (bench/*.py but this one)."""
    return sorted(p.stem for p in BENCH.glob("*.py") if p.stem != SELF)


def last_json(stdout: str) -> Any:
    """The last line of ``stdout`` that is a JSON object or array (None if none)."""
    for line in reversed(stdout.splitlines()):
        line = line.strip()
        if line.startswith(("{", "[")):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                continue
    try:  # pretty-printed over several lines
        return json.loads(stdout)
    except json.JSONDecodeError:
        return None


def scalars(value: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key, number or bool) pairs of a JSON value, depth first."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from scalars(item, f"{prefix}{key}.")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from scalars(item, f"{prefix}{i}.")
    elif isinstance(value, (int, float, bool)):
        yield prefix.rstrip("."), value


def run(name: str, out: Path, domain_id: int) -> dict[str, Any]:
    """Run ``bench/<name>.py``; its JSON to ``out/<name>.json``; one summary row."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("MPLBACKEND", "Agg")
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, str(BENCH / f"{name}.py")],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    wall_s = round(time.monotonic() - t0, 1)
    result = last_json(proc.stdout)
    if result is not None:
        (out / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
    row: dict[str, Any] = {"name": name, "exit": proc.returncode, "wall_s": wall_s}
    if proc.returncode != 0 or result is None:
        tail = (proc.stderr.strip().splitlines() or ["no JSON on stdout"])[-1]
        row["error"] = tail[:200]
    row["figures"] = dict(list(scalars(result))[:MAX_FIGURES]) if result is not None else {}
    return row


def table(rows: list[dict[str, Any]]) -> str:
    lines = ["| benchmark | exit | wall s | figures |", "|---|---|---|---|"]
    for row in rows:
        figures = ", ".join(
            f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in row["figures"].items()
        )
        text = row.get("error", "") if row["exit"] != 0 else figures
        lines.append(f"| {row['name']} | {row['exit']} | {row['wall_s']} | {text} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    names = benchmarks()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench"), help="(%(default)s)")
    parser.add_argument("--skip", nargs="+", default=[], choices=names, metavar="NAME")
    parser.add_argument("--only", nargs="+", choices=names, metavar="NAME")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    chosen = [n for n in (args.only or names) if n not in args.skip]
    base = int(os.environ.get("ROS_DOMAIN_ID", "60"))
    rows = []
    try:
        for i, name in enumerate(chosen):
            print(f"bench: {name} ...", file=sys.stderr, flush=True)
            rows.append(run(name, args.out, (base + 1 + i) % 100 + 1))
    except KeyboardInterrupt:
        print("bench: interrupted", file=sys.stderr)
        return 130
    (args.out / "summary.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(table(rows))
    return 0 if all(r["exit"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
