"""``ros2 run omnicrawler sim_bridge``: the generic bridge node over the backend named by the
``backend`` parameter (default the pybullet `SimBackend`), plus the ``snapshot`` service.

Parameters: config/sim_bridge.yaml (bridge parameters of `crawler_control.bridge_node` and the
backend's below). ``gui:=true`` opens the pybullet GUI when a display exists (``DISPLAY`` set),
else it warns and stays headless.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from crawler_control.bridge_node import BridgeNode
from crawler_control.node_runtime import spin_node
from crawler_control.params import ParamSpec
from crawler_msgs_py.backend import BACKENDS, Backend, load_backend
from crawler_msgs_py.names import Services

NODE_NAME = "sim_bridge"

#: Backend parameters of the sim_bridge node (read-only: they shape the world at start).
BACKEND_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "backend", "sim", "which backend drives the robot", read_only=True, choices=tuple(BACKENDS)
    ),
    ParamSpec(
        "scenario",
        "vertical_acrylic",
        "pipe world: a name from config/scenarios/ or a path to a scenario YAML",
        read_only=True,
    ),
    ParamSpec("physics_hz", 1000.0, "physics rate, Hz", lo=50.0, hi=10000.0, read_only=True),
    ParamSpec("gui", False, "open the pybullet GUI (needs a display)", read_only=True),
    ParamSpec(
        "mu",
        -1.0,
        "wall friction coefficient; < 0: the scenario's value",
        lo=-1.0,
        hi=5.0,
        read_only=True,
    ),
    ParamSpec(
        "sea",
        "on",
        "J2/J3 as SEAs ('on') or as the spring-only robot's passive springs ('off')",
        read_only=True,
        choices=("on", "off"),
    ),
    ParamSpec("snapshot_dir", "", "directory for snapshot PNGs ('' = the current directory)"),
)


def make_backend(params: Mapping[str, Any], **sim_kwargs: Any) -> Backend:
    """The pybullet backend (``params['backend']`` must be 'sim'), configured from the
    parameters above. The robot's springs and SEA set-up (``sim_kwargs``: SimBackend ``joints``
    / ``preload_from``) default to what ``omnicrawler run`` builds for the scenario
    (config/run.yaml), so a launched robot is the same robot.

    Raises ValueError (unknown backend, bad scenario or value), ImportError (not installed).
    """
    if params["backend"] != "sim":
        raise ValueError(
            f"backend {params['backend']!r} goes through the CAN path: run hw_bridge "
            "(config/hw_bridge.yaml); sim_bridge runs 'sim'"
        )
    cls = load_backend(params["backend"])
    gui = bool(params["gui"])
    if gui and not os.environ.get("DISPLAY"):
        import rclpy.logging

        rclpy.logging.get_logger(NODE_NAME).warning("gui:=true but no DISPLAY: running headless")
        gui = False
    mu = params["mu"]
    if not sim_kwargs:
        from crawler_control.run import RunOptions, plan_run

        # hw_bridge's emulated plant has no `sea` parameter: its SEA boards are SEAs.
        sea = params.get("sea", "on")
        opts = RunOptions(params["scenario"], mu=None if mu < 0 else mu, sea=sea)
        sim_kwargs = plan_run(opts).sim_kwargs
    return cls(
        scenario=params["scenario"],
        physics_hz=params["physics_hz"],
        gui=gui,
        mu=None if mu < 0 else mu,
        **sim_kwargs,
    )


def _add_snapshot_service(node: BridgeNode) -> None:
    from std_srvs.srv import Trigger

    def snapshot(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        directory = Path(node.params["snapshot_dir"] or ".")
        path = directory / f"snapshot_{node.now_s():010.4f}s.png"
        try:
            directory.mkdir(parents=True, exist_ok=True)
            node.backend.snapshot(str(path))
        except Exception as exc:  # a render failure is reported, not raised
            response.success, response.message = False, f"snapshot failed: {exc}"
        else:
            response.success, response.message = True, str(path.resolve())
        return response

    node.create_service(Trigger, Services.SNAPSHOT, snapshot)


def make_node(**node_kwargs: Any) -> BridgeNode:
    """The sim_bridge node (keyword arguments go to `BridgeNode`, e.g. ``context``)."""
    node = BridgeNode(make_backend, node_name=NODE_NAME, backend_specs=BACKEND_SPECS, **node_kwargs)
    if hasattr(node.backend, "snapshot"):
        _add_snapshot_service(node)
    return node


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``sim_bridge``: spin until SIGINT; exit 0, or 2 on bad parameters."""
    return spin_node(make_node, argv)


if __name__ == "__main__":
    sys.exit(main())
