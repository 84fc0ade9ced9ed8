"""Console scripts: a Ctrl-C while the command is still importing ends it quietly, with the code
the command gives for a Ctrl-C (130 for ``omnicrawler``, 0 for a node), before it starts."""

import configparser
import importlib
import sys
from pathlib import Path

import pytest

from crawler_msgs_py.console import run_main

MODULE = """
import os, signal
os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C halfway through the imports
import json  # the rest of the import still runs
STARTED = []
def main():
    STARTED.append(True)
    return 0
"""


@pytest.fixture
def module(tmp_path, monkeypatch):
    def make(name, text):
        (tmp_path / f"{name}.py").write_text(text)
        return name

    monkeypatch.syspath_prepend(str(tmp_path))
    yield make
    for name in [n for n in sys.modules if n.startswith("slow_cli")]:
        del sys.modules[name]


def test_ctrl_c_while_importing_exits_with_the_interrupted_code_and_never_starts(module):
    name = module("slow_cli", MODULE)
    assert run_main(name, 130) == 130
    assert importlib.import_module(name).STARTED == []


def test_without_ctrl_c_main_runs_and_its_code_is_returned(module):
    name = module("slow_cli_quiet", "def main():\n    return 7\n")
    assert run_main(name, 130) == 7


def test_every_console_script_goes_through_run_main():
    """setup.cfg's console scripts are the `console` modules' entry points, each naming a module
    with a ``main``."""
    cfg = configparser.ConfigParser()
    cfg.read(Path(__file__).resolve().parents[1] / "setup.cfg")
    lines = [x for x in cfg["options.entry_points"]["console_scripts"].splitlines() if x.strip()]
    assert lines
    for line in lines:
        target = line.split("=", 1)[1].strip()
        module_name, function = target.split(":")
        assert module_name.endswith(".console"), line
        assert callable(getattr(importlib.import_module(module_name), function))
