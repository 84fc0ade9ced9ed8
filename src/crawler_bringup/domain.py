"""The ROS domain of a run (no ROS): the user's ``ROS_DOMAIN_ID``, or a free one picked and
held for the run.

A DDS participant of domain d binds the RTPS well-known unicast discovery port
7410 + 250·d + 2·i, i being its participant index on the host (the RTPS spec's default port
mapping, which Fast DDS — the stack's RMW — follows; the index is the lowest whose ports are
free). So a domain whose ports of the first `PROBED_PARTICIPANTS` indices are all free has
nobody on it on this host, and holding the port of index 0 reserves it: a second run picking
at the same moment finds that port taken, and this run's own participant takes index 1. A run
also holds the flock of ``$TMPDIR/omnicrawler-ros-domain-<id>.lock``, the lease
``omnicrawler envelope`` takes for each of its runs' domains (`lowest_free_domain`), so that
the two never meet.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import socket
import tempfile
import time
from collections.abc import Iterator, Mapping
from pathlib import Path

#: ROS domain ids (rcl accepts up to 232 on Linux).
MAX_DOMAIN_ID = 232
#: The ids a run picks from: 0 is everybody's default, above 101 the ports can clash with
#: Linux's ephemeral ports (ROS 2 docs, "The ROS_DOMAIN_ID").
PICK_RANGE = range(1, 102)
PROBED_PARTICIPANTS = 10
_PORT_BASE, _DOMAIN_GAIN, _UNICAST_OFFSET, _PARTICIPANT_GAIN = 7400, 250, 10, 2
_LEASES = Path(tempfile.gettempdir())


class DomainError(ValueError):
    """``ROS_DOMAIN_ID`` is not a domain id, or no free domain was found."""


def given_domain(env: Mapping[str, str] = os.environ) -> int | None:
    """The domain id the user set in ``ROS_DOMAIN_ID`` (None: unset or empty). Raises
    DomainError for anything but an integer in 0..`MAX_DOMAIN_ID`."""
    text = env.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
        raise DomainError(f"ROS_DOMAIN_ID={text!r}: must be an integer in 0..{MAX_DOMAIN_ID}")
    return int(text)


def discovery_port(domain_id: int, participant: int = 0) -> int:
    """The RTPS unicast discovery port of participant index ``participant`` in a domain."""
    return _PORT_BASE + _DOMAIN_GAIN * domain_id + _UNICAST_OFFSET + _PARTICIPANT_GAIN * participant


def _bind(port: int) -> socket.socket | None:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("0.0.0.0", port))
    except OSError:
        sock.close()
        return None
    return sock


def _lease(domain_id: int) -> int | None:
    """The open, flocked lease file of the domain, or None if another process holds it."""
    path = _LEASES / f"omnicrawler-ros-domain-{domain_id}.lock"
    fd = os.open(path, os.O_RDONLY | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


@contextlib.contextmanager
def _reserved(domain_id: int) -> Iterator[bool]:
    """Hold the domain (its lease and the port of participant 0) while nobody is on it:
    yields True, or False (and holds nothing) if it is taken."""
    with contextlib.ExitStack() as held:
        fd = _lease(domain_id)
        if fd is None:
            yield False
            return
        held.callback(os.close, fd)
        port = _bind(discovery_port(domain_id))
        if port is None:
            yield False
            return
        held.enter_context(port)
        for index in range(1, PROBED_PARTICIPANTS):
            probe = _bind(discovery_port(domain_id, index))
            if probe is None:
                yield False
                return
            probe.close()
        yield True


@contextlib.contextmanager
def run_domain(env: Mapping[str, str] = os.environ) -> Iterator[tuple[int, bool]]:
    """(domain id, picked): ``ROS_DOMAIN_ID`` if given, else a random free id of `PICK_RANGE`,
    held (its lease and participant-0 port) until the block ends. Raises DomainError for a bad
    ``ROS_DOMAIN_ID`` or when every id of the range is in use."""
    given = given_domain(env)
    if given is not None:
        yield given, False
        return
    for domain_id in random.sample(PICK_RANGE, len(PICK_RANGE)):
        with _reserved(domain_id) as free:
            if free:
                yield domain_id, True
                return
    raise DomainError(
        f"no free ROS domain in {PICK_RANGE.start}..{PICK_RANGE.stop - 1}: set ROS_DOMAIN_ID"
    )


@contextlib.contextmanager
def lowest_free_domain(base: int, poll_s: float = 0.05) -> Iterator[int]:
    """The lowest free domain id from ``base`` to the top of `PICK_RANGE`, held (its lease and
    participant-0 port, as `run_domain` holds a picked one) until the block ends or the process
    dies; waits while all are taken. What ``omnicrawler envelope`` runs each cell on."""
    while True:
        for domain_id in range(base, PICK_RANGE.stop):
            with _reserved(domain_id) as free:
                if free:
                    yield domain_id
                    return
        time.sleep(poll_s)
