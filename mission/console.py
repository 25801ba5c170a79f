"""What every command-line entry shares, below the commands it serves.

Exit codes, the JSON printer, the option types (:func:`positive_seconds`,
:func:`count`, :func:`seed`), and :func:`guarded`, which runs one command and
turns what went wrong into an exit code and one line: bad input (any
:class:`models.errors.InputError`) exits 2, an interrupt 130, anything else is
an internal error (exit 3; ``SYNCHRON_DEBUG=1`` prints the traceback).
Every command's module and the entry point (``synchron.cli``) use it; it
imports none of them.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
import traceback
import warnings

from models.errors import InputError

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "InputError", "StdoutError",
           "print_json", "guarded", "OneLineParser", "checked_stdout", "plain_warnings", "exit_process", "positive_seconds", "count", "seed"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_INTERRUPTED = 130


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, as every other bad input's:
    ``synchron: error: argument --runs: invalid int value: 'abc' (see synchron compare --help)``,
    exit 2 (its sub-parsers are of the same class)."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"synchron: error: {message} (see {self.prog} --help)\n")


def positive_seconds(text: str) -> float:
    """An option's positive finite number of seconds (argparse type)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got '{text}'") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number of seconds, got '{text}'")
    return v


def count(text: str) -> int:
    """An option's non-negative integer (argparse type)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got '{text}'") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got '{text}'")
    return v


seed = count  # a seed is a non-negative integer too


def print_json(obj) -> None:
    """One JSON object on stdout (numpy values, enums and non-finite floats made JSON-able)."""
    from planners.base import to_jsonable

    sys.stdout.write(json.dumps(to_jsonable(obj), indent=2) + "\n")


def _exit_now(signum, frame) -> None:  # pragma: no cover - runs in a signal handler
    """A second Ctrl-C: stop at once with status 130 (temporary files left
    behind are removed by the next run, see mission.io)."""
    try:
        sys.stdout.flush()
        sys.stderr.write("synchron: interrupted again, stopping now\n")
        sys.stderr.flush()
    finally:
        os._exit(EXIT_INTERRUPTED)


def second_interrupt_exits() -> None:
    """After the first Ctrl-C the clean-up may take a moment; a second one ends the process."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _exit_now)


class StdoutError(InputError):
    """The standard output cannot be written (a full disk, ``/dev/full``, a closed pipe): exit 2."""


def _drop_output(stream) -> None:
    """Point ``stream``'s file at /dev/null, so that what it still buffers is dropped without error."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())
        os.close(devnull)
    except (OSError, AttributeError, ValueError):  # not a real file (a StringIO in tests)
        pass


class _CheckedStdout:
    """``sys.stdout`` while a command runs: a failed write or flush raises
    :class:`StdoutError` (one line, exit 2) instead of an internal error, and
    the output still buffered is dropped, so that the interpreter's last flush
    at exit does not fail (and print a traceback) again."""

    def __init__(self, stream):
        self._stream = stream

    def _failed(self, exc: OSError) -> StdoutError:
        _drop_output(self._stream)
        return StdoutError(f"cannot write to the standard output: {exc.strerror or exc}")

    def write(self, text):
        try:
            return self._stream.write(text)
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self):
        try:
            return self._stream.flush()
        except OSError as exc:
            raise self._failed(exc) from None

    def __getattr__(self, name):
        return getattr(self._stream, name)


@contextlib.contextmanager
def checked_stdout():
    """While inside, a failed write to ``sys.stdout`` raises :class:`StdoutError`
    (argparse's ``--help`` would drop it silently, anything else would end with
    a traceback)."""
    stdout = sys.stdout
    sys.stdout = stdout if isinstance(stdout, _CheckedStdout) else _CheckedStdout(stdout)
    try:
        yield
    finally:
        sys.stdout = stdout


def _format_warning(message, category, filename, lineno, line=None) -> str:
    """A warning as one line for users: ``synchron: warning: MESSAGE`` (the
    category named unless it is a plain UserWarning), without Python's source line."""
    kind = "" if category is UserWarning else f"{category.__name__}: "
    return f"synchron: warning: {kind}{message}\n"


@contextlib.contextmanager
def plain_warnings():
    """While inside, warnings print as :func:`_format_warning` does (restored
    after; where warnings are recorded, as under pytest, they still are)."""
    before = warnings.formatwarning
    warnings.formatwarning = _format_warning
    try:
        yield
    finally:
        warnings.formatwarning = before


def guarded(command, args) -> int:
    """Run ``command(args)`` and return its exit code, or the code of what it
    raised (a standard output that cannot be written is exit 2 too); warnings
    are printed as one line each."""
    with checked_stdout(), plain_warnings():
        return _run_guarded(command, args)


def _run_guarded(command, args) -> int:
    try:
        code = command(args)
        sys.stdout.flush()
    except KeyboardInterrupt:
        second_interrupt_exits()
        print("synchron: interrupted", file=sys.stderr)
        code = EXIT_INTERRUPTED
    except InputError as exc:
        print(f"synchron: error: {exc}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except Exception as exc:
        if os.environ.get("SYNCHRON_DEBUG"):
            traceback.print_exc()
        print(f"synchron: internal error: {type(exc).__name__}: {exc} "
              "(set SYNCHRON_DEBUG=1 for the traceback)", file=sys.stderr)
        code = EXIT_INTERNAL
    try:
        sys.stdout.flush()
    except StdoutError:  # after the failure reported above: its code stands
        pass
    return code


def exit_process(code: int) -> None:  # pragma: no cover - ends the process
    """End a command-line process with ``code`` (console scripts' last call)."""
    if code == EXIT_INTERRUPTED:
        # the interpreter's shutdown can take a while and restores the default handlers, so a
        # second Ctrl-C then would kill the process with SIGINT (-2): leave at once instead
        second_interrupt_exits()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)
    from models._startup import end_process  # no interpreter tear-down: 0.2-0.4 s of a short command

    end_process(code)
