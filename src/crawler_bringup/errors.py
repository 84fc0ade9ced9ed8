"""Errors of the command-line tools."""


class UsageError(Exception):
    """Bad command-line input; printed as one line, exit code 2."""
