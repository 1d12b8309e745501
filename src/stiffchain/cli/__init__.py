"""The ``stiffchain`` command line: one subcommand per job.

Each subcommand lives in its own module with ``register(subparsers)``, which adds its
parser and sets ``run(args) -> int`` as the parser's ``handler``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from ..errors import StiffchainError

__all__ = ["main"]

SUBCOMMANDS = ("critical", "reproduce", "plot", "curve")
EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The full parser, with every subcommand registered."""
    from .. import __version__

    parser = OneLineParser(
        prog="stiffchain",
        description="Nonlinear stiffness and buckling of compliant serial chains.",
    )
    parser.add_argument("--version", action="version", version=f"stiffchain {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version and usage errors
        return int(stop.code or 0) if isinstance(stop.code, int) else EXIT_BAD_INPUT
    try:
        return int(args.handler(args))
    except StiffchainError as exc:
        code = EXIT_BAD_INPUT if isinstance(exc, ValueError) else EXIT_FAILED
        print(f"stiffchain {args.command}: error: {exc}", file=sys.stderr)
        return code
    except BrokenPipeError:  # output piped into a pager that quit early
        return 0
