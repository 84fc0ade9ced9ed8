"""The simulation's error type."""


class SimError(RuntimeError):
    """The simulation cannot start or was used in the wrong state."""
