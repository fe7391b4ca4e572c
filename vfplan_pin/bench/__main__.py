"""``python -m vfplan_pin.bench mbm ...``: the same as ``vfplan bench mbm``."""

import sys

from vfplan_pin.adapters.ompl import silence_leak_warnings
from vfplan_pin.cli.bench import main

silence_leak_warnings()
sys.exit(main())
