"""Typed errors of the CAN driver, raised at its API boundary and caught at the node boundary.

python-can's own exceptions never leave :mod:`crawler_hw_bridge`: :func:`translate` maps them
(and the OSError a driver may raise) onto this hierarchy.
"""

from __future__ import annotations

import can


class CrawlerCanError(Exception):
    """Base of every error the CAN driver raises."""


class CanInitError(CrawlerCanError):
    """The bus (or the protocol description) could not be set up."""


class CanTimeoutError(CrawlerCanError):
    """Something the driver waited for (boards ready, a frame sent) did not happen in time."""


class CanOperationError(CrawlerCanError):
    """A send or receive on an open bus failed (bus-off, interface down, buffer full, ...)."""


def translate(exc: BaseException) -> CrawlerCanError:
    """The :class:`CrawlerCanError` for a python-can exception or an OSError (message kept)."""
    if isinstance(exc, CrawlerCanError):
        return exc
    if isinstance(exc, can.CanInitializationError | can.CanInterfaceNotImplementedError):
        return CanInitError(str(exc))
    if isinstance(exc, can.CanTimeoutError):
        return CanTimeoutError(str(exc))
    return CanOperationError(f"{type(exc).__name__}: {exc}")
