"""The backends a ``bridge`` can serve: each backend package registers a :class:`BackendPlugin`
as an entry point in the contract's group (``setup.cfg``); :func:`load_plugin` looks one up
by the ``backend`` parameter's value. This layer never imports a backend.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from crawler_model.params import ParamSpec
from crawler_msgs_py.backend import BACKENDS, ENTRY_POINT_GROUP, Backend

BackendFactory = Callable[[Mapping[str, Any]], Backend]
#: Adds a backend's own interfaces to the node (before the backend starts); returns a cleanup.
Attach = Callable[[Any], Callable[[], None] | None]


def _nothing(_node: Any) -> None:
    return None


@dataclass(frozen=True)
class BackendPlugin:
    """What a backend package registers: the parameters its factory reads (declared on the
    bridge node, read-only), the factory, and optional extra interfaces (``attach``)."""

    specs: tuple[ParamSpec, ...]
    make: BackendFactory
    attach: Attach = _nothing
    #: The pip extra that brings the backend's dependencies (for the error message).
    extra: str = ""


def registered_backends() -> tuple[str, ...]:
    """The backend names installed under the entry-point group, in the contract's order."""
    names = {ep.name for ep in entry_points(group=ENTRY_POINT_GROUP)}
    return tuple(n for n in BACKENDS if n in names) + tuple(sorted(names - set(BACKENDS)))


def load_plugin(name: str) -> BackendPlugin:
    """The plugin registered as ``name``.

    Raises:
        ValueError: no backend of that name is installed (the text lists the installed ones).
        ImportError: the backend's dependencies are missing (the text names the pip extra).
        TypeError: the entry point is not a BackendPlugin.
    """
    found = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
    if not found:
        raise ValueError(f"unknown backend {name!r}; installed: {list(registered_backends())}")
    try:
        plugin = found[0].load()
    except ImportError as exc:
        raise ImportError(
            f"backend {name!r} cannot be loaded ({exc}); install its dependencies "
            f"(pip install 'omnicrawler[sim]' for the simulated backends)"
        ) from exc
    if not isinstance(plugin, BackendPlugin):
        raise TypeError(f"entry point {found[0].value} is not a BackendPlugin")
    return plugin
