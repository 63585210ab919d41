"""The ``reflow`` command: one module a command, each with ``register(commands)``."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import warnings
from functools import partial

from .. import __version__
from . import animate, bench, demo, info, plot, run, scenes, validate, view
from .arguments import Parser

COMMANDS = (demo, run, view, scenes, animate, plot, bench, validate, info)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="reflow", description="A mass-conserving SPH fluid on the GPU (GLSL compute shaders).")
    parser.add_argument("--version", action="version", version=f"reflow {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        command.register(commands)
    for sub in commands.choices.values():
        sub.set_defaults(parser=sub)  # whose usage an unknown option is said against
    return parser


def _warning(command: str, message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line, as errors are: ``reflow run: warning: ...``."""
    print(f"reflow {command}: warning: {message}", file=sys.stderr)


class Terminated(BaseException):
    """SIGTERM, raised where the process was, so that outputs close (and temporary files go) as on Ctrl+C."""


def _terminate(signum, frame):
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # said against the command's usage, or reflow's where it comes before the command
        given = sys.argv[1:] if argv is None else list(argv)
        before = args.command is None or given.index(unknown[0]) < given.index(args.command)
        (parser if before else args.parser).error(f"unrecognized arguments: {' '.join(unknown)}")
    if args.command is None:  # as argparse answers a missing argument
        parser.print_help(sys.stderr)
        print("reflow: error: give a COMMAND (reflow demo runs the default demo)", file=sys.stderr)
        return 2
    from ..gpu import GLUnavailableError
    from ..io.atomic import os_error_text
    from ..parallel.devices import launched_ranks

    # Signals are handled in the main thread alone. Under MPI a rank blocked in a collective call
    # would never run the handler and its peers would wait for ever: there SIGTERM keeps killing.
    previous = None
    if threading.current_thread() is threading.main_thread() and launched_ranks() == 1:
        previous = signal.getsignal(signal.SIGTERM)  # None: set outside Python; SIG_IGN: ignored; both left alone
        if previous is signal.SIG_IGN:
            previous = None
        if previous is not None:
            signal.signal(signal.SIGTERM, _terminate)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = partial(_warning, args.command)
            return args.run(args)
    except (GLUnavailableError, ValueError) as error:
        print(f"reflow {args.command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a file that cannot be written or read: one line, not a traceback
        print(f"reflow {args.command}: error: {os_error_text(error)}", file=sys.stderr)
        return 1
    except MemoryError as error:  # e.g. frames upscaled beyond the host's memory
        print(f"reflow {args.command}: error: out of memory ({error})", file=sys.stderr)
        return 1
    except RuntimeError as error:  # e.g. an encoder that wrote nothing: the previous file is kept
        print(f"reflow {args.command}: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # outputs already written, and partial logs, are kept as on any error
        print(f"reflow {args.command}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"reflow {args.command}: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
