"""The ``curvhist`` command line: one entry point, one subcommand per job.

Exit codes: 0 success, 2 bad input (unreadable mesh, invalid option; a one-line message on
standard error), 1 internal error. Nothing is written to the output on failure.

Modules: :mod:`~curvhist.cli.parser` (one small builder per subcommand; options checked by
their argparse ``type``), :mod:`~curvhist.cli.commands` (what each subcommand does) and
:mod:`~curvhist.cli.summaries` (what they print).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import warnings
from contextlib import contextmanager

from ..errors import MeshError
from .parser import EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_OK, build_parser
from .summaries import format_evaluation, format_histogram, format_summary

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INTERNAL",
    "EXIT_OK",
    "build_parser",
    "format_evaluation",
    "format_histogram",
    "format_summary",
    "main",
]


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (``--help`` exits, as argparse does)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # a refused option: one line printed, code 2 (--help: 0)
        if not stop.code:
            raise
        return int(stop.code)
    with _interrupt_handler_kept(argv is not None):
        return _run(args, argv)


def _run(args, argv: list[str] | None) -> int:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            # Python's default: resource warnings are for developers (an import cut short by
            # Ctrl-C in the writers' preload thread left one beside "interrupted").
            warnings.simplefilter("ignore", ResourceWarning)
            warnings.showwarning = _one_line_warning
            return args.run(args)
    except (MeshError, OSError, ValueError) as error:  # bad input or a bad option
        print(f"curvhist: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("curvhist: interrupted", file=sys.stderr)
        if argv is None:  # the command itself, not a call from Python code
            _exit_at_once(130)
        return 130
    except BaseException as error:  # noqa: BLE001 - a Rust panic arrives as BaseException
        print(f"curvhist: internal error: {type(error).__name__}: {error}", file=sys.stderr)
        return EXIT_INTERNAL


@contextmanager
def _interrupt_handler_kept(keep: bool):
    """A command ignores Ctrl-C once its output folder is swapped in (the run has finished:
    :meth:`~curvhist.output_folder.OutputFolder.commit`); called from Python (``keep``), the
    caller's handler is given back afterwards."""
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGINT) if keep and main_thread else None
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"curvhist: warning: {message}", file=sys.stderr)


def _exit_at_once(code: int) -> None:
    """End the process now: after Ctrl-C the stages have stopped and the output folder has
    been cleaned up (the ``with`` blocks have unwound), but the interpreter's teardown of
    numpy, scipy and matplotlib would still take 0.3-1 s on a loaded machine."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
