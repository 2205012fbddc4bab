"""Subcommand registration. Each handler builds a config and calls one library function."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    """Add every subcommand to the argparse sub-parser collection ``sub``."""
    p = sub.add_parser(
        "demo", help="simulate a short tabletop sequence and write a contact sheet to out/demo/"
    )
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.set_defaults(handler=_demo)


def _demo(args: argparse.Namespace) -> int:
    raise NotImplementedError("demo is being built")
