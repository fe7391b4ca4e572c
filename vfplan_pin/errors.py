"""One exception tree for vfplan-pin.

Expected planning outcomes (target not reached, local minimum, collision) are a
:class:`~vfplan_pin.engine.result.Status` in the result, never an exception.  These
exceptions are for misuse and bad input only::

    VfplanError
    +-- InputError          bad user input: FILE: KEY.PATH: expected ... (got ...)
    |   +-- ScenarioError   a scenario file
    |   +-- RobotError      a robot file or its URDF
    |   +-- OutputError     a result folder that cannot be written where asked
    +-- ConfigError         API misuse, an invalid parameter (also a ValueError)

The CLI prints any of them as one line, ``vfplan: error: ...``, and exits with code 2.
"""

from __future__ import annotations

import reprlib

__all__ = ["VfplanError", "InputError", "ScenarioError", "RobotError", "OutputError", "ConfigError"]


class VfplanError(Exception):
    """Base class of every error raised by vfplan-pin."""


class InputError(VfplanError):
    """Bad user input: a file, a key path inside it and what was expected.

    The message is one line, ``FILE: KEY.PATH: expected ...``; the CLI prints it
    and exits with code 2.

    Attributes:
        file: The file the input came from (or ``"<api>"``).
        key_path: Dotted key path inside the file, e.g. ``obstacles[1].size``.
        expected: What was expected, in words.
        got: What was found, if relevant.
    """

    def __init__(self, file: str, key_path: str, expected: str, got: object = None):
        self.file = str(file)
        self.key_path = key_path or "<root>"
        self.expected = expected
        self.got = got
        super().__init__(self._message())

    def __reduce__(self):  # picklable (worker processes), whatever the subclass
        return (type(self), (self.file, self.key_path, self.expected, self.got))

    def _message(self) -> str:
        msg = f"{self.file}: {self.key_path}: {self.expected}"
        if self.got is not None:
            msg += f" (got {short_repr(self.got)})"
        return _one_line(msg)


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict, _REPR.maxset = 3, 6, 6, 6, 6
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 60, 60, 40


def short_repr(value: object, width: int = 80) -> str:
    """A bounded repr of a value for an error message, at most ``width`` characters.

    Bounded while it is built (:mod:`reprlib`: 3 levels, 6 items each), never the whole value
    first: a value made of aliases (a YAML alias bomb) can be small in memory and astronomically
    long as text.
    """
    try:
        text = _REPR.repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails still gets its one line
        text = f"<{type(value).__name__}>"
    return text[: width - 3] + "..." if len(text) > width else text


def _one_line(text: str) -> str:
    """Escape anything that is not printable (newlines, separators, controls): one line, always."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ScenarioError(InputError):
    """A scenario file is malformed or describes an impossible problem."""


class RobotError(InputError):
    """A robot file or its URDF is malformed, or a robot name is unknown."""


class OutputError(InputError):
    """The result folder cannot be written where it was asked for."""


_NOT_GIVEN = object()


class ConfigError(VfplanError, ValueError):
    """API misuse or an invalid parameter: ``KEY: expected ..., got ...`` (one line).

    Also a :class:`ValueError`, so ``except ValueError`` keeps working.  Raised by
    the parameter objects' validation (:mod:`vfplan_pin.config`,
    :class:`~vfplan_pin.config.TimingOptions`, ...) and by functions given
    arguments they cannot use; a file's bad content is an :class:`InputError`.

    Attributes:
        key: What was wrong, e.g. ``TimingOptions.rate_hz`` or ``plan_global.planner``.
        field: The parameter's own name (the part of ``key`` after its last dot),
            e.g. ``rate_hz``; the CLI maps it to its flag.
        expected: What was expected, in words.
        got: The value given (``None`` when not relevant).
    """

    def __init__(self, key: str, expected: str, got: object = _NOT_GIVEN):
        self.key = str(key)
        self.field = self.key.rsplit(".", 1)[-1]
        self.expected = str(expected)
        self.got = None if got is _NOT_GIVEN else got
        self._args = (self.key, self.expected) + (() if got is _NOT_GIVEN else (got,))
        msg = f"{self.key}: expected {self.expected}"
        if got is not _NOT_GIVEN:
            msg += f", got {short_repr(got)}"
        super().__init__(_one_line(msg))

    def __reduce__(self):  # picklable (worker processes)
        return (type(self), self._args)
