"""Entry point: ``mvrec <command> ...``; user errors exit 2 with one message, no traceback."""

from __future__ import annotations

import argparse
import errno
import os
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

from mvrec import __version__
from mvrec.cli._commands import FIX_OUTPUT as _FIX
from mvrec.errors import MVRecError

Handler = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(2, f"mvrec: error: {message}\n")


class _SubcommandParser(_Parser):
    """A subcommand's parser: it refuses the arguments it does not know itself, so the usage
    shown is the subcommand's (argparse would pass them up to ``mvrec``'s, which shows its own)."""

    def parse_known_args(  # type: ignore[override]
        self, args: list[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        parsed, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return parsed, extras


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mvrec",
        description="Multi-view, multi-observer object recognition: simulate, recognise, evaluate.",
    )
    parser.add_argument("--version", action="version", version=f"mvrec {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_SubcommandParser)
    from mvrec.cli import _commands

    _commands.register(sub)
    return parser


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: object = None,
    line: str | None = None,
) -> None:
    """A warning as one line on stderr (``--debug`` keeps Python's form, with file and line)."""
    print(f"mvrec: warning: {message}", file=sys.stderr)


_OUTPUT_FLAGS = (("--json", "json"), ("--out", "out"), ("--cache", "cache"))
"""The flags that name where a command writes, and their argparse destinations.  ``--bop-csv``
(``mvrec run``) is checked before the work like them, but its files are written by
:func:`mvrec.data.bop.write_bop19_csv`, which reports a write that fails after the checks as an
InputError naming the file, so no OSError of them reaches :func:`_output_of`."""

_WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})
"""Errors only a write raises; Python gives them no file name (the file was opened before)."""

_BESIDE = frozenset({".png", ".anno"})
"""What commands write beside an output file: plots (the benches), the V4R annotation
(recognize)."""


def _output_of(args: argparse.Namespace, exc: OSError) -> str | None:
    """The message for an output that failed after the checks (a disk that filled up), naming
    the flag that gave it; None if ``exc`` is not about one of the command's outputs."""
    given = [
        (flag, getattr(args, dest), Path(os.path.abspath(getattr(args, dest))))
        for flag, dest in _OUTPUT_FLAGS
        if getattr(args, dest, None) is not None
    ]
    reason = exc.strerror or str(exc)
    fix = "free some space, or choose another place" if exc.errno in _WRITE_ERRNOS else _FIX
    if exc.filename is not None:
        failed = Path(os.path.abspath(os.fsdecode(exc.filename)))
        for flag, value, path in given:
            if failed == path:
                return f"{flag} {value}: {reason}; the output could not be written: {fix}"
        for flag, value, path in given:  # a file in an output folder, or written beside an output file
            beside = path.suffix and failed.parent == path.parent and failed.suffix in _BESIDE
            if path in failed.parents or beside:
                return f"{flag} {value}: {exc.filename}: {reason}; {fix}"
        return None
    if exc.errno in _WRITE_ERRNOS and given:
        named = " or ".join(f"{flag} {value}" for flag, value, _ in given)
        return f"{named}: {reason} while writing the output; {fix}"
    return None


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 2 bad input)."""
    parser = build_parser()
    words = list(sys.argv[1:] if argv is None else argv)
    if "--debug" in words[1:]:  # the flag is the top parser's, but a user puts it anywhere
        words = ["--debug", *(w for w in words if w != "--debug")]
    args = parser.parse_args(words)
    if args.command is None:
        parser.print_help()
        return 2
    handler: Handler = args.handler
    try:
        with warnings.catch_warnings():
            if not args.debug:
                warnings.showwarning = _show_warning
            return handler(args)
    except MVRecError as exc:
        if args.debug:
            raise
        print(f"mvrec: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that could not be read or written after the checks (disk full, ...)
        if args.debug:
            raise
        output = _output_of(args, exc)
        if output is not None:
            print(f"mvrec: error: {output} (--debug shows the traceback)", file=sys.stderr)
            return 2
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"mvrec: error: {where}{exc.strerror or exc} (--debug shows the traceback)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mvrec: interrupted", file=sys.stderr)
        return 130
