"""The ``vfplan`` command line: the console entry point (the commands are in :mod:`vfplan_pin.cli.main`).

**Ctrl-C.** :func:`console_main` takes over SIGINT before it imports anything
heavy (this file imports nothing but ``sys``, and ``vfplan_pin/__init__.py`` is
as cheap), so that a Ctrl-C at any moment, during the imports, the compilation
of the kernels, planning, timing or writing, ends the command with one line,
``vfplan: interrupted``, and exit code 130: no traceback, and
no partial result folder (results are written to a temporary folder and renamed
into place, :func:`vfplan_pin.io.result_dir.write_result_dir`).  The first Ctrl-C
raises ``KeyboardInterrupt`` where the program is, so that the cleanup on the
way out runs; a second one ends the process at once; once the command is over
(its exit code known) Ctrl-C is ignored, so that Python's teardown does not die
by the signal.  Only the moment between the interpreter's start and the first
line of :func:`console_main` (the ``import`` of this package) is left to
Python's own handler.

**Phases.** When ``$VFPLAN_PHASE_FILE`` names a file, the command appends a
line to it as it enters each phase: ``imports`` (here, before the commands are
imported), ``compile`` and ``plan`` (:func:`vfplan_pin._jit.warm_up`: the
kernels are compiled or loaded, then the planner starts), then the labels of
``vfplan plan``'s progress (``timing``, ``write``; ``report`` with ``--html``).
``tests/test_sigint.py`` waits for a phase there before it interrupts it.

**The compile notice.** A run that has to compile the kernels (the first one
on a machine, or after numba or the kernels changed) says so on stderr first,
in one line (:data:`vfplan_pin._jit.COMPILE_NOTICE`); ``--quiet`` silences it.
"""

import sys

__all__ = ["console_main", "INTERRUPTED"]

#: The one line of an interrupted command (the same as :func:`vfplan_pin.cli.main.main` prints).
INTERRUPTED = "vfplan: interrupted"
_interrupted = False


def _on_sigint(signum, frame):  # pragma: no cover - exercised in subprocesses (tests/test_sigint.py)
    """First Ctrl-C: ``KeyboardInterrupt`` here (the cleanup runs); a second one: leave at once."""
    global _interrupted
    if _interrupted:
        import os

        os._exit(130)
    _interrupted = True
    raise KeyboardInterrupt


def _drop_interrupt_reports(hook):
    """``sys.unraisablehook`` that drops the "Exception ignored in ..." report of a KeyboardInterrupt."""

    def unraisable(info):
        if info.exc_type is not None and issubclass(info.exc_type, KeyboardInterrupt):
            return
        hook(info)

    return unraisable


def console_main() -> None:  # pragma: no cover - the installed `vfplan` command, run in subprocesses by the tests
    """Entry point of the ``vfplan`` command (and of ``python -m vfplan_pin.cli``)."""
    import signal

    signal.signal(signal.SIGINT, _on_sigint)
    sys.unraisablehook = _drop_interrupt_reports(sys.unraisablehook)
    code = 130
    try:
        try:
            from vfplan_pin import _jit

            _jit.phase("imports")
            if "--quiet" not in sys.argv[1:]:
                _jit.set_notice(lambda line: print(line, file=sys.stderr, flush=True))
            from vfplan_pin.cli.main import main

            code = main()
        finally:
            # from here on a Ctrl-C is ignored: the command is over (or reporting its interrupt), and Python's
            # teardown would otherwise die by the signal (exit -2, the default handler is back by then)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    except KeyboardInterrupt:
        code = 130
        print(INTERRUPTED, file=sys.stderr, flush=True)
    if "ompl" in sys.modules:  # nanobind's leak report at exit (OMPL objects in module globals): drop it
        from vfplan_pin.adapters.ompl import silence_leak_warnings

        silence_leak_warnings()
    sys.exit(code)
