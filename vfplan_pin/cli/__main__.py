"""``python -m vfplan_pin.cli``: the ``vfplan`` command."""

from vfplan_pin.cli import console_main

console_main()
