"""Typed errors of the contract."""


class MalformedMessageError(ValueError):
    """A message does not satisfy the contract (wrong length, unknown name, NaN/inf, ...).

    The text says which field was wrong and what was expected, so a node can log it as is.
    """
