"""The ``omnicrawler`` console script (:func:`crawler_msgs_py.console.run_main`): Ctrl-C while it
is still importing exits 130, as anywhere later in the CLI."""

from crawler_msgs_py.console import run_main


def omnicrawler() -> int:
    return run_main("crawler_bringup.cli", 130)
