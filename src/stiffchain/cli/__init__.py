"""The ``stiffchain`` command line: one subcommand per job.

Each subcommand lives in its own module with ``register(subparsers)``, which adds its
parser and sets ``run(args) -> int`` as the parser's ``handler``.  :func:`main` turns
every failure into one line on stderr: bad input exits 2, a failed computation or an
operating-system error (a full disk, a read-only folder) 1, Ctrl-C 130.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import warnings
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

from stiffchain.errors import StiffchainError

__all__ = ["main"]

SUBCOMMANDS = (
    "critical",
    "curve",
    "equilibrium",
    "explore",
    "montecarlo",
    "optimize",
    "plot",
    "reproduce",
    "sweep",
)
EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report it

# Any float a user writes, also negative and in scientific notation: argparse's own test
# (-1, -.5) would take "-7.7e-05" or "-1e3" for an unknown option.
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr and exit code 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {_printable(message)}\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand registered, or only ``command`` when it names one.

    A command line names its subcommand first, so :func:`main` registers that one alone and
    a run imports only the modules its command uses (``stiffchain critical`` never loads the
    path tracer, the plots or the paper's report).
    """
    from stiffchain import __version__

    parser = OneLineParser(
        prog="stiffchain",
        description="Nonlinear stiffness and buckling of compliant serial chains.",
        epilog="Run 'stiffchain COMMAND --help' for the options of one command.",
    )
    parser.add_argument("--version", action="version", version=f"stiffchain {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name in (command,) if command in SUBCOMMANDS else SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def _command_named(argv: Sequence[str]) -> str | None:
    """The subcommand a command line names: its first word that is not an option."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in SUBCOMMANDS else None
        if word == "--":
            return None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); return the exit code.

    With no command it prints the usage and the command list and returns 0.
    """
    parser = build_parser(_command_named(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version and usage errors
        return int(stop.code or 0) if isinstance(stop.code, int) else EXIT_BAD_INPUT
    if args.command is None:
        parser.print_help()
        return 0
    prefix = f"stiffchain {args.command}: error:"
    try:
        # numpy's overflow and division warnings would break the one-line rule; the
        # results they concern are checked (finite forces, residuals) where they are used
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            code = int(args.handler(args))
        sys.stdout.flush()  # a full disk or a closed pipe shows here, not in a traceback at exit
        return code
    except StiffchainError as exc:
        code = EXIT_BAD_INPUT if isinstance(exc, ValueError) else EXIT_FAILED
        print(f"{prefix} {_printable(str(exc))}", file=sys.stderr)
        return code
    except BrokenPipeError:  # output piped into a pager that quit early
        return 0
    except OSError as exc:  # the machine: a full disk, a read-only folder, a file-size limit
        where = f"{exc.filename}: " if exc.filename is not None else ""
        print(f"{prefix} {_printable(where + (exc.strerror or str(exc)))}", file=sys.stderr)
        return EXIT_FAILED
    except MemoryError:
        print(f"{prefix} out of memory", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"stiffchain {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _printable(text: str) -> str:
    """``text`` as one line of plain characters: controls, escapes and lone surrogates escaped."""
    out = []
    for c in text:
        if c.isprintable() and not 0xD800 <= ord(c) <= 0xDFFF:
            out.append(c)
        else:
            out.append(c.encode("unicode_escape", "backslashreplace").decode("ascii"))
    return "".join(out)
