"""``vfplan examples``: the shipped example scenarios, listed or copied out to edit.

``vfplan examples`` prints one line per scenario (file name and the first
sentence of its ``description:``); ``vfplan examples --copy DIR`` copies the
scenario files into ``DIR`` (created if needed).  It never overwrites: if any
of the files is already in ``DIR`` it prints one line, ``vfplan: error:
<command line>: --copy: ...``, exits 2 and writes nothing.  The copies name
their robots by name (``robot: denso_vs6556``), which any scenario anywhere may
do: the shipped robots come with the package (:mod:`vfplan_pin.io.shipped`)::

    mkdir try && cd try
    vfplan examples --copy .
    vfplan plan paper_task1.yaml

Only ``argparse`` and :mod:`pathlib` are imported with this module (``vfplan
--help`` builds its parser); YAML is read when the list is printed.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from vfplan_pin.cli.common import COMMAND_LINE
from vfplan_pin.errors import InputError, ScenarioError
from vfplan_pin.io.shipped import shipped_dir

__all__ = ["add_parser", "cmd_examples", "example_files", "describe"]
#: The longest description shown (one line each).
DESCRIPTION_CHARS = 90


def add_parser(sub) -> None:
    """Add ``examples`` to the ``vfplan`` sub-command parsers."""
    pe = sub.add_parser("examples", help="list the shipped example scenarios; --copy DIR copies them out to edit")
    pe.add_argument("--copy", type=Path, default=None, metavar="DIR",
                    help="copy the scenario files into DIR (created if needed; existing files are never overwritten)")
    pe.set_defaults(func=cmd_examples)


def example_files() -> list[Path]:
    """The shipped scenario files, by name."""
    return sorted(shipped_dir("scenarios").glob("*.yaml"))


def describe(path: Path) -> str:
    """The first sentence of a scenario's ``description:`` (empty when it has none)."""
    from vfplan_pin.io.schema import load_yaml

    data = load_yaml(path, ScenarioError)
    text = " ".join(str(data.get("description", "") if isinstance(data, dict) else "").split())
    first = re.split(r"(?<=[.!?])\s", text, maxsplit=1)[0]
    if len(first) > DESCRIPTION_CHARS:
        first = first[:DESCRIPTION_CHARS].rsplit(" ", 1)[0] + " ..."
    return first


def cmd_examples(args: argparse.Namespace) -> int:
    """Run ``vfplan examples``: list the shipped scenarios, or copy them into ``--copy DIR``."""
    files = example_files()
    if args.copy is None:
        width = max((len(f.name) for f in files), default=0)
        for f in files:
            print(f"{f.name:<{width}}  {describe(f)}")
        print(f"({len(files)} scenarios in {shipped_dir('scenarios')}; `vfplan examples --copy DIR` copies them out)")
        return 0
    _copy(files, args.copy)
    names = [f.name for f in files]
    first = "paper_task1.yaml" if "paper_task1.yaml" in names else names[0] if names else None
    print(f"copied {len(files)} scenarios to {args.copy}" + (f" (plan one: vfplan plan {args.copy / first})"
                                                            if first else ""))
    return 0


def _copy(files: list[Path], dest: Path) -> None:
    """Copy ``files`` into ``dest``: all of them, or (bad input, an interrupt, a full disk) none."""
    if dest.exists() and not dest.is_dir():
        raise InputError(COMMAND_LINE, "--copy", "a folder to copy the examples into (this is a file)", str(dest))
    clash = [dest / f.name for f in files if (dest / f.name).exists() or (dest / f.name).is_symlink()]
    if clash:
        more = f" and {len(clash) - 1} more" if len(clash) > 1 else ""
        raise InputError(COMMAND_LINE, "--copy", "a folder without the example files (nothing is overwritten; "
                         "nothing copied)", f"{clash[0].name}{more} already in {dest}")
    created = not dest.exists()
    written: list[Path] = []
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for f in files:
            target = dest / f.name
            with open(target, "xb") as out:  # "x": fails if the file appeared meanwhile, never overwrites
                written.append(target)
                out.write(f.read_bytes())
    except BaseException:
        for p in written:
            p.unlink(missing_ok=True)
        if created:
            try:
                dest.rmdir()
            except OSError:
                pass
        raise
