"""Argument checks shared by the ``omnicrawler`` subcommands (pure: no ROS).

Numbers get a range (:func:`number`), output paths are checked before anything runs
(:func:`output_file`, :func:`new_directory`): a run must not execute for minutes and then fail
to write its plot. Each check raises ``argparse.ArgumentTypeError`` with one line naming what
is accepted, which the parser turns into ``omnicrawler <cmd>: error: argument --x: ...``.
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path

#: Filesystems that hold no user files: kernel interfaces, device nodes.
SPECIAL_FILESYSTEMS = frozenset(
    {
        "autofs",
        "binfmt_misc",
        "bpf",
        "cgroup",
        "cgroup2",
        "configfs",
        "debugfs",
        "devpts",
        "devtmpfs",
        "efivarfs",
        "fusectl",
        "hugetlbfs",
        "mqueue",
        "nsfs",
        "proc",
        "pstore",
        "rpc_pipefs",
        "securityfs",
        "selinuxfs",
        "sysfs",
        "tracefs",
    }
)
#: Figure formats of the plots (matplotlib's Agg backend writes each of these).
PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")
_MOUNTS = Path("/proc/self/mounts")


def _interval(lo: float, hi: float, lo_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"


def number(
    lo: float, hi: float, unit: str = "", *, lo_open: bool = False, integer: bool = False
) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in [lo, hi] (or (lo, hi] with ``lo_open``), an
    integer with ``integer``; the error names the range (and ``unit``)."""
    span = _interval(lo, hi, lo_open) + (f" {unit}" if unit else "")

    def parse(text: str) -> float:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            kind = "an integer" if integer else "a number"
            raise argparse.ArgumentTypeError(f"not {kind}: {text!r} (range {span})") from None
        inside = lo < value if lo_open else lo <= value
        if not (math.isfinite(value) and inside and value <= hi):
            raise argparse.ArgumentTypeError(f"must be in {span}, got {text!r}")
        return value

    return parse


def number_list(item: Callable[[str], float], max_items: int) -> Callable[[str], tuple[float, ...]]:
    """An argparse ``type``: 1..``max_items`` comma-separated values, each parsed by ``item``."""

    def parse(text: str) -> tuple[float, ...]:
        values = tuple(item(v) for v in text.split(","))
        if len(values) > max_items:
            raise argparse.ArgumentTypeError(f"at most {max_items} values, got {len(values)}")
        return values

    return parse


def _unescape(field: str) -> str:
    return re.sub(r"\\([0-7]{3})", lambda m: chr(int(m.group(1), 8)), field)


def filesystem_type(path: Path) -> str | None:
    """The type of the filesystem that holds the existing ``path`` (Linux: the longest mount
    point above it in /proc/self/mounts), or None where that cannot be told."""
    try:
        lines = _MOUNTS.read_text().splitlines()
    except OSError:
        return None
    target, best, kind = path.resolve(), -1, None
    for line in lines:
        fields = line.split()
        if len(fields) < 3:
            continue
        mount = Path(_unescape(fields[1]))
        if (target == mount or mount in target.parents) and len(mount.parts) >= best:
            best, kind = len(mount.parts), fields[2]
    return kind


def check_writable_location(path: Path) -> None:
    """Raise ``ArgumentTypeError`` unless ``path`` can be created: its nearest existing
    ancestor is a writable, searchable directory on an ordinary filesystem (missing
    directories in between are created by the writer)."""
    ancestor = path.absolute().parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: {ancestor} is not a directory")
    kind = filesystem_type(ancestor)
    if kind in SPECIAL_FILESYSTEMS:
        raise argparse.ArgumentTypeError(
            f"{path}: {ancestor} is on a {kind} filesystem, which holds no files"
        )
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{path}: directory {ancestor} is not writable")


def output_file(suffixes: Sequence[str] | None = None) -> Callable[[str], Path]:
    """An argparse ``type``: a file to (over)write — a regular file or nothing yet, in a
    writable place (:func:`check_writable_location`), ending in one of ``suffixes`` if given."""

    def parse(text: str) -> Path:
        path = Path(text)
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: is a directory")
        if path.exists() and not path.is_file():
            raise argparse.ArgumentTypeError(f"{text}: not a regular file")
        if path.exists() and not os.access(path, os.W_OK):
            raise argparse.ArgumentTypeError(f"{text}: not writable")
        if suffixes is not None and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: must end in {', '.join(suffixes)}")
        check_writable_location(path)
        return path

    return parse


def new_directory(text: str) -> Path:
    """An argparse ``type``: a directory to create (a bag): it must not exist and must be
    creatable (:func:`check_writable_location`)."""
    path = Path(text)
    if path.exists() or path.is_symlink():
        raise argparse.ArgumentTypeError(f"{text} exists; a bag is never overwritten")
    check_writable_location(path)
    return path
