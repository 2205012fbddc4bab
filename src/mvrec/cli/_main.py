"""Entry point: ``mvrec <command> ...``; user errors exit 2 with one message, no traceback."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable

from mvrec import __version__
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
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"mvrec: error: {where}{exc.strerror or exc} (--debug shows the traceback)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mvrec: interrupted", file=sys.stderr)
        return 130
