"""The error types that runner_usd raises on bad input.

Every error carries a one-line message that names *where* (file, prim, key or parameter),
*what* (the offending value) and *what is allowed*. The command line prints that line and
exits with code 2; it never shows a traceback for these.
"""

from __future__ import annotations

__all__ = ["RunnerError", "ParameterError", "InputError", "OutputExistsError"]


class RunnerError(Exception):
    """Base class of runner_usd's own errors (exit code 2 on the command line)."""

    exit_code = 2


class ParameterError(RunnerError, ValueError):
    """A gene or model parameter is non-finite, out of range or inconsistent.

    Parameters
    ----------
    name : str
        The parameter (gene name or option).
    value : object
        The offending value.
    allowed : str
        What is allowed, e.g. ``"[0.3, 3.0] m"``.
    where : str, optional
        Context such as a file, a prim or the index of an individual in a batch.
    """

    def __init__(self, name: str, value: object, allowed: str, where: str = ""):
        self.name, self.value, self.allowed, self.where = name, value, allowed, where
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}{name} = {value!r} is not allowed; allowed: {allowed}")


class InputError(RunnerError):
    """A file or spec cannot be used (missing, unreadable, malformed, wrong content)."""


class OutputExistsError(RunnerError):
    """An output file exists and ``force`` was not given."""

    def __init__(self, path):
        self.path = path
        super().__init__(f"{path}: exists; pass --force to overwrite")
