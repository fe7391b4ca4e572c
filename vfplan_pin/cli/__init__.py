"""The ``vfplan`` command line (see :mod:`vfplan_pin.cli.main`): one module per command."""

from vfplan_pin.cli.main import console_main
from vfplan_pin.cli.main import main as main  # the command as a function (tests, embedding)

__all__ = ["console_main"]
