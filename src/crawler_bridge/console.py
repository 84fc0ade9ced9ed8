"""The ``bridge`` console script (:func:`crawler_msgs_py.console.run_main`): Ctrl-C while it is
still importing exits 0, as a Ctrl-C while it starts up."""

from crawler_msgs_py.console import run_main


def bridge() -> int:
    return run_main("crawler_bridge.main", 0)
