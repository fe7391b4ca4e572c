"""The ``vfplan`` command line: one module per command, each registered here.

Exit codes: 0 success, 1 planned but not successful, 2 bad input.

Every flag's value is checked before anything is planned or written; a bad one
gets one line, ``vfplan: error: <command line>: --flag: expected ... (got ...)``,
and exit code 2.  Each command is a module of :mod:`vfplan_pin.cli` with an
``add_parser(sub)`` that declares its flags and picks its function with
argparse's ``set_defaults(func=...)``.
"""

from __future__ import annotations

import argparse
import sys

from vfplan_pin import __version__
from vfplan_pin.cli import bench, compare, covers, import_moveit, plan, run, sweep, validate, view
from vfplan_pin.cli.common import COMMAND_LINE
from vfplan_pin.errors import ConfigError, InputError

__all__ = ["main", "console_main", "COMMAND_LINE", "COMMANDS"]

#: The command modules, in the order ``vfplan --help`` lists them.
COMMANDS = (plan, view, validate, compare, covers, run, import_moveit, bench, sweep)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vfplan", description="Virtual-force motion planning for manipulators.")
    p.add_argument("--version", action="version", version=f"vfplan {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the ``vfplan`` command with ``argv`` (default ``sys.argv[1:]``); its exit code."""
    args = _parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (InputError, ConfigError) as exc:
        print(f"vfplan: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an unwritable --out
        print(f"vfplan: error: {getattr(exc, 'filename', '') or ''}: cannot write results "
              f"({exc.strerror or exc})", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vfplan: interrupted; nothing written", file=sys.stderr)
        return 130


def console_main() -> None:  # pragma: no cover - the installed `vfplan` command
    """Entry point of the ``vfplan`` command: :func:`main`, without nanobind's exit-time leak report."""
    try:
        from vfplan_pin.adapters.ompl import silence_leak_warnings

        silence_leak_warnings()
    except ImportError:
        pass
    sys.exit(main())
