"""The pybullet client of a simulation: an injected BulletClient reset, or a new one."""

from __future__ import annotations

import os
import sys
from typing import Any

import pybullet

from crawler_sim_bridge.errors import SimError
from crawler_sim_bridge.stdio import stdout_to_stderr


def connect(client: Any, gui: bool) -> Any:
    """``client`` reset, if given; else a new DIRECT client (GUI if ``gui``).

    Raises:
        SimError: ``client`` is not a ``pybullet_utils.bullet_client.BulletClient``, or
            ``gui=True`` without a display.
    """
    if client is not None:
        if not hasattr(client, "_client"):
            raise SimError("client: expected a pybullet_utils.bullet_client.BulletClient")
        client.resetSimulation()
        return client
    from pybullet_utils import bullet_client

    if gui and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        # pybullet would print "cannot connect to X server" and exit the process.
        raise SimError("gui=True needs a display, and DISPLAY is not set")
    mode = pybullet.GUI if gui else pybullet.DIRECT
    with stdout_to_stderr():  # pybullet prints "argv[0]=" on stdout when connecting
        return bullet_client.BulletClient(connection_mode=mode)
