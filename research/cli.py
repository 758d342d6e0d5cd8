"""``shipgnc`` command line.

Each subcommand lives in :mod:`shipgnc.research.commands` (one module a command). Bad input -- a
malformed scenario, an unknown name, a value out of range, an unusable ``--out`` -- prints one
line naming the field and the allowed values to stderr and exits with status 2, writing nothing.
Ctrl-C and SIGTERM end a command with status 130 / 143 after removing its temporary folders
(:mod:`shipgnc.research.output`). An unexpected exception is a bug: one line and status 70
(``SHIPGNC_DEBUG=1`` re-raises it with its traceback).
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import signal
import sys
import threading
import warnings

from shipgnc._version import __version__

COMMAND_MODULES = (
    "shipgnc.research.commands.catalog",
    "shipgnc.research.commands.run",
    "shipgnc.research.commands.compare",
    "shipgnc.research.commands.paper",
    "shipgnc.research.commands.manoeuvre",
    "shipgnc.research.commands.identify",
    "shipgnc.research.commands.analyze",
    "shipgnc.research.commands.campaign",
    "shipgnc.research.commands.summarize",
    "shipgnc.research.commands.cache",
    "shipgnc.research.commands.plants",
    "shipgnc.research.commands.design",
)
EXIT_BAD_INPUT, EXIT_SOFTWARE, EXIT_SIGINT, EXIT_SIGTERM = 2, 70, 130, 143
#: a reader of stdout that went away (``shipgnc ... | head``): 128 + SIGPIPE, what a shell reports
EXIT_SIGPIPE = 141


class UsageError(ValueError):
    """Bad input from the command line (exit status 2)."""


class _ArgumentError(Exception):
    """argparse's complaint, carried out of the parser as one line."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the field and the problem), not the usage text."""

    def error(self, message):  # noqa: D102 - argparse API
        raise _ArgumentError(f"{self.prog}: error: {message}")


class Terminated(BaseException):
    """SIGTERM received: unwinds like Ctrl-C so that ``finally`` blocks remove temporary files."""


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser with every subcommand of COMMAND_MODULES registered."""
    parser = _Parser(prog="shipgnc", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"shipgnc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # a command whose optional module is absent
            if exc.name and exc.name.startswith(name):
                continue
            raise
        module.register(sub)
    return parser


@contextlib.contextmanager
def _sigterm_raises():
    """SIGTERM raises :class:`Terminated` in the main thread for the duration (then restored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 2000 else text[:1997] + "..."


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"shipgnc: warning: {_one_line(message)}", file=sys.stderr if file is None else file)


def _silence_stdout() -> None:
    """Point stdout at /dev/null (after a broken pipe; see the Python docs' note on SIGPIPE)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):   # stdout without a file descriptor (captured in a test)
        pass


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``shipgnc`` script; returns the exit status (2 on bad input)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        print(_one_line(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    with _sigterm_raises(), warnings.catch_warnings():
        warnings.showwarning = _show_warning  # one line a warning, like the errors (restored on exit)
        try:
            status = int(args.func(args) or 0)
            sys.stdout.flush()   # here, so that a reader gone away is a BrokenPipeError below
            return status
        except (ValueError, FileNotFoundError, IsADirectoryError) as exc:
            print(f"shipgnc {args.command}: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except RecursionError:  # a parser recursing into pathologically nested input
            print(f"shipgnc {args.command}: error: input nested too deeply", file=sys.stderr)
            return EXIT_BAD_INPUT
        except BrokenPipeError:
            # the reader closed the pipe (``| head``): not an error of ours, and nothing more to
            # say; stdout goes to /dev/null so that the interpreter's own flush at exit is quiet
            _silence_stdout()
            return EXIT_SIGPIPE
        except KeyboardInterrupt:
            print(f"shipgnc {args.command}: interrupted", file=sys.stderr)
            return EXIT_SIGINT
        except Terminated:
            print(f"shipgnc {args.command}: terminated", file=sys.stderr)
            return EXIT_SIGTERM
        except MemoryError:
            print(f"shipgnc {args.command}: error: out of memory", file=sys.stderr)
            return EXIT_BAD_INPUT
        except Exception as exc:
            if os.environ.get("SHIPGNC_DEBUG"):
                raise
            print(f"shipgnc {args.command}: internal error ({type(exc).__name__}: {_one_line(exc)}); "
                  "please report it (SHIPGNC_DEBUG=1 shows the traceback)", file=sys.stderr)
            return EXIT_SOFTWARE


if __name__ == "__main__":
    sys.exit(main())
