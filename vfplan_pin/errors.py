"""One exception tree for vfplan-pin.

Expected planning outcomes (target not reached, local minimum, collision) are a
:class:`~vfplan_pin.result.Status` in the result, never an exception.  These
exceptions are for misuse and bad input only.
"""

from __future__ import annotations

__all__ = ["VfplanError", "InputError", "ScenarioError", "RobotError"]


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

    def _message(self) -> str:
        msg = f"{self.file}: {self.key_path}: {self.expected}"
        if self.got is not None:
            got = repr(self.got)
            if len(got) > 80:
                got = got[:77] + "..."
            msg += f" (got {got})"
        return _one_line(msg)


def _one_line(text: str) -> str:
    """Escape anything that is not printable (newlines, separators, controls): one line, always."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ScenarioError(InputError):
    """A scenario file is malformed or describes an impossible problem."""


class RobotError(InputError):
    """A robot file or its URDF is malformed, or a robot name is unknown."""
