"""A tiny progress bar on stderr, drawn only for a person watching a terminal.

Nothing is written when the stream is not a TTY (pipes, CI logs, tests) or
when ``quiet`` is set, so machine-read output never sees it::

    with Progress(len(methods), "compare", quiet=args.quiet) as bar:
        for m in methods:
            ...
            bar.update(label=m)
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from vfplan_pin._jit import phase

__all__ = ["Progress"]


class Progress:
    """``label [#########---------]  12/40  30%``, redrawn in place on a TTY.

    Args:
        total: Number of steps (``None`` or 0: a counter without a bar).
        label: Text before the bar.
        stream: Where to draw (default ``sys.stderr``, looked up at creation).
        quiet: Draw nothing.
        width: Bar width in characters.
        min_interval_s: Redraw at most this often (the last step is always drawn).
    """

    def __init__(self, total: int | None = None, label: str = "", *, stream: TextIO | None = None,
                 quiet: bool = False, width: int = 30, min_interval_s: float = 0.1):
        self.total = int(total) if total else 0
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = max(5, int(width))
        self.min_interval_s = float(min_interval_s)
        self.done = 0
        self._last = -1.0
        self._shown = 0  # characters on the current line
        isatty = getattr(self.stream, "isatty", None)
        try:
            tty = bool(isatty()) if callable(isatty) else False
        except (ValueError, OSError):  # a closed stream
            tty = False
        self.enabled = tty and not quiet

    def update(self, n: int = 1, *, label: str | None = None) -> None:
        """Advance by ``n`` steps (and optionally change the label: a new phase, see :func:`vfplan_pin._jit.phase`)."""
        self.done += int(n)
        if label is not None:
            if label != self.label:
                phase(label)
            self.label = label
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < self.min_interval_s and not (self.total and self.done >= self.total):
            return
        self._last = now
        self._draw()

    def _draw(self) -> None:
        if self.total:
            frac = min(1.0, max(0.0, self.done / self.total))
            fill = int(round(frac * self.width))
            text = (f"{self.label} [{'#' * fill}{'-' * (self.width - fill)}] "
                    f"{self.done}/{self.total} {frac * 100:3.0f}%")
        else:
            text = f"{self.label} {self.done}"
        pad = max(0, self._shown - len(text))
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self._shown = len(text)

    def close(self) -> None:
        """Erase the bar (the line is left clean for the next output)."""
        if self.enabled and self._shown:
            self.stream.write("\r" + " " * self._shown + "\r")
            self.stream.flush()
            self._shown = 0
        self.enabled = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
