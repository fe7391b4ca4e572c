"""The ``vfplan`` command line: one module per command, each registered here.

Exit codes: 0 success, 1 planned but not successful, 2 bad input.

Every flag's value is checked before anything is planned or written; a bad one
gets one line, ``vfplan: error: <command line>: --flag: expected ... (got ...)``,
and exit code 2; a value argparse itself refuses (an unknown choice, ``--rate abc``,
a missing argument or command, an unknown flag) too (:class:`_Parser`).  Each command
is a module of :mod:`vfplan_pin.cli` with an ``add_parser(sub)`` that declares its flags
and picks its function with argparse's ``set_defaults(func=...)``.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import NoReturn

from vfplan_pin import __version__
from vfplan_pin.cli import bench, compare, covers, examples, import_moveit, plan, run, sweep, validate, view
from vfplan_pin.cli.common import COMMAND_LINE
from vfplan_pin.errors import ConfigError, InputError
from vfplan_pin.io.result_dir import set_command

__all__ = ["main", "COMMAND_LINE", "COMMANDS", "UsageError", "usage_error"]

#: The command modules, in the order ``vfplan --help`` lists them.
COMMANDS = (plan, view, validate, compare, covers, run, import_moveit, bench, sweep, examples)


class UsageError(InputError):
    """A command line argparse refused (raised by :meth:`_Parser.error`, printed as one line, exit 2)."""


_ARGUMENT_RE = re.compile(r"^argument (?P<flag>[^:]+): (?P<what>.*)$", re.S)
_CHOICE_RE = re.compile(r"^invalid choice: (?P<got>.*?) \(choose from (?P<choices>.*)\)$", re.S)
_TYPE_RE = re.compile(r"^invalid (?P<type>\w+) value: (?P<got>.*)$", re.S)
_TYPE_WORDS = {"float": "a number", "int": "an integer", "Path": "a path"}


class _Words(str):
    """A ``got`` printed as words, unquoted (``(got nothing)``)."""

    def __repr__(self) -> str:
        return str(self)


def usage_error(message: str, parser: argparse.ArgumentParser | None = None) -> UsageError:
    """Argparse's ``message`` as ``<command line>: --flag: what was expected (got ...)``."""
    msg = " ".join(str(message).split())
    m = _ARGUMENT_RE.match(msg)
    if m:
        flag = m["flag"].split("/")[-1] if m["flag"].startswith("-") else m["flag"].upper()
        what = m["what"]
        if c := _CHOICE_RE.match(what):
            choices = c["choices"].replace("'", "")
            return UsageError(COMMAND_LINE, flag, f"one of: {choices}", _unquote(c["got"]))
        if t := _TYPE_RE.match(what):
            return UsageError(COMMAND_LINE, flag, _TYPE_WORDS.get(t["type"], f"a {t['type']} value"),
                              _unquote(t["got"]))
        if what == "expected one argument":
            return UsageError(COMMAND_LINE, flag, "a value after the flag", _Words("nothing"))
        if (g := re.search(r" \(got (.*)\)$", what)) is not None:  # an ArgumentTypeError of ours
            return UsageError(COMMAND_LINE, flag, what[: g.start()], _unquote(g[1]))
        return UsageError(COMMAND_LINE, flag, what, None)
    if msg.startswith("the following arguments are required: "):
        names = msg.split(": ", 1)[1]
        first = names.split(", ")[0]
        flag = first.split("/")[-1] if first.startswith("-") else first.upper()
        subs = [a for a in (parser._actions if parser is not None else [])
                if isinstance(a, argparse._SubParsersAction) and a.dest == first]
        if subs:
            return UsageError(COMMAND_LINE, flag, f"a command, one of: {', '.join(subs[0].choices)}",
                              _Words("nothing"))
        return UsageError(COMMAND_LINE, flag, f"a required argument ({names})", _Words("nothing"))
    if msg.startswith("unrecognized arguments: "):
        rest = msg.split(": ", 1)[1]
        return UsageError(COMMAND_LINE, rest.split()[0], "a known flag or argument (see --help)", rest)
    return UsageError(COMMAND_LINE, "<arguments>", msg, None)


def _unquote(text: str) -> str:
    t = text.strip()
    return t[1:-1] if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"" else t


class _Parser(argparse.ArgumentParser):
    """argparse, with every refusal one line (``vfplan: error: <command line>: --flag: ...``, exit 2).

    Sub-command parsers are of this class too (``add_subparsers`` makes them of their parent's).
    ``--help`` and ``--version`` print as argparse does and exit 0.
    """

    def error(self, message: str) -> NoReturn:
        raise usage_error(message, self)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="vfplan", description="Virtual-force motion planning for manipulators.")
    p.add_argument("--version", action="version", version=f"vfplan {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the ``vfplan`` command with ``argv`` (default ``sys.argv[1:]``); its exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = _parser().parse_args(argv)
    except UsageError as exc:
        print(f"vfplan: error: {exc}", file=sys.stderr)
        return 2
    set_command(argv)  # the command line the result folders' markers record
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
        print("vfplan: interrupted", file=sys.stderr)  # a result folder is written whole or not at all
        return 130
