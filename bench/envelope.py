"""The envelope of docs/control.md ("The envelope"): ``omnicrawler envelope`` over its full
grid — Ø65/75/85/100 mm × true μ 0.45/0.55/0.7/0.9 × incline 0/45/90° × roll 0/90°, the
SEA robot clamping for design μ 0.55 and 0.7 and the spring-only robot (288 runs) — printing
its JSON object and writing the heat map docs/img/envelope.png.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=40 \\
        .venv/bin/python bench/envelope.py [--workers 2] [--scheduler ADDRESS]

Every other ``omnicrawler envelope`` option passes through (e.g. ``--mus 0.9`` for a part of
the grid). Exit code: the command's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from crawler_bringup import cli

FIGURE = Path(__file__).resolve().parents[1] / "docs" / "img" / "envelope.png"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, default=FIGURE, help="(%(default)s)")
    args, rest = parser.parse_known_args()
    return cli.main(["envelope", "--plot", str(args.plot), *rest])


if __name__ == "__main__":
    sys.exit(main())
