"""Every failure a user can cause is a :class:`PropwatchError` with a message they can act on.

The CLI prints ``error: <message>`` and exits with code 2 for these; anything else is a bug.
"""

from __future__ import annotations


class PropwatchError(Exception):
    """Base class of all user-facing errors."""


class InputNotFoundError(PropwatchError):
    """A file or folder named by the user does not exist."""


class UnsupportedFormatError(PropwatchError):
    """The input is not in any format propwatch reads (or not the one asked for)."""


class CorruptFileError(PropwatchError):
    """The input is in a known format but is truncated or damaged."""


class MissingSignalError(PropwatchError):
    """A signal or topic that the operation needs is not in the input."""


class InvalidValueError(PropwatchError):
    """An argument, label, vehicle description or flight content is invalid."""


class ModelError(PropwatchError):
    """A model file is missing, corrupt, of another version or unfit for the input."""


class IncompatibleFlightError(PropwatchError):
    """A flight cannot feed a model or feature set: a signal it needs is missing, the flight is
    logged too slowly, or its vehicle's rotor layout is another."""
