"""The ``vfplan`` command line (see :mod:`vfplan_pin.cli.main`)."""

from vfplan_pin.cli.main import console_main, main

__all__ = ["main", "console_main"]
