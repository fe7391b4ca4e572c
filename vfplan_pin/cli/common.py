"""What every ``vfplan`` command shares: the "file" of a flag's error, a flag's value checked by its config object."""

from __future__ import annotations

import argparse
from typing import Any

from vfplan_pin.errors import ConfigError, InputError

__all__ = ["COMMAND_LINE", "options_from_flags", "fmt"]

#: The "file" of a flag's error: ``vfplan: error: <command line>: --flag: ...``.
COMMAND_LINE = "<command line>"


def options_from_flags(cls: type, args: argparse.Namespace, flags: dict[str, tuple[str, str]],
                       base: Any = None, fields: dict[str, Any] | None = None) -> Any:
    """A config object from command-line flags, checked by the object's own declared rules.

    Args:
        cls: The config class (:mod:`vfplan_pin.config`).
        args: The parsed flags.
        flags: Field name -> ``(argparse attribute, flag)`` of the flags that set it.
        base: The object the flags change (default: ``cls()``).
        fields: Without ``base``: field values the flags go on top of (e.g. those a file set), the
            object made anew from them (so that the fields a class fills from others, such as a
            profile's, are filled from the result).

    Raises:
        InputError: ``<command line>: --flag: expected ...``, for the first value its rule refuses.
    """
    import dataclasses

    changes = {key: getattr(args, attr) for key, (attr, _) in flags.items() if getattr(args, attr) is not None}
    try:
        return dataclasses.replace(base, **changes) if base is not None else cls(**{**(fields or {}), **changes})
    except ConfigError as exc:
        flag = flags[exc.field][1] if exc.field in flags else exc.key
        raise InputError(COMMAND_LINE, flag, exc.expected, exc.got) from None


def fmt(x: float | None, unit: str = "", scale: float = 1.0, prec: int = 1) -> str:
    """A number for a summary line (``n/a`` when there is none)."""
    return "n/a" if x is None else f"{x * scale:.{prec}f}{unit}"
